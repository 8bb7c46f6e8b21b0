//! The `netft` backend's parameters (`[sensor.netft]`) and what the stage does with a record
//! stream: a Net F/T (RDT) box's samples, checked (`cabwipe_netft`), averaged over each control
//! period, then validated like every backend's samples.

use serde::Deserialize;

/// `[sensor.netft]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NetFtParams {
    /// The box: `host` or `host:port` (RDT port 49152 by default).
    pub address: String,
    /// Where the counts per unit come from: `manifest` (the two keys below) or `fetch` (the
    /// box's `/netftcalapi.xml`, read over HTTP at start).
    #[serde(default = "default_calibration")]
    pub calibration: String,
    /// Counts per newton of the box's calibration (`calibration = "manifest"`; its `/netftcalapi.xml` `cfgcpf`).
    #[serde(default = "default_counts")]
    pub counts_per_force: f64,
    /// Counts per N·m of the box's calibration (`cfgcpt`).
    #[serde(default = "default_counts")]
    pub counts_per_torque: f64,
    /// The calibration page's `host:port` (default: the box's host, port 80).
    #[serde(default)]
    pub http: Option<String>,
    /// The box's RDT output rate (Hz), as set on its web pages; at least the control rate.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Silence (s) after which the start request is sent again; also the time the calibration
    /// page and the first record are waited for before a launch.
    #[serde(default = "default_timeout")]
    pub timeout_s: f64,
    /// What paces the stage: `graph` (the graph's sample clock, `sim/wrench`: one sample per
    /// tick, the mean of the records since the last — needs the sim plant) or `device` (the box's
    /// stream: one sample per `rate_hz / run.rate_hz` records — for a graph without the plant).
    #[serde(default = "default_pace")]
    pub pace: String,
    /// Send the box's own bias command once streaming has started (the arm at rest, out of
    /// contact). frame_transform's tare still runs after it and then only finds the tool's
    /// weight offset.
    #[serde(default)]
    pub box_bias: bool,
    /// Simulation: the sim plant serves `address` (and `http`) with the Net F/T emulator, with
    /// the plant's true wrench plus the `[sensor]` bias and noise, at `rate_hz`.
    #[serde(default)]
    pub emulate: bool,
    /// Faults the emulator injects (tests, with `emulate`).
    #[serde(default)]
    pub faults: EmulatorFaults,
}

/// `[sensor.netft.faults]`.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EmulatorFaults {
    /// Datagrams not sent (%; their `rdt_sequence` is used up, as a lost packet's).
    #[serde(default)]
    pub loss_pct: f64,
    /// Datagrams held back and sent after the next one (%).
    #[serde(default)]
    pub reorder_pct: f64,
    /// Datagrams sent twice (%).
    #[serde(default)]
    pub duplicate_pct: f64,
    /// Status word of every record.
    #[serde(default)]
    pub status: u32,
    /// From this time (s of the plant's clock) the box sends nothing for `silence_ms` (0 with `silence_ms = 0`: never).
    #[serde(default)]
    pub silence_at_s: f64,
    /// How long the injected silence lasts (ms).
    #[serde(default)]
    pub silence_ms: f64,
    /// Counts per force the calibration page claims (0: the true ones).
    #[serde(default)]
    pub wrong_counts_per_force: f64,
    /// Seed of the fault draws.
    #[serde(default)]
    pub seed: u64,
}

fn default_calibration() -> String {
    "manifest".into()
}
fn default_counts() -> f64 {
    1_000_000.0
}
fn default_rate() -> f64 {
    1000.0
}
fn default_pace() -> String {
    "graph".into()
}
fn default_timeout() -> f64 {
    0.5
}

