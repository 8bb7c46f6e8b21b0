//! The `baxter` backend's parameters (`[actuator_bridge.baxter]`): a Rethink Baxter driven over
//! ROS 1 in velocity mode, as baxter_interface drives it, and the emulated Baxter's settings for
//! a run without the robot.

use serde::Deserialize;

/// `[actuator_bridge.baxter]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaxterParams {
    /// The ROS master (`http://host:11311`); empty: `ROS_MASTER_URI`. With `emulate`, empty
    /// starts a master of cabwipe's own on a free loopback port.
    #[serde(default)]
    pub master_uri: String,
    /// The limb: `right` or `left`.
    #[serde(default = "default_side")]
    pub side: String,
    /// The robot's command timeout (s), set on `joint_command_timeout` at start: no command for
    /// this long and the robot leaves velocity mode and holds its position (Baxter's default 0.2).
    #[serde(default = "default_command_timeout")]
    pub command_timeout_s: f64,
    /// The joint states' rate (Hz), set on `/robot/joint_state_publish_rate` at start (Baxter's
    /// default 100).
    #[serde(default = "default_rate")]
    pub joint_state_rate_hz: f64,
    /// Each step of the start (the master, the first joint states, enabling, a subscriber on the
    /// command topic), s.
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// No joint state for this long (ms) ends the run with the arm stopped.
    #[serde(default = "default_stall")]
    pub stall_ms: f64,
    /// What paces the bridge: `graph` (the sim plant's samples) or `device` (its own timer at
    /// the control rate, each tick taking the latest joint state).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// Simulation: the sim plant serves an emulated Baxter on the master (its own, on loopback,
    /// if `master_uri` is empty), and the bridge drives it.
    #[serde(default)]
    pub emulate: bool,
}

fn default_side() -> String {
    "right".into()
}
fn default_command_timeout() -> f64 {
    0.2
}
fn default_rate() -> f64 {
    100.0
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

impl BaxterParams {
    /// The checks that need no robot; `rate_hz` is the graph's control rate.
    pub fn validate(&self, rate_hz: f64) -> Result<(), Invalid> {
        if !matches!(self.side.as_str(), "right" | "left") {
            return Err(("baxter.side", format!("`{}`: a Baxter's limbs are `right` and `left`", self.side)));
        }
        if !self.master_uri.is_empty() && !self.master_uri.starts_with("http://") {
            return Err(("baxter.master_uri", format!("`{}`: a ROS master URI is http://host:port", self.master_uri)));
        }
        for (k, v, lo, hi, unit) in [
            ("baxter.command_timeout_s", self.command_timeout_s, 0.0, 10.0, "s"),
            ("baxter.joint_state_rate_hz", self.joint_state_rate_hz, 0.0, 1000.0, "Hz"),
            ("baxter.timeout_s", self.timeout_s, 0.0, 600.0, "s"),
            ("baxter.stall_ms", self.stall_ms, 0.0, 60_000.0, "ms"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((k, format!("{v}: must be a positive number")));
            }
            cabwipe_params::within(k, v, lo, hi, unit)?;
        }
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("baxter.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        let period_s = 1.0 / rate_hz;
        if self.command_timeout_s < 2.0 * period_s {
            return Err((
                "baxter.command_timeout_s",
                format!("{} s is less than two control periods ({:.3} s)", self.command_timeout_s, 2.0 * period_s),
            ));
        }
        if self.joint_state_rate_hz.fract() != 0.0 || self.joint_state_rate_hz > u16::MAX as f64 {
            return Err(("baxter.joint_state_rate_hz", "Baxter takes a whole number of Hz (std_msgs/UInt16)".into()));
        }
        if self.pace == "device" && self.joint_state_rate_hz < rate_hz {
            return Err((
                "baxter.joint_state_rate_hz",
                format!(
                    "{} Hz is slower than run.rate_hz {rate_hz}: each tick needs a new joint state",
                    self.joint_state_rate_hz
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_baxters_and_bad_values_are_named() {
        let p: BaxterParams = toml::from_str("emulate = true").unwrap();
        assert_eq!((p.side.as_str(), p.command_timeout_s, p.joint_state_rate_hz), ("right", 0.2, 100.0));
        assert_eq!(p.validate(100.0), Ok(()));
        let bad = |t: &str| toml::from_str::<BaxterParams>(t).unwrap().validate(100.0).unwrap_err().0;
        assert_eq!(bad("side = \"middle\""), "baxter.side");
        assert_eq!(bad("master_uri = \"localhost:11311\""), "baxter.master_uri");
        assert_eq!(bad("command_timeout_s = 0.01"), "baxter.command_timeout_s");
        assert_eq!(bad("joint_state_rate_hz = 50.5"), "baxter.joint_state_rate_hz");
        assert_eq!(bad("pace = \"device\"\njoint_state_rate_hz = 50"), "baxter.joint_state_rate_hz");
        assert!(toml::from_str::<BaxterParams>("sid = \"right\"").is_err(), "unknown keys refused");
    }
}
