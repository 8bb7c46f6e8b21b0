//! `cabwipe tune MANIFEST`: the controller's gains searched on the manifest's plant, each
//! candidate scored by full simulated runs on several seeds and on perturbed plants, and the
//! best written into a copy of the manifest.
//!
//! - [`objective`]: what is minimized (documented there), from the runs' Table I rows;
//! - [`plants`]: the perturbed plants and the tunable keys;
//! - [`eval`]: a candidate's runs, in parallel threads;
//! - [`search`]: Nelder–Mead over log-magnitudes, resumable from its state file.

pub mod eval;
pub mod objective;
pub mod plants;
pub mod search;

use anyhow::{bail, Context, Result};
use cabwipe_config::derived::beside;
use eval::{Evaluator, RunResult};
use plants::Plant;
use search::{Identity, Param, Problem};
use std::path::{Path, PathBuf};

/// What `cabwipe tune` is asked to do.
#[derive(Debug, Clone, Default)]
pub struct TuneOptions {
    pub manifest: PathBuf,
    pub sets: Vec<String>,
    /// Seeds the candidates are scored on.
    pub seeds: Vec<u64>,
    /// Seeds the result is checked on (not tuned on).
    pub check_seeds: Vec<u64>,
    /// Nelder–Mead iterations.
    pub budget: u64,
    /// Keys to tune (empty: [`plants::default_params`]).
    pub params: Vec<String>,
    /// Perturbed plants ([`plants::ROBUST`]).
    pub robust: Vec<String>,
    pub out: Option<PathBuf>,
    pub state: Option<PathBuf>,
    /// Threads (default: the machine's cores).
    pub jobs: usize,
    pub quiet: bool,
}

/// The result: the values, the objective's course, and the Table I rows before and after on
/// every plant for the check seeds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TuneReport {
    pub manifest: String,
    pub out: String,
    pub state: String,
    pub plot: Vec<String>,
    pub params: Vec<Param>,
    pub tuned: Vec<f64>,
    pub evaluations: usize,
    pub cost_before: f64,
    pub cost_after: f64,
    /// Best cost after each evaluation.
    pub best_by_evaluation: Vec<f64>,
    pub seeds: Vec<u64>,
    pub check_seeds: Vec<u64>,
    pub before: Vec<RunResult>,
    pub after: Vec<RunResult>,
}

fn checked_params(m: &cabwipe_config::manifest::Manifest, asked: &[String]) -> Result<Vec<Param>> {
    let keys = if asked.is_empty() { plants::default_params(m) } else { asked.to_vec() };
    if keys.is_empty() {
        bail!("nothing to tune: give --params");
    }
    keys.iter()
        .map(|k| {
            let Some(v) = plants::value_of(m, k) else {
                bail!("--params: `{k}` is not tunable (tunable: {})", plants::TUNABLE.join(", "))
            };
            let scale = if v == 0.0 { plants::zero_scale(k) } else { Some(0.0) };
            let Some(scale) = scale.filter(|_| v.is_finite()) else {
                bail!("`{k}` is {v} in the manifest: tune searches around a non-zero start (on a log scale); give one with --set {k}=…");
            };
            Ok(Param { key: k.clone(), start: v, scale })
        })
        .collect()
}

/// Where a figure goes: `<tuned>.<name>.png` and `.svg` (the plots replace the extension).
fn plot_base(out: &Path, name: &str) -> PathBuf {
    beside(out, &format!("{name}.png"))
}

