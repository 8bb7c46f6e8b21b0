//! The search: Nelder–Mead (argmin) over the logarithms of the parameters' magnitudes (gains span
//! decades; each keeps its sign, as the sign conventions require), each cost a candidate's runs.
//! Every evaluated candidate is appended to a state file; a search restarted on it takes those
//! costs from the file instead of running them again, and — the search and the runs being
//! deterministic — ends where the first would have.

use crate::eval::{Evaluator, RunResult};
use crate::objective::candidate_cost;
use anyhow::{bail, Context, Result};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;

/// A tuned parameter: its key and the value it starts from. A non-zero start is searched on
/// the logarithm of its magnitude (gains span decades; the sign is kept, as the sign conventions
/// require); a zero start (a term that is off) linearly in units of `scale`, so the search can
/// turn it on — and below zero it stays off (the other sign is refused by the checks: a cliff
/// of refused candidates there would make the simplex shrink instead of search).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Param {
    pub key: String,
    pub start: f64,
    /// For a zero start: the value one unit of the search coordinate is.
    pub scale: f64,
}

impl Param {
    /// The value at search coordinate `x`.
    pub fn value(&self, x: f64) -> f64 {
        if self.start == 0.0 {
            self.scale * x.max(0.0) + 0.0 // (+ 0.0: never -0.0)
        } else {
            self.start.signum() * x.exp()
        }
    }
    pub fn x0(&self) -> f64 {
        if self.start == 0.0 {
            0.0
        } else {
            self.start.abs().ln()
        }
    }
    /// The first step of the initial simplex: ×1.5 of a non-zero start, one `scale` from zero.
    pub fn step(&self) -> f64 {
        if self.start == 0.0 {
            1.0
        } else {
            1.5f64.ln()
        }
    }
}

/// One evaluated candidate, as the state file keeps it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Evaluated {
    pub x: Vec<f64>,
    pub values: Vec<f64>,
    pub cost: f64,
    pub runs: Vec<RunResult>,
}

/// What identifies a tuning (the state file's first line): a file from another is refused.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Identity {
    pub manifest: String,
    pub sets: Vec<String>,
    pub params: Vec<Param>,
    pub seeds: Vec<u64>,
    pub plants: Vec<String>,
}

pub struct Problem<'a> {
    pub eval: &'a Evaluator,
    pub params: Vec<Param>,
    pub seeds: Vec<u64>,
    /// Costs known from the state file, by the bits of x.
    known: Mutex<BTreeMap<Vec<u64>, Evaluated>>,
    /// Every evaluation in order (resumed ones included).
    pub history: Mutex<Vec<Evaluated>>,
    state: Mutex<std::fs::File>,
    progress: Box<dyn Fn(usize, f64) + Sync + 'a>,
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

impl<'a> Problem<'a> {
    /// Opens (or resumes) the state file `path` of the tuning `id`.
    pub fn new(
        eval: &'a Evaluator,
        id: &Identity,
        path: &PathBuf,
        progress: Box<dyn Fn(usize, f64) + Sync + 'a>,
    ) -> Result<Problem<'a>> {
        let mut known = BTreeMap::new();
        if let Ok(text) = std::fs::read_to_string(path) {
            let mut lines = text.lines();
            let first: Identity = lines
                .next()
                .and_then(|l| serde_json::from_str(l).ok())
                .with_context(|| format!("{}: not a cabwipe tune state file", path.display()))?;
            if first != *id {
                bail!(
                    "{}: the state of another tuning (manifest, sets, params, seeds or plants differ): remove it or give another --state",
                    path.display()
                );
            }
            for (i, l) in lines.enumerate() {
                // A line cut by an interrupted write is the last one: the rest is redone.
                let Ok(e) = serde_json::from_str::<Evaluated>(l) else {
                    eprintln!("{}: line {} unreadable, evaluated again", path.display(), i + 2);
                    break;
                };
                known.insert(bits(&e.x), e);
            }
        }
        let fresh = known.is_empty();
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        if fresh {
            f.set_len(0)?;
            writeln!(f, "{}", serde_json::to_string(id)?)?;
        }
        Ok(Problem {
            eval,
            params: id.params.clone(),
            seeds: id.seeds.clone(),
            known: Mutex::new(known),
            history: Mutex::new(Vec::new()),
            state: Mutex::new(f),
            progress,
        })
    }

    pub fn sets(&self, values: &[f64]) -> Vec<String> {
        self.params.iter().zip(values).map(|(p, v)| format!("{}={v:?}", p.key)).collect()
    }

    /// The candidate's cost: all tuned seeds on the manifest's plant, the first on each
    /// perturbed one.
    pub fn evaluate(&self, x: &[f64]) -> Result<Evaluated> {
        if let Some(e) = self.known.lock().expect("not poisoned").get(&bits(x)) {
            return Ok(e.clone());
        }
        let values: Vec<f64> = self.params.iter().zip(x).map(|(p, x)| p.value(*x)).collect();
        let mut which: Vec<(usize, u64)> = self.seeds.iter().map(|s| (0, *s)).collect();
        which.extend((1..self.eval.plants.len()).map(|p| (p, self.seeds[0])));
        let runs = self.eval.runs(&self.sets(&values), &which)?;
        let (nominal, perturbed): (Vec<&RunResult>, Vec<&RunResult>) = runs.iter().partition(|r| r.plant == "manifest");
        let cost = candidate_cost(
            &nominal.iter().map(|r| r.cost).collect::<Vec<_>>(),
            &perturbed.iter().map(|r| r.cost).collect::<Vec<_>>(),
        );
        let e = Evaluated { x: x.to_vec(), values, cost, runs };
        writeln!(self.state.lock().expect("not poisoned"), "{}", serde_json::to_string(&e)?)?;
        // A point the simplex comes back to costs nothing the second time.
        self.known.lock().expect("not poisoned").insert(bits(x), e.clone());
        Ok(e)
    }
}

