//! The actuator bridge's `dynamixel` backend: the arm's servos on one serial bus.
//!
//! At start (any failure is one `error:` line and exit 2, before anything moves): open the
//! port, ping every id and check its model number, torque off, set the Return Delay Time, the
//! mode (X-series: Velocity Control; AX-12: joint mode with the CW/CCW Angle Limits at the
//! URDF's limits), read the Velocity Limit, torque on at zero velocity, arm the Bus Watchdog
//! (X-series). Each tick: read every servo (one SYNC_READ of Present Velocity + Position on
//! Protocol 2.0, one READ each on 1.0), publish the joint state stamped when read. Each command:
//! one SYNC_WRITE (Goal Velocity; AX-12: Goal Position + Moving Speed). A servo that reports a
//! hardware alarm or refuses, or fails `missed_reads` reads in a row, ends the run with its id
//! named, after the zero-velocity stop. See `cabwipe_actuator_bridge::dynamixel` for the units
//! and the AX-12's joint mode.

use crate::Robot;
use anyhow::{anyhow, bail, Context, Result};
use cabwipe_actuator_bridge::dynamixel::Joint;
use cabwipe_actuator_bridge::DynamixelParams;
use cabwipe_dynamixel::client::{BusError, Client};
use cabwipe_dynamixel::model::{from_bytes, to_bytes};
use cabwipe_dynamixel::serial::Serial;
use cabwipe_interfaces::{JointState, JointVelocityCommand, DEVICE_COUNTERS, MAX_JOINTS};
use cabwipe_kinematics::Chain;
use cabwipe_node::transport::Out;
use cabwipe_runtime::{monotonic_ns, Graph};
use std::path::{Path, PathBuf};
use std::time::Duration;

pub struct Arm {
    client: Client,
    joints: Vec<Joint>,
    /// AX-12: the CW/CCW Angle Limits (counts); X-series: unused.
    angle_limits: Vec<(i64, i64)>,
    /// The largest velocity command each servo takes (units).
    velocity_limit: Vec<i64>,
    /// The last Present Position read (counts), and the joint state made of it.
    present: Vec<i64>,
    last: JointState,
    misses: Vec<u32>,
    missed_reads: u32,
    /// The command on the graph (`sim/joint_command`): what was sent, for the recording and, in
    /// lockstep, the plant's word that the sample was answered.
    notice: Out<JointVelocityCommand>,
    lockstep: bool,
    torque_off_on_exit: bool,
    /// The Bus Watchdog setting (X-series), checked every `watchdog_every` cycles; the times a
    /// tripped one was cleared.
    watchdog_units: u8,
    watchdog_every: u64,
    watchdog_clears: u64,
    cycles: u64,
}

/// Waits for the emulated bus the sim plant serves (it starts after the stages in real time).
fn emulated_port(graph: &Graph) -> Result<PathBuf> {
    let link = cabwipe_node::rendezvous::path(graph, cabwipe_node::rendezvous::DYNAMIXEL_BUS);
    cabwipe_node::rendezvous::wait_for(&link, "Dynamixel bus", |p| p.exists().then(|| p.to_path_buf()))
}

/// A lockstep bus's status packet allowance (ms): see [`Arm::open`].
const LOCKSTEP_TIMEOUT_MS: f64 = 1000.0;

/// Transactions of the set-up are tried this many times when the line fails them.
const TRIES: u32 = 3;

/// One transaction of the set-up, tried again on a line error, its failure named.
fn setup<T>(c: &mut Client, j: &Joint, f: impl FnMut(&mut Client) -> Result<T, BusError>) -> Result<T> {
    c.again(TRIES, f).map_err(|e| anyhow!("{} (setting up the joint)", described(c, j, e)))
}

/// A bus error in words; a hardware alert of an X-series servo with what its Hardware Error
/// Status says.
fn described(c: &mut Client, j: &Joint, e: BusError) -> String {
    match e {
        BusError::Alarm { id, .. } if j.model.protocol == 2 => {
            // Its status packets all carry the alert, this one with the register's value.
            let hes = j.model.reg("Hardware Error Status");
            match c.read(id, hes.address, 1) {
                Ok(b) | Err(BusError::Alarm { data: b, .. }) if b.len() == 1 => {
                    format!("servo id {id} reports {}", hardware_errors(from_bytes(&b)))
                }
                _ => format!("servo id {id} reports a hardware alert"),
            }
        }
        e => e.to_string(),
    }
}