/// The tuning's parameters, its runner and its identity (the state file's first line).
fn setup(o: &TuneOptions) -> Result<(Vec<Param>, Evaluator, Identity)> {
    let (m, _dir) = cabwipe_config::derived::load_with_sets(&o.manifest, &o.sets)?;
    if o.seeds.is_empty() || o.budget == 0 {
        bail!("--seeds and --budget must not be empty");
    }
    let params = checked_params(&m, &o.params)?;
    let reference = m.raw.run.reference.as_ref();
    let scale = objective::Scale {
        tracking_mm: reference.map_or(1.0, |r| r.tracking_error_mean_mm),
        force_std_n: reference.map_or(1.0, |r| r.force_z_std_n),
        fz: m.raw.admittance.fz,
    };
    let mut all = vec![Plant { name: "manifest".into(), sets: Vec::new() }];
    all.extend(plants::perturbed(&m, &o.robust)?);
    let id = Identity {
        manifest: o.manifest.display().to_string(),
        sets: o.sets.clone(),
        params: params.clone(),
        seeds: o.seeds.clone(),
        plants: all.iter().map(|p| p.name.clone()).collect(),
    };
    let eval = Evaluator {
        manifest: o.manifest.clone(),
        base_sets: o.sets.clone(),
        plants: all,
        scale,
        jobs: if o.jobs == 0 { std::thread::available_parallelism().map_or(2, |n| n.get()) } else { o.jobs },
    };
    Ok((params, eval, id))
}

/// The check seeds' Table I figures on every plant before and after (one strip per plant and
/// side, a bar at the median): μ_ε and s_fz, PNG and SVG beside the tuned manifest.
fn plot_rows(out: &Path, before: &[RunResult], after: &[RunResult]) -> Result<Vec<PathBuf>> {
    let mut plants: Vec<&str> = Vec::new();
    for r in before {
        if !plants.contains(&r.plant.as_str()) {
            plants.push(&r.plant);
        }
    }
    let mut files = Vec::new();
    for (suffix, what, figure) in [
        (
            "tracking",
            "mean tracking error μ_ε (mm)",
            (|r: &RunResult| r.tracking_error_mean_mm) as fn(&RunResult) -> f64,
        ),
        ("force_spread", "force spread s_fz (N)", |r: &RunResult| r.force_z_std_n),
    ] {
        let mut names = Vec::new();
        let mut values = Vec::new();
        for p in &plants {
            for (side, rows) in [("before", before), ("after", after)] {
                names.push(format!("{p} {side}"));
                values.push(rows.iter().filter(|r| r.plant == *p).map(figure).collect::<Vec<f64>>());
            }
        }
        let groups: Vec<cabwipe_plots::Strip> =
            names.iter().zip(&values).map(|(name, values)| cabwipe_plots::Strip { name, values }).collect();
        // The strip plot's bar is the median (its legend says so).
        let marks: Vec<f64> = values.iter().map(|v| cabwipe_metrics::median(v)).collect();
        files.extend(
            cabwipe_plots::strips(
                &plot_base(out, suffix),
                &format!("cabwipe tune: {what}, check seeds"),
                what,
                &groups,
                &marks,
            )
            .map_err(|e| anyhow::anyhow!("the before/after plot: {e}"))?,
        );
    }
    Ok(files)
}

/// The objective per candidate and the best so far (PNG and SVG beside the tuned manifest).
fn plot_objective(out: &Path, history: &[search::Evaluated], best: &[f64], cost_before: f64) -> Result<Vec<PathBuf>> {
    let series: Vec<(f64, f64)> = best.iter().enumerate().map(|(i, c)| ((i + 1) as f64, *c)).collect();
    // Refused or failed candidates (10⁶) clipped, so the course stays readable.
    let each: Vec<(f64, f64)> =
        history.iter().enumerate().map(|(i, e)| ((i + 1) as f64, e.cost.min(10.0 * cost_before))).collect();
    cabwipe_plots::lines(
        &plot_base(out, "objective"),
        "cabwipe tune: objective per candidate",
        "candidate",
        "objective",
        &[
            cabwipe_plots::Series { name: "each candidate", points: &each, color: cabwipe_plots::GREY_LINE },
            cabwipe_plots::Series { name: "best so far", points: &series, color: cabwipe_plots::BLUE_LINE },
        ],
        false,
    )
    .map_err(|e| anyhow::anyhow!("the objective's plot: {e}"))
}

