//! The controller's side of the bus: one instruction out, its status packet(s) back within a
//! timeout, over a [`Serial`] line. Either protocol; the errors name the servo.

use crate::serial::Serial;
use crate::{inst, p1, p2, PacketError};
use std::time::{Duration, Instant};

/// What went wrong talking to one servo.
#[derive(Debug)]
pub enum BusError {
    Io(std::io::Error),
    /// No (whole) status packet within the timeout.
    Timeout {
        id: u8,
    },
    /// A status packet that does not check out.
    Corrupt {
        id: u8,
        what: PacketError,
    },
    /// The servo refused the instruction (its error field).
    Refused {
        id: u8,
        what: String,
    },
    /// The servo reports a hardware alarm (overload, overheating, ...); `data` is what the
    /// status packet carried all the same.
    Alarm {
        id: u8,
        what: String,
        data: Vec<u8>,
    },
}

impl std::fmt::Display for BusError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BusError::Io(e) => write!(f, "serial line: {e}"),
            BusError::Timeout { id } => write!(f, "servo id {id} did not answer"),
            BusError::Corrupt { id, what } => write!(f, "servo id {id}: a damaged status packet ({what})"),
            BusError::Refused { id, what } => write!(f, "servo id {id} refused the instruction: {what}"),
            BusError::Alarm { id, what, .. } => write!(f, "servo id {id} reports {what}"),
        }
    }
}

impl std::error::Error for BusError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            BusError::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl BusError {
    pub fn id(&self) -> Option<u8> {
        match self {
            BusError::Io(_) => None,
            BusError::Timeout { id }
            | BusError::Corrupt { id, .. }
            | BusError::Refused { id, .. }
            | BusError::Alarm { id, .. } => Some(*id),
        }
    }
}

/// What the client saw (the bridge's device counters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    pub transactions: u64,
    pub timeouts: u64,
    pub corrupt: u64,
    pub refused: u64,
    pub alarms: u64,
    pub retries: u64,
}

pub struct Client {
    pub line: Serial,
    pub protocol: u8,
    /// How long a status packet may take (beyond the bytes' own time on the wire).
    pub timeout: Duration,
    pub counters: Counters,
    rx: Vec<u8>,
}

/// A servo's answer: its parameters.
pub type Data = Vec<u8>;

impl Client {
    pub fn new(line: Serial, protocol: u8, timeout: Duration) -> Client {
        Client { line, protocol, timeout, counters: Counters::default(), rx: Vec::new() }
    }

    fn packet(&self, id: u8, instruction: u8, params: &[u8]) -> Vec<u8> {
        if self.protocol == 1 {
            p1::instruction(id, instruction, params)
        } else {
            p2::instruction(id, instruction, params)
        }
    }

    /// The time `n` bytes take on the wire (10 bits each).
    fn wire(&self, n: usize) -> Duration {
        Duration::from_secs_f64(n as f64 * 10.0 / self.line.baud as f64)
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), BusError> {
        // A late answer to an earlier instruction must not be taken for this one's.
        self.line.discard_input();
        self.rx.clear();
        self.counters.transactions += 1;
        self.line.send(bytes).map_err(BusError::Io)
    }

    /// The next status packet from servo `id`, carrying `len` parameter bytes.
    fn receive(&mut self, id: u8, len: usize) -> Result<Data, BusError> {
        self.receive_all(&[id], len).pop().expect("one id, one result")
    }

