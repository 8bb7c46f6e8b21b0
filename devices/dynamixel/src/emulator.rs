//! An emulated bus of servos: bytes from the controller in, the servos' status packets out,
//! as the e-Manual's Protocol 1.0 and 2.0 pages describe the instructions (PING, READ, WRITE,
//! REG_WRITE, ACTION, SYNC_WRITE; Protocol 2.0 also SYNC_READ and REBOOT) and the status
//! packets (each servo after its Return Delay Time; in a SYNC_READ or a broadcast PING, in the
//! order of the IDs asked). Pure: the host owns the line (a pseudo-terminal) and the clock.
//!
//! Faults for tests: a servo that stops answering, corrupted status packets, an overload, and
//! servos set to another baud rate than the line (they then hear only noise).

use crate::servo::{Refusal, Servo};
use crate::{inst, p1, p2, PacketError};

/// Faults the emulator injects.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// This servo stops answering (and acting) `silent_after_s` after the start (the bus's clock's
    /// zero: the plant's time in lockstep, the first bytes on the line in real time).
    pub silent_id: Option<u8>,
    pub silent_after_s: f64,
    /// Every n-th status packet goes out with a wrong checksum (0: none).
    pub corrupt_every: u32,
    /// This servo overloads `overload_after_s` after the start (as above).
    pub overload_id: Option<u8>,
    pub overload_after_s: f64,
    /// The servos listen at this rate instead of the line's configured one.
    pub baud: Option<u32>,
}

/// What the emulator did (the plant's device counters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Instruction packets understood.
    pub packets: u64,
    /// Status packets sent.
    pub replies: u64,
    /// Instruction packets with a bad checksum (or that could not be framed).
    pub bad_packets: u64,
    /// Packets the servos could not hear: the line's rate differs from theirs.
    pub wrong_baud: u64,
    /// Status packets corrupted on purpose.
    pub corrupted: u64,
    /// Requests a silenced servo did not answer.
    pub silenced: u64,
    /// Bus Watchdog stops.
    pub watchdog_trips: u64,
    /// Goal writes (WRITE or SYNC_WRITE of a goal register) applied.
    pub goal_writes: u64,
}

/// A status packet to send `delay_us` after the previous one (the servo's Return Delay Time).
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    pub delay_us: f64,
    pub bytes: Vec<u8>,
}

pub struct Bus {
    pub protocol: u8,
    pub servos: Vec<Servo>,
    pub faults: Faults,
    pub counters: Counters,
    buf: Vec<u8>,
}

/// One instruction packet, either protocol.
struct Instruction {
    id: u8,
    code: u8,
    params: Vec<u8>,
}

impl Bus {
    pub fn new(protocol: u8, servos: Vec<Servo>, faults: Faults) -> Bus {
        let mut servos = servos;
        if let Some(b) = faults.baud {
            for s in servos.iter_mut() {
                let code = crate::servo::baud_code(s.model, b).unwrap_or(0);
                let reg = s.model.reg("Baud Rate");
                s.write(reg.address, &[code]).expect("Baud Rate is writable with the torque off");
            }
        }
        Bus { protocol, servos, faults, counters: Counters::default(), buf: Vec::new() }
    }

    pub fn servo(&self, id: u8) -> Option<&Servo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    pub fn servo_mut(&mut self, id: u8) -> Option<&mut Servo> {
        self.servos.iter_mut().find(|s| s.id() == id)
    }

    /// The clock's effects: faults that come due, the Bus Watchdogs.
    pub fn tick(&mut self, now_s: f64) {
        let f = self.faults.clone();
        for s in self.servos.iter_mut() {
            if f.overload_id == Some(s.id()) && now_s >= f.overload_after_s && !s.overloaded {
                s.overload();
            }
            let trips = s.watchdog_trips;
            s.watchdog(now_s);
            self.counters.watchdog_trips += s.watchdog_trips - trips;
        }
    }

    fn silent(&self, id: u8, now_s: f64) -> bool {
        self.faults.silent_id == Some(id) && now_s >= self.faults.silent_after_s
    }

