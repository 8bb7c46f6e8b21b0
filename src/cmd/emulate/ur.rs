//! `cabwipe emulate ur --manifest M [--host ADDR]`: an emulated Universal Robots controller on
//! the standard ports (RTDE 30004, secondary 30002, dashboard 29999) of ADDR (127.0.0.1), the
//! manifest's robot behind it in the sim plant, in real time. Standard RTDE clients read it
//! (e.g. `ur_rtde`'s `RTDEReceiveInterface` with the variables the emulator has); the secondary
//! interface runs cabwipe's own speedj program and `stopj` only (see `cabwipe_ur_rtde::ports`).

use crate::manifest::Manifest;
use anyhow::{bail, Result};
use cabwipe_interfaces::UR_EMULATOR_COUNTERS;
use cabwipe_sim::Plant;
use cabwipe_sim_process::ur::UrHost;
use cabwipe_ur_rtde::robot::Addresses;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct UrArgs {
    /// The robot (and, if it has one, the `[actuator_bridge.ur_rtde]` emulator settings).
    #[arg(long)]
    manifest: PathBuf,
    /// The address to listen on; other than loopback exposes an arm's control to the network.
    #[arg(long, default_value = "127.0.0.1")]
    host: String,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// The counters at exit as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &UrArgs) -> Result<ExitCode> {
    let m = Manifest::load(&a.manifest)?;
    let r = &m.raw;
    if m.chain.dof() != 6 {
        bail!("{}: the robot has {} joints; a UR controller drives 6", a.manifest.display(), m.chain.dof());
    }
    if let Some(d) = a.duration.filter(|d| !(d.is_finite() && *d > 0.0)) {
        bail!("--duration {d}: must be a positive number of seconds");
    }
    let mut host =
        UrHost::new(&crate::component::plant_config(&m, r.run.seed), &Addresses::standard(&a.host), false, true)?;
    let mut plant = Plant::new(m.chain.clone(), &r.tool, &r.sim, &r.robot.q0).map_err(anyhow::Error::msg)?;
    eprintln!("emulate ur: Ctrl-C to stop");
    super::stop_on_signals();
    let period_ns = (1e9 / r.run.rate_hz).round() as u64;
    let t0 = Instant::now();
    let mut k = 1u64;
    while !super::stopped() && a.duration.is_none_or(|d| t0.elapsed().as_secs_f64() < d) {
        plant.advance_to(k * period_ns);
        let w = plant.true_wrench();
        host.on_sample(&mut plant, &w.wrench);
        k += 1;
        let due = t0 + Duration::from_nanos(k * period_ns);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
    }
    let c = host.finish();
    super::print_counters("ur", &UR_EMULATOR_COUNTERS, &c, a.json);
    Ok(ExitCode::SUCCESS)
}
