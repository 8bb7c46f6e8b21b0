//! The TOML manifest: parsed with `deny_unknown_fields` into [`RawManifest`], then validated into
//! a [`Manifest`] (paths resolved against the manifest's folder, the robot's chain loaded,
//! every stage's parameters checked) before anything runs. Every error names the file, the line
//! when it can be found, and the field.

use cabwipe_actuator_bridge::ActuatorParams;
use cabwipe_admittance::AdmittanceParams;
use cabwipe_frame_transform::FrameTransformParams;
use cabwipe_ik_solver::IkParams;
use cabwipe_kinematics::tool::{RobotParams, ToolParams};
use cabwipe_kinematics::Chain;
use cabwipe_path_tracker::PathTrackerParams;
use cabwipe_sensor::SensorParams;
use cabwipe_sim::SimParams;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Table I figures of the paper for this experiment, printed beside the run's.
#[derive(Debug, Clone, Deserialize, PartialEq, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub tracking_error_mean_mm: f64,
    pub tracking_error_std_mm: f64,
    pub force_z_mean_n: f64,
    pub force_z_std_n: f64,
}

/// `[run]`: the whole graph's settings.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunParams {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Control rate (Hz): one F/T sample, one pass through the stages, one joint command.
    pub rate_hz: f64,
    /// Default seed of the simulated noise (`--seed` overrides it).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// A simulated run stops (not completed) after this much simulated time (s).
    #[serde(default = "default_max_duration")]
    pub max_duration_s: f64,
    #[serde(default)]
    pub reference: Option<Reference>,
}

fn default_seed() -> u64 {
    1
}
fn default_max_duration() -> f64 {
    600.0
}

/// Restart policy of a component.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    Never,
    OnFailure,
}

/// What a component sleeps on between messages (`launch.wakeup`).
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WakeupMode {
    /// A wait set (epoll) over one iceoryx2 listener per input (a Unix-datagram event each),
    /// deadlines and timers: what every backend supports.
    #[default]
    WaitSet,
    /// One futex inbox per component (iceoryx2's semaphore-based event): producers ring their
    /// consumers' inboxes, a component sleeps on its inbox alone (the plant, which also waits on
    /// the emulated devices' descriptors, keeps its wait set). See BENCHMARKS.md.
    Inbox,
}

/// One component's entry under `[launch.components.<name>]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ComponentParams {
    /// Run this executable (and arguments) instead of the built-in stage; it must speak the
    /// same services. Relative paths are relative to the manifest.
    #[serde(default)]
    pub command: Option<Vec<String>>,
    /// Leave the component out (something outside the launch provides its outputs).
    #[serde(default = "yes")]
    pub enabled: bool,
    #[serde(default)]
    pub restart: Option<Restart>,
    #[serde(default)]
    pub max_restarts: Option<u32>,
    #[serde(default)]
    pub backoff_ms: Option<u64>,
    /// Inputs read from another producer than the built-in one: input name →
    /// `<producer>.<output>` (`wrench = "notch.wrench"`; see `crate::nodes`).
    #[serde(default)]
    pub inputs: BTreeMap<String, String>,
}

fn yes() -> bool {
    true
}

impl Default for ComponentParams {
    fn default() -> Self {
        ComponentParams {
            command: None,
            enabled: true,
            restart: None,
            max_restarts: None,
            backoff_ms: None,
            inputs: BTreeMap::new(),
        }
    }
}