    /// Bytes from the line, which the controller sent at `line_baud`: the status packets to send
    /// back, in order.
    pub fn feed(&mut self, bytes: &[u8], line_baud: u32, now_s: f64) -> Vec<Reply> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        loop {
            let parsed = if self.protocol == 1 {
                p1::parse_status(&self.buf).map(|(s, n)| (Instruction { id: s.id, code: s.error, params: s.params }, n))
            } else {
                p2::parse(&self.buf).map(|(p, n)| (Instruction { id: p.id, code: p.instruction, params: p.params }, n))
            };
            match parsed {
                Ok((i, used)) => {
                    self.buf.drain(..used);
                    if !self.servos.iter().any(|s| s.baud() == line_baud) {
                        self.counters.wrong_baud += 1;
                        continue;
                    }
                    if self.protocol == 2 && i.code == inst::STATUS {
                        continue; // another servo's status, on a shared line
                    }
                    self.counters.packets += 1;
                    self.execute(&i, line_baud, now_s, &mut out);
                }
                Err(PacketError::Incomplete) => break,
                Err(PacketError::Checksum { .. }) => {
                    // The addressed servo says so (when it can tell it was addressed).
                    self.counters.bad_packets += 1;
                    let id = if self.protocol == 1 { self.buf.get(2) } else { self.buf.get(4) }.copied();
                    let n = self.frame_len().unwrap_or(1);
                    self.buf.drain(..n.min(self.buf.len()));
                    if let Some(id) = id.filter(|id| *id != crate::BROADCAST) {
                        self.status(id, Err(Refusal::Checksum), now_s, &mut out);
                    }
                }
                Err(_) => {
                    // Noise before a header, or a length that cannot be: skip a byte.
                    self.counters.bad_packets += 1;
                    self.buf.drain(..1);
                }
            }
        }
        // Never hold more than a packet's worth of noise.
        if self.buf.len() > 1024 {
            self.buf.clear();
        }
        self.counters.replies += out.len() as u64;
        out
    }

    /// The length of the packet at the front of the buffer, as its length field says.
    fn frame_len(&self) -> Option<usize> {
        let b = &self.buf;
        if self.protocol == 1 {
            b.get(3).map(|l| 4 + *l as usize)
        } else {
            Some(7 + u16::from_le_bytes([*b.get(5)?, *b.get(6)?]) as usize)
        }
    }

    /// The status packet of servo `id` for a result, unless it is silent or may not answer.
    fn status(&mut self, id: u8, result: Result<Vec<u8>, Refusal>, now_s: f64, out: &mut Vec<Reply>) {
        if self.silent(id, now_s) {
            self.counters.silenced += 1;
            return;
        }
        let Some(s) = self.servo(id) else { return };
        let (alarm, delay_us) = (s.alarm_bits(), s.return_delay_us());
        let (params, error) = match result {
            Ok(p) => (p, alarm),
            Err(r) if self.protocol == 1 => (Vec::new(), alarm | r.p1_bits()),
            Err(r) => (Vec::new(), alarm | r.p2_number()),
        };
        let mut bytes =
            if self.protocol == 1 { p1::instruction(id, error, &params) } else { p2::status(id, error, &params) };
        let n = self.counters.replies + out.len() as u64 + 1;
        if self.faults.corrupt_every > 0 && n.is_multiple_of(self.faults.corrupt_every as u64) {
            *bytes.last_mut().expect("a packet") ^= 0x5A;
            self.counters.corrupted += 1;
        }
        out.push(Reply { delay_us, bytes });
    }

    /// The servos an instruction reaches (its ID, or all for the broadcast ID), that can hear it.
    fn reached(&self, id: u8, line_baud: u32) -> Vec<u8> {
        self.servos
            .iter()
            .filter(|s| (id == crate::BROADCAST || s.id() == id) && s.baud() == line_baud)
            .map(|s| s.id())
            .collect()
    }

    fn execute(&mut self, i: &Instruction, line_baud: u32, now_s: f64, out: &mut Vec<Reply>) {
        let reached = self.reached(i.id, line_baud);
        for id in &reached {
            if !self.silent(*id, now_s) {
                self.servo_mut(*id).expect("reached").heard(now_s);
            }
        }
        let broadcast = i.id == crate::BROADCAST;
        match i.code {
            inst::SYNC_WRITE => self.sync_write(&i.params, now_s),
            inst::SYNC_READ if self.protocol == 2 => self.sync_read(&i.params, line_baud, now_s, out),
            inst::PING if broadcast && self.protocol == 2 => {
                for id in reached {
                    let r = self.ping_params(id);
                    self.status(id, Ok(r), now_s, out);
                }
            }
            _ => {
                for id in reached {
                    if self.silent(id, now_s) {
                        if !broadcast {
                            self.counters.silenced += 1;
                        }
                        continue;
                    }
                    let r = self.one(id, i);
                    let answers = self.servo_mut(id).expect("reached").answers(i.code);
                    if !broadcast && answers {
                        self.status(id, r, now_s, out);
                    }
                }
            }
        }
    }

    fn ping_params(&self, id: u8) -> Vec<u8> {
        let s = self.servo(id).expect("a servo");
        if self.protocol == 1 {
            return Vec::new();
        }
        let mut p = (s.get("Model Number") as u16).to_le_bytes().to_vec();
        p.push(s.get("Firmware Version") as u8);
        p
    }

    /// Address and length fields: one byte each in Protocol 1.0, two in 2.0.
    fn address_len(&self, p: &[u8]) -> Option<(u16, u16, usize)> {
        if self.protocol == 1 {
            Some((*p.first()? as u16, *p.get(1)? as u16, 2))
        } else {
            let a = u16::from_le_bytes([*p.first()?, *p.get(1)?]);
            Some((a, u16::from_le_bytes([*p.get(2)?, *p.get(3)?]), 4))
        }
    }

    fn address(&self, p: &[u8]) -> Option<(u16, usize)> {
        if self.protocol == 1 {
            Some((*p.first()? as u16, 1))
        } else {
            Some((u16::from_le_bytes([*p.first()?, *p.get(1)?]), 2))
        }
    }

    /// One servo's part of PING, READ, WRITE, REG_WRITE, ACTION, REBOOT.
    fn one(&mut self, id: u8, i: &Instruction) -> Result<Vec<u8>, Refusal> {
        let ping = self.ping_params(id);
        let proto = self.protocol;
        let al = self.address_len(&i.params);
        let ad = self.address(&i.params);
        let s = self.servo_mut(id).expect("a servo");
        match i.code {
            inst::PING => Ok(ping),
            inst::READ => {
                let (a, n, _) = al.ok_or(Refusal::Range)?;
                s.read(a, n)
            }
            inst::WRITE => {
                let (a, k) = ad.ok_or(Refusal::Range)?;
                let goal = is_goal(s, a);
                s.write(a, &i.params[k..])?;
                self.counters.goal_writes += goal as u64;
                Ok(Vec::new())
            }
            inst::REG_WRITE => {
                let (a, k) = ad.ok_or(Refusal::Range)?;
                s.register(a, &i.params[k..]).map(|_| Vec::new())
            }
            inst::ACTION => s.action().map(|_| Vec::new()),
            REBOOT if proto == 2 => {
                s.reboot();
                Ok(Vec::new())
            }
            _ => Err(Refusal::Instruction),
        }
    }

    /// SYNC_WRITE: `address, length, (id, data)…`; no answer.
    fn sync_write(&mut self, p: &[u8], now_s: f64) {
        let Some((a, n, k)) = self.address_len(p) else { return };
        let mut goal = false;
        for chunk in p[k..].chunks(1 + n as usize).filter(|c| c.len() == 1 + n as usize) {
            if self.silent(chunk[0], now_s) {
                continue;
            }
            if let Some(s) = self.servo_mut(chunk[0]) {
                goal |= is_goal(s, a);
                let _ = s.write(a, &chunk[1..]);
            }
        }
        self.counters.goal_writes += goal as u64;
    }

    /// SYNC_READ: `address, length, id…`; each servo answers in the order asked.
    fn sync_read(&mut self, p: &[u8], line_baud: u32, now_s: f64, out: &mut Vec<Reply>) {
        let Some((a, n, k)) = self.address_len(p) else { return };
        for id in p[k..].iter().copied() {
            let Some(r) = self.servo(id).filter(|s| s.baud() == line_baud).map(|s| s.read(a, n)) else { continue };
            self.status(id, r, now_s, out);
        }
    }
}

