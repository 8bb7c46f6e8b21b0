//! `cabwipe emulate ros2 --manifest M [--domain N]`: a ros2_control arm on DDS, the manifest's
//! arm behind it in the sim plant, in real time at the manifest's control rate (the controller
//! manager's update rate). It publishes `/joint_states` (every joint by name) and runs a
//! forward_command_controller of the `velocity` interface on the manifest's command topic
//! ([`cabwipe_ros2::emulator`]): it holds the last command, as the real one does — so that
//! ROS 2 tools and cabwipe's own bridge can be tried without an arm. The topics, the discovery
//! range and the QoS are the manifest's `[actuator_bridge.ros2]` (its defaults if the manifest
//! has none); a command acts from the next update. With `[sensor] backend = "ros2_wrench"` it
//! is also the arm's force_torque_sensor_broadcaster (the plant's wrench at F with the `[sensor]`
//! bias and noise, on the sensor table's topic and frame, on the same domain), as
//! ur_robot_driver serves both.

use crate::manifest::Manifest;
use anyhow::{bail, Result};
use cabwipe_actuator_bridge::Ros2Params;
use cabwipe_interfaces::ROS2_EMULATOR_COUNTERS;
use cabwipe_sim::Plant;
use cabwipe_sim_process::topic_arm::{run_real_time, ArmHost};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Ros2Args {
    /// The robot (its URDF's chain, start joints, `[actuator_bridge.ros2]` topics and QoS).
    #[arg(long)]
    manifest: PathBuf,
    /// The DDS domain (default: the manifest's `domain_id`).
    #[arg(long)]
    domain: Option<u16>,
    /// The plant's realistic profile (`ideal`, `baxter`, `prototype`; default: the manifest's).
    #[arg(long)]
    profile: Option<String>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// The counters at exit as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &Ros2Args) -> Result<ExitCode> {
    let m = Manifest::load(&a.manifest)?;
    let r = &m.raw;
    let p = r.actuator_bridge.ros2.clone().unwrap_or_else(|| toml::from_str::<Ros2Params>("").expect("defaults"));
    let domain = a.domain.unwrap_or(p.domain_id);
    if domain > 232 {
        bail!("--domain {domain}: ROS 2 domains are 0–232");
    }
    if let Some(d) = a.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        bail!("--duration {d}: must be a positive number of seconds");
    }
    let mut sim = r.sim.clone();
    if let Some(profile) = &a.profile {
        sim.profile = toml::Value::String(profile.clone())
            .try_into()
            .map_err(|_| anyhow::anyhow!("--profile {profile}: one of ideal, baxter, prototype"))?;
    }
    let c = crate::component::plant_config(&m, r.run.seed);
    let c = cabwipe_sim_process::PlantConfig { sim: &sim, ..c };
    let mut host = cabwipe_sim_process::ros2::host(&c, &p, domain, false)?;
    // The broadcaster, from the sensor's table as if it said `emulate`, on the arm's domain.
    let mut sensor = r.sensor.clone();
    if let Some(w) = sensor.ros2_wrench.as_mut().filter(|_| sensor.backend == "ros2_wrench") {
        w.emulate = true;
        w.domain_id = domain;
    }
    let mut ft = cabwipe_sim_process::ros2_wrench::WrenchHost::start(&cabwipe_sim_process::PlantConfig {
        sensor: &sensor,
        ..c
    })?
    .map(|h| h.without_waiting());
    let mut plant =
        Plant::new(m.chain.clone(), &r.tool, &sim, &r.robot.q0).map_err(anyhow::Error::msg)?.seeded(r.run.seed);
    ArmHost::take_over(&mut plant);
    eprintln!("emulate ros2: Ctrl-C to stop");
    super::stop_on_signals();
    let period_ns = (1e9 / r.run.rate_hz).round() as u64;
    run_real_time(&mut plant, period_ns, a.duration, super::stopped, |plant| {
        let js = plant.joint_state();
        host.on_sample(plant, &js);
        if let Some(f) = ft.as_mut() {
            let w = plant.true_wrench();
            f.on_sample(&w.wrench, w.header.source_stamp_ns);
        }
    });
    let c = host.finish();
    super::print_counters("ros2", &ROS2_EMULATOR_COUNTERS, &c, a.json);
    Ok(ExitCode::SUCCESS)
}
