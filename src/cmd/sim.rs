//! `cabwipe sim MANIFEST`: the whole loop in one process against the simulated plant.

use crate::lockstep::Lockstep;
use crate::manifest::Manifest;
use crate::metrics::Metrics;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct SimArgs {
    /// The manifest (TOML).
    manifest: PathBuf,
    /// Seed of the simulated sensor noise (default: the manifest's `[run] seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write a per-cycle trace (CSV) to this file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
    /// Override a manifest value for this run, e.g. `--set admittance.kz=-0.02` (repeatable;
    /// TOML values: strings in quotes).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Do not also run the paper's law on the same plant (run when the manifest's law is
    /// another, to compare like with like).
    #[arg(long)]
    no_compare: bool,
}

/// The same run with the paper's law (`admittance.law = "paper"`: the manifest's `[admittance]`
/// gains, no law table) on the same plant and seed, for comparison; `None` when the manifest
/// runs the paper's law already.
fn paper_law_run(a: &SimArgs, m: &Manifest, seed: u64) -> Option<Metrics> {
    if a.no_compare || m.raw.admittance.law == cabwipe_admittance::Law::Paper {
        return None;
    }
    if !a.quiet {
        eprintln!("{}: the paper's law on the same plant, for comparison (--no-compare skips it)", m.raw.run.name);
    }
    let mut sets = a.sets.clone();
    sets.push("admittance.law=\"paper\"".into());
    // A --set only the run's law takes (its `ki`, say) leaves nothing to compare with.
    match cabwipe_lockstep::run_with_sets(&a.manifest, &sets, seed) {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("no comparison with the paper's law: with these --set values it cannot run ({e:#})");
            None
        }
    }
}

pub fn run(a: &SimArgs) -> Result<ExitCode> {
    let (m, _derived) = cabwipe_config::derived::load_with_sets(&a.manifest, &a.sets)?;
    let seed = a.seed.unwrap_or(m.raw.run.seed);
    let mut ls = Lockstep::new(&m, seed).map_err(|e| anyhow::anyhow!("{}: {e}", a.manifest.display()))?;
    let mut csv = match &a.csv {
        Some(p) => {
            let f = std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(w, "{}", cabwipe_lockstep::report::TRACE_HEADER)
                .with_context(|| format!("cannot write {}", p.display()))?;
            Some(w)
        }
        None => None,
    };
    let length = ls.tracker.pattern().length();
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new((length * 1000.0).round() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} mm of path  {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_prefix(m.raw.run.name.clone());
        b
    };
    while !ls.finished() {
        let Some(r) = ls.step() else { continue };
        if ls.cycle() % 50 == 0 {
            bar.set_position((r.status.theta_hat * 1000.0) as u64);
            bar.set_message(format!("{} t={:.1}s", cabwipe_interfaces::phase_name(r.phase), r.t));
        }
        if let Some(w) = csv.as_mut() {
            cabwipe_lockstep::report::write_trace_row(w, &r)
                .with_context(|| format!("cannot write {}", a.csv.as_deref().unwrap_or(Path::new("")).display()))?;
        }
    }
    bar.finish_and_clear();
    if let Some(mut w) = csv {
        w.flush().with_context(|| format!("cannot write {}", a.csv.as_deref().unwrap_or(Path::new("")).display()))?;
    }
    let s = ls.summary();
    let paper_law = paper_law_run(a, &m, seed);
    if a.json {
        let mut v = serde_json::to_value(&s)?;
        v["name"] = serde_json::json!(m.raw.run.name);
        v["seed"] = serde_json::json!(seed);
        if let Some(r) = &m.raw.run.reference {
            v["paper"] = serde_json::to_value(r)?;
        }
        if let Some(p) = &paper_law {
            v["paper_law"] = serde_json::to_value(p)?;
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&m, seed, &s, paper_law.as_ref());
    }
    Ok(if s.completed { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The summary table (`cabwipe_lockstep::report`), printed.
pub fn print_table(m: &Manifest, seed: u64, s: &Metrics, paper_law: Option<&Metrics>) {
    print!("{}", cabwipe_lockstep::report::summary_table(m, seed, s, paper_law));
}