impl Bus {
    /// Serves the line once: what the controller sent since the last call, answered after each
    /// servo's Return Delay Time and the bytes' time on the wire at the line's rate. Returns the
    /// bytes taken.
    pub fn serve(&mut self, pty: &crate::serial::Pty, now_s: f64) -> std::io::Result<usize> {
        let mut taken = 0;
        loop {
            let mut b = [0u8; 512];
            let n = pty.read(&mut b)?;
            if n == 0 {
                return Ok(taken);
            }
            taken += n;
            let baud = pty.line_baud();
            for r in self.feed(&b[..n], baud, now_s) {
                let wire_us = r.bytes.len() as f64 * 10.0 / baud.max(1) as f64 * 1e6;
                pause_us(r.delay_us + wire_us);
                pty.write(&r.bytes)?;
            }
        }
    }
}

/// Waits `us` microseconds (spinning the last stretch: a sleep overshoots by ~50 µs).
fn pause_us(us: f64) {
    if us <= 0.0 {
        return;
    }
    let until = std::time::Instant::now() + std::time::Duration::from_secs_f64(us * 1e-6);
    if us > 200.0 {
        std::thread::sleep(std::time::Duration::from_secs_f64((us - 100.0) * 1e-6));
    }
    while std::time::Instant::now() < until {
        std::hint::spin_loop();
    }
}

