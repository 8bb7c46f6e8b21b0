//! `cabwipe calibrate tool MANIFEST`: the tool's mass, centre of mass and the sensor's bias from
//! static wrist poses (`cabwipe_calibrate`).

use anyhow::Result;
use cabwipe_calibrate::{poses::PlanParams, session::MoveParams, ToolOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct CalibrateArgs {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// Identify `[tool] mass, com` and the sensor's bias: the arm lifts the tool and turns its
    /// wrist through static poses (the workspace must be clear), and writes a calibrated manifest.
    Tool(ToolArgs),
}

#[derive(clap::Args)]
struct ToolArgs {
    manifest: PathBuf,
    /// Static poses to sample (at least 3; the lifted start pose is the first).
    #[arg(long, default_value_t = 12)]
    poses: usize,
    /// How far the flange is raised before the wrist turns (m).
    #[arg(long, default_value_t = 0.10)]
    lift: f64,
    /// Joint speed cap (rad/s; at most half of each joint's URDF limit too).
    #[arg(long, default_value_t = 0.3)]
    speed: f64,
    /// Wrench samples averaged per pose.
    #[arg(long, default_value_t = 100)]
    samples: usize,
    /// The calibrated manifest (default: `<name>.calibrated.toml` beside the manifest).
    #[arg(long, value_name = "M.toml")]
    out: Option<PathBuf>,
    /// Change a manifest parameter for the calibration (repeatable), e.g. `sensor.noise_force_std=0.7`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Real hardware: the workspace is clear, start without asking.
    #[arg(long)]
    yes: bool,
    /// Print the result as one JSON object.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: &CalibrateArgs) -> Result<ExitCode> {
    let What::Tool(t) = &a.what;
    let speed_ok = t.speed > 0.0 && t.speed <= 1.0;
    if !(0.0..=0.5).contains(&t.lift) || !speed_ok || t.samples == 0 {
        anyhow::bail!("--lift must be in [0, 0.5] m, --speed in (0, 1] rad/s, --samples at least 1");
    }
    let o = ToolOptions {
        manifest: t.manifest.clone(),
        sets: t.sets.clone(),
        plan: PlanParams { poses: t.poses, lift: t.lift, ..PlanParams::default() },
        motion: MoveParams { speed: t.speed, samples: t.samples, ..MoveParams::default() },
        out: t.out.clone(),
        yes: t.yes,
        quiet: t.quiet || t.json,
    };
    let r = cabwipe_calibrate::tool(&o, preflight)?;
    if t.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{r}");
    }
    Ok(ExitCode::SUCCESS)
}

/// The devices' own checks, as `launch` makes them (both the sensor and the bridge run here).
fn preflight(m: &cabwipe_config::manifest::Manifest) -> Result<()> {
    crate::cmd::launch::preflight(m, cabwipe_launcher::launch::Here { sensor: true, bridge: true })
}
