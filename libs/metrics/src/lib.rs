//! The run's figures: the paper's Table I row over the contact phase, and truths only a
//! simulation knows.

use cabwipe_path_tracker::Plane;
use nalgebra::Point3;
use serde::Serialize;

/// Mean, standard deviation and extremes, accumulated one value at a time (Welford).
#[derive(Debug, Clone, Default)]
pub struct RunningStats {
    n: u64,
    mean: f64,
    m2: f64,
    max: f64,
    min: f64,
}

impl RunningStats {
    pub fn push(&mut self, x: f64) {
        if self.n == 0 {
            self.max = x;
            self.min = x;
        }
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
        self.max = self.max.max(x);
        self.min = self.min.min(x);
    }
    pub fn count(&self) -> u64 {
        self.n
    }
    pub fn summary(&self) -> Stats {
        Stats {
            mean: self.mean,
            std: if self.n > 1 { (self.m2 / (self.n - 1) as f64).sqrt() } else { 0.0 },
            max: self.max,
            min: self.min,
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Stats {
    pub mean: f64,
    pub std: f64,
    pub max: f64,
    pub min: f64,
}

/// The median (the mean of the middle two for an even count); NaN for none.
pub fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => (s[n / 2 - 1] + s[n / 2]) / 2.0,
    }
}

pub use cabwipe_coverage::grid::{Coverage, Grid};

/// The Table I statistics over the contact (wiping) phase, fed one control cycle at a time by
/// either runner (`cabwipe sim` in one process, `cabwipe launch` from the graph's messages), so
/// both compute the same figures the same way.
#[derive(Debug, Clone)]
pub struct Accumulator {
    pub tracking_error: RunningStats,
    pub force_z: RunningStats,
    pub alignment: RunningStats,
    pub true_normal: RunningStats,
    pub coverage: Coverage,
}

impl Accumulator {
    pub fn new(coverage: Coverage) -> Self {
        Accumulator {
            tracking_error: RunningStats::default(),
            force_z: RunningStats::default(),
            alignment: RunningStats::default(),
            true_normal: RunningStats::default(),
            coverage,
        }
    }

    /// One cycle: the tracker's status, the contact state it was computed from, and the plant's
    /// truth for the same sample. Only the wiping phase counts.
    pub fn push(
        &mut self,
        plane: &Plane,
        status: &cabwipe_interfaces::TrackingStatus,
        fz: f64,
        alignment_deg: f64,
        true_normal_force: f64,
        contact_points: &[Point3<f64>],
    ) {
        if status.phase != cabwipe_interfaces::PHASE_WIPING {
            return;
        }
        self.tracking_error.push(status.tracking_error * 1e3);
        self.force_z.push(fz);
        // Truths only a simulation knows: NaN on a real robot, and then not accumulated.
        if alignment_deg.is_finite() {
            self.alignment.push(alignment_deg);
        }
        if true_normal_force.is_finite() {
            self.true_normal.push(true_normal_force);
        }
        self.coverage.stamp(plane, contact_points);
    }
}

/// Whether a run whose tracker's last status is `s` completed its pattern: it ended in phase
/// `done`, without a fault, with θ̂ at the pattern's end (2 mm: a little more than the tracker's
/// own end tolerance, for the closest-point refinement). Shared by `sim` and `launch`.
pub fn pattern_completed(s: &cabwipe_interfaces::TrackingStatus) -> bool {
    s.phase == cabwipe_interfaces::PHASE_DONE && s.fault == 0 && s.theta_hat >= s.path_length - 2e-3
}

/// Angle (deg) between a tool axis and the inward surface normal.
pub fn alignment_deg(tool_axis: &[f64; 3], surface_normal: &[f64; 3]) -> f64 {
    let d: f64 = tool_axis.iter().zip(surface_normal.iter()).map(|(a, b)| a * b).sum();
    (-d).clamp(-1.0, 1.0).acos().to_degrees()
}

/// The run's summary (`--json` field names are part of the CLI's contract).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Metrics {
    /// The whole pattern was run, then the tool retracted.
    pub completed: bool,
    pub final_phase: String,
    /// Why the run was abandoned (`none` when it was not).
    pub fault: String,
    /// ε over the contact phase (mm).
    pub tracking_error_mm: Stats,
    /// Measured f_z in S over the contact phase (N).
    pub force_z_n: Stats,
    /// Angle between the tool axis and the true surface normal (deg) — sim truth.
    pub alignment_error_deg: Stats,
    /// True total normal contact force (N) — sim truth.
    pub true_normal_force_n: Stats,
    /// Planned area swept by the pad's true footprint (%).
    pub coverage_pct: f64,
    pub duration_s: f64,
    pub contact_duration_s: f64,
    pub steps: u64,
    pub joint_limit_hits: u64,
    pub max_joint_velocity_ratio: f64,
    pub rejected_inputs: u64,
    pub limited_commands: u64,
    /// Times the force limit paused the pattern.
    pub force_limit_pauses: u64,
}

/// The Table I metrics of a process graph from its messages — live (`cabwipe launch`) or
/// recorded (`cabwipe report`): the tracker's status, the contact state and the plant's truth of
/// each sample are paired by the sample's sequence number, as they may arrive in any order.
pub struct GraphMetrics {
    plane: Plane,
    acc: Accumulator,
    statuses: std::collections::BTreeMap<u64, cabwipe_interfaces::TrackingStatus>,
    contacts: std::collections::BTreeMap<u64, cabwipe_interfaces::ContactState>,
    truths: std::collections::BTreeMap<u64, cabwipe_interfaces::SimTruth>,
    pub last_status: Option<cabwipe_interfaces::TrackingStatus>,
    pub last_contact: Option<cabwipe_interfaces::ContactState>,
    pub last_truth: Option<cabwipe_interfaces::SimTruth>,
    /// Times the force limit paused the pattern.
    pub pauses: u64,
    /// (sample, stamp) at which the tracker finished: the run's length (the plant runs on a
    /// little while the graph is being stopped).
    pub end_sample: Option<(u64, u64)>,
    /// Whether the plant's truth comes (a simulation); without it, status and contact are paired
    /// alone and the truth-only figures stay empty.
    with_truth: bool,
}