/// `[launch]`: how `cabwipe launch` runs the graph.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LaunchParams {
    /// Default restart policy of the stages (the sim plant is never restarted: it is the robot).
    #[serde(default = "default_restart")]
    pub restart: Restart,
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
    /// First restart delay (ms), doubled at each further restart of the same component.
    #[serde(default = "default_backoff")]
    pub backoff_ms: u64,
    #[serde(default)]
    pub components: BTreeMap<String, ComponentParams>,
    /// The user's nodes (`[[launch.node]]`, see `crate::nodes`).
    #[serde(default)]
    pub node: Vec<crate::nodes::NodeParams>,
    /// SCHED_FIFO priority (1–99) for the components, when the user is allowed to set it;
    /// 0 = normal scheduling.
    #[serde(default)]
    pub realtime_priority: u8,
    /// CPUs the components are pinned to (empty: no pinning). On small machines pinning the
    /// whole chain to one core avoids cross-core wake-ups (BENCHMARKS.md).
    #[serde(default)]
    pub cpus: Vec<usize>,
    /// A running component whose inputs flow but which publishes nothing for this long (s) is
    /// hung: it is killed and the restart policy applies. A plant silent this long stalls the run.
    #[serde(default = "default_stall_timeout")]
    pub stall_timeout_s: f64,
    /// A run that misses more than this share of its control cycles (%) over `missed_window_s`
    /// ends with a named fault (windows with a restart or a swap in them are not judged).
    #[serde(default = "default_max_missed_pct")]
    pub max_missed_pct: f64,
    #[serde(default = "default_missed_window")]
    pub missed_window_s: f64,
    /// What the components sleep on: `wait-set` (default) or `inbox`.
    #[serde(default)]
    pub wakeup: WakeupMode,
    /// With `wakeup = "inbox"`: how long (µs) a component watches its inbox before it sleeps
    /// (0, the default: it sleeps at once). Spends a core's time to save a wake-up's latency.
    #[serde(default)]
    pub spin_us: f64,
    /// Serve the run live to Foxglove on this `HOST:PORT` (`cabwipe launch --live`, which
    /// overrides it; see the live view). Another host than 127.0.0.1 opens the run, and its gains,
    /// to the network.
    #[serde(default)]
    pub live: Option<String>,
    /// Allow a real actuator bridge with a simulated, recorded or emulated F/T sensor: a dry run
    /// with the arm in the air (`crate::hardware`). Off: such a graph is refused.
    #[serde(default)]
    pub allow_mixed_sim: bool,
}

fn default_restart() -> Restart {
    Restart::OnFailure
}
fn default_max_restarts() -> u32 {
    5
}
fn default_backoff() -> u64 {
    100
}
fn default_stall_timeout() -> f64 {
    2.0
}
fn default_max_missed_pct() -> f64 {
    10.0
}
fn default_missed_window() -> f64 {
    5.0
}

impl Default for LaunchParams {
    fn default() -> Self {
        LaunchParams {
            restart: default_restart(),
            max_restarts: default_max_restarts(),
            backoff_ms: default_backoff(),
            components: Default::default(),
            node: Vec::new(),
            realtime_priority: 0,
            cpus: Vec::new(),
            stall_timeout_s: default_stall_timeout(),
            max_missed_pct: default_max_missed_pct(),
            missed_window_s: default_missed_window(),
            wakeup: WakeupMode::default(),
            spin_us: 0.0,
            live: None,
            allow_mixed_sim: false,
        }
    }
}

/// The manifest as written.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawManifest {
    pub run: RunParams,
    pub robot: RobotParams,
    pub tool: ToolParams,
    pub sensor: SensorParams,
    #[serde(default)]
    pub frame_transform: FrameTransformParams,
    pub admittance: AdmittanceParams,
    pub path_tracker: PathTrackerParams,
    #[serde(default)]
    pub ik_solver: IkParams,
    #[serde(default)]
    pub actuator_bridge: ActuatorParams,
    pub sim: SimParams,
    #[serde(default)]
    pub launch: LaunchParams,
    /// One graph over several machines (`crate::hosts`): host name → its endpoints and components.
    #[serde(default)]
    pub hosts: std::collections::BTreeMap<String, crate::hosts::HostParams>,
    #[serde(default)]
    pub gateway: crate::hosts::GatewayParams,
}

/// A validated manifest.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The manifest file, absolute.
    pub path: PathBuf,
    pub raw: RawManifest,
    /// Line lookup for errors found after loading (wiring, commands).
    pub text: String,
    pub chain: Chain,
    pub posture: Vec<f64>,
    /// The user's nodes, checked and wired (`crate::nodes`).
    pub nodes: Vec<crate::nodes::UserNode>,
}

/// A manifest error: file, line (when known), field (when known), reason.
#[derive(Debug, Clone, PartialEq)]
pub struct ManifestError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub field: Option<String>,
    pub reason: String,
}