/// What a model's Hardware Error Status bits mean (e-Manual XM430-W350, Shutdown(63)).
fn hardware_errors(bits: i64) -> String {
    const NAMES: [(i64, &str); 5] = [
        (0x01, "input voltage"),
        (0x04, "overheating"),
        (0x08, "motor encoder"),
        (0x10, "electrical shock"),
        (0x20, "overload"),
    ];
    let v: Vec<&str> = NAMES.iter().filter(|(b, _)| bits & b != 0).map(|(_, n)| *n).collect();
    if v.is_empty() {
        format!("Hardware Error Status 0x{bits:02x}")
    } else {
        v.join(", ")
    }
}

/// The serial line at the manifest's baud rate, with a client of the manifest's protocol.
fn open_bus(p: &DynamixelParams, port: &Path, timeout_ms: f64) -> Result<Client> {
    let line = Serial::open(port, p.baud).with_context(|| format!("cannot open the serial port {}", port.display()))?;
    Ok(Client::new(line, p.protocol, Duration::from_secs_f64(timeout_ms * 1e-3)))
}

/// Every servo answers a ping with the model the manifest says.
fn check_servos(client: &mut Client, joints: &[Joint], port: &Path, p: &DynamixelParams) -> Result<()> {
    for j in joints {
        match client.again(TRIES, |c| c.ping(j.id)) {
            Ok(n) if n == j.model.number => {}
            Ok(n) => bail!(
                "servo id {} is model number {n}{}, the manifest says {} (model number {})",
                j.id,
                cabwipe_dynamixel::model::by_number(n).map(|m| format!(" ({})", m.name)).unwrap_or_default(),
                j.model.name,
                j.model.number
            ),
            Err(BusError::Timeout { .. }) => bail!(
                "servo id {} does not answer a ping on {} at {} baud (Protocol {}.0): check its id, the baud \
                     rate, the power and the cable",
                j.id,
                port.display(),
                p.baud,
                p.protocol
            ),
            Err(e) => bail!("{} (setting up the joint)", described(client, j, e)),
        }
    }
    Ok(())
}

/// Before a launch on a real bus: the port opens and every servo answers with its model.
/// Nothing is written. (An emulated bus is served by the plant once it runs.)
pub fn preflight(p: &DynamixelParams, chain: &Chain) -> Result<()> {
    let joints = p.joints(chain.dof()).map_err(|(f, why)| anyhow!("actuator_bridge.{f}: {why}"))?;
    let port = PathBuf::from(&p.port);
    let mut client = open_bus(p, &port, p.timeout_ms)?;
    check_servos(&mut client, &joints, &port, p)
}

impl Arm {
    pub fn open(
        p: &DynamixelParams,
        chain: &Chain,
        graph: &Graph,
        notice: Out<JointVelocityCommand>,
        rate_hz: f64,
    ) -> Result<Arm> {
        let port = if p.emulate { emulated_port(graph)? } else { PathBuf::from(&p.port) };
        // In lockstep the bus is the plant's, which answers when it is scheduled: a loaded
        // machine must not turn into a silent servo (a fault injected still shows, later).
        let timeout = if graph.lossless() { p.timeout_ms.max(LOCKSTEP_TIMEOUT_MS) } else { p.timeout_ms };
        let mut arm = Arm::connect(p, chain, &port, notice, timeout)?;
        arm.lockstep = graph.lossless();
        // The Bus Watchdogs are looked at about every 100 ms.
        arm.watchdog_every = (0.1 * rate_hz).ceil().max(1.0) as u64;
        Ok(arm)
    }

