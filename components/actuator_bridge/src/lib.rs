//! actuator_bridge stage: forwards joint velocity commands to the robot (backend `sim`, later
//! real servos), publishes the robot's joint state to the graph, and is the last line of safety:
//!
//! - **watchdog**: no fresh valid command for `watchdog_cycles` robot cycles → zero velocity,
//!   held until commands resume;
//! - **validation**: commands with the wrong joint count or non-finite values are rejected
//!   (counted) and never reach the robot;
//! - **limits**: each joint is clamped to its URDF velocity limit, and a joint at (or past) a
//!   position limit is not driven further into it.
//!
//! Pure step functions: [`ActuatorBridge::on_command`] when a command arrives,
//! [`ActuatorBridge::tick`] on each joint state read from the robot.

use cabwipe_interfaces::{Header, JointState, JointVelocityCommand, MAX_JOINTS};
use cabwipe_kinematics::JointLimits;
use serde::Deserialize;

/// Parameters (the manifest's `[actuator_bridge]` section).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorParams {
    /// Robot backend: `sim`.
    #[serde(default = "default_backend")]
    pub backend: String,
    /// Robot cycles without a fresh command before the watchdog stops the arm.
    #[serde(default = "default_watchdog")]
    pub watchdog_cycles: u32,
}

fn default_backend() -> String {
    "sim".into()
}
fn default_watchdog() -> u32 {
    3
}

pub const BACKENDS: &[&str] = &["sim"];

impl Default for ActuatorParams {
    fn default() -> Self {
        ActuatorParams { backend: default_backend(), watchdog_cycles: default_watchdog() }
    }
}

impl ActuatorParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !BACKENDS.contains(&self.backend.as_str()) {
            return Err(("backend", format!("unknown backend `{}` (known: {})", self.backend, BACKENDS.join(", "))));
        }
        if self.watchdog_cycles == 0 {
            return Err(("watchdog_cycles", "must be at least 1".into()));
        }
        Ok(())
    }
}

/// What one tick sends to the robot and publishes to the graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput {
    /// Velocity set-points for the robot's servos (chain order).
    pub robot_command: JointVelocityCommand,
    /// The joint state for the graph.
    pub joint_state: JointState,
    /// True when the watchdog is holding the arm stopped.
    pub watchdog_stopped: bool,
}

/// The actuator bridge.
#[derive(Debug, Clone)]
pub struct ActuatorBridge {
    limits: Vec<JointLimits>,
    watchdog_cycles: u32,
    last: Option<JointVelocityCommand>,
    cycles_since_command: u32,
    seq: u64,
    generation: u32,
    /// Commands rejected (wrong count, non-finite).
    pub rejected: u64,
    /// Robot cycles spent stopped by the watchdog.
    pub watchdog_cycles_stopped: u64,
    /// Commands (per joint) clamped at a velocity or position limit.
    pub clamped: u64,
}

impl ActuatorBridge {
    pub fn new(limits: Vec<JointLimits>, p: &ActuatorParams, generation: u32) -> Self {
        ActuatorBridge {
            limits,
            watchdog_cycles: p.watchdog_cycles,
            last: None,
            cycles_since_command: u32::MAX,
            seq: 0,
            generation,
            rejected: 0,
            watchdog_cycles_stopped: 0,
            clamped: 0,
        }
    }

    /// A command from the ik_solver. Returns false (and counts it) when it is rejected.
    pub fn on_command(&mut self, c: &JointVelocityCommand) -> bool {
        let n = self.limits.len();
        if c.count as usize != n || !c.velocity[..n].iter().all(|v| v.is_finite()) {
            self.rejected += 1;
            return false;
        }
        self.last = Some(*c);
        self.cycles_since_command = 0;
        true
    }