    /// One status packet from each of `ids` (in any order: one that does not answer must not
    /// cost the others theirs), each carrying `len` parameter bytes, within one deadline.
    fn receive_all(&mut self, ids: &[u8], len: usize) -> Vec<Result<Data, BusError>> {
        let deadline = Instant::now() + self.timeout + self.wire((len + 11) * ids.len());
        let mut got: Vec<Option<Result<Data, BusError>>> = ids.iter().map(|_| None).collect();
        while got.iter().any(|g| g.is_none()) {
            let parsed = if self.protocol == 1 {
                p1::parse_status(&self.rx).map(|(s, n)| ((s.id, s.error, s.params), n))
            } else {
                p2::parse(&self.rx).map(|(p, n)| ((p.id, p.error, p.params), n))
            };
            match parsed {
                Ok(((from, error, params), used)) => {
                    self.rx.drain(..used);
                    // Not asked for: a late answer of another servo.
                    if let Some(i) = ids.iter().position(|x| *x == from).filter(|i| got[*i].is_none()) {
                        got[i] = Some(self.judge(from, error, params));
                    }
                    continue;
                }
                Err(PacketError::Incomplete) => {}
                Err(PacketError::Header) => {
                    // Noise (the rest of a damaged packet): keep what could start a header.
                    let keep = self.rx.len().min(3);
                    self.rx.drain(..self.rx.len() - keep);
                }
                Err(what) => {
                    // Damaged: charged to the first servo still owed an answer.
                    self.counters.corrupt += 1;
                    // Past the damaged packet's header (noise may come before it).
                    let header: &[u8] = if self.protocol == 1 { &[0xFF, 0xFF] } else { &[0xFF, 0xFF, 0xFD, 0x00] };
                    let at = self.rx.windows(header.len()).position(|w| w == header).unwrap_or(0);
                    self.rx.drain(..(at + 1).min(self.rx.len()));
                    if let Some(i) = got.iter().position(|g| g.is_none()) {
                        got[i] = Some(Err(BusError::Corrupt { id: ids[i], what }));
                    }
                    continue;
                }
            }
            let mut b = [0u8; 256];
            match self.line.recv(&mut b, deadline) {
                Ok(0) => break,
                Ok(n) => self.rx.extend_from_slice(&b[..n]),
                Err(e) => {
                    for g in got.iter_mut().filter(|g| g.is_none()) {
                        *g = Some(Err(BusError::Io(std::io::Error::new(e.kind(), e.to_string()))));
                    }
                }
            }
        }
        got.into_iter()
            .zip(ids)
            .map(|(g, id)| {
                g.unwrap_or_else(|| {
                    self.counters.timeouts += 1;
                    Err(BusError::Timeout { id: *id })
                })
            })
            .collect()
    }

    /// The status's error field: an alarm (the servo's hardware) or a refusal.
    fn judge(&mut self, id: u8, error: u8, params: Data) -> Result<Data, BusError> {
        if self.protocol == 1 {
            const ALARMS: u8 = 0x01 | 0x04 | 0x20; // input voltage, overheating, overload
            if error & ALARMS != 0 {
                self.counters.alarms += 1;
                return Err(BusError::Alarm { id, what: p1::error_names(error & ALARMS).join(", "), data: params });
            }
            if error != 0 {
                self.counters.refused += 1;
                return Err(BusError::Refused { id, what: p1::error_names(error).join(", ") });
            }
        } else {
            if error & 0x80 != 0 {
                self.counters.alarms += 1;
                return Err(BusError::Alarm { id, what: "a hardware alert".into(), data: params });
            }
            if error != 0 {
                self.counters.refused += 1;
                return Err(BusError::Refused { id, what: p2::error_name(error) });
            }
        }
        Ok(params)
    }

    /// PING: the servo's model number (Protocol 2.0 says it in the answer; 1.0 is read).
    pub fn ping(&mut self, id: u8) -> Result<u16, BusError> {
        let p = self.packet(id, inst::PING, &[]);
        self.send(&p)?;
        if self.protocol == 2 {
            let d = self.receive(id, 3)?;
            return d
                .get(..2)
                .map(|m| u16::from_le_bytes([m[0], m[1]]))
                .ok_or(BusError::Corrupt { id, what: PacketError::Length(d.len()) });
        }
        self.receive(id, 0)?;
        let d = self.read(id, 0, 2)?;
        Ok(u16::from_le_bytes([d[0], d[1]]))
    }

    fn address_len(&self, address: u16, len: u16) -> Vec<u8> {
        if self.protocol == 1 {
            vec![address as u8, len as u8]
        } else {
            [address.to_le_bytes(), len.to_le_bytes()].concat()
        }
    }

