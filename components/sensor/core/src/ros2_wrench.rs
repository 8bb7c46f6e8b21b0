//! The `ros2_wrench` backend's parameters (`[sensor.ros2_wrench]`): an F/T sensor read from a
//! ROS 2 topic of `geometry_msgs/msg/WrenchStamped` over DDS — ros2_controllers'
//! force_torque_sensor_broadcaster (`/<name>/wrench`, or `~/wrench_filtered` behind a filter
//! chain), or any F/T driver's — with the same conditioning, rejection and counters as the Net
//! F/T backend. The wrench is taken to be in the sensor frame F (`[tool] sensor`); `frame_id`,
//! when set, must match every message's (the broadcaster's `frame_id` parameter).

use serde::Deserialize;

/// `[sensor.ros2_wrench]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ros2WrenchParams {
    /// The DDS domain (`ROS_DOMAIN_ID`, 0–232).
    #[serde(default)]
    pub domain_id: u16,
    /// Where discovery goes: `localhost` or `subnet` (as `ROS_AUTOMATIC_DISCOVERY_RANGE`).
    #[serde(default = "default_discovery")]
    pub discovery: String,
    /// The topic.
    #[serde(default = "default_topic")]
    pub topic: String,
    /// The frame every message must name (`header.frame_id`); empty: any.
    #[serde(default)]
    pub frame_id: String,
    /// `default` (reliable, keep last 10: the broadcaster's) or `sensor_data` (best effort).
    #[serde(default = "default_qos")]
    pub qos: String,
    /// `graph` (one sample per tick of the graph's clock: the newest message) or `device`
    /// (every message is a sample, published as it arrives).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// The first message is waited for this long at start (s).
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// Simulation: the sim plant publishes its wrench (with the `[sensor]` bias and noise) on
    /// the topic at the control rate, stamped with its time, as a broadcaster would.
    #[serde(default)]
    pub emulate: bool,
}

fn default_discovery() -> String {
    "localhost".into()
}
fn default_topic() -> String {
    "/force_torque_sensor_broadcaster/wrench".into()
}
fn default_qos() -> String {
    "default".into()
}
fn default_pace() -> String {
    "graph".into()
}
fn default_timeout() -> f64 {
    5.0
}

impl Default for Ros2WrenchParams {
    fn default() -> Self {
        toml::from_str("").expect("every key has a default")
    }
}

impl Ros2WrenchParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.domain_id > 232 {
            return Err(("ros2_wrench.domain_id", format!("{}: ROS 2 domains are 0–232", self.domain_id)));
        }
        if !matches!(self.discovery.as_str(), "localhost" | "subnet") {
            return Err((
                "ros2_wrench.discovery",
                format!("`{}`: must be \"localhost\" or \"subnet\"", self.discovery),
            ));
        }
        cabwipe_params::ros2_topic("ros2_wrench.topic", &self.topic, "/force_torque_sensor_broadcaster/wrench")?;
        if !matches!(self.qos.as_str(), "default" | "sensor_data") {
            return Err(("ros2_wrench.qos", format!("`{}`: must be \"default\" or \"sensor_data\"", self.qos)));
        }
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("ros2_wrench.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0 && self.timeout_s <= 600.0) {
            return Err(("ros2_wrench.timeout_s", format!("{}: must be in (0, 600] s", self.timeout_s)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_refusals() {
        let p = Ros2WrenchParams::default();
        assert_eq!(
            (p.topic.as_str(), p.discovery.as_str(), p.emulate),
            ("/force_torque_sensor_broadcaster/wrench", "localhost", false)
        );
        assert_eq!(p.validate(), Ok(()));
        let bad = |t: &str| toml::from_str::<Ros2WrenchParams>(t).unwrap().validate().unwrap_err().0;
        assert_eq!(bad("topic = \"wrench\""), "ros2_wrench.topic");
        assert_eq!(bad("domain_id = 300"), "ros2_wrench.domain_id");
        assert_eq!(bad("discovery = \"lan\""), "ros2_wrench.discovery");
        assert_eq!(bad("qos = \"fast\""), "ros2_wrench.qos");
        assert_eq!(bad("pace = \"fast\""), "ros2_wrench.pace");
        assert_eq!(bad("timeout_s = 0"), "ros2_wrench.timeout_s");
        assert!(toml::from_str::<Ros2WrenchParams>("topics = \"/w\"").is_err(), "unknown keys refused");
    }
}