    /// Opens the bus and sets every servo up (see the module's description).
    fn connect(
        p: &DynamixelParams,
        chain: &Chain,
        port: &Path,
        notice: Out<JointVelocityCommand>,
        timeout_ms: f64,
    ) -> Result<Arm> {
        let joints = p.joints(chain.dof()).map_err(|(f, why)| anyhow!("actuator_bridge.{f}: {why}"))?;
        let mut client = open_bus(p, port, timeout_ms)?;
        check_servos(&mut client, &joints, port, p)?;
        let mut velocity_limit = Vec::new();
        let mut angle_limits = Vec::new();
        for (j, l) in joints.iter().zip(chain.limits()) {
            let reg = |name: &str| j.model.reg(name);
            let torque = reg("Torque Enable");
            setup(&mut client, j, |c| c.write(j.id, torque.address, &[0]))?;
            let rd = reg("Return Delay Time");
            let want = (p.return_delay_us / 2) as i64;
            if from_bytes(&setup(&mut client, j, |c| c.read(j.id, rd.address, 1))?) != want {
                setup(&mut client, j, |c| c.write(j.id, rd.address, &[want as u8]))?;
            }
            if j.model.protocol == 2 {
                let bw = reg("Bus Watchdog");
                setup(&mut client, j, |c| c.write(j.id, bw.address, &[0]))?;
                let mode = reg("Operating Mode");
                if from_bytes(&setup(&mut client, j, |c| c.read(j.id, mode.address, 1))?) != 1 {
                    setup(&mut client, j, |c| c.write(j.id, mode.address, &[1]))?;
                }
                let vl = reg("Velocity Limit");
                velocity_limit.push(from_bytes(&setup(&mut client, j, |c| c.read(j.id, vl.address, 4))?));
                angle_limits.push((0, 0));
            } else {
                let lim = j.angle_limits(l);
                let cw = reg("CW Angle Limit");
                let bytes = [to_bytes(lim.0, 2), to_bytes(lim.1, 2)].concat();
                if setup(&mut client, j, |c| c.read(j.id, cw.address, 4))? != bytes {
                    setup(&mut client, j, |c| c.write(j.id, cw.address, &bytes))?;
                }
                velocity_limit.push(1023);
                angle_limits.push(lim);
            }
        }
        let n = joints.len();
        let mut arm = Arm {
            client,
            joints,
            angle_limits,
            velocity_limit,
            present: vec![0; n],
            last: JointState { count: n.min(MAX_JOINTS) as u32, ..Default::default() },
            misses: vec![0; n],
            missed_reads: p.missed_reads,
            notice,
            lockstep: false,
            torque_off_on_exit: p.torque_off_on_exit,
            watchdog_units: (p.bus_watchdog_ms / 20.0).round() as u8,
            watchdog_every: 10,
            watchdog_clears: 0,
            cycles: 0,
        };
        // Where the arm is, so that zero velocity holds it there (AX-12): every servo read.
        let mut tries = 0;
        loop {
            arm.read_all()?;
            match arm.misses.iter().position(|m| *m > 0) {
                None => break,
                Some(i) if tries + 1 >= TRIES => bail!("servo id {}: no reading of its position", arm.joints[i].id),
                Some(_) => tries += 1,
            }
        }
        arm.write_velocity(&vec![0.0; n])?;
        for j in arm.joints.clone() {
            let torque = j.model.reg("Torque Enable");
            setup(&mut arm.client, &j, |c| c.write(j.id, torque.address, &[1]))?;
            if j.model.protocol == 2 {
                let bw = j.model.reg("Bus Watchdog");
                let units = (p.bus_watchdog_ms / 20.0).round() as u8;
                setup(&mut arm.client, &j, |c| c.write(j.id, bw.address, &[units]))?;
            }
        }
        Ok(arm)
    }

    /// Reads every servo into `present` / `last`. A servo that fails is tried again next
    /// cycle (its last reading stands) until `missed_reads` in a row; an alarm or a refusal
    /// ends the run at once.
    fn read_all(&mut self) -> Result<()> {
        let protocol = self.client.protocol;
        let first = self.joints[0].model;
        let (address, len) = if protocol == 2 {
            (first.reg("Present Velocity").address, 8)
        } else {
            (first.reg("Present Position").address, 4)
        };
        let ids: Vec<u8> = self.joints.iter().map(|j| j.id).collect();
        let stamp = monotonic_ns();
        let results = self.client.read_each(address, len, &ids);
        for (i, r) in results.into_iter().enumerate() {
            let j = self.joints[i];
            match r {
                Ok(d) => {
                    self.misses[i] = 0;
                    let (counts, units) = if protocol == 2 {
                        (from_bytes(&d[4..8]), from_bytes(&d[0..4]))
                    } else {
                        (from_bytes(&d[0..2]), from_bytes(&d[2..4]))
                    };
                    self.present[i] = counts;
                    self.last.position[i] = j.q(counts);
                    self.last.velocity[i] = j.qd(units);
                }
                Err(e @ (BusError::Timeout { .. } | BusError::Corrupt { .. })) => {
                    self.misses[i] += 1;
                    if self.misses[i] >= self.missed_reads {
                        bail!(
                            "servo id {} stopped answering: {} reads in a row failed (the last: {e})",
                            j.id,
                            self.misses[i]
                        );
                    }
                }
                Err(e) => bail!("{}", described(&mut self.client, &j, e)),
            }
        }
        self.last.stamp_ns = stamp;
        self.cycles += 1;
        Ok(())
    }

