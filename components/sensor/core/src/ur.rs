//! The `ur_rtde` backend's parameters (`[sensor.ur_rtde]`): the e-Series wrist F/T sensor read
//! through RTDE (`ft_raw_wrench`), and what the stage does with its reading.
//!
//! Frames: `ft_raw_wrench` is the wrist sensor's raw force and torque, not compensated for the
//! payload, taken here to be expressed in the tool flange frame N at the flange's origin (UR's
//! RTDE guide names the field without a frame; check the signs on your robot, README
//! "Connecting a Universal Robots arm"). The stage re-expresses it in the manifest's sensor
//! frame F (`[tool] sensor`, the pose of F in N): for the built-in sensor leave `[tool] sensor`
//! at the flange (identity), and frame_transform's tool-weight compensation and tare work as
//! for any sensor (`cabwipe_kinematics::tool::wrench_in` does the re-expressing).

use serde::Deserialize;

/// `[sensor.ur_rtde]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UrSensorParams {
    /// The controller's address; empty: the one of `[actuator_bridge.ur_rtde]`.
    #[serde(default)]
    pub address: String,
    /// Simulation: the controller emulated by the sim plant (as for the bridge).
    #[serde(default)]
    pub emulate: bool,
    /// `graph` (one sample per tick of the graph's clock) or `device` (one per RTDE sample).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// Connecting and each answer of the set-up (s).
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
}

fn default_pace() -> String {
    "graph".into()
}
fn default_timeout() -> f64 {
    2.0
}

impl Default for UrSensorParams {
    fn default() -> Self {
        UrSensorParams { address: String::new(), emulate: false, pace: default_pace(), timeout_s: default_timeout() }
    }
}

impl UrSensorParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("ur_rtde.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0) {
            return Err(("ur_rtde.timeout_s", format!("{}: must be a positive number", self.timeout_s)));
        }
        Ok(())
    }
}
