//! The `ur_rtde` backend's parameters (`[actuator_bridge.ur_rtde]`): a Universal Robots arm
//! driven with `speedj` through RTDE input registers (see `cabwipe_ur_rtde::program`), and the
//! emulated controller's settings for a run without the robot.

use serde::Deserialize;

/// `[actuator_bridge.ur_rtde]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UrParams {
    /// The controller's host name or address (its ports: RTDE 30004, secondary 30002, dashboard
    /// 29999). Not used with `emulate`.
    #[serde(default)]
    pub address: String,
    /// Joint acceleration bound of `speedj` and `stopj` (rad/s²). The wiping loop's commands
    /// change quickly (the force noise through the admittance): a low bound filters them and the
    /// path error grows (the UR5 example: 2 → 1.46 mm mean, 10 → 1.32, 40 → 0.48, unbounded →
    /// 0.12 as on the sim backend). The controller's own limits still apply on a real arm.
    #[serde(default = "default_accel")]
    pub accel: f64,
    /// The robot-side watchdog: the program stops the arm when the command counter has not
    /// changed for this long (ms).
    #[serde(default = "default_watchdog")]
    pub watchdog_ms: f64,
    /// The bridge's own watch of the RTDE stream: no sample for this long (ms) ends the run
    /// with the arm stopped.
    #[serde(default = "default_stall")]
    pub stall_ms: f64,
    /// Connecting and each answer of the set-up (s).
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// What paces the bridge: `graph` (the sim plant's samples) or `device` (its own timer at
    /// the control rate, each tick taking the latest RTDE sample).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// Simulation: the sim plant serves an emulated controller on loopback (free ports) and
    /// the bridge connects to it instead of `address`.
    #[serde(default)]
    pub emulate: bool,
    #[serde(default)]
    pub emulator: UrEmulatorParams,
    #[serde(default)]
    pub faults: UrFaults,
}

/// `[actuator_bridge.ur_rtde.emulator]`: the emulated controller (`emulate`, `cabwipe emulate ur`).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UrEmulatorParams {
    /// Its software version: 5.x is an e-Series (500 Hz, wrist F/T sensor from 5.9), 3.x a CB3
    /// (125 Hz, no wrist sensor).
    #[serde(default = "default_version")]
    pub version: [u32; 4],
    /// The safety configuration's TCP force limit (N): above it, a protective stop.
    #[serde(default = "default_force_limit")]
    pub force_limit_n: f64,
    /// The pendant's Remote Control switch (e-Series): off, no script runs.
    #[serde(default = "yes")]
    pub remote_control: bool,
}

fn yes() -> bool {
    true
}

impl Default for UrEmulatorParams {
    fn default() -> Self {
        UrEmulatorParams { version: default_version(), force_limit_n: default_force_limit(), remote_control: true }
    }
}

/// `[actuator_bridge.ur_rtde.faults]`: what the emulated controller does wrong (tests), times in
/// the plant's seconds.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UrFaults {
    /// The controller goes into a protective stop at this time (s).
    #[serde(default)]
    pub protective_stop_at_s: Option<f64>,
    /// The controller closes every client connection at this time (s).
    #[serde(default)]
    pub drop_connections_at_s: Option<f64>,
    /// The controller stops sending RTDE output at this time (s) …
    #[serde(default)]
    pub stall_at_s: Option<f64>,
    /// … for this long (s).
    #[serde(default)]
    pub stall_for_s: f64,
}

fn default_accel() -> f64 {
    40.0
}
fn default_watchdog() -> f64 {
    100.0
}
fn default_stall() -> f64 {
    100.0
}
fn default_timeout() -> f64 {
    2.0
}
fn default_pace() -> String {
    "graph".into()
}
fn default_version() -> [u32; 4] {
    [5, 11, 0, 0]
}
fn default_force_limit() -> f64 {
    150.0
}

