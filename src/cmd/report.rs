//! `cabwipe report FILE.mcap`: the run's Table I row and figures, from the recording alone (the
//! manifest and URDF it carries): the metrics of `cabwipe sim` under the same `--json` names,
//! and, as the paper draws them (Fig. 7–11), the contact path on P against the reference, the
//! contact path in 3D, f_z against its set-point, the tracking error and the alignment error over
//! time — PNG and SVG, with a Markdown summary that embeds them.

use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A recording made with `cabwipe launch --record`.
    file: PathBuf,
    /// Directory for the figures and summary.md (default: FILE without `.mcap`, plus `_report`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the metrics and the files written as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &ReportArgs) -> Result<ExitCode> {
    let r = cabwipe_report::report(&a.file, a.out.as_deref())?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r.json)?);
    } else {
        crate::cmd::sim::print_table(&r.manifest, r.seed, &r.metrics);
        println!();
        println!("  report: {} ({} figures, PNG and SVG)", r.summary.display(), r.figures);
    }
    Ok(if r.metrics.completed { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
