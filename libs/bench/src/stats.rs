//! What repeated runs say: the median over repeats, the spread, and a paired bootstrap 95 %
//! interval of a ratio between variants.
//!
//! The variants of one repeat run back to back (in rotated order), under the same load of the
//! machine, so their figures are paired by repeat: a resample draws `n` repeat indices with
//! replacement and takes those repeats of every variant in the ratio. With `n` repeats there are
//! only `n^n` equally likely resamples; up to [`EXACT_UP_TO`] repeats all of them are taken (the
//! interval is then the exact bootstrap one, no random numbers), above that [`DRAWS`] seeded
//! draws. The interval is the percentile interval: the 2.5 % and 97.5 % points of the
//! resampled ratio's distribution. A ratio is *resolved* when its interval excludes 1 — and
//! never with fewer than [`MIN_RESOLVED`] repeats, whose intervals are too coarse to mean it.

use serde::Serialize;

/// Repeats up to which every resample is enumerated (6^6 = 46 656).
pub const EXACT_UP_TO: usize = 6;
/// Resamples drawn above that.
pub const DRAWS: usize = 20_000;
/// Fewer repeats than this never resolve a ratio.
pub const MIN_RESOLVED: usize = 3;

/// The median (the mean of the middle two for an even count); NaN for none.
pub use cabwipe_metrics::median;

/// The smallest and the largest value.
pub fn spread(v: &[f64]) -> [f64; 2] {
    v.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], x| [lo.min(*x), hi.max(*x)])
}

/// A ratio with its interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ratio {
    pub median: f64,
    pub ci95: [f64; 2],
    pub resolved: bool,
}

/// splitmix64: a seeded stream for the draws (the result must not change from run to run).
struct Draws(u64);

impl Draws {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

/// The resampled values of `stat` over repeat-index resamples of `n` repeats: every one of the
/// `n^n` when `exact`, else [`DRAWS`] seeded draws. Resamples where `stat` is undefined are
/// left out.
fn resamples(n: usize, exact: bool, stat: &dyn Fn(&[usize]) -> Option<f64>) -> Vec<f64> {
    let mut out = Vec::new();
    let mut idx = vec![0usize; n];
    if exact {
        loop {
            out.extend(stat(&idx).filter(|v| v.is_finite()));
            // The next n-tuple, as an odometer.
            let mut k = 0;
            while k < n {
                idx[k] += 1;
                if idx[k] < n {
                    break;
                }
                idx[k] = 0;
                k += 1;
            }
            if k == n {
                break;
            }
        }
    } else {
        let mut d = Draws(0x0005_eed0_fcab_71be);
        for _ in 0..DRAWS {
            for i in idx.iter_mut() {
                *i = d.below(n);
            }
            out.extend(stat(&idx).filter(|v| v.is_finite()));
        }
    }
    out
}

/// The value at cumulative share `p` of the sorted `v`: the smallest with at least `p` of the
/// values at or below it.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// `stat` on all `n` repeats, with its paired bootstrap interval; `exact` chooses the method
/// (see the module), `None` = by `n`.
pub fn bootstrap(n: usize, exact: Option<bool>, stat: &dyn Fn(&[usize]) -> Option<f64>) -> Option<Ratio> {
    let all: Vec<usize> = (0..n).collect();
    let median = stat(&all).filter(|v| v.is_finite())?;
    let mut r = resamples(n, exact.unwrap_or(n <= EXACT_UP_TO), stat);
    if r.is_empty() {
        return None;
    }
    r.sort_by(f64::total_cmp);
    let ci95 = [percentile(&r, 0.025), percentile(&r, 0.975)];
    let resolved = n >= MIN_RESOLVED && (ci95[1] < 1.0 || ci95[0] > 1.0);
    Some(Ratio { median, ci95, resolved })
}

/// The values of the repeats `idx` names (one resample of `v`).
pub fn pick(v: &[f64], idx: &[usize]) -> Vec<f64> {
    idx.iter().map(|&i| v[i]).collect()
}

/// median(a) / median(b) over the same repeats, paired: `a[i]` and `b[i]` ran in repeat `i`.
pub fn ratio_of_medians(a: &[f64], b: &[f64]) -> Option<Ratio> {
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let stat = |idx: &[usize]| {
        let d = median(&pick(b, idx));
        (d > 0.0).then(|| median(&pick(a, idx)) / d)
    };
    bootstrap(a.len(), None, &stat)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_and_spreads_of_known_lists() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
        assert_eq!(spread(&[2.0, -1.0, 5.0]), [-1.0, 5.0]);
    }

