//! `cabwipe ros2-guard` (hidden): the ros2 bridge's zero-velocity guard process
//! ([`cabwipe_ros2::guard`]), started by the bridge with a pipe on its stdin.

use anyhow::{anyhow, Result};
use cabwipe_ros2::guard::GuardConfig;
use cabwipe_ros2::{Qos, Range};
use std::process::ExitCode;
use std::time::Duration;

#[derive(clap::Args)]
pub struct GuardArgs {
    #[arg(long)]
    domain: u16,
    #[arg(long)]
    range: String,
    #[arg(long)]
    qos: String,
    #[arg(long)]
    topic: String,
    #[arg(long)]
    joints: usize,
    #[arg(long)]
    timeout_s: f64,
}

pub fn run(a: &GuardArgs) -> Result<ExitCode> {
    let c = GuardConfig {
        domain_id: a.domain,
        range: Range::parse(&a.range).ok_or_else(|| anyhow!("--range {}: localhost or subnet", a.range))?,
        qos: Qos::parse(&a.qos).ok_or_else(|| anyhow!("--qos {}: default or sensor_data", a.qos))?,
        topic: a.topic.clone(),
        joints: a.joints,
        timeout: Duration::try_from_secs_f64(a.timeout_s).map_err(|e| anyhow!("--timeout-s {}: {e}", a.timeout_s))?,
    };
    cabwipe_ros2::guard::run(&c, std::io::stdin(), std::io::stdout()).map_err(|e| anyhow!("ros2-guard: {e}"))?;
    Ok(ExitCode::SUCCESS)
}
