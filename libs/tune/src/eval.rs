//! A candidate's runs: full `cabwipe sim` runs (the single-process loop, deterministic by seed)
//! of the manifest with the candidate's values, on each plant and seed, in parallel threads.

use crate::objective::{run_cost, Scale};
use crate::plants::Plant;
use anyhow::Result;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One run's figures (the Table I row) and cost.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct RunResult {
    pub plant: String,
    pub seed: u64,
    pub cost: f64,
    pub broken: Vec<String>,
    pub completed: bool,
    pub tracking_error_mean_mm: f64,
    pub force_z_mean_n: f64,
    pub force_z_std_n: f64,
    pub alignment_mean_deg: f64,
    pub coverage_pct: f64,
}

impl RunResult {
    fn refused(plant: &Plant, seed: u64, why: String) -> RunResult {
        RunResult {
            plant: plant.name.clone(),
            seed,
            cost: crate::objective::REFUSED,
            broken: vec![why],
            completed: false,
            tracking_error_mean_mm: f64::NAN,
            force_z_mean_n: f64::NAN,
            force_z_std_n: f64::NAN,
            alignment_mean_deg: f64::NAN,
            coverage_pct: 0.0,
        }
    }
}

/// Runs candidates of one tuning.
pub struct Evaluator {
    pub manifest: PathBuf,
    /// The user's `--set`s, before every candidate's.
    pub base_sets: Vec<String>,
    /// The manifest's own plant first (no sets), then the perturbed ones.
    pub plants: Vec<Plant>,
    pub scale: Scale,
    pub jobs: usize,
}

impl Evaluator {
    /// One run of the manifest with `sets` (plant and candidate), seed `seed`.
    fn run(&self, plant: &Plant, values: &[String], seed: u64) -> Result<RunResult> {
        let mut sets = self.base_sets.clone();
        sets.extend(plant.sets.iter().cloned());
        sets.extend(values.iter().cloned());
        // A candidate the manifest's checks refuse (a gain of the wrong sign, a cut-off past
        // Nyquist) is a run that could not start: the worst cost, not the end of the search.
        let s = match cabwipe_lockstep::run_with_sets(&self.manifest, &sets, seed) {
            Ok(s) => s,
            Err(e) => return Ok(RunResult::refused(plant, seed, format!("refused: {e:#}"))),
        };
        let (cost, broken) = run_cost(&s, &self.scale);
        Ok(RunResult {
            plant: plant.name.clone(),
            seed,
            cost,
            broken: broken.into_iter().map(String::from).collect(),
            completed: s.completed,
            tracking_error_mean_mm: s.tracking_error_mm.mean,
            force_z_mean_n: s.force_z_n.mean,
            force_z_std_n: s.force_z_n.std,
            alignment_mean_deg: s.alignment_error_deg.mean,
            coverage_pct: s.coverage_pct,
        })
    }

    /// The runs of `(plant index, seed)` pairs with the candidate `values` (`key=value`), on
    /// `self.jobs` threads, in the order asked.
    pub fn runs(&self, values: &[String], which: &[(usize, u64)]) -> Result<Vec<RunResult>> {
        let next = AtomicUsize::new(0);
        let out: Mutex<Vec<Option<Result<RunResult>>>> = Mutex::new((0..which.len()).map(|_| None).collect());
        std::thread::scope(|s| {
            for _ in 0..self.jobs.clamp(1, which.len().max(1)) {
                s.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(p, seed)) = which.get(i) else { break };
                    let r = self.run(&self.plants[p], values, seed);
                    out.lock().expect("no thread panics holding it")[i] = Some(r);
                });
            }
        });
        out.into_inner().expect("threads joined").into_iter().map(|r| r.expect("every run done")).collect()
    }
}