impl GraphMetrics {
    pub fn new(m: &cabwipe_config::manifest::Manifest, with_truth: bool) -> anyhow::Result<Self> {
        let tracker = cabwipe_path_tracker::PathTracker::new(&m.raw.path_tracker, 0).map_err(anyhow::Error::msg)?;
        let coverage = Coverage::new(tracker.pattern(), m.raw.sim.pad.sample_spacing(), m.raw.sim.pad.radius);
        Ok(GraphMetrics {
            plane: *tracker.plane(),
            acc: Accumulator::new(coverage),
            statuses: Default::default(),
            contacts: Default::default(),
            truths: Default::default(),
            last_status: None,
            last_contact: None,
            last_truth: None,
            pauses: 0,
            end_sample: None,
            with_truth,
        })
    }

    pub fn status(&mut self, s: cabwipe_interfaces::TrackingStatus) {
        use cabwipe_interfaces::{PHASE_ABORTED, PHASE_DONE, PHASE_PAUSED};
        if s.phase == PHASE_PAUSED && self.last_status.is_some_and(|l| l.phase != PHASE_PAUSED) {
            self.pauses += 1;
        }
        if s.phase == PHASE_DONE || s.phase == PHASE_ABORTED {
            self.end_sample.get_or_insert((s.header.source_seq, s.header.source_stamp_ns));
        }
        self.last_status = Some(s);
        self.statuses.insert(s.header.source_seq, s);
    }

    pub fn contact(&mut self, c: cabwipe_interfaces::ContactState) {
        self.last_contact = Some(c);
        self.contacts.insert(c.header.source_seq, c);
    }

    pub fn truth(&mut self, t: cabwipe_interfaces::SimTruth) {
        self.last_truth = Some(t);
        self.truths.insert(t.header.source_seq, t);
    }

    /// Accumulates every sample whose three messages are in; forgets unpaired ones 200 samples
    /// behind the newest truth.
    pub fn pair(&mut self) {
        let ready: Vec<u64> = self
            .statuses
            .keys()
            .copied()
            .filter(|k| self.contacts.contains_key(k) && (self.truths.contains_key(k) || !self.with_truth))
            .collect();
        for k in ready {
            let (Some(s), Some(c)) = (self.statuses.remove(&k), self.contacts.remove(&k)) else { continue };
            match self.truths.remove(&k) {
                Some(t) => {
                    let pts: Vec<Point3<f64>> = t.contact_points[..t.contact_count as usize]
                        .iter()
                        .map(|p| Point3::new(p[0], p[1], p[2]))
                        .collect();
                    let align = alignment_deg(&t.tool_axis, &t.surface_normal);
                    self.acc.push(&self.plane, &s, c.wrench_s[2], align, t.normal_force, &pts);
                }
                None => self.acc.push(&self.plane, &s, c.wrench_s[2], f64::NAN, f64::NAN, &[]),
            }
        }
        let newest = if self.with_truth {
            self.last_truth.map_or(0, |t| t.header.source_seq)
        } else {
            self.last_contact.map_or(0, |c| c.header.source_seq)
        };
        self.statuses.retain(|k, _| k + 200 > newest);
        self.contacts.retain(|k, _| k + 200 > newest);
        self.truths.retain(|k, _| k + 200 > newest);
    }

    /// The summary; `failed`: a component failed for good (the run cannot count as completed).
    pub fn metrics(&self, period_s: f64, rejected_inputs: u64, failed: bool) -> Metrics {
        use cabwipe_interfaces::{fault_name, phase_name};
        let truth = self.last_truth.unwrap_or_default();
        let acc = &self.acc;
        Metrics {
            completed: self.last_status.as_ref().is_some_and(pattern_completed) && !failed,
            final_phase: self.last_status.map_or("none", |s| phase_name(s.phase)).to_string(),
            fault: fault_name(self.last_status.map_or(0, |s| s.fault)).to_string(),
            tracking_error_mm: acc.tracking_error.summary(),
            force_z_n: acc.force_z.summary(),
            alignment_error_deg: acc.alignment.summary(),
            true_normal_force_n: acc.true_normal.summary(),
            coverage_pct: acc.coverage.percent(),
            duration_s: self.end_sample.map_or(truth.header.source_stamp_ns, |e| e.1) as f64 * 1e-9,
            contact_duration_s: acc.force_z.count() as f64 * period_s,
            steps: self.end_sample.map_or(truth.header.source_seq, |e| e.0) + 1,
            joint_limit_hits: truth.limit_hits,
            max_joint_velocity_ratio: truth.max_velocity_ratio,
            rejected_inputs,
            limited_commands: 0,
            force_limit_pauses: self.pauses,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_match_two_pass() {
        let xs = [1.0, 4.0, -2.0, 7.5, 3.25];
        let mut s = RunningStats::default();
        xs.iter().for_each(|x| s.push(*x));
        let mean = xs.iter().sum::<f64>() / 5.0;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 4.0;
        let r = s.summary();
        assert!((r.mean - mean).abs() < 1e-12 && (r.std - var.sqrt()).abs() < 1e-12);
        assert_eq!((r.max, r.min), (7.5, -2.0));
    }
}
