//! `cabwipe emulate baxter --manifest M [--master URI] [--side right]`: a Baxter on a ROS 1
//! graph, the manifest's arm behind it in the sim plant (the `baxter` realistic profile unless
//! `--profile` says otherwise), in real time. It registers with the master (`--master`, else
//! `ROS_MASTER_URI`, else a master of cabwipe's own on a free loopback port, printed), publishes
//! `/robot/joint_states` and `/robot/state`, and obeys enable, stop, reset, velocity and position
//! commands with the command timeout — so that baxter_interface-style clients and cabwipe's own
//! bridge can be tried without the robot. The limb runs at 1 kHz; a command acts from the next
//! millisecond.

use crate::manifest::Manifest;
use anyhow::{bail, Result};
use cabwipe_interfaces::BAXTER_EMULATOR_COUNTERS;
use cabwipe_sim::Plant;
use cabwipe_sim_process::topic_arm::{run_real_time, ArmHost};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct BaxterArgs {
    /// The robot: its URDF's chain is the limb (7 joints named `<side>_s0` … `<side>_w2`).
    #[arg(long)]
    manifest: PathBuf,
    /// The ROS master to register with (default: ROS_MASTER_URI, else one of cabwipe's own on
    /// 127.0.0.1, its URI printed on the first line).
    #[arg(long)]
    master: Option<String>,
    /// The limb the manifest's chain is.
    #[arg(long, default_value = "right")]
    side: String,
    /// The plant's realistic profile (`ideal`, `baxter`, `prototype`).
    #[arg(long, default_value = "baxter")]
    profile: String,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// The counters at exit as JSON.
    #[arg(long)]
    json: bool,
}

/// The limb's cycle (s): 1 kHz.
const CYCLE_NS: u64 = 1_000_000;

pub fn run(a: &BaxterArgs) -> Result<ExitCode> {
    let m = Manifest::load(&a.manifest)?;
    let r = &m.raw;
    if !matches!(a.side.as_str(), "right" | "left") {
        bail!("--side {}: a Baxter's limbs are right and left", a.side);
    }
    let own = cabwipe_baxter::limb::joint_names(&a.side);
    let names: Vec<String> = m.chain.joint_names().map(String::from).collect();
    if names != own {
        bail!(
            "{}: the chain's joints are {} — the {} limb of a Baxter is {} (is --side right, or [robot] tip?)",
            a.manifest.display(),
            names.join(", "),
            a.side,
            own.join(", ")
        );
    }
    if let Some(d) = a.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        bail!("--duration {d}: must be a positive number of seconds");
    }
    let mut sim = r.sim.clone();
    sim.profile = toml::Value::String(a.profile.clone())
        .try_into()
        .map_err(|_| anyhow::anyhow!("--profile {}: one of ideal, baxter, prototype", a.profile))?;
    let master = cabwipe_ros1::master_uri_or_env(a.master.as_deref().unwrap_or("")).unwrap_or_default();
    let c = crate::component::plant_config(&m, r.run.seed);
    let c = cabwipe_sim_process::PlantConfig { sim: &sim, ..c };
    let mut host = cabwipe_sim_process::baxter::host_on_master(&c, &master, &a.side)?;
    println!("{}", host.ros_master().unwrap_or_default());
    let mut plant =
        Plant::new(m.chain.clone(), &r.tool, &sim, &r.robot.q0).map_err(anyhow::Error::msg)?.seeded(r.run.seed);
    ArmHost::take_over(&mut plant);
    eprintln!("emulate baxter: Ctrl-C to stop");
    super::stop_on_signals();
    let (n, mut window) = (m.chain.dof(), cabwipe_sim_process::baxter::VelocityWindow::default());
    run_real_time(&mut plant, CYCLE_NS, a.duration, super::stopped, |plant| {
        let mut js = plant.joint_state();
        window.apply(&mut js, n, CYCLE_NS);
        host.on_sample(plant, &js);
    });
    let c = host.finish();
    super::print_counters("baxter", &BAXTER_EMULATOR_COUNTERS, &c, a.json);
    Ok(ExitCode::SUCCESS)
}
