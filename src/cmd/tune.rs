//! `cabwipe tune MANIFEST`: the gains searched on the manifest's plant and perturbed ones
//! (`cabwipe_tune`).

use anyhow::{bail, Result};
use cabwipe_tune::TuneOptions;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct TuneArgs {
    manifest: PathBuf,
    /// Seeds each candidate is run on (`1-5` or `1,3,4`).
    #[arg(long, default_value = "1-3")]
    seeds: String,
    /// Seeds the result is checked on, not tuned on.
    #[arg(long, default_value = "6-7")]
    check_seeds: String,
    /// Nelder–Mead iterations in all, run in two legs (each one or two candidates; a shrink one per parameter).
    #[arg(long, default_value_t = 40)]
    budget: u64,
    /// Keys to tune, comma-separated (default: the law's force and tilt gains, its filter
    /// cut-offs where on, path_tracker.kp).
    #[arg(long, value_delimiter = ',')]
    params: Vec<String>,
    /// Perturbed plants each candidate is also run on: stiffness0.5, stiffness2, delay10ms,
    /// noise2, or none.
    #[arg(long, value_delimiter = ',', default_value = "stiffness0.5,stiffness2,delay10ms,noise2")]
    robust: Vec<String>,
    /// The tuned manifest (default: `<name>.tuned.toml` beside the manifest).
    #[arg(long, value_name = "TUNED.toml")]
    out: Option<PathBuf>,
    /// The state file a stopped tuning resumes from (default: `<name>.tune-state.jsonl` beside it).
    #[arg(long)]
    state: Option<PathBuf>,
    /// Threads running candidates' runs (default: the machine's cores).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Change a manifest parameter for the tuning (repeatable), e.g. `sim.profile="baxter"`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print the result as one JSON object.
    #[arg(long)]
    json: bool,
    /// No progress display.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: &TuneArgs) -> Result<ExitCode> {
    let o = TuneOptions {
        manifest: a.manifest.clone(),
        sets: a.sets.clone(),
        seeds: cabwipe_tune::seeds("--seeds", &a.seeds)?,
        check_seeds: cabwipe_tune::seeds("--check-seeds", &a.check_seeds)?,
        budget: a.budget,
        params: a.params.clone(),
        robust: a.robust.clone(),
        out: a.out.clone(),
        state: a.state.clone(),
        jobs: a.jobs,
        quiet: a.quiet || a.json,
    };
    if o.seeds.iter().any(|s| o.check_seeds.contains(s)) {
        bail!("--check-seeds must differ from --seeds (the result is checked on seeds it was not tuned on)");
    }
    let r = cabwipe_tune::tune(&o)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{r}");
    }
    Ok(ExitCode::SUCCESS)
}