    /// One robot cycle: `robot` is the joint state just read from the robot.
    pub fn tick(&mut self, robot: &JointState) -> TickOutput {
        let n = self.limits.len();
        let stopped = self.cycles_since_command >= self.watchdog_cycles;
        let mut cmd = JointVelocityCommand { count: n as u32, ..Default::default() };
        if let (false, Some(last)) = (stopped, self.last.as_ref()) {
            cmd = *last;
            for i in 0..n {
                let l = &self.limits[i];
                let v = cmd.velocity[i];
                let mut c = v.clamp(-l.velocity, l.velocity);
                let q = robot.position[i];
                if (q >= l.upper && c > 0.0) || (q <= l.lower && c < 0.0) {
                    c = 0.0;
                }
                if c != v {
                    self.clamped += 1;
                }
                cmd.velocity[i] = c;
            }
        } else {
            self.watchdog_cycles_stopped += 1;
        }
        self.cycles_since_command = self.cycles_since_command.saturating_add(1);
        let header = Header {
            seq: self.seq,
            source_seq: robot.header.source_seq,
            source_stamp_ns: robot.header.source_stamp_ns,
            generation: self.generation,
            _reserved: 0,
        };
        self.seq += 1;
        cmd.header.generation = self.generation;
        let mut js = *robot;
        js.header = header;
        js.count = n.min(MAX_JOINTS) as u32;
        TickOutput { robot_command: cmd, joint_state: js, watchdog_stopped: stopped }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Vec<JointLimits> {
        vec![JointLimits { lower: -1.0, upper: 1.0, velocity: 0.5 }, JointLimits { lower: -2.0, upper: 2.0, velocity: 1.0 }]
    }

    fn cmd(v: [f64; 2]) -> JointVelocityCommand {
        let mut c = JointVelocityCommand { count: 2, ..Default::default() };
        c.velocity[..2].copy_from_slice(&v);
        c
    }

    fn robot(q: [f64; 2]) -> JointState {
        let mut s = JointState { count: 2, ..Default::default() };
        s.position[..2].copy_from_slice(&q);
        s
    }

    #[test]
    fn watchdog_stops_after_the_set_cycles_and_resumes_on_a_command() {
        let mut b = ActuatorBridge::new(limits(), &ActuatorParams { backend: "sim".into(), watchdog_cycles: 3 }, 0);
        assert!(b.tick(&robot([0.0, 0.0])).watchdog_stopped, "no command yet: stopped");
        assert!(b.on_command(&cmd([0.1, -0.2])));
        for _ in 0..3 {
            let o = b.tick(&robot([0.0, 0.0]));
            assert!(!o.watchdog_stopped);
            assert_eq!(&o.robot_command.velocity[..2], &[0.1, -0.2]);
        }
        let o = b.tick(&robot([0.0, 0.0]));
        assert!(o.watchdog_stopped);
        assert_eq!(&o.robot_command.velocity[..2], &[0.0, 0.0]);
        b.on_command(&cmd([0.3, 0.0]));
        assert_eq!(b.tick(&robot([0.0, 0.0])).robot_command.velocity[0], 0.3);
    }

    #[test]
    fn limits_are_enforced_and_bad_commands_never_reach_the_robot() {
        let mut b = ActuatorBridge::new(limits(), &ActuatorParams::default(), 0);
        b.on_command(&cmd([2.0, -3.0]));
        let o = b.tick(&robot([0.0, 0.0]));
        assert_eq!(&o.robot_command.velocity[..2], &[0.5, -1.0]);
        b.on_command(&cmd([0.2, -0.2]));
        let o = b.tick(&robot([1.0, -2.0]));
        assert_eq!(&o.robot_command.velocity[..2], &[0.0, 0.0], "at the limits, moving further in");
        assert!(!b.on_command(&cmd([f64::NAN, 0.0])));
        let mut three = cmd([0.0, 0.0]);
        three.count = 3;
        assert!(!b.on_command(&three));
        assert_eq!(b.rejected, 2);
        // The last good command (0.2, −0.2) is still the one in force, away from the limits.
        let o = b.tick(&robot([0.0, 0.0]));
        assert_eq!(&o.robot_command.velocity[..2], &[0.2, -0.2]);
    }
}