impl fmt::Display for ManifestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.reason)
    }
}

impl std::error::Error for ManifestError {}

impl ManifestError {
    /// The field and the reason, without the file: for a manifest cabwipe wrote itself (a
    /// recording's, a swap's), whose temporary file means nothing to the user.
    pub fn what(&self) -> String {
        match &self.field {
            Some(f) => format!("field `{f}`: {}", self.reason),
            None => self.reason.clone(),
        }
    }
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|b| *b == b'\n').count() + 1
}

/// Best-effort line of `key` in table `section` (dotted), for errors found after parsing:
/// a `key = ...` line under `[section]`, or inside an inline table of a parent section, or the
/// section's header.
pub fn find_line(text: &str, section: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    let mut header_line = None;
    let (parent, leaf) = match section.rsplit_once('.') {
        Some((p, l)) => (p.to_string(), Some(l.to_string())),
        None => (section.to_string(), None),
    };
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            current = line.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if current == section {
                header_line = Some(i + 1);
            }
            continue;
        }
        let starts_with_key = |k: &str| line.strip_prefix(k).is_some_and(|rest| rest.trim_start().starts_with('='));
        if current == section && starts_with_key(key) {
            return Some(i + 1);
        }
        if current == parent {
            if let Some(leaf) = &leaf {
                if starts_with_key(leaf) {
                    if key.is_empty() || line.contains(&format!("{key} =")) || line.contains(&format!("{key}=")) {
                        return Some(i + 1);
                    }
                    header_line.get_or_insert(i + 1);
                }
            }
        }
    }
    header_line
}

impl Manifest {
    /// The devices the sim plant serves in this manifest.
    pub fn emulated(&self) -> crate::hardware::Emulated {
        crate::hardware::Emulated::of(&self.raw)
    }