type Invalid = (&'static str, String);

/// The largest RTDE output rate of a controller of software major version `major`.
pub fn max_rate_hz(major: u32) -> f64 {
    if major >= 5 {
        500.0
    } else {
        125.0
    }
}

impl UrParams {
    /// The checks that need no robot; `rate_hz` is the graph's control rate.
    pub fn validate(&self, rate_hz: f64) -> Result<(), Invalid> {
        if self.address.is_empty() && !self.emulate {
            return Err(("ur_rtde.address", "the controller's address is needed (or `emulate = true`)".into()));
        }
        let positive = [
            ("ur_rtde.accel", self.accel),
            ("ur_rtde.watchdog_ms", self.watchdog_ms),
            ("ur_rtde.stall_ms", self.stall_ms),
            ("ur_rtde.timeout_s", self.timeout_s),
            ("ur_rtde.emulator.force_limit_n", self.emulator.force_limit_n),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((k, format!("{v}: must be a positive number")));
            }
        }
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("ur_rtde.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        // 1e9 rad/s² is as good as unbounded (the tests' "no bound"); minutes are no watchdog.
        cabwipe_params::within("ur_rtde.accel", self.accel, 1e-3, 1e9, "rad/s²")?;
        cabwipe_params::within("ur_rtde.watchdog_ms", self.watchdog_ms, 0.0, 10_000.0, "ms")?;
        cabwipe_params::within("ur_rtde.stall_ms", self.stall_ms, 0.0, 60_000.0, "ms")?;
        cabwipe_params::within("ur_rtde.timeout_s", self.timeout_s, 0.0, 600.0, "s")?;
        let period_ms = 1e3 / rate_hz;
        if self.watchdog_ms < 2.0 * period_ms {
            return Err((
                "ur_rtde.watchdog_ms",
                format!("{} ms is less than two control periods ({:.1} ms)", self.watchdog_ms, 2.0 * period_ms),
            ));
        }
        if self.emulate {
            let v = self.emulator.version;
            if !matches!(v[0], 3 | 5) {
                return Err((
                    "ur_rtde.emulator.version",
                    format!("{v:?}: the emulator is a CB3 (3.x) or an e-Series (5.x)"),
                ));
            }
            if rate_hz > max_rate_hz(v[0]) {
                return Err((
                    "ur_rtde.emulator.version",
                    format!("run.rate_hz {rate_hz} is above this controller's {} Hz", max_rate_hz(v[0])),
                ));
            }
        }
        let f = &self.faults;
        for (k, v) in [
            ("ur_rtde.faults.protective_stop_at_s", f.protective_stop_at_s),
            ("ur_rtde.faults.drop_connections_at_s", f.drop_connections_at_s),
            ("ur_rtde.faults.stall_at_s", f.stall_at_s),
        ] {
            if v.is_some_and(|t| !(t.is_finite() && t >= 0.0)) {
                return Err((k, "must be a time (s) of 0 or more".into()));
            }
        }
        if !(f.stall_for_s.is_finite() && f.stall_for_s >= 0.0) {
            return Err(("ur_rtde.faults.stall_for_s", "must be a duration (s) of 0 or more".into()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(toml_text: &str) -> UrParams {
        toml::from_str(toml_text).unwrap()
    }

    #[test]
    fn defaults_and_what_is_refused() {
        let p = params("emulate = true");
        assert_eq!((p.accel, p.watchdog_ms, p.pace.as_str()), (40.0, 100.0, "graph"));
        assert_eq!(p.validate(500.0), Ok(()));
        assert_eq!(params("").validate(500.0).unwrap_err().0, "ur_rtde.address");
        assert_eq!(params("address = \"ur\"").validate(500.0), Ok(()));
        // A CB3 streams at 125 Hz at most.
        let cb3 = params("emulate = true\nemulator = { version = [3, 15, 0, 0] }");
        assert_eq!(cb3.validate(125.0), Ok(()));
        assert!(cb3.validate(500.0).unwrap_err().1.contains("125 Hz"));
        assert_eq!(params("emulate = true\nwatchdog_ms = 3").validate(500.0).unwrap_err().0, "ur_rtde.watchdog_ms");
        assert_eq!(params("emulate = true\npace = \"fast\"").validate(500.0).unwrap_err().0, "ur_rtde.pace");
        assert!(toml::from_str::<UrParams>("adress = \"x\"").is_err(), "unknown keys are refused");
    }
}
