//! The objective `cabwipe tune` minimizes, from the summaries of full simulated runs.
//!
//! One run's cost is `μ_ε / μ_ε,paper + s_fz / s_fz,paper + ᾱ / 2°` — its tracking error and
//! force spread relative to the paper's Table I row (`[run] reference`), and its mean alignment
//! error relative to 2° — plus penalties for the hard constraints, each large enough that a run
//! that breaks one never beats one that does not: not completed (+100), a force-limit pause
//! (+10 each, up to 5), a joint-limit hit (+10), |μ_fz − F| above 0.1 N (+10, and +10 per 0.1 N
//! beyond); a candidate the manifest's checks refuse costs 10⁶.
//! A candidate's cost is the mean over the tuned seeds on the manifest's plant plus the mean over
//! the perturbed plants (first seed), so gains tuned to one plant pay on the others.

use cabwipe_metrics::Metrics;

/// What a run is scored against.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Scale {
    /// The paper's mean tracking error (mm) and force spread (N) for this experiment.
    pub tracking_mm: f64,
    pub force_std_n: f64,
    /// The force set-point (N).
    pub fz: f64,
}

/// The cost of a run the manifest's checks refused, or whose figures are not finite.
pub const REFUSED: f64 = 1e6;

/// Alignment error the cost is relative to (°).
pub const ALIGNMENT_DEG: f64 = 2.0;
/// Tolerance on the mean force (N).
pub const FORCE_MEAN_TOL: f64 = 0.1;

/// One run's cost and the constraints it broke (by name).
pub fn run_cost(s: &Metrics, k: &Scale) -> (f64, Vec<&'static str>) {
    let mut broken = Vec::new();
    let mut cost = s.tracking_error_mm.mean / k.tracking_mm
        + s.force_z_n.std / k.force_std_n
        + s.alignment_error_deg.mean / ALIGNMENT_DEG;
    if !s.completed {
        cost += 100.0;
        broken.push("not completed");
    }
    if s.force_limit_pauses > 0 {
        cost += 10.0 * s.force_limit_pauses.min(5) as f64;
        broken.push("force-limit pause");
    }
    if s.joint_limit_hits > 0 {
        cost += 10.0;
        broken.push("joint-limit hit");
    }
    let off = (s.force_z_n.mean - k.fz).abs();
    if off > FORCE_MEAN_TOL {
        cost += 10.0 * (off - FORCE_MEAN_TOL) / FORCE_MEAN_TOL + 10.0;
        broken.push("mean force off");
    }
    if !cost.is_finite() {
        return (REFUSED, vec!["not finite"]);
    }
    (cost, broken)
}

/// A candidate's cost from its nominal runs and its perturbed-plant runs.
pub fn candidate_cost(nominal: &[f64], perturbed: &[f64]) -> f64 {
    let mean = |v: &[f64]| if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 };
    mean(nominal) + mean(perturbed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(mean: f64, std: f64) -> cabwipe_metrics::Stats {
        cabwipe_metrics::Stats { mean, std, max: mean + 3.0 * std, min: mean - 3.0 * std }
    }

    fn good() -> Metrics {
        Metrics {
            completed: true,
            final_phase: "done".into(),
            fault: "none".into(),
            tracking_error_mm: st(1.22, 0.5),
            force_z_n: st(-10.02, 0.675),
            alignment_error_deg: st(1.0, 0.5),
            true_normal_force_n: st(10.0, 0.5),
            coverage_pct: 100.0,
            duration_s: 60.0,
            contact_duration_s: 50.0,
            steps: 6000,
            joint_limit_hits: 0,
            max_joint_velocity_ratio: 0.5,
            rejected_inputs: 0,
            limited_commands: 0,
            force_limit_pauses: 0,
        }
    }

    const K: Scale = Scale { tracking_mm: 2.44, force_std_n: 1.35, fz: -10.0 };

    #[test]
    fn the_cost_is_the_three_ratios_when_no_constraint_is_broken() {
        let (c, broken) = run_cost(&good(), &K);
        assert!(broken.is_empty());
        assert!((c - (0.5 + 0.5 + 0.5)).abs() < 1e-12, "{c}");
    }

    #[test]
    fn a_broken_constraint_costs_more_than_any_unbroken_run() {
        let mut v = good();
        v.force_z_n.mean = -10.15;
        let (c, broken) = run_cost(&v, &K);
        assert_eq!(broken, ["mean force off"]);
        assert!((c - (1.5 + 5.0 + 10.0)).abs() < 1e-9, "{c}");
        let mut v = good();
        v.completed = false;
        v.joint_limit_hits = 3;
        let (c, broken) = run_cost(&v, &K);
        assert_eq!(broken, ["not completed", "joint-limit hit"]);
        assert!(c > 110.0);
        assert_eq!(candidate_cost(&[1.0, 3.0], &[4.0]), 6.0);
    }
}