pub fn tune(o: &TuneOptions) -> Result<TuneReport> {
    let (params, eval, id) = setup(o)?;
    let out = cabwipe_config::derived::copy_path(&o.manifest, o.out.as_deref(), "tuned.toml", "tuned")?;
    let state = o.state.clone().unwrap_or_else(|| beside(&o.manifest, "tune-state.jsonl"));
    let bar = if o.quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new_spinner() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("tune {spinner} {pos} candidates  best {msg}  {elapsed}")
            .expect("template"),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let problem = Problem::new(
        &eval,
        &id,
        &state,
        Box::new(|n, best| {
            bar.set_position(n as u64);
            bar.set_message(format!("{best:.4}"));
        }),
    )?;
    let best = search::search(&problem, o.budget)?;
    bar.finish_and_clear();
    let history = problem.history.lock().expect("not poisoned").clone();
    let best_by_evaluation: Vec<f64> = history
        .iter()
        .scan(f64::INFINITY, |b, e| {
            *b = b.min(e.cost);
            Some(*b)
        })
        .collect();
    let x0: Vec<f64> = params.iter().map(Param::x0).collect();
    let (cost_before, cost_after) = (problem.evaluate(&x0)?.cost, problem.evaluate(&best)?.cost);
    // As written into the manifest (six digits), so the check runs what the manifest runs.
    let tuned: Vec<f64> = params.iter().zip(&best).map(|(p, x)| short(p.value(*x))).collect();
    // The check: seeds not tuned on, every plant, before and after.
    let which: Vec<(usize, u64)> =
        (0..eval.plants.len()).flat_map(|p| o.check_seeds.iter().map(move |s| (p, *s))).collect();
    let start: Vec<f64> = params.iter().map(|p| p.start).collect();
    let before = eval.runs(&problem.sets(&start), &which)?;
    let after = eval.runs(&problem.sets(&tuned), &which)?;
    let text = std::fs::read_to_string(&o.manifest).with_context(|| format!("cannot read {}", o.manifest.display()))?;
    let note = format!(
        "cabwipe tune: {} tuned for seeds {:?} on plants {} ({} candidates; objective {cost_before:.4} → {cost_after:.4})",
        params.iter().map(|p| p.key.as_str()).collect::<Vec<_>>().join(", "),
        o.seeds,
        id.plants.join(", "),
        history.len()
    );
    let mut sets = o.sets.clone();
    // Into the running law's table where the manifest keeps one (`[law.damped.admittance]`).
    let mut table: toml::Table = text.parse().context("the manifest is not TOML")?;
    cabwipe_config::sets::apply_sets(&mut table, &o.sets)?;
    let law = cabwipe_config::laws::running_law(&table).map_err(anyhow::Error::msg)?;
    sets.extend(
        params
            .iter()
            .zip(&tuned)
            .map(|(p, v)| format!("{}={v:?}", cabwipe_config::laws::key_for(&table, &law, &p.key))),
    );
    std::fs::write(&out, write_tuned(&text, &sets, &note)?)
        .with_context(|| format!("cannot write {}", out.display()))?;
    let mut plot = plot_objective(&out, &history, &best_by_evaluation, cost_before)?;
    plot.extend(plot_rows(&out, &before, &after)?);
    Ok(TuneReport {
        manifest: o.manifest.display().to_string(),
        out: out.display().to_string(),
        state: state.display().to_string(),
        plot: plot.iter().map(|p| p.display().to_string()).collect(),
        params,
        tuned,
        evaluations: history.len(),
        cost_before,
        cost_after,
        best_by_evaluation,
        seeds: o.seeds.clone(),
        check_seeds: o.check_seeds.clone(),
        before,
        after,
    })
}

