//! `cabwipe ros2-views [--graph G] [--domain N] [--discovery localhost|subnet]`: a running
//! launch's standard ROS 2 views on DDS (`cabwipe_ros2_views`). `cabwipe launch --ros2 N` starts
//! the same with the graph.

use anyhow::{anyhow, bail, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Ros2ViewsArgs {
    /// The launch to watch: its run's name (`[run] name`) or its graph id (`cabwipe swap --list`
    /// lists both); needed only when several run.
    #[arg(long)]
    graph: Option<String>,
    /// The DDS domain (ROS_DOMAIN_ID).
    #[arg(long, default_value_t = 0)]
    domain: u16,
    /// Where discovery goes: `localhost` (this machine only) or `subnet`.
    #[arg(long, default_value = "localhost")]
    discovery: String,
    /// Started by `cabwipe launch --ros2`: the launch's manifest (the graph comes from the
    /// environment, as for the components).
    #[arg(long, hide = true)]
    manifest: Option<PathBuf>,
}

pub fn run(a: &Ros2ViewsArgs) -> Result<ExitCode> {
    if a.domain > 232 {
        bail!("--domain {}: ROS 2 domains are 0–232", a.domain);
    }
    let range = cabwipe_ros2::Range::parse(&a.discovery)
        .ok_or_else(|| anyhow!("--discovery {}: localhost or subnet", a.discovery))?;
    let (m, graph) = super::live::watched(a.manifest.as_deref(), a.graph.as_deref())?;
    let node = graph.node("ros2_views")?;
    let c = cabwipe_ros2_views::Ros2ViewsConfig {
        taps: crate::component::taps_config(&m, m.urdf_text()?),
        domain_id: a.domain,
        range,
    };
    cabwipe_ros2_views::run(c, &graph, &node)?;
    Ok(ExitCode::SUCCESS)
}
