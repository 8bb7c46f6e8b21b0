//! An emulated arm on a topic graph beside the sim plant — a Baxter on ROS 1 ([`crate::baxter`]),
//! a ros2_control arm on DDS ([`crate::ros2`]) — whose joints are the plant's: its joint states
//! go out stamped with the plant's time, and the plant follows the velocities its controller
//! writes.
//!
//! The controller's cycle is the plant's sample, and a command that arrives between samples
//! acts at once (in real time its arrival wakes the plant; in lockstep the bridge's notice on
//! `sim/joint_command` says how many commands to wait for) — so a command acts over the rest of
//! the period, as on the sim backend.

use cabwipe_interfaces::{JointState, DEVICE_COUNTERS};
use cabwipe_sim::Plant;
use std::os::unix::net::UnixStream;
use std::time::Duration;

/// What the plant needs of an emulated arm's device.
pub trait EmulatedArm {
    /// "emulated Baxter", "emulated ros2_control arm": for the plant's messages.
    fn label(&self) -> &'static str;
    /// The wire its commands come over ("TCPROS", "DDS").
    fn wire(&self) -> &'static str;
    /// The controller's cycle at `now_s` with the joints `q`, `qd`: the velocities it writes,
    /// and whether it took a command; its joint states go out when due, stamped `stamp_ns`.
    fn cycle(&mut self, q: &[f64], qd: &[f64], now_s: f64, stamp_ns: u64) -> (Vec<f64>, bool);
    /// Says on stderr what the device did since the last call.
    fn say_events(&mut self);
    /// Waits up to `timeout` until `k` commands have arrived.
    fn wait_for_commands(&self, k: u64, timeout: Duration) -> bool;
    /// Readable when a command has arrived (real time).
    fn command_wake(&self) -> &UnixStream;
    /// Whether, the graph gone, the device still moves the arm: the plant runs it on (up to
    /// 1 s) until it stops — a Baxter's command timeout, a ros2_control arm's zero from the
    /// bridge or its guard.
    fn still_moving(&self) -> bool;
    /// Its counters, and the device gone.
    fn finish(&mut self) -> [u64; DEVICE_COUNTERS];
    /// The ROS 1 master it is on, if it is on one.
    fn ros_master(&self) -> Option<&str> {
        None
    }
}

pub struct ArmHost {
    dev: Box<dyn EmulatedArm>,
    lockstep: bool,
    dof: usize,
    lost_told: bool,
    /// The velocities last set on the plant.
    last_set: Vec<f64>,
    /// The joints the plant last read.
    last_js: JointState,
}

impl ArmHost {
    pub fn new(dev: Box<dyn EmulatedArm>, dof: usize, lockstep: bool) -> ArmHost {
        ArmHost { dev, lockstep, dof, lost_told: false, last_set: vec![0.0; dof], last_js: JointState::default() }
    }

    pub fn ros_master(&self) -> Option<&str> {
        self.dev.ros_master()
    }

    /// The controller's cycle with the joints as last sampled (a new reading would draw the
    /// realistic plant's encoder noise again, and the run would differ from `cabwipe sim`): the
    /// commands that arrived, then its velocities to the plant; the joint states go out when due.
    fn cycle(&mut self, plant: &mut Plant) {
        let js = self.last_js;
        let (q, qd) = (&js.position[..self.dof], &js.velocity[..self.dof]);
        let t = plant.time_ns();
        let (v, took) = self.dev.cycle(q, qd, t as f64 * 1e-9, js.header.source_stamp_ns);
        // A set-point reaches the servos when the controller changes it (a command taken, a
        // timeout's hold, a position servo), once — as the sim backend sets one per command:
        // the realistic plant's command path counts each as a packet.
        if took || v != self.last_set {
            plant.set_command(&v);
            self.last_set = v;
        }
        self.dev.say_events();
    }

    /// The plant's own command timeout (the sim backend's stand-in for a robot controller's
    /// watchdog) is off: the emulated controller is the robot's, with its own rules.
    pub fn take_over(plant: &mut Plant) {
        plant.set_command_timeout(None);
    }

    /// Each plant sample, with the joints it read: the controller's cycle, and its joint states.
    pub fn on_sample(&mut self, plant: &mut Plant, js: &JointState) {
        self.last_js = *js;
        self.cycle(plant);
    }

    /// Lockstep: waits (up to 1 s) until the bridge's `k`-th command has arrived, then the
    /// controller's cycle runs with it. One that never arrives (the bridge is gone) is said once
    /// and the plant goes on with what the controller holds.
    pub fn settle(&mut self, plant: &mut Plant, k: u64) {
        if !self.dev.wait_for_commands(k, Duration::from_secs(1)) && !self.lost_told {
            eprintln!("sim: {}: the bridge's command {k} never arrived over {}", self.dev.label(), self.dev.wire());
            self.lost_told = true;
        }
        self.cycle(plant);
    }

    /// Real time: a command arrived; the controller's cycle runs now.
    pub fn on_inputs(&mut self, plant: &mut Plant) {
        self.cycle(plant);
    }

    /// The descriptor readable when a command has arrived (real time).
    pub fn command_wake(&self) -> &UnixStream {
        self.dev.command_wake()
    }

    /// On the plant's way out: a robot that still moves the arm is run on (up to 1 s) until
    /// it stops.
    pub fn wind_down(&mut self, plant: &mut Plant, period_ns: u64) {
        let t0 = std::time::Instant::now();
        while self.dev.still_moving() && t0.elapsed() < Duration::from_secs(1) {
            plant.advance_to(plant.time_ns() + period_ns);
            let js = plant.joint_state();
            self.on_sample(plant, &js);
            if !self.lockstep {
                std::thread::sleep(Duration::from_nanos(period_ns));
            }
        }
    }

    /// The device's counters, and the device gone.
    pub fn finish(mut self) -> [u64; DEVICE_COUNTERS] {
        self.dev.finish()
    }
}

/// `cabwipe emulate baxter|ros2`: the plant in real time, one `cycle` every `period_ns` (it
/// samples the plant and serves the hosts), until `stopped()` or `duration` seconds.
pub fn run_real_time(
    plant: &mut Plant,
    period_ns: u64,
    duration: Option<f64>,
    stopped: impl Fn() -> bool,
    mut cycle: impl FnMut(&mut Plant),
) {
    let t0 = std::time::Instant::now();
    let mut k = 1u64;
    while !stopped() && duration.is_none_or(|d| t0.elapsed().as_secs_f64() < d) {
        plant.advance_to(k * period_ns);
        cycle(plant);
        k += 1;
        let due = t0 + std::time::Duration::from_nanos(k * period_ns);
        std::thread::sleep(due.saturating_duration_since(std::time::Instant::now()));
    }
}