    /// The sim plant's clock input that a device paces instead of `c`, in this manifest (a Net F/T box
    /// a Dynamixel bus or a UR controller with `pace = "device"`): a graph without the plant lacks it.
    pub fn paced_by_device(&self, c: cabwipe_graph::Component) -> Option<&'static str> {
        use cabwipe_graph::Component::{ActuatorBridge, Sensor};
        use cabwipe_interfaces::services::{SIM_JOINT_STATE, SIM_TRUE_WRENCH};
        let r = &self.raw;
        match c {
            Sensor if r.sensor.backend == "netft" && r.sensor.netft.as_ref().is_some_and(|n| n.pace == "device") => {
                Some(SIM_TRUE_WRENCH)
            }
            Sensor
                if r.sensor.backend == "ur_rtde" && r.sensor.ur_rtde.as_ref().is_some_and(|n| n.pace == "device") =>
            {
                Some(SIM_TRUE_WRENCH)
            }
            ActuatorBridge
                if r.actuator_bridge.backend == "dynamixel"
                    && r.actuator_bridge.dynamixel.as_ref().is_some_and(|d| d.pace == "device") =>
            {
                Some(SIM_JOINT_STATE)
            }
            ActuatorBridge
                if r.actuator_bridge.backend == "ur_rtde"
                    && r.actuator_bridge.ur_rtde.as_ref().is_some_and(|d| d.pace == "device") =>
            {
                Some(SIM_JOINT_STATE)
            }
            _ => None,
        }
    }

    /// An error about `section.key` of this manifest.
    pub fn error(&self, section: &str, key: &str, reason: String) -> ManifestError {
        ManifestError {
            file: self.path.clone(),
            line: find_line(&self.text, section, key),
            field: Some(if key.is_empty() { section.to_string() } else { format!("{section}.{key}") }),
            reason,
        }
    }

    /// The robot's URDF file (the manifest's `robot.urdf`, relative to the manifest).
    pub fn urdf_path(&self) -> PathBuf {
        self.path.parent().unwrap_or(Path::new(".")).join(&self.raw.robot.urdf)
    }

    /// The URDF's text (the observers store and publish it).
    pub fn urdf_text(&self) -> anyhow::Result<String> {
        let p = self.urdf_path();
        std::fs::read_to_string(&p).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", p.display()))
    }

    /// Whether a built-in stage reads one of its inputs from another producer than its own
    /// (`[launch.components.<stage>] inputs`).
    pub fn remapped(&self, stage: cabwipe_graph::Component) -> bool {
        self.raw.launch.components.get(stage.name()).is_some_and(|p| !p.inputs.is_empty())
    }

    /// The service a built-in stage reads for its input on `service`, after the remap.
    pub fn input_service(&self, stage: cabwipe_graph::Component, service: &str) -> String {
        crate::nodes::input_service(&self.raw, &self.nodes, stage, service)
    }

    /// Reads, parses and validates a manifest file.
    pub fn load(path: &Path) -> Result<Manifest, ManifestError> {
        let err = |line, field: Option<String>, reason: String| ManifestError {
            file: path.to_path_buf(),
            line,
            field,
            reason,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(None, None, format!("cannot read manifest: {e}")))?;
        let raw: RawManifest = toml::from_str(&text).map_err(|e| {
            let line = e.span().map(|s| line_of(&text, s.start));
            let at =
                line.and_then(|l| text.lines().nth(l - 1)).map(|l| format!(" (in `{}`)", l.trim())).unwrap_or_default();
            err(line, None, format!("{}{at}", e.message().trim()))
        })?;
        Self::validate(path, &text, raw)
    }

    fn validate(path: &Path, text: &str, raw: RawManifest) -> Result<Manifest, ManifestError> {
        // `field` may be dotted (`pad.radius`): its prefix names a sub-table of `section`.
        let at = |section: &str, field: &str, reason: String| {
            let full = if field.is_empty() { section.to_string() } else { format!("{section}.{field}") };
            let (table, key) = full.rsplit_once('.').unwrap_or((section, field));
            ManifestError {
                file: path.to_path_buf(),
                line: find_line(text, table, key),
                field: Some(full.clone()),
                reason,
            }
        };
        let check = |section: &str, r: Result<(), (&'static str, String)>| r.map_err(|(f, why)| at(section, f, why));
        let run = &raw.run;
        use cabwipe_params::within;
        check("run", cabwipe_params::positive("rate_hz", run.rate_hz))?;
        check("run", within("rate_hz", run.rate_hz, 1.0, 10_000.0, "Hz"))?;
        check("run", cabwipe_params::positive("max_duration_s", run.max_duration_s))?;
        check("run", within("max_duration_s", run.max_duration_s, 1e-3, 86_400.0, "s"))?;
        if let Some(r) = &run.reference {
            let v = [r.tracking_error_mean_mm, r.tracking_error_std_mm, r.force_z_mean_n, r.force_z_std_n];
            check("run.reference", cabwipe_params::finite("", &v).map_err(|(_, why)| ("", why)))?;
            if let Some(x) = v.iter().find(|x| x.abs() > 1e4) {
                return Err(at(
                    "run",
                    "reference",
                    format!("{x}: the paper's figures are millimetres and newtons (at most 1e4)"),
                ));
            }
        }
        let l = &raw.launch;
        check("launch", within("stall_timeout_s", l.stall_timeout_s, 0.1, 3600.0, "s"))?;
        check("launch", within("max_missed_pct", l.max_missed_pct, 0.0, 100.0, "%"))?;
        check("launch", within("missed_window_s", l.missed_window_s, 0.1, 3600.0, "s"))?;
        check("launch", within("spin_us", l.spin_us, 0.0, 10_000.0, "µs"))?;
        if let Some(a) = &l.live {
            crate::addr::parse_addr(a).map_err(|e| at("launch", "live", format!("{e:#}")))?;
        }
        if raw.sim.physics_rate_hz < run.rate_hz {
            return Err(at(
                "sim",
                "physics_rate_hz",
                format!("{} Hz is slower than the control rate {} Hz", raw.sim.physics_rate_hz, run.rate_hz),
            ));
        }
        check("tool", raw.tool.validate())?;
        check("sensor", raw.sensor.validate())?;
        let c = raw.sensor.cutoff_hz;
        if !(c == 0.0 || (c > 0.0 && c < 0.45 * run.rate_hz)) {
            return Err(at(
                "sensor",
                "cutoff_hz",
                format!("{c}: must be 0 (off) or below 0.45 × the control rate ({} Hz)", 0.45 * run.rate_hz),
            ));
        }
        if let Some(n) = &raw.sensor.netft {
            check("sensor", n.validate(run.rate_hz))?;
        }
        check("frame_transform", raw.frame_transform.validate())?;
        check("admittance", raw.admittance.validate())?;
        forces_within_limits(&raw).map_err(|(s, k, why)| at(s, k, why))?;
        check("path_tracker", raw.path_tracker.validate())?;
        check("ik_solver", raw.ik_solver.validate())?;
        check("actuator_bridge", raw.actuator_bridge.validate())?;
        if let Some(u) = &raw.actuator_bridge.ur_rtde {
            check("actuator_bridge", u.validate(run.rate_hz))?;
        }
        if raw.sensor.backend == "ur_rtde" {
            let bridge = raw.actuator_bridge.ur_rtde.as_ref();
            let s = raw.sensor.ur_rtde.clone().unwrap_or_default();
            if s.address.is_empty() && !s.emulate && bridge.is_none_or(|b| b.address.is_empty() && !b.emulate) {
                return Err(at(
                    "sensor",
                    "ur_rtde",
                    "the ur_rtde sensor needs the controller: [sensor.ur_rtde] address, or emulate, or an \
                     [actuator_bridge.ur_rtde] table"
                        .into(),
                ));
            }
        }
        check("sim", raw.sim.validate())?;
        crate::hardware::check(&raw).map_err(|(s, k, why)| at(s, k, why))?;

        let dir = path.parent().unwrap_or(Path::new("."));
        if let Some(f) = &raw.sensor.replay_file {
            if raw.sensor.backend == "replay" && !dir.join(f).is_file() {
                return Err(at("sensor", "replay_file", format!("{} is not a file", dir.join(f).display())));
            }
        }
        let urdf_path = dir.join(&raw.robot.urdf);
        let chain = Chain::from_urdf_file(&urdf_path, &raw.robot.base, &raw.robot.tip).map_err(|e| {
            let field = match &e {
                cabwipe_kinematics::KinematicsError::UnknownLink { link, .. } if *link == raw.robot.base => "base",
                cabwipe_kinematics::KinematicsError::UnknownLink { .. } => "tip",
                cabwipe_kinematics::KinematicsError::NoChain { .. } => "tip",
                _ => "urdf",
            };
            at("robot", field, e.to_string())
        })?;
        let n = chain.dof();
        if raw.robot.q0.len() != n {
            return Err(at(
                "robot",
                "q0",
                format!(
                    "has {} values but the chain {} → {} has {n} joints",
                    raw.robot.q0.len(),
                    raw.robot.base,
                    raw.robot.tip
                ),
            ));
        }
        for (i, (q, l)) in raw.robot.q0.iter().zip(chain.limits()).enumerate() {
            if !(q.is_finite() && *q >= l.lower && *q <= l.upper) {
                return Err(at(
                    "robot",
                    "q0",
                    format!(
                        "value {} ({q}) is outside joint `{}`'s limits [{}, {}]",
                        i + 1,
                        chain.joints()[i].name,
                        l.lower,
                        l.upper
                    ),
                ));
            }
        }
        let posture = raw.robot.posture.clone().unwrap_or_else(|| raw.robot.q0.clone());
        if posture.len() != n || !posture.iter().all(|v| v.is_finite()) {
            return Err(at("robot", "posture", format!("needs {n} finite values, got {}", posture.len())));
        }
        // Unlimited joints still have a posture of a few turns at most.
        for (i, (q, l)) in posture.iter().zip(chain.limits()).enumerate() {
            let (lo, hi) = (l.lower.max(-100.0), l.upper.min(100.0));
            if !(*q >= lo && *q <= hi) {
                return Err(at(
                    "robot",
                    "posture",
                    format!("value {} ({q}) is outside joint `{}`'s range [{lo}, {hi}]", i + 1, chain.joints()[i].name),
                ));
            }
        }
        check("sim", raw.sim.effects(n).map(|_| ()))?;
        within_reach(&raw, chain.reach()).map_err(|(s, k, why)| at(s, k, why))?;
        if n > cabwipe_interfaces::MAX_JOINTS {
            return Err(at(
                "robot",
                "tip",
                format!("the chain has {n} joints; messages carry at most {}", cabwipe_interfaces::MAX_JOINTS),
            ));
        }
        if let Some(d) = &raw.actuator_bridge.dynamixel {
            let joints = d.joints(n).map_err(|(f, why)| at("actuator_bridge", f, why))?;
            for (f, id) in [
                ("dynamixel.faults.silent_id", d.faults.silent_id),
                ("dynamixel.faults.overload_id", d.faults.overload_id),
            ] {
                if let Some(id) = id.filter(|id| !joints.iter().any(|j| j.id == *id)) {
                    return Err(at("actuator_bridge", f, format!("no servo has id {id}")));
                }
            }
        }
        let nodes = crate::nodes::check(path, text, &raw)?;
        if !nodes.is_empty() && raw.launch.wakeup == WakeupMode::Inbox {
            return Err(at(
                "launch",
                "wakeup",
                "user nodes ([[launch.node]]) need `wait-set` wake-ups: their producers do not ring inboxes".into(),
            ));
        }
        let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        Ok(Manifest { path: abs, raw, text: text.to_string(), chain, posture, nodes })
    }
}