impl NetFtParams {
    /// Checks that need no network (the address is resolved: a name that does not resolve is
    /// known before start).
    pub fn validate(&self, control_rate_hz: f64) -> Result<(), (&'static str, String)> {
        let addr = cabwipe_netft::resolve(&self.address, cabwipe_netft::RDT_PORT).map_err(|e| ("netft.address", e))?;
        if !matches!(self.pace.as_str(), "graph" | "device") {
            return Err(("netft.pace", format!("`{}`: must be \"graph\" or \"device\"", self.pace)));
        }
        if !matches!(self.calibration.as_str(), "manifest" | "fetch") {
            return Err(("netft.calibration", format!("`{}`: must be \"manifest\" or \"fetch\"", self.calibration)));
        }
        for (k, v) in
            [("netft.counts_per_force", self.counts_per_force), ("netft.counts_per_torque", self.counts_per_torque)]
        {
            if !(v.is_finite() && v > 0.0 && v <= 1e9) {
                return Err((k, format!("{v}: must be positive, at most 1e9 counts per unit")));
            }
        }
        if let Some(h) = &self.http {
            cabwipe_netft::resolve(h, 80).map_err(|e| ("netft.http", e))?;
        }
        if !(self.rate_hz >= control_rate_hz && self.rate_hz <= 10_000.0) {
            return Err((
                "netft.rate_hz",
                format!("{}: must be from the control rate ({control_rate_hz} Hz) to 10000 Hz", self.rate_hz),
            ));
        }
        if !(self.timeout_s > 0.0 && self.timeout_s <= 60.0) {
            return Err(("netft.timeout_s", format!("{}: must be in (0, 60] s", self.timeout_s)));
        }
        if self.emulate && !addr.ip().is_loopback() {
            return Err(("netft.address", format!("{addr}: the emulator serves loopback addresses only (127.0.0.1)")));
        }
        let f = &self.faults;
        for (k, v) in [
            ("netft.faults.loss_pct", f.loss_pct),
            ("netft.faults.reorder_pct", f.reorder_pct),
            ("netft.faults.duplicate_pct", f.duplicate_pct),
        ] {
            if !(0.0..=50.0).contains(&v) {
                return Err((k, format!("{v}: must be from 0 to 50 %")));
            }
        }
        if !(f.silence_at_s >= 0.0 && f.silence_ms >= 0.0 && f.silence_at_s.is_finite() && f.silence_ms <= 3.6e6) {
            return Err(("netft.faults.silence_ms", "silence_at_s and silence_ms must be zero or positive".into()));
        }
        if !(f.wrong_counts_per_force >= 0.0 && f.wrong_counts_per_force.is_finite()) {
            return Err(("netft.faults.wrong_counts_per_force", "must be zero or positive".into()));
        }
        if *f != EmulatorFaults::default() && !self.emulate {
            return Err(("netft.faults", "faults are injected by the emulator: set emulate = true".into()));
        }
        Ok(())
    }

    /// The calibration page's address.
    pub fn http_address(&self) -> String {
        match &self.http {
            Some(h) => h.clone(),
            None => {
                let host = match cabwipe_netft::resolve(&self.address, cabwipe_netft::RDT_PORT) {
                    Ok(a) => a.ip().to_string(),
                    Err(_) => self.address.clone(),
                };
                if host.contains(':') {
                    format!("[{host}]:80")
                } else {
                    format!("{host}:80")
                }
            }
        }
    }

    /// Device samples per control period.
    pub fn per_period(&self, control_rate_hz: f64) -> u32 {
        (self.rate_hz / control_rate_hz).round().max(1.0) as u32
    }

    /// The emulator's faults.
    pub fn emulator_faults(&self) -> cabwipe_netft::Faults {
        let f = &self.faults;
        cabwipe_netft::Faults {
            loss_pct: f.loss_pct,
            reorder_pct: f.reorder_pct,
            duplicate_pct: f.duplicate_pct,
            status: f.status,
            silence_at_s: f.silence_at_s,
            silence_ms: f.silence_ms,
            seed: f.seed,
        }
    }
}