/// Protocol 2.0 REBOOT.
const REBOOT: u8 = 0x08;

fn is_goal(s: &Servo, address: u16) -> bool {
    s.model.registers.iter().any(|r| r.address == address && (r.name.starts_with("Goal ") || r.name == "Moving Speed"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{to_bytes, AX12, XM430};

    fn x_bus(faults: Faults) -> Bus {
        Bus::new(2, (1..=3).map(|id| Servo::new(XM430, id, 1_000_000, 0)).collect(), faults)
    }

    #[test]
    fn protocol_2_answers_ping_read_write_and_sync_read_byte_for_byte() {
        let mut bus = x_bus(Faults::default());
        // The e-Manual's PING example: ID 1 answers model 1020 (0x03FC) and its firmware.
        let r = bus.feed(&p2::instruction(1, inst::PING, &[]), 1_000_000, 0.0);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].bytes, p2::status(1, 0, &[0xFC, 0x03, 45]));
        // Fed one byte at a time: the same answer once the packet is whole.
        let ping = p2::instruction(2, inst::PING, &[]);
        for b in &ping[..ping.len() - 1] {
            assert!(bus.feed(&[*b], 1_000_000, 0.0).is_empty());
        }
        assert_eq!(bus.feed(&ping[ping.len() - 1..], 1_000_000, 0.0).len(), 1);
        // WRITE Operating Mode 1, Torque Enable 1, Goal Velocity −100; READ it back.
        bus.feed(&p2::instruction(2, inst::WRITE, &[11, 0, 1]), 1_000_000, 0.0);
        bus.feed(&p2::instruction(2, inst::WRITE, &[64, 0, 1]), 1_000_000, 0.0);
        let w = [&[104u8, 0][..], &to_bytes(-100, 4)].concat();
        assert_eq!(bus.feed(&p2::instruction(2, inst::WRITE, &w), 1_000_000, 0.0)[0].bytes, p2::status(2, 0, &[]));
        let r = bus.feed(&p2::instruction(2, inst::READ, &[104, 0, 4, 0]), 1_000_000, 0.0);
        assert_eq!(r[0].bytes, p2::status(2, 0, &to_bytes(-100, 4)));
        // EEPROM with the torque on: Access Error (7).
        let r = bus.feed(&p2::instruction(2, inst::WRITE, &[11, 0, 3]), 1_000_000, 0.0);
        assert_eq!(r[0].bytes, p2::status(2, 7, &[]));
        // SYNC_READ of Present Velocity + Position from 3, 1: one status each, in that order.
        for (i, s) in bus.servos.iter_mut().enumerate() {
            s.sense(0.1 * i as f64, 0.0);
        }
        let r = bus.feed(&p2::sync_read(128, 8, &[3, 1]), 1_000_000, 0.0);
        let ids: Vec<u8> = r.iter().map(|x| p2::parse(&x.bytes).unwrap().0.id).collect();
        assert_eq!(ids, [3, 1]);
        let (st, _) = p2::parse(&r[0].bytes).unwrap();
        assert_eq!(&st.params[4..], &to_bytes(XM430.counts(0.2), 4)[..]);
        // SYNC_WRITE reaches every servo listed, answers nothing.
        let data: Vec<(u8, Vec<u8>)> = (1..=3).map(|id| (id, to_bytes(7 * id as i64, 4))).collect();
        assert!(bus.feed(&p2::sync_write(104, 4, &data), 1_000_000, 0.0).is_empty());
        assert_eq!(bus.servos[2].get("Goal Velocity"), 21);
        assert_eq!(bus.servos[0].get("Goal Velocity"), 7);
        assert_eq!(bus.servos[0].setpoint(), 0.0, "torque off: written, but nothing moves");
        // An unknown instruction: Instruction Error (2).
        assert_eq!(bus.feed(&p2::instruction(1, 0x77, &[]), 1_000_000, 0.0)[0].bytes, p2::status(1, 2, &[]));
        // A corrupted instruction: CRC Error (3) from the addressed servo.
        let mut bad = p2::instruction(1, inst::PING, &[]);
        *bad.last_mut().unwrap() ^= 1;
        assert_eq!(bus.feed(&bad, 1_000_000, 0.0)[0].bytes, p2::status(1, 3, &[]));
        assert_eq!(bus.counters.bad_packets, 1);
    }

    #[test]
    fn protocol_1_answers_the_ax12_instructions() {
        let mut bus = Bus::new(1, (1..=2).map(|id| Servo::new(AX12, id, 1_000_000, 0)).collect(), Faults::default());
        // PING: an empty status.
        assert_eq!(
            bus.feed(&p1::instruction(1, inst::PING, &[]), 1_000_000, 0.0)[0].bytes,
            [0xFF, 0xFF, 1, 2, 0, 0xFC]
        );
        // READ Model Number: 12.
        assert_eq!(
            bus.feed(&p1::instruction(2, inst::READ, &[0, 2]), 1_000_000, 0.0)[0].bytes,
            p1::instruction(2, 0, &[12, 0])
        );
        // SYNC_WRITE of Goal Position + Moving Speed to both; torque first.
        bus.feed(&p1::instruction(crate::BROADCAST, inst::WRITE, &[24, 1]), 1_000_000, 0.0);
        let d = |g: i64, v: i64| [to_bytes(g, 2), to_bytes(v, 2)].concat();
        assert!(bus.feed(&p1::sync_write(30, 4, &[(1, d(1023, 50)), (2, d(0, 60))]), 1_000_000, 0.0).is_empty());
        assert_eq!((bus.servos[0].get("Moving Speed"), bus.servos[1].get("Goal Position")), (50, 0));
        assert!(bus.servos[0].setpoint() > 0.0 && bus.servos[1].setpoint() < 0.0);
        // REG_WRITE then ACTION (broadcast).
        bus.feed(&p1::instruction(1, 4, &[32, 10, 0]), 1_000_000, 0.0);
        assert_eq!(bus.servos[0].get("Moving Speed"), 50);
        bus.feed(&p1::instruction(crate::BROADCAST, 5, &[]), 1_000_000, 0.0);
        assert_eq!(bus.servos[0].get("Moving Speed"), 10);
        // Overload: every status carries bit 5, the torque is off.
        bus.servos[1].overload();
        let r = bus.feed(&p1::instruction(2, inst::READ, &[36, 2]), 1_000_000, 0.0);
        assert_eq!(p1::parse_status(&r[0].bytes).unwrap().0.error, 0x20);
        assert_eq!(bus.servos[1].setpoint(), 0.0);
    }

    #[test]
    fn faults_silence_corrupt_and_deafen() {
        let mut bus = x_bus(Faults { silent_id: Some(2), silent_after_s: 1.0, corrupt_every: 3, ..Default::default() });
        assert_eq!(bus.feed(&p2::instruction(2, inst::PING, &[]), 1_000_000, 0.5).len(), 1);
        assert!(bus.feed(&p2::instruction(2, inst::PING, &[]), 1_000_000, 1.5).is_empty());
        let r = bus.feed(&p2::sync_read(132, 4, &[1, 2, 3]), 1_000_000, 1.5);
        assert_eq!(r.len(), 2, "the silent servo leaves a gap");
        // The third reply overall is corrupted.
        assert!(matches!(p2::parse(&r[1].bytes), Err(PacketError::Checksum { .. })));
        assert_eq!((bus.counters.silenced, bus.counters.corrupted), (2, 1));
        // Servos at 57,600 do not hear a line at 1 M.
        let mut deaf = x_bus(Faults { baud: Some(57600), ..Default::default() });
        assert!(deaf.feed(&p2::instruction(1, inst::PING, &[]), 1_000_000, 0.0).is_empty());
        assert_eq!(deaf.counters.wrong_baud, 1);
        assert_eq!(deaf.feed(&p2::instruction(1, inst::PING, &[]), 57600, 0.0).len(), 1);
    }
}
