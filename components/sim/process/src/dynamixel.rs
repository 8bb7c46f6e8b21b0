//! The Dynamixel bus emulator beside the sim plant (`[actuator_bridge.dynamixel] emulate =
//! true`): a pseudo-terminal whose servos are the plant's joints. The servos sense the joints
//! (Present Position / Velocity in their units) before each read is answered, and the plant's
//! joints follow the servos' set-points (Goal Velocity, or an AX-12's position loop) — so that the
//! bridge's dynamixel backend runs against the wire protocol with the simulated arm behind it.
//! The plant's own command timeout never fires here: a servo holds its set-point until its Bus
//! Watchdog (X-series) stops it, or forever (AX-12), as the real ones do.
//!
//! The bridge finds the pty through a symbolic link named after the graph ([`rendezvous`]).
//! The emulator's clock is the plant's time in lockstep (the run depends on the data only) and
//! the wall clock in real time.

use anyhow::{Context, Result};
use cabwipe_actuator_bridge::dynamixel::Joint;
use cabwipe_actuator_bridge::ActuatorParams;
use cabwipe_dynamixel::emulator::{Bus, Counters, Faults};
use cabwipe_dynamixel::serial::Pty;
use cabwipe_dynamixel::servo::Servo;
use cabwipe_runtime::Graph;
use cabwipe_sim::Plant;
use std::path::PathBuf;
use std::time::Instant;

/// Where a graph's emulated bus is linked: the bridge opens this path.
pub fn rendezvous(graph: &Graph) -> PathBuf {
    cabwipe_node::rendezvous::path(graph, cabwipe_node::rendezvous::DYNAMIXEL_BUS)
}

pub struct DxlHost {
    pty: Pty,
    bus: Bus,
    joints: Vec<Joint>,
    link: PathBuf,
    /// In real time, the bus's clock starts at the first bytes on the line (the faults' and the
    /// watchdogs' times count from there, not from the plant's start, which on a loaded machine
    /// may come seconds before the bridge's first packet).
    t0: Option<Instant>,
    lockstep: bool,
}

impl DxlHost {
    /// `None` unless the manifest asks for an emulated bus.
    pub fn start(p: &ActuatorParams, dof: usize, graph: &Graph, lockstep: bool) -> Result<Option<DxlHost>> {
        let Some(d) = p.dynamixel.as_ref().filter(|d| d.emulate) else { return Ok(None) };
        let joints = d.joints(dof).map_err(|(f, why)| anyhow::anyhow!("actuator_bridge.{f}: {why}"))?;
        let link = rendezvous(graph);
        let host = DxlHost::serve_at(d, joints, Some(link.clone()), lockstep)?;
        Ok(Some(host))
    }

    /// A bus for `joints` as the manifest sets them up (ids, baud, return delay), linked at
    /// `link` if given.
    pub fn serve_at(
        d: &cabwipe_actuator_bridge::DynamixelParams,
        joints: Vec<Joint>,
        link: Option<PathBuf>,
        lockstep: bool,
    ) -> Result<DxlHost> {
        let servos = joints.iter().map(|j| Servo::new(j.model, j.id, d.baud, d.return_delay_us)).collect();
        let f = &d.faults;
        let faults = Faults {
            silent_id: f.silent_id,
            silent_after_s: f.silent_after_s,
            corrupt_every: f.corrupt_every,
            overload_id: f.overload_id,
            overload_after_s: f.overload_after_s,
            baud: f.baud,
        };
        let pty = Pty::open().context("dynamixel emulator: cannot open a pseudo-terminal")?;
        let link = match link {
            Some(l) => {
                let _ = std::fs::remove_file(&l);
                std::os::unix::fs::symlink(&pty.path, &l)
                    .with_context(|| format!("dynamixel emulator: cannot link {}", l.display()))?;
                l
            }
            None => PathBuf::new(),
        };
        Ok(DxlHost { pty, bus: Bus::new(d.protocol, servos, faults), joints, link, t0: None, lockstep })
    }