/// The manifest's text with `sets` (`a.b.c=<TOML value>`: the tuning's own `--set`s, then the
/// tuned values) applied — toml_edit: comments and layout kept — and `note` as a comment at the
/// top.
pub fn write_tuned(text: &str, sets: &[String], note: &str) -> Result<String> {
    let mut doc: toml_edit::DocumentMut = text.parse().context("the manifest is not TOML")?;
    for kv in sets {
        let (key, v) = kv.split_once('=').with_context(|| format!("`{kv}`: not key=value"))?;
        let value: toml_edit::DocumentMut =
            format!("v = {v}").parse().with_context(|| format!("`{kv}`: the value is not TOML"))?;
        let path: Vec<&str> = key.trim().split('.').collect();
        let (name, tables) = path.split_last().context("an empty key")?;
        let mut t: &mut dyn toml_edit::TableLike = doc.as_table_mut();
        for part in tables {
            if t.get(part).is_none() {
                t.insert(part, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            t = t
                .get_mut(part)
                .and_then(|i| i.as_table_like_mut())
                .with_context(|| format!("`{key}`: {part} is not a table"))?;
        }
        t.insert(name, value["v"].clone());
    }
    Ok(format!("# {note}\n") + &doc.to_string())
}

/// A tuned value as a user would write it (six significant digits).
fn short(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// A list of seeds as a flag gives it: `1-5` or `1,3,4` (`flag` names it in the error).
pub fn seeds(flag: &str, s: &str) -> Result<Vec<u64>> {
    let bad = || anyhow::anyhow!("{flag} {s}: give seeds as `1-5` or `1,3,4`");
    if let Some((a, b)) = s.split_once('-') {
        let (a, b): (u64, u64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
        if a > b || b - a > 100 {
            return Err(bad());
        }
        return Ok((a..=b).collect());
    }
    s.split(',').map(|x| x.trim().parse().map_err(|_| bad())).collect()
}

/// What `cabwipe tune` prints (`--json` gives the same as JSON).
impl std::fmt::Display for TuneReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = self;
        writeln!(
            f,
            "{}: {} candidates, objective {:.4} → {:.4}",
            r.manifest, r.evaluations, r.cost_before, r.cost_after
        )?;
        for (p, v) in r.params.iter().zip(&r.tuned) {
            writeln!(f, "  {:28} {:>12.6} → {:>12.6}", p.key, p.start, v)?;
        }
        writeln!(f, "  checked on seeds {:?} (tuned on {:?}):", r.check_seeds, r.seeds)?;
        writeln!(
            f,
            "  {:14} {:>5}  {:>16} {:>16} {:>16} {:>14} {:>10}",
            "plant", "seed", "μ_ε mm", "μ_fz N", "s_fz N", "alignment °", "coverage %"
        )?;
        for (b, a) in r.before.iter().zip(&r.after) {
            let pair = |x: f64, y: f64, d: usize| format!("{x:.d$} → {y:.d$}");
            writeln!(
                f,
                "  {:14} {:>5}  {:>16} {:>16} {:>16} {:>14} {:>10}{}",
                b.plant,
                b.seed,
                pair(b.tracking_error_mean_mm, a.tracking_error_mean_mm, 2),
                pair(b.force_z_mean_n, a.force_z_mean_n, 2),
                pair(b.force_z_std_n, a.force_z_std_n, 2),
                pair(b.alignment_mean_deg, a.alignment_mean_deg, 2),
                pair(b.coverage_pct, a.coverage_pct, 0),
                if a.broken.is_empty() { String::new() } else { format!("  after: {}", a.broken.join(", ")) }
            )?;
        }
        writeln!(f, "  wrote  {}", r.out)?;
        writeln!(f, "  plot   {}", r.plot.join(", "))?;
        writeln!(f, "  state  {} (a stopped tuning resumes from it)", r.state)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn tuned_keys_are_set_and_the_rest_kept() {
        let text = "# mine\n[admittance]\nkz = -0.03 # paper\nkxy = -7.0\n\n[path_tracker]\nkp = 100.0\n";
        let sets =
            ["admittance.kz=-0.0412346".to_string(), "path_tracker.kp=250.0".into(), "sim.pad.stiffness=2e3".into()];
        let out = super::write_tuned(text, &sets, "n").unwrap();
        let v: toml::Table = out.parse().unwrap();
        assert_eq!(v["admittance"]["kz"].as_float(), Some(-0.0412346));
        assert_eq!(v["sim"]["pad"]["stiffness"].as_float(), Some(2000.0));
        assert_eq!(super::short(-0.041234567), -0.0412346);
        assert_eq!(v["admittance"]["kxy"].as_float(), Some(-7.0));
        assert_eq!(v["path_tracker"]["kp"].as_float(), Some(250.0));
        assert!(out.starts_with("# n\n# mine\n"), "{out}");
    }
}