    /// Two repeats: the four resamples are (0,0), (0,1), (1,0), (1,1); the median of two is their
    /// mean, so the ratio is a0/b0, (a0+a1)/(b0+b1) twice, a1/b1 — the 2.5 % and 97.5 % points
    /// of that distribution are its smallest and largest values. Two repeats never resolve.
    #[test]
    fn two_repeats_enumerated_by_hand() {
        let (a, b) = ([2.0, 6.0], [1.0, 2.0]);
        let r = ratio_of_medians(&a, &b).unwrap();
        assert_eq!(r.median, 8.0 / 3.0);
        let by_hand = [2.0, 8.0 / 3.0, 8.0 / 3.0, 3.0];
        assert_eq!(r.ci95, [by_hand[0], by_hand[3]]);
        assert!(!r.resolved);
    }

    /// Identical repeats: every resample gives the one ratio, which is resolved unless it is 1.
    #[test]
    fn constant_repeats_give_a_point_interval() {
        let r = ratio_of_medians(&[3.0; 5], &[2.0; 5]).unwrap();
        assert_eq!((r.median, r.ci95, r.resolved), (1.5, [1.5, 1.5], true));
        let r = ratio_of_medians(&[2.0; 5], &[2.0; 5]).unwrap();
        assert!(!r.resolved);
    }

    /// The seeded draws and the full enumeration are two methods for one interval: on six
    /// repeats (46 656 resamples) their percentile points agree to within the gap between
    /// neighbouring resampled values.
    #[test]
    fn drawn_resamples_agree_with_the_enumeration() {
        let a = [110.0, 131.0, 95.0, 150.0, 122.0, 101.0];
        let b = [60.0, 71.0, 66.0, 58.0, 90.0, 64.0];
        let stat = |idx: &[usize]| Some(median(&pick(&a, idx)) / median(&pick(&b, idx)));
        let exact = bootstrap(6, Some(true), &stat).unwrap();
        let drawn = bootstrap(6, Some(false), &stat).unwrap();
        let mut all = resamples(6, true, &stat);
        assert_eq!(all.len(), 46_656);
        all.sort_by(f64::total_cmp);
        all.dedup();
        for k in 0..2 {
            let at = all.iter().position(|v| *v == exact.ci95[k]).unwrap();
            let near = &all[at.saturating_sub(3)..(at + 4).min(all.len())];
            assert!(near.contains(&drawn.ci95[k]), "{k}: {exact:?} against {drawn:?}");
        }
        assert_eq!(exact.median, drawn.median);
    }

    /// Over many simulated benchmarks with a known true ratio (lognormal run-to-run noise, as a
    /// busy machine gives), the interval of 5 repeats holds the true ratio most of the time, and
    /// a ratio of 1 is resolved rarely — the property "resolved" is meant to have.
    #[test]
    fn intervals_hold_the_true_ratio_and_rarely_resolve_a_null() {
        let mut d = Draws(7);
        let mut normal = || {
            // Box–Muller from two uniforms.
            let u1 = (d.below(1 << 30) as f64 + 0.5) / (1u64 << 30) as f64;
            let u2 = (d.below(1 << 30) as f64 + 0.5) / (1u64 << 30) as f64;
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let (trials, mut held, mut false_resolved) = (400, 0, 0);
        for t in 0..trials {
            let truth = if t % 2 == 0 { 1.0 } else { 1.8 };
            let b: Vec<f64> = (0..5).map(|_| 100.0 * (0.2 * normal()).exp()).collect();
            let a: Vec<f64> = (0..5).map(|_| truth * 100.0 * (0.2 * normal()).exp()).collect();
            let r = ratio_of_medians(&a, &b).unwrap();
            held += (r.ci95[0] <= truth && truth <= r.ci95[1]) as usize;
            false_resolved += (truth == 1.0 && r.resolved) as usize;
        }
        // A percentile interval of 5 repeats is a little narrower than 95 % in truth (here it
        // held 96 % and resolved 6.5 % of the nulls); it must hold the ratio in nearly all
        // trials and resolve a null in few.
        assert!(held as f64 / trials as f64 > 0.85, "{held} of {trials}");
        assert!((false_resolved as f64) / (trials as f64 / 2.0) < 0.12, "{false_resolved}");
    }
}