    /// X-series: a servo whose Bus Watchdog ran out (the bus was silent too long: the bridge was
    /// held up) has stopped and takes no goal until the error is cleared — which a SYNC_WRITE,
    /// unanswered, would never show. Cleared and re-armed here, as the e-Manual's example does,
    /// and said once per servo; the commands then move it again.
    fn check_watchdogs(&mut self) -> Result<()> {
        if self.client.protocol != 2 {
            return Ok(());
        }
        let bw = self.joints[0].model.reg("Bus Watchdog").address;
        let ids: Vec<u8> = self.joints.iter().map(|j| j.id).collect();
        let states = self.client.read_each(bw, 1, &ids);
        for (id, r) in ids.into_iter().zip(states) {
            if let Ok(d) = r {
                if d[0] == 0xFF {
                    self.watchdog_clears += 1;
                    eprintln!(
                        "actuator_bridge: servo id {id} was stopped by its Bus Watchdog (the bus was silent for \
                         more than {} ms); cleared and re-armed",
                        self.watchdog_units as u32 * 20
                    );
                    self.client.again(TRIES, |c| c.write(id, bw, &[0])).map_err(|e| anyhow!("{e}"))?;
                    let units = self.watchdog_units;
                    self.client.again(TRIES, |c| c.write(id, bw, &[units])).map_err(|e| anyhow!("{e}"))?;
                }
            }
        }
        Ok(())
    }

    /// One SYNC_WRITE of the joint velocities.
    fn write_velocity(&mut self, qd: &[f64]) -> Result<()> {
        let first = self.joints[0].model;
        let (address, len) = if self.client.protocol == 2 {
            (first.reg("Goal Velocity").address, 4)
        } else {
            (first.reg("Goal Position").address, 4)
        };
        let data: Vec<(u8, Vec<u8>)> = self
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.id, j.command(qd[i], self.velocity_limit[i], self.angle_limits[i], self.present[i])))
            .collect();
        self.client.sync_write(address, len, &data).map_err(|e| anyhow!("{e}"))?;
        if self.lockstep {
            // A round trip: the servos have the command before the plant hears it was sent.
            let id = self.joints[0].id;
            self.client.again(TRIES, |c| c.ping(id)).map_err(|e| anyhow!("{e}"))?;
        }
        Ok(())
    }

    /// Zero velocity, the Bus Watchdog off (so that a stopped arm does not end in its error
    /// state), and the torque off if asked. Errors are reported, not returned: this is the way
    /// out.
    fn shut(&mut self) {
        let torque_off = self.torque_off_on_exit;
        let n = self.joints.len();
        if let Err(e) = self.write_velocity(&vec![0.0; n]) {
            eprintln!("actuator_bridge: the stop on exit: {e:#}");
        }
        for j in self.joints.clone() {
            if j.model.protocol == 2 {
                let _ = self.client.write(j.id, j.model.reg("Bus Watchdog").address, &[0]);
            }
            if torque_off {
                if let Err(e) = self.client.write(j.id, j.model.reg("Torque Enable").address, &[0]) {
                    eprintln!("actuator_bridge: torque off on servo id {}: {e}", j.id);
                }
            }
        }
    }
}

impl Robot for Arm {
    fn read(&mut self, tick: &JointState) -> Result<JointState> {
        self.read_all()?;
        if self.cycles.is_multiple_of(self.watchdog_every) {
            self.check_watchdogs()?;
        }
        Ok(JointState { header: tick.header, ..self.last })
    }

    fn send(&mut self, c: &JointVelocityCommand) -> Result<()> {
        let n = self.joints.len();
        self.write_velocity(&c.velocity[..n])?;
        self.notice.send(*c)
    }

    fn stop(&mut self, zero: &JointVelocityCommand) -> Result<()> {
        self.send(zero)
    }

    /// On any exit: zero velocity, then torque off if the manifest says so.
    fn close(&mut self) {
        self.shut();
    }

    fn counters(&self) -> Option<[u64; DEVICE_COUNTERS]> {
        let c = &self.client.counters;
        Some([self.cycles, c.transactions, c.timeouts, c.corrupt, c.refused, c.alarms, c.retries, self.watchdog_clears])
    }
}
