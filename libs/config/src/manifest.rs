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
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Mean tracking error μ_ε of the paper's row (mm).
    pub tracking_error_mean_mm: f64,
    /// Its standard deviation s_ε (mm).
    pub tracking_error_std_mm: f64,
    /// Mean normal force μ_fz of the paper's row (N; negative = pressing).
    pub force_z_mean_n: f64,
    /// Its standard deviation s_fz (N).
    pub force_z_std_n: f64,
}

/// `[run]`: the whole graph's settings.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunParams {
    /// The run's name: in summaries, recordings, log folders, and for `--graph NAME`.
    pub name: String,
    /// Free text, shown nowhere but in the file.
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
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    Never,
    OnFailure,
}

/// What a component sleeps on between messages (`launch.wakeup`).
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WakeupMode {
    /// A wait set (epoll) over one iceoryx2 listener per input (a Unix-datagram event each),
    /// deadlines and timers.
    WaitSet,
    /// One futex word per component (its inbox): producers ring their consumers' inboxes after
    /// publishing, a component sleeps on its inbox alone (the plant, which also waits on the
    /// emulated devices' descriptors, keeps its wait set; a component that waits on a device's
    /// descriptor sleeps on a wait set). Lower latency and CPU than wait sets (BENCHMARKS.md).
    Inbox,
}

/// One component's entry under `[launch.components.<name>]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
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
    /// Restarts allowed before the component has failed for good (default `[launch] max_restarts`).
    #[serde(default)]
    pub max_restarts: Option<u32>,
    /// First restart delay (ms), doubled at each restart (default `[launch] backoff_ms`).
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
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LaunchParams {
    /// Default restart policy of the stages (the sim plant is never restarted: it is the robot).
    #[serde(default = "default_restart")]
    pub restart: Restart,
    /// Restarts allowed per component before it has failed for good.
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
    /// ends with a named fault (windows with a restart or a swap in them are not judged); 100:
    /// never.
    #[serde(default = "default_max_missed_pct")]
    pub max_missed_pct: f64,
    /// The window (s) over which `max_missed_pct` is judged.
    #[serde(default = "default_missed_window")]
    pub missed_window_s: f64,
    /// What the components sleep on: `inbox` or `wait-set`. Unset: inboxes, except in a graph
    /// with user nodes or over several hosts, whose nodes and gateways publish without ringing
    /// inboxes (see `Manifest::wakeup`).
    #[serde(default)]
    pub wakeup: Option<WakeupMode>,
    /// With `wakeup = "inbox"`: how long (µs) a component watches its inbox before it sleeps
    /// (0, the default: it sleeps at once). Spends a core's time to save a wake-up's latency.
    #[serde(default)]
    pub spin_us: f64,
    /// Serve the run live to Foxglove on this `HOST:PORT` (`cabwipe launch --live`, which
    /// overrides it; see the live view). Another host than 127.0.0.1 opens the run, and its gains,
    /// to the network.
    #[serde(default)]
    pub live: Option<String>,
    /// Offer the standard ROS 2 views on DDS (`cabwipe launch --ros2 N`, which overrides the
    /// domain): `{ domain_id = N, discovery = "localhost" | "subnet" }`.
    #[serde(default)]
    pub ros2: Option<Ros2Views>,
    /// Allow a real actuator bridge with a simulated, recorded or emulated F/T sensor: a dry run
    /// with the arm in the air (`crate::hardware`). Off: such a graph is refused.
    #[serde(default)]
    pub allow_mixed_sim: bool,
}

/// `[launch] ros2`: where the views go on DDS.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ros2Views {
    /// The DDS domain (`ROS_DOMAIN_ID`, 0–232).
    #[serde(default)]
    pub domain_id: u16,
    /// `localhost` (this machine only, as `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`) or `subnet`.
    #[serde(default = "default_discovery")]
    pub discovery: String,
}

fn default_discovery() -> String {
    "localhost".into()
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
            wakeup: None,
            spin_us: 0.0,
            live: None,
            ros2: None,
            allow_mixed_sim: false,
        }
    }
}

/// The manifest as written.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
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
    /// `[law.<name>.<section>]`: the settings that go with a law (`crate::laws`), laid over the
    /// sections when the manifest is loaded — so empty in a loaded manifest.
    #[serde(default)]
    #[schemars(with = "serde_json::Map<String, serde_json::Value>")]
    pub law: toml::Table,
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
    /// What the components sleep on: `[launch] wakeup` if set; else futex inboxes, unless the
    /// graph has user nodes or spans hosts — the SDK's nodes and the gateways publish without
    /// ringing inboxes, so a stage fed by them sleeps on a wait set.
    pub fn wakeup(&self) -> WakeupMode {
        self.raw.launch.wakeup.unwrap_or(if self.nodes.is_empty() && self.raw.hosts.is_empty() {
            WakeupMode::Inbox
        } else {
            WakeupMode::WaitSet
        })
    }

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
            Sensor
                if r.sensor.backend == "ros1_wrench"
                    && r.sensor.ros1_wrench.as_ref().is_some_and(|n| n.pace == "device") =>
            {
                Some(SIM_TRUE_WRENCH)
            }
            Sensor
                if r.sensor.backend == "ros2_wrench"
                    && r.sensor.ros2_wrench.as_ref().is_some_and(|n| n.pace == "device") =>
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
            ActuatorBridge
                if r.actuator_bridge.backend == "baxter"
                    && r.actuator_bridge.baxter.as_ref().is_some_and(|d| d.pace == "device") =>
            {
                Some(SIM_JOINT_STATE)
            }
            ActuatorBridge
                if r.actuator_bridge.backend == "ros2"
                    && r.actuator_bridge.ros2.as_ref().is_some_and(|d| d.pace == "device") =>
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
        let syntax = |e: toml::de::Error| {
            let line = e.span().map(|s| line_of(&text, s.start));
            let at =
                line.and_then(|l| text.lines().nth(l - 1)).map(|l| format!(" (in `{}`)", l.trim())).unwrap_or_default();
            err(line, None, format!("{}{at}", e.message().trim()))
        };
        // Read as written first: what is wrong there is named with its line.
        let mut raw: RawManifest = toml::from_str(&text).map_err(syntax)?;
        if !raw.law.is_empty() {
            // The running law's settings laid over the rest (`crate::laws`); what they set is
            // checked as if written in its section.
            let mut table: toml::Table = toml::from_str(&text).map_err(syntax)?;
            let law = crate::laws::running_law(&table).unwrap_or_default();
            crate::laws::resolve(&mut table).map_err(|why| {
                err(text.lines().position(|l| l.trim_start().starts_with("[law")).map(|i| i + 1), None, why)
            })?;
            raw = toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| {
                err(None, None, format!("{} (with [law.{law}] applied)", e.message().trim()))
            })?;
        }
        crate::validate::validate(path, &text, raw)
    }
}

pub use crate::validate::Refusal;
