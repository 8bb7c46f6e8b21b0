//! `cabwipe replay FILE.mcap --component STAGE`: one stage re-run on a recording and compared
//! with it (`crate::replay`).

use crate::replay::ReplayOptions;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// A recording made with `cabwipe launch --record`.
    file: PathBuf,
    /// The stage to re-run (sensor, frame_transform, admittance, path_tracker, ik_solver,
    /// actuator_bridge), or a user node (`[[launch.node]]`) recorded in the run, by its name.
    #[arg(long)]
    component: String,
    /// Change a manifest parameter for the replay (repeatable), e.g. `admittance.kz=-0.05`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Publish the inputs at their recorded timing, this many times faster (default 1).
    #[arg(long, conflicts_with = "fast")]
    speed: Option<f64>,
    /// Lockstep: each input as soon as the stage has answered the previous ones.
    #[arg(long)]
    fast: bool,
    /// Record the replayed stage's outputs to this MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    out: Option<PathBuf>,
    /// Print the result as one JSON object.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

impl ReplayArgs {
    fn options(&self) -> ReplayOptions {
        ReplayOptions {
            file: self.file.clone(),
            component: self.component.clone(),
            sets: self.sets.clone(),
            speed: self.speed,
            fast: self.fast,
            out: self.out.clone(),
            json: self.json,
            quiet: self.quiet,
        }
    }
}

pub fn run(a: &ReplayArgs) -> Result<ExitCode> {
    crate::replay::run(&a.options())
}
