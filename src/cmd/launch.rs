//! `cabwipe launch MANIFEST`: the manifest's graph, every stage its own process (`crate::launch`).

use crate::launch::{launch, Here, LaunchOptions};
use crate::manifest::Manifest;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct LaunchArgs {
    /// The manifest (TOML).
    manifest: PathBuf,
    /// Stop after this many seconds (wall clock) even if the pattern is not finished.
    #[arg(long)]
    duration: Option<f64>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
    /// Simulation only: the plant advances one control period per answered sample instead of in
    /// real time (as fast as the graph computes; reproduces `cabwipe sim`).
    #[arg(long)]
    lockstep: bool,
    /// Seed of the simulated sensor noise (default: the manifest's).
    #[arg(long)]
    seed: Option<u64>,
    /// No live status table.
    #[arg(long, short)]
    quiet: bool,
    /// Record every service of the graph to this MCAP file (a recorder component).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Carry the data over Unix-domain sockets, serialized (CDR), instead of iceoryx2 shared
    /// memory — the usual alternative, for `cabwipe bench` to compare with.
    #[arg(long, conflicts_with = "record")]
    unix_sockets: bool,
    /// Add N passive observers of every service (`cabwipe bench --observers`; at most 16).
    #[arg(long, default_value_t = 0)]
    observers: usize,
    /// With observers: a stream of B bytes per control cycle from the sensor to observer 0
    /// (`cabwipe bench --payload-bytes`).
    #[arg(long, default_value_t = 0, value_name = "B")]
    payload_bytes: usize,
    /// Serve the run live to Foxglove (WebSocket) on HOST:PORT (default 127.0.0.1:8765: this
    /// machine only); the manifest's gains are its parameters, and setting one swaps the stage.
    /// Another address opens the run and its gains to that network (no authentication).
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1, default_missing_value = cabwipe_config::addr::DEFAULT_ADDR, conflicts_with = "unix_sockets")]
    live: Option<String>,
    /// Offer the run's standard ROS 2 views (/joint_states, /tf, /viz/*, /robot_description) on
    /// this DDS domain, discovery on this machine unless `[launch] ros2` says `subnet` — for
    /// `ros2 topic echo`, RViz and Foxglove's ROS 2 connection on a stock ROS 2 install.
    #[arg(long, value_name = "DOMAIN", conflicts_with = "unix_sockets")]
    ros2: Option<u16>,
    /// Start only this host's share of the manifest's `[hosts]` graph, and its gateway to the
    /// other hosts over zenoh (run the same manifest with `--host` on each machine).
    #[arg(long, value_name = "NAME")]
    host: Option<String>,
    /// Override a manifest value for this run, e.g. `--set admittance.kz=-0.02` (repeatable;
    /// TOML values: strings in quotes). The recording keeps the manifest as run.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Real hardware: start without asking (scripts and CI; from a terminal the launcher shows
    /// what it is about to drive and waits for Enter).
    #[arg(long, short = 'y')]
    yes: bool,
    /// The first run on a real cell: the tangential speed (`path_tracker.cv`) and the approach
    /// speed halved.
    #[arg(long)]
    first_contact: bool,
    /// Where the run's log folder goes (each component's stdout and stderr; default
    /// `$CABWIPE_LOG_DIR`, else `$XDG_STATE_HOME/cabwipe/log`, i.e. `~/.local/state/cabwipe/log`).
    #[arg(long, value_name = "DIR")]
    log_dir: Option<std::path::PathBuf>,
    /// Also stream every component's output here, each line as `[component] line`.
    #[arg(long, short = 'v')]
    verbose: bool,
}

impl LaunchArgs {
    fn options(&self) -> LaunchOptions {
        LaunchOptions {
            manifest: self.manifest.clone(),
            duration: self.duration,
            json: self.json,
            lockstep: self.lockstep,
            seed: self.seed,
            quiet: self.quiet,
            record: self.record.clone(),
            unix_sockets: self.unix_sockets,
            observers: self.observers,
            payload_bytes: self.payload_bytes,
            live: self.live.clone(),
            ros2: self.ros2,
            host: self.host.clone(),
            sets: self.sets.clone(),
            yes: self.yes,
            first_contact: self.first_contact,
            log_dir: self.log_dir.clone(),
            verbose: self.verbose,
        }
    }
}

pub fn run(a: &LaunchArgs) -> Result<ExitCode> {
    launch(&a.options(), preflight)
}

/// A real Net F/T box, Dynamixel bus, UR controller or Baxter that this host drives answers (and its
/// servos and recipes are what the manifest says) before anything starts.
pub fn preflight(m: &Manifest, here: Here) -> Result<()> {
    let sensor = &m.raw.sensor;
    if let Some(n) = sensor.netft.as_ref().filter(|n| sensor.backend == "netft" && !n.emulate && here.sensor) {
        cabwipe_sensor_process::netft::preflight(n).map_err(|e| anyhow::anyhow!("sensor (netft): {e:#}"))?;
    }
    if let Some(r) =
        sensor.ros1_wrench.as_ref().filter(|r| sensor.backend == "ros1_wrench" && !r.emulate && here.sensor)
    {
        cabwipe_sensor_process::ros1_wrench::preflight(r)
            .map_err(|e| anyhow::anyhow!("sensor (ros1_wrench): {e:#}"))?;
    }
    if let Some(r) =
        sensor.ros2_wrench.as_ref().filter(|r| sensor.backend == "ros2_wrench" && !r.emulate && here.sensor)
    {
        cabwipe_sensor_process::ros2_wrench::preflight(r)
            .map_err(|e| anyhow::anyhow!("sensor (ros2_wrench): {e:#}"))?;
    }
    let bridge = &m.raw.actuator_bridge;
    if let Some(d) = bridge.dynamixel.as_ref().filter(|d| bridge.backend == "dynamixel" && !d.emulate && here.bridge) {
        cabwipe_actuator_bridge_process::dynamixel::preflight(d, &m.chain)
            .map_err(|e| anyhow::anyhow!("actuator_bridge (dynamixel): {e:#}"))?;
    }
    if let Some(u) = bridge.ur_rtde.as_ref().filter(|u| bridge.backend == "ur_rtde" && !u.emulate && here.bridge) {
        cabwipe_actuator_bridge_process::ur::preflight(u, m.raw.run.rate_hz)
            .map_err(|e| anyhow::anyhow!("actuator_bridge (ur_rtde): {e:#}"))?;
    }
    if let Some(b) = bridge.baxter.as_ref().filter(|b| bridge.backend == "baxter" && !b.emulate && here.bridge) {
        let names: Vec<String> = m.chain.joint_names().map(String::from).collect();
        cabwipe_actuator_bridge_process::baxter::preflight(b, &names)
            .map_err(|e| anyhow::anyhow!("actuator_bridge (baxter): {e:#}"))?;
    }
    if let Some(r) = bridge.ros2.as_ref().filter(|r| bridge.backend == "ros2" && !r.emulate && here.bridge) {
        let names: Vec<String> = m.chain.joint_names().map(String::from).collect();
        cabwipe_actuator_bridge_process::ros2::preflight(r, &names)
            .map_err(|e| anyhow::anyhow!("actuator_bridge (ros2): {e:#}"))?;
    }
    Ok(())
}
