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

pub mod baxter;
pub mod dynamixel;
pub mod ros2;
pub mod ur;

pub use baxter::BaxterParams;
use cabwipe_interfaces::{Header, JointState, JointVelocityCommand, COMMAND_WATCHDOG_STOP, MAX_JOINTS};
use cabwipe_kinematics::JointLimits;
pub use dynamixel::DynamixelParams;
pub use ros2::Ros2Params;
use serde::Deserialize;
pub use ur::UrParams;

/// Parameters (the manifest's `[actuator_bridge]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatorParams {
    /// Robot backend: `sim` (the sim plant's joints over the graph), `dynamixel` (a
    /// Dynamixel bus, `[actuator_bridge.dynamixel]`), `ur_rtde` (a Universal Robots arm,
    /// `[actuator_bridge.ur_rtde]`) or `baxter` (a Rethink Baxter over ROS 1,
    /// `[actuator_bridge.baxter]`) or `ros2` (any ros2_control arm over DDS,
    /// `[actuator_bridge.ros2]`).
    #[serde(default = "default_backend")]
    pub backend: String,
    /// Robot cycles without a fresh command before the watchdog stops the arm.
    #[serde(default = "default_watchdog")]
    pub watchdog_cycles: u32,
    #[serde(default)]
    pub dynamixel: Option<DynamixelParams>,
    #[serde(default)]
    pub ur_rtde: Option<UrParams>,
    #[serde(default)]
    pub baxter: Option<BaxterParams>,
    #[serde(default)]
    pub ros2: Option<Ros2Params>,
}

fn default_backend() -> String {
    "sim".into()
}
fn default_watchdog() -> u32 {
    3
}

pub const BACKENDS: &[&str] = &["sim", "dynamixel", "ur_rtde", "baxter", "ros2"];

impl Default for ActuatorParams {
    fn default() -> Self {
        ActuatorParams {
            backend: default_backend(),
            watchdog_cycles: default_watchdog(),
            dynamixel: None,
            ur_rtde: None,
            baxter: None,
            ros2: None,
        }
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
        match &self.dynamixel {
            Some(d) => d.validate()?,
            None if self.backend == "dynamixel" => {
                return Err(("dynamixel", "the dynamixel backend needs an [actuator_bridge.dynamixel] table".into()))
            }
            None => {}
        }
        if self.backend == "ur_rtde" && self.ur_rtde.is_none() {
            return Err(("ur_rtde", "the ur_rtde backend needs an [actuator_bridge.ur_rtde] table".into()));
        }
        if self.backend == "baxter" && self.baxter.is_none() {
            return Err(("baxter", "the baxter backend needs an [actuator_bridge.baxter] table".into()));
        }
        if self.backend == "ros2" && self.ros2.is_none() {
            return Err(("ros2", "the ros2 backend needs an [actuator_bridge.ros2] table".into()));
        }
        Ok(())
    }
}

/// What one robot cycle publishes, and the stop command the watchdog sends, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput {
    /// The joint state for the graph.
    pub joint_state: JointState,
    /// Zero velocity for the robot when the watchdog has fired (sent every cycle while stopped).
    pub stop: Option<JointVelocityCommand>,
}

/// The actuator bridge.
#[derive(Debug, Clone)]
pub struct ActuatorBridge {
    limits: Vec<JointLimits>,
    watchdog_cycles: u32,
    cycles_since_command: u32,
    seq: u64,
    generation: u32,
    /// Commands rejected (wrong count, non-finite).
    pub rejected: u64,
    /// Robot cycles spent stopped by the watchdog.
    pub watchdog_cycles_stopped: u64,
    /// Joint commands clamped at a velocity or position limit.
    pub clamped: u64,
}

impl ActuatorBridge {
    pub fn new(limits: Vec<JointLimits>, p: &ActuatorParams, generation: u32) -> Self {
        ActuatorBridge {
            limits,
            watchdog_cycles: p.watchdog_cycles,
            cycles_since_command: u32::MAX,
            seq: 0,
            generation,
            rejected: 0,
            watchdog_cycles_stopped: 0,
            clamped: 0,
        }
    }