/// The problem as argmin's solver sees it (it owns what it solves).
struct Search<'p, 'a>(&'p Problem<'a>);

impl CostFunction for Search<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let e = self.0.evaluate(x)?;
        let cost = e.cost;
        let mut h = self.0.history.lock().expect("not poisoned");
        h.push(e);
        let best = h.iter().map(|e| e.cost).fold(f64::INFINITY, f64::min);
        (self.0.progress)(h.len(), best);
        Ok(cost)
    }
}

/// Runs the search for `iterations` Nelder–Mead iterations in all, in legs of at most half of
/// them; the best candidate found. Each leg after the first starts from a full-size simplex about
/// the best point so far (Nelder–Mead is local, and a simplex that has shrunk stalls on a ridge
/// it could leave with steps of the first size); a leg also ends when its simplex's costs agree
/// within 1e-3. The search ends when a leg finds nothing better than the point it started from.
pub fn search(problem: &Problem, iterations: u64) -> Result<Vec<f64>> {
    let mut best: Vec<f64> = problem.params.iter().map(Param::x0).collect();
    let mut best_cost = problem.evaluate(&best)?.cost;
    let mut left = iterations;
    let leg = iterations.div_ceil(2).max(1);
    while left > 0 {
        let mut simplex = vec![best.clone()];
        for i in 0..best.len() {
            let mut x = best.clone();
            x[i] += problem.params[i].step();
            simplex.push(x);
        }
        let solver = NelderMead::new(simplex).with_sd_tolerance(1e-3)?;
        let res = Executor::new(Search(problem), solver).configure(|s| s.max_iters(left.min(leg))).run()?;
        let state = res.state();
        left = left.saturating_sub(state.get_iter().max(1));
        let Some(x) = state.get_best_param() else { break };
        let cost = state.get_best_cost();
        if cost.is_nan() || cost >= best_cost - 1e-3 {
            break;
        }
        (best, best_cost) = (x.clone(), cost);
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::Param;

    #[test]
    fn a_start_is_where_the_search_begins_and_its_sign_is_kept() {
        for start in [-5.44, -0.00677, 0.27, 1149.0] {
            let p = Param { key: "k".into(), start, scale: 1.0 };
            assert!((p.value(p.x0()) - start).abs() <= 1e-12 * start.abs(), "{start}");
            // One step is ×1.5 of the magnitude, same sign.
            let v = p.value(p.x0() + p.step());
            assert!((v / start - 1.5).abs() < 1e-12, "{start}: {v}");
            // Far down the logarithm the value shrinks toward zero but never crosses it.
            assert_eq!(p.value(p.x0() - 40.0).signum(), start.signum());
        }
    }

    #[test]
    fn a_zero_start_is_searched_linearly_so_the_term_can_be_turned_on() {
        let p = Param { key: "admittance.curvature_ff".into(), start: 0.0, scale: 0.2 };
        assert_eq!(p.value(p.x0()), 0.0);
        assert!((p.value(p.x0() + p.step()) - 0.2).abs() < 1e-15);
        assert_eq!(p.value(-1.5), 0.0, "the other side of zero is off, not the other sign");
    }
}