    pub fn path(&self) -> &std::path::Path {
        &self.pty.path
    }

    pub fn pty(&self) -> &Pty {
        &self.pty
    }

    fn now_s(&self, plant: &Plant) -> f64 {
        if self.lockstep {
            plant.time_ns() as f64 * 1e-9
        } else {
            self.t0.map_or(0.0, |t| t.elapsed().as_secs_f64())
        }
    }

    /// The servos sense the joints; the clock's effects (watchdogs, faults) happen.
    fn sense(&mut self, plant: &mut Plant) {
        let js = plant.joint_state();
        let now = self.now_s(plant);
        for (i, (j, s)) in self.joints.iter().zip(self.bus.servos.iter_mut()).enumerate() {
            s.sense(j.servo_angle(js.position[i]), js.velocity[i] * j.direction);
        }
        self.bus.tick(now);
    }

    /// The joints follow the servos' set-points.
    fn drive(&self, plant: &mut Plant) {
        let v: Vec<f64> = self.joints.iter().zip(&self.bus.servos).map(|(j, s)| j.direction * s.setpoint()).collect();
        plant.set_command(&v);
    }

    /// The line has bytes: answer them with the plant as it is now.
    pub fn serve(&mut self, plant: &mut Plant) -> Result<()> {
        self.t0.get_or_insert_with(Instant::now);
        self.sense(plant);
        let now = self.now_s(plant);
        self.bus.serve(&self.pty, now).context("dynamixel emulator: the pseudo-terminal")?;
        self.drive(plant);
        Ok(())
    }

    /// Each plant sample: the servos see the joints, their clocks run, they keep driving.
    pub fn on_sample(&mut self, plant: &mut Plant) {
        self.sense(plant);
        self.drive(plant);
    }

    pub fn finish(self) -> Counters {
        if !self.link.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.link);
        }
        self.bus.counters
    }

    /// The longest a Bus Watchdog took to stop its servo after the last instruction (s).
    pub fn watchdog_stop_after_s(&self) -> f64 {
        self.bus.servos.iter().map(|s| s.watchdog_stop_after_s).fold(0.0, f64::max)
    }
}

/// The counters as the plant's [`cabwipe_interfaces::ComponentStats::device`]
/// ([`cabwipe_interfaces::DYNAMIXEL_EMULATOR_COUNTERS`]); the last is the slowest watchdog stop
/// in µs.
pub fn counters(c: &Counters, watchdog_stop_after_s: f64) -> [u64; cabwipe_interfaces::DEVICE_COUNTERS] {
    [
        c.packets,
        c.replies,
        c.bad_packets,
        c.wrong_baud,
        c.corrupted,
        c.silenced,
        c.watchdog_trips,
        (watchdog_stop_after_s * 1e6) as u64,
    ]
}

/// `cabwipe emulate dynamixel`: the bus served on its pty with the plant in real time behind it,
/// until `stopped()` or `duration` seconds; the counters at the end.
pub fn serve_standalone(
    mut host: DxlHost,
    plant: &mut Plant,
    duration: Option<f64>,
    stopped: impl Fn() -> bool,
) -> Result<[u64; cabwipe_interfaces::DEVICE_COUNTERS]> {
    use std::os::fd::AsRawFd;
    let t0 = Instant::now();
    let fd = host.pty().as_raw_fd();
    while !stopped() {
        let t = t0.elapsed();
        if duration.is_some_and(|d| t.as_secs_f64() >= d) {
            break;
        }
        plant.advance_to(t.as_nanos() as u64);
        host.on_sample(plant);
        // Wait up to 1 ms for the client's bytes (the plant's clock advances at least that often).
        let mut pfd = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd on the pty's master, which the host owns.
        if unsafe { libc::poll(&mut pfd, 1, 1) } > 0 {
            plant.advance_to(t0.elapsed().as_nanos() as u64);
            host.serve(plant)?;
        }
    }
    let slowest = host.watchdog_stop_after_s();
    let c = host.finish();
    Ok(counters(&c, slowest))
}