    /// A command from the ik_solver, with the robot's latest joint positions: the command to send
    /// to the robot now (clamped to the velocity limits, and not driving a joint further into a
    /// position limit it has reached), or `None` when it is rejected (and counted).
    pub fn on_command(&mut self, c: &JointVelocityCommand, robot_q: &[f64]) -> Option<JointVelocityCommand> {
        let n = self.limits.len();
        if c.count as usize != n || !c.velocity[..n].iter().all(|v| v.is_finite()) || robot_q.len() < n {
            self.rejected += 1;
            return None;
        }
        let mut out = *c;
        for i in 0..n {
            let l = &self.limits[i];
            let v = c.velocity[i];
            let mut v2 = v.clamp(-l.velocity, l.velocity);
            let q = robot_q[i];
            if (q >= l.upper && v2 > 0.0) || (q <= l.lower && v2 < 0.0) {
                v2 = 0.0;
            }
            if v2 != v {
                self.clamped += 1;
            }
            out.velocity[i] = v2;
        }
        out.velocity[n..].iter_mut().for_each(|v| *v = 0.0);
        self.cycles_since_command = 0;
        Some(out)
    }

    /// One robot cycle: `robot` is the joint state just read from the robot.
    pub fn tick(&mut self, robot: &JointState) -> TickOutput {
        let n = self.limits.len();
        self.cycles_since_command = self.cycles_since_command.saturating_add(1);
        let stop = if self.cycles_since_command > self.watchdog_cycles {
            self.watchdog_cycles_stopped += 1;
            let mut z = JointVelocityCommand { count: n as u32, limited: COMMAND_WATCHDOG_STOP, ..Default::default() };
            z.header.generation = self.generation;
            Some(z)
        } else {
            None
        };
        let mut js = *robot;
        js.header = Header::descend(self.seq, self.generation, &robot.header);
        js.count = n.min(MAX_JOINTS) as u32;
        self.seq += 1;
        TickOutput { joint_state: js, stop }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Vec<JointLimits> {
        vec![
            JointLimits { lower: -1.0, upper: 1.0, velocity: 0.5 },
            JointLimits { lower: -2.0, upper: 2.0, velocity: 1.0 },
        ]
    }

    fn cmd(v: [f64; 2]) -> JointVelocityCommand {
        let mut c = JointVelocityCommand { count: 2, ..Default::default() };
        c.velocity[..2].copy_from_slice(&v);
        c
    }

    fn robot() -> JointState {
        JointState { count: 2, ..Default::default() }
    }

    #[test]
    fn watchdog_stops_after_the_set_cycles_and_resumes_on_a_command() {
        let mut b = ActuatorBridge::new(limits(), &ActuatorParams { watchdog_cycles: 3, ..Default::default() }, 0);
        assert!(b.tick(&robot()).stop.is_some(), "no command yet: stopped");
        let sent = b.on_command(&cmd([0.1, -0.2]), &[0.0, 0.0]).unwrap();
        assert_eq!(&sent.velocity[..2], &[0.1, -0.2]);
        for _ in 0..3 {
            assert!(b.tick(&robot()).stop.is_none());
        }
        let stop = b.tick(&robot()).stop.expect("fourth cycle without a command");
        assert_eq!(&stop.velocity[..2], &[0.0, 0.0]);
        assert!(b.tick(&robot()).stop.is_some(), "held while no command comes");
        b.on_command(&cmd([0.3, 0.0]), &[0.0, 0.0]).unwrap();
        assert!(b.tick(&robot()).stop.is_none(), "resumes");
        assert_eq!(b.watchdog_cycles_stopped, 3);
    }

    #[test]
    fn limits_are_enforced_and_bad_commands_never_reach_the_robot() {
        let mut b = ActuatorBridge::new(limits(), &ActuatorParams::default(), 0);
        let s = b.on_command(&cmd([2.0, -3.0]), &[0.0, 0.0]).unwrap();
        assert_eq!(&s.velocity[..2], &[0.5, -1.0]);
        let s = b.on_command(&cmd([0.2, -0.2]), &[1.0, -2.0]).unwrap();
        assert_eq!(&s.velocity[..2], &[0.0, 0.0], "at the limits, moving further in");
        let s = b.on_command(&cmd([-0.2, 0.2]), &[1.0, -2.0]).unwrap();
        assert_eq!(&s.velocity[..2], &[-0.2, 0.2], "leaving the limits is allowed");
        assert!(b.on_command(&cmd([f64::NAN, 0.0]), &[0.0, 0.0]).is_none());
        let mut three = cmd([0.0, 0.0]);
        three.count = 3;
        assert!(b.on_command(&three, &[0.0, 0.0]).is_none());
        assert_eq!((b.rejected, b.clamped), (2, 4));
    }
}
