//! `cabwipe report FILE.mcap`: the run's Table I row and figures, from the recording alone (the
//! manifest and URDF it carries): the metrics of `cabwipe sim` under the same `--json` names,
//! and, as the paper draws them (Fig. 7–11), the contact path on P against the reference, the
//! contact path in 3D, f_z against its set-point, the tracking error and the alignment error over
//! time — PNG and SVG, with a Markdown summary that embeds them; and what was cleaned, from the
//! measured contact (maps of passes and force, the re-wipe manifest).

use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct ReportArgs {
    /// A recording made with `cabwipe launch --record`; with more than one (a first pass and its
    /// re-wipes over the same surface), the maps of what was cleaned accumulate them all over the
    /// first one's planned area.
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,
    /// Directory for the figures and summary.md (default: FILE without `.mcap`, plus `_report`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the metrics and the files written as one JSON object.
    #[arg(long)]
    json: bool,
    /// The force band (± % of the set-point) a cell must be wiped within to count.
    #[arg(long, default_value_t = 30.0, value_name = "PERCENT")]
    force_band: f64,
    /// Write a manifest that wipes again what was missed or wiped outside the band.
    #[arg(long, value_name = "OUT.toml")]
    rewipe: Option<PathBuf>,
}

pub fn run(a: &ReportArgs) -> Result<ExitCode> {
    let opts = cabwipe_report::Options { force_band: a.force_band / 100.0, rewipe: a.rewipe.clone() };
    let r = cabwipe_report::report(&a.files, a.out.as_deref(), &opts)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r.json)?);
    } else {
        crate::cmd::sim::print_table(&r.manifest, r.seed, &r.metrics, None);
        println!();
        let pct = |k: &str| r.json[k].as_f64().map_or("—".to_string(), |v| format!("{v:.1} %"));
        println!(
            "  measured: {} of the planned area wiped, {} within ±{} % of the set-point (truth: {}, {})",
            pct("measured_coverage_pct"),
            pct("force_band_coverage_pct"),
            a.force_band,
            pct("truth_coverage_pct"),
            pct("truth_force_band_coverage_pct")
        );
        if let Some(p) = r.json["rewipe"].as_str() {
            println!("  re-wipe: {p} (cabwipe launch {p})");
        }
        println!("  report: {} ({} figures, PNG and SVG)", r.summary.display(), r.figures);
    }
    Ok(if r.metrics.completed { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