    pub fn read(&mut self, id: u8, address: u16, len: u16) -> Result<Data, BusError> {
        let p = self.packet(id, inst::READ, &self.address_len(address, len));
        self.send(&p)?;
        let d = self.receive(id, len as usize)?;
        if d.len() != len as usize {
            self.counters.corrupt += 1;
            return Err(BusError::Corrupt { id, what: PacketError::Length(d.len()) });
        }
        Ok(d)
    }

    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        let mut params = if self.protocol == 1 { vec![address as u8] } else { address.to_le_bytes().to_vec() };
        params.extend_from_slice(data);
        let p = self.packet(id, inst::WRITE, &params);
        self.send(&p)?;
        self.receive(id, 0).map(|_| ())
    }

    /// SYNC_WRITE (broadcast, no answer).
    pub fn sync_write(&mut self, address: u16, len: u16, data: &[(u8, Vec<u8>)]) -> Result<(), BusError> {
        let p = if self.protocol == 1 {
            p1::sync_write(address as u8, len as u8, data)
        } else {
            p2::sync_write(address, len, data)
        };
        self.send(&p)?;
        // The line is free again once the packet is out.
        std::thread::sleep(self.wire(p.len()));
        Ok(())
    }

    /// `f` tried up to `tries` times while it fails on the line (no answer, a damaged one): a
    /// refusal or an alarm is the servo's word and is not asked again.
    pub fn again<T>(
        &mut self,
        tries: u32,
        mut f: impl FnMut(&mut Client) -> Result<T, BusError>,
    ) -> Result<T, BusError> {
        let mut left = tries.max(1);
        loop {
            match f(self) {
                Err(BusError::Timeout { .. } | BusError::Corrupt { .. }) if left > 1 => {
                    left -= 1;
                    self.counters.retries += 1;
                }
                r => return r,
            }
        }
    }

    /// The same registers of several servos: one SYNC_READ (Protocol 2.0) or one READ each
    /// (1.0, which has none). One result per servo, in order; a failed read is tried once more.
    pub fn read_each(&mut self, address: u16, len: u16, ids: &[u8]) -> Vec<Result<Data, BusError>> {
        let mut out: Vec<Result<Data, BusError>> = if self.protocol == 2 {
            let p = p2::sync_read(address, len, ids);
            match self.send(&p) {
                Err(_) => ids.iter().map(|id| Err(BusError::Timeout { id: *id })).collect(),
                Ok(()) => self.receive_all(ids, len as usize),
            }
        } else {
            ids.iter().map(|id| self.read(*id, address, len)).collect()
        };
        for (i, id) in ids.iter().enumerate() {
            if matches!(out[i], Err(BusError::Timeout { .. }) | Err(BusError::Corrupt { .. })) {
                self.counters.retries += 1;
                out[i] = self.read(*id, address, len);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulator::{Bus, Faults};
    use crate::model::{to_bytes, AX12, XM430};
    use crate::serial::Pty;
    use crate::servo::Servo;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;

    /// A bus served on a pseudo-terminal by a thread, as the plant serves it.
    fn served(bus: Bus) -> (std::path::PathBuf, Arc<AtomicBool>, std::thread::JoinHandle<Bus>) {
        let pty = Pty::open().unwrap();
        let path = pty.path.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let s2 = stop.clone();
        let t = std::thread::spawn(move || {
            let mut bus = bus;
            let t0 = Instant::now();
            while !s2.load(Ordering::Relaxed) {
                bus.tick(t0.elapsed().as_secs_f64());
                bus.serve(&pty, t0.elapsed().as_secs_f64()).unwrap();
                std::thread::sleep(Duration::from_micros(100));
            }
            bus
        });
        (path, stop, t)
    }

    #[test]
    fn a_client_talks_to_the_emulated_bus_over_a_pty_in_both_protocols() {
        let faults = Faults { silent_id: Some(2), silent_after_s: 0.3, ..Default::default() };
        let bus = Bus::new(2, (1..=3).map(|id| Servo::new(XM430, id, 1_000_000, 0)).collect(), faults);
        let (path, stop, t) = served(bus);
        let mut c = Client::new(Serial::open(&path, 1_000_000).unwrap(), 2, Duration::from_millis(20));
        assert_eq!(c.ping(1).unwrap(), 1020);
        assert!(matches!(c.ping(9), Err(BusError::Timeout { id: 9 })));
        c.write(2, 64, &[1]).unwrap();
        match c.write(2, 11, &[1]) {
            Err(BusError::Refused { id: 2, what }) => assert_eq!(what, "access error"),
            other => panic!("EEPROM with the torque on: {other:?}"),
        }
        let r = c.read_each(132, 4, &[1, 2, 3]);
        assert!(r.iter().all(|x| x.as_ref().is_ok_and(|d| d == &to_bytes(2048, 4))), "{r:?}");
        std::thread::sleep(Duration::from_millis(350));
        let r = c.read_each(132, 4, &[1, 2, 3]);
        assert!(r[0].is_ok() && r[2].is_ok(), "{r:?}");
        assert!(matches!(r[1], Err(BusError::Timeout { id: 2 })), "the silent servo is named: {r:?}");
        stop.store(true, Ordering::Relaxed);
        let bus = t.join().unwrap();
        assert!(bus.counters.silenced >= 2);

        let faults = Faults { corrupt_every: 2, overload_id: Some(1), overload_after_s: 0.2, ..Default::default() };
        let bus = Bus::new(1, (1..=2).map(|id| Servo::new(AX12, id, 1_000_000, 0)).collect(), faults);
        let (path, stop, t) = served(bus);
        let mut c = Client::new(Serial::open(&path, 1_000_000).unwrap(), 1, Duration::from_millis(20));
        // Every second status is damaged: read_each tries again.
        let r = c.read_each(0, 2, &[1, 2]);
        assert!(r.iter().all(|x| x.as_ref().is_ok_and(|d| d == &[12, 0])), "{r:?}");
        assert!(c.counters.corrupt >= 1 && c.counters.retries >= 1, "{:?}", c.counters);
        std::thread::sleep(Duration::from_millis(250));
        let r = c.read_each(36, 2, &[1]);
        match &r[0] {
            Err(BusError::Alarm { id: 1, what, data }) => assert_eq!((what.as_str(), data.len()), ("overload", 2)),
            other => panic!("{other:?}"),
        }
        stop.store(true, Ordering::Relaxed);
        t.join().unwrap();
    }
}

#[cfg(test)]
mod count_tests {
    use super::*;
    use crate::emulator::{Bus, Faults};
    use crate::model::XM430;
    use crate::serial::Pty;
    use crate::servo::Servo;

    #[test]
    fn every_damaged_status_is_counted_once() {
        let pty = Pty::open().unwrap();
        let path = pty.path.clone();
        let faults = Faults { corrupt_every: 7, ..Default::default() };
        let mut bus = Bus::new(2, (1..=6).map(|id| Servo::new(XM430, id, 1_000_000, 0)).collect(), faults);
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let s2 = stop.clone();
        let t = std::thread::spawn(move || {
            while !s2.load(std::sync::atomic::Ordering::Relaxed) {
                bus.serve(&pty, 0.0).unwrap();
                std::thread::sleep(Duration::from_micros(50));
            }
            bus.counters
        });
        let mut c = Client::new(Serial::open(&path, 1_000_000).unwrap(), 2, Duration::from_millis(20));
        for _ in 0..50 {
            let r = c.read_each(128, 8, &[1, 2, 3, 4, 5, 6]);
            assert!(r.iter().all(|x| x.is_ok()), "{r:?}");
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let e = t.join().unwrap();
        assert_eq!((c.counters.corrupt, c.counters.timeouts), (e.corrupted, 0), "{:?} {e:?}", c.counters);
    }
}
