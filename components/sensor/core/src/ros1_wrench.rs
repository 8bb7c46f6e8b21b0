//! The `ros1_wrench` backend's parameters (`[sensor.ros1_wrench]`): an F/T sensor read from a
//! ROS 1 topic of `geometry_msgs/WrenchStamped` — e.g. netft_rdt_driver's `/netft_data`, as the
//! paper's lab had its ATI Gamma — with the same conditioning, rejection and counters as the
//! Net F/T backend. The wrench is taken to be in the sensor frame F (`[tool] sensor`), as
//! netft_rdt_driver publishes it; `frame_id`, when set, must match every message's.

use serde::Deserialize;

/// `[sensor.ros1_wrench]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ros1WrenchParams {
    /// The ROS master (`http://host:11311`); empty: `ROS_MASTER_URI` (or, with `emulate`, the
    /// emulated Baxter's master, else one of cabwipe's own on loopback).
    #[serde(default)]
    pub master_uri: String,
    /// The topic.
    #[serde(default = "default_topic")]
    pub topic: String,
    /// The frame every message must name (`header.frame_id`); empty: any.
    #[serde(default)]
    pub frame_id: String,
    /// `graph` (one sample per tick of the graph's clock: the newest message) or `device`
    /// (every message is a sample, published as it arrives).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// The first message is waited for this long at start (s).
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// Simulation: the sim plant publishes its wrench (with the `[sensor]` bias and noise) on
    /// the topic at the control rate, stamped with its time.
    #[serde(default)]
    pub emulate: bool,
}

fn default_topic() -> String {
    "/netft_data".into()
}
fn default_pace() -> String {
    "graph".into()
}
fn default_timeout() -> f64 {
    5.0
}

impl Default for Ros1WrenchParams {
    fn default() -> Self {
        Ros1WrenchParams {
            master_uri: String::new(),
            topic: default_topic(),
            frame_id: String::new(),
            pace: default_pace(),
            timeout_s: default_timeout(),
            emulate: false,
        }
    }
}

impl Ros1WrenchParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !self.master_uri.is_empty() && !self.master_uri.starts_with("http://") {
            return Err((
                "ros1_wrench.master_uri",
                format!("`{}`: a ROS master URI is http://host:port", self.master_uri),
            ));
        }
        if !self.topic.starts_with('/') || self.topic.len() < 2 || self.topic.contains(char::is_whitespace) {
            return Err(("ros1_wrench.topic", format!("`{}`: a global ROS name such as /netft_data", self.topic)));
        }
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("ros1_wrench.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0 && self.timeout_s <= 600.0) {
            return Err(("ros1_wrench.timeout_s", format!("{}: must be in (0, 600] s", self.timeout_s)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_refusals() {
        let p = Ros1WrenchParams::default();
        assert_eq!((p.topic.as_str(), p.pace.as_str(), p.emulate), ("/netft_data", "graph", false));
        assert_eq!(p.validate(), Ok(()));
        let bad = |p: Ros1WrenchParams| p.validate().unwrap_err().0;
        let d = Ros1WrenchParams::default;
        assert_eq!(bad(Ros1WrenchParams { topic: "netft_data".into(), ..d() }), "ros1_wrench.topic");
        assert_eq!(bad(Ros1WrenchParams { master_uri: "ros:11311".into(), ..d() }), "ros1_wrench.master_uri");
        assert_eq!(bad(Ros1WrenchParams { pace: "fast".into(), ..d() }), "ros1_wrench.pace");
        assert_eq!(bad(Ros1WrenchParams { timeout_s: 0.0, ..d() }), "ros1_wrench.timeout_s");
    }
}
