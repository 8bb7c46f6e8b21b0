//! The `ros2` backend's parameters (`[actuator_bridge.ros2]`): any ros2_control arm over DDS —
//! velocities to a forward_command_controller of the `velocity` interface, joints from the
//! joint_state_broadcaster — and the emulated arm's settings for a run without one.

use serde::Deserialize;

/// `[actuator_bridge.ros2]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ros2Params {
    /// The DDS domain (`ROS_DOMAIN_ID`, 0–232).
    #[serde(default)]
    pub domain_id: u16,
    /// Where discovery goes (`ROS_AUTOMATIC_DISCOVERY_RANGE`): `localhost` (nothing leaves the
    /// machine: the arm's driver runs on this PC) or `subnet` (the lab network).
    #[serde(default = "default_discovery")]
    pub discovery: String,
    /// The forward controller's command topic (`std_msgs/Float64MultiArray`).
    #[serde(default = "default_command_topic")]
    pub command_topic: String,
    /// The joint_state_broadcaster's topic (`sensor_msgs/JointState`).
    #[serde(default = "default_joint_states_topic")]
    pub joint_states_topic: String,
    /// The controller's `joints` parameter, in its order (a command's values go in this order);
    /// empty: the URDF chain's order.
    #[serde(default)]
    pub joint_order: Vec<String>,
    /// The QoS of both topics: `default` (reliable, keep last 10: ros2_control's) or
    /// `sensor_data` (best effort).
    #[serde(default = "default_qos")]
    pub qos: String,
    /// Each step of the start (the first joint states, the controller's subscriber), s.
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// No joint state for this long (ms) ends the run with the arm stopped.
    #[serde(default = "default_stall")]
    pub stall_ms: f64,
    /// What paces the bridge: `graph` (the sim plant's samples) or `device` (its own timer at
    /// the control rate, each tick taking the latest joint state).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// Simulation: the sim plant serves an emulated ros2_control arm on the domain, and the
    /// bridge drives it.
    #[serde(default)]
    pub emulate: bool,
}

fn default_discovery() -> String {
    "localhost".into()
}
fn default_command_topic() -> String {
    "/forward_velocity_controller/commands".into()
}
fn default_joint_states_topic() -> String {
    "/joint_states".into()
}
fn default_qos() -> String {
    "default".into()
}
fn default_timeout() -> f64 {
    5.0
}
fn default_stall() -> f64 {
    100.0
}
fn default_pace() -> String {
    "graph".into()
}

type Invalid = (&'static str, String);

/// A ROS 2 topic name as rcl accepts it (absolute here: no node namespace to resolve against).
fn topic_ok(t: &str) -> bool {
    t.starts_with('/')
        && !t.ends_with('/')
        && !t.contains("//")
        && !t.contains("__")
        && t[1..].split('/').all(|p| {
            !p.is_empty()
                && !p.starts_with(|c: char| c.is_ascii_digit())
                && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

impl Ros2Params {
    /// The checks that need no robot; `chain` is the URDF chain's joints.
    pub fn validate(&self, chain: &[String]) -> Result<(), Invalid> {
        if self.domain_id > 232 {
            return Err(("ros2.domain_id", format!("{}: ROS 2 domains are 0–232", self.domain_id)));
        }
        if !matches!(self.discovery.as_str(), "localhost" | "subnet") {
            return Err(("ros2.discovery", format!("`{}`: must be \"localhost\" or \"subnet\"", self.discovery)));
        }
        if !matches!(self.qos.as_str(), "default" | "sensor_data") {
            return Err(("ros2.qos", format!("`{}`: must be \"default\" or \"sensor_data\"", self.qos)));
        }
        for (k, t) in
            [("ros2.command_topic", &self.command_topic), ("ros2.joint_states_topic", &self.joint_states_topic)]
        {
            if !topic_ok(t) {
                return Err((k, format!("`{t}`: an absolute ROS 2 topic name (/a/b: letters, digits, _)")));
            }
        }
        for (k, v, hi, unit) in
            [("ros2.timeout_s", self.timeout_s, 600.0, "s"), ("ros2.stall_ms", self.stall_ms, 60_000.0, "ms")]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err((k, format!("{v}: must be a positive number")));
            }
            cabwipe_params::within(k, v, 0.0, hi, unit)?;
        }
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("ros2.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        if !self.joint_order.is_empty() {
            let mut a = self.joint_order.clone();
            let mut b = chain.to_vec();
            a.sort();
            b.sort();
            if a != b {
                return Err((
                    "ros2.joint_order",
                    format!(
                        "[{}] is not the URDF chain's joints ({}) in some order: list the controller's `joints` \
                         parameter as its YAML does",
                        self.joint_order.join(", "),
                        chain.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The controller's joint order (the chain's if none is given).
    pub fn controller_joints(&self, chain: &[String]) -> Vec<String> {
        if self.joint_order.is_empty() {
            chain.to_vec()
        } else {
            self.joint_order.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_ros2_controls_and_bad_values_are_named() {
        let chain: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
        let p: Ros2Params = toml::from_str("emulate = true").unwrap();
        assert_eq!(
            (p.domain_id, p.discovery.as_str(), p.command_topic.as_str(), p.joint_states_topic.as_str()),
            (0, "localhost", "/forward_velocity_controller/commands", "/joint_states")
        );
        assert_eq!(p.validate(&chain), Ok(()));
        assert_eq!(p.controller_joints(&chain), chain);
        let bad = |t: &str| toml::from_str::<Ros2Params>(t).unwrap().validate(&chain).unwrap_err().0;
        assert_eq!(bad("domain_id = 233"), "ros2.domain_id");
        assert_eq!(bad("discovery = \"everywhere\""), "ros2.discovery");
        assert_eq!(bad("qos = \"reliable\""), "ros2.qos");
        assert_eq!(bad("command_topic = \"forward_velocity_controller/commands\""), "ros2.command_topic");
        assert_eq!(bad("joint_states_topic = \"/joint states\""), "ros2.joint_states_topic");
        assert_eq!(bad("joint_order = [\"a\"]"), "ros2.joint_order");
        assert_eq!(bad("joint_order = [\"a\", \"c\"]"), "ros2.joint_order");
        assert_eq!(bad("pace = \"own\""), "ros2.pace");
        let swapped: Ros2Params = toml::from_str("joint_order = [\"b\", \"a\"]").unwrap();
        assert_eq!(swapped.validate(&chain), Ok(()));
        assert!(toml::from_str::<Ros2Params>("domain = 3").is_err(), "unknown keys refused");
    }
}