/// A refusal found across sections (`forces_within_limits`, `within_reach`, `crate::hardware`):
/// the section and the key it is about, and why (with what to change).
pub type Refusal = (&'static str, &'static str, String);

/// The force set-point within what the tracker allows and the sensor reads, and the
/// admittance's filters below the control rate's Nyquist limit.
fn forces_within_limits(raw: &RawManifest) -> Result<(), Refusal> {
    let a = &raw.admittance;
    let press = -a.setpoint_wrench()[2];
    let max_force = raw.path_tracker.max_force;
    if press >= max_force {
        return Err((
            "admittance",
            "fz",
            format!("asks for {press} N of pressure, at or above path_tracker.max_force ({max_force} N), which pauses the pattern"),
        ));
    }
    if press > raw.sensor.force_range {
        return Err((
            "admittance",
            "fz",
            format!("asks for {press} N, beyond the sensor's range (sensor.force_range {} N)", raw.sensor.force_range),
        ));
    }
    if max_force > raw.sensor.force_range {
        return Err((
            "path_tracker",
            "max_force",
            format!(
                "{max_force} N is beyond the sensor's range (sensor.force_range {} N): it could never trip",
                raw.sensor.force_range
            ),
        ));
    }
    let nyquist = 0.45 * raw.run.rate_hz;
    for (key, hz) in [("force_cutoff_hz", a.force_cutoff_hz), ("torque_cutoff_hz", a.torque_cutoff_hz)] {
        if hz >= nyquist {
            return Err((
                "admittance",
                key,
                format!("{hz} Hz: must be 0 (off) or below 0.45 × the control rate ({nyquist} Hz)"),
            ));
        }
    }
    Ok(())
}

/// The pattern plane where the tool can reach it, and the simulated surface near enough to
/// be touched: `reach` is the chain's bound on the flange's distance from the base.
fn within_reach(raw: &RawManifest, reach: f64) -> Result<(), Refusal> {
    let norm = |v: [f64; 3]| nalgebra::Vector3::from(v).norm();
    let tool = norm(raw.tool.contact.xyz);
    let d = norm(raw.path_tracker.plane.origin);
    if d > reach + tool {
        return Err((
            "path_tracker",
            "plane",
            format!(
                "its origin is {d:.3} m from the base; the arm with its tool reaches at most {:.3} m",
                reach + tool
            ),
        ));
    }
    // A surface farther than this can never be touched (a metre of slack for its extent).
    let far = reach + tool + 1.0;
    let s = norm(raw.sim.surface.pose().xyz);
    if s > far {
        return Err((
            "sim",
            "surface",
            format!("its pose is {s:.3} m from the base; the arm with its tool reaches at most {:.3} m", reach + tool),
        ));
    }
    Ok(())
}
