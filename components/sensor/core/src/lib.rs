//! sensor stage: turns F/T samples into [`RawWrench`] messages for the graph.
//!
//! One sample per control cycle, at the manifest's `[run] rate_hz`.
//!
//! Backends: `sim` (the simulated sensor: the plant's noise-free wrench at F plus a bias and
//! seeded Gaussian noise), `replay` (a recorded F/T stream played into a live graph, one
//! recorded sample per sample tick of the graph) and `netft` (a Net F/T-class box over RDT/UDP,
//! its device-rate samples averaged over each control period: [`netft`]). Every backend shares
//! [`SampleFilter`]: samples with non-finite values, out-of-range values, or a timestamp not
//! after the previous one are rejected and counted, never published; the accepted ones go through
//! the optional low-pass ([`lowpass`]).

pub mod lowpass;
pub mod netft;
pub mod ros1_wrench;
pub mod ros2_wrench;
pub mod ur;
pub use lowpass::LowPass;
pub use netft::NetFtParams;
pub use ros1_wrench::Ros1WrenchParams;
pub use ros2_wrench::Ros2WrenchParams;
pub use ur::UrSensorParams;

use cabwipe_interfaces::{Header, RawWrench};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

/// Parameters (the manifest's `[sensor]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Acquisition backend: `sim`, `replay`, `netft` (`[sensor.netft]`), `ur_rtde` (the UR
    /// e-Series wrist sensor), `ros1_wrench` (a WrenchStamped topic, `[sensor.ros1_wrench]`) or
    /// `ros2_wrench` (a WrenchStamped topic over DDS, `[sensor.ros2_wrench]`).
    #[serde(default = "default_backend")]
    pub backend: String,
    /// `replay` backend: the recording (MCAP, relative to the manifest) whose `/wrench/raw`
    /// stream is played.
    #[serde(default)]
    pub replay_file: Option<std::path::PathBuf>,
    /// Standard deviation of the force noise (N), per axis.
    #[serde(default = "default_force_noise")]
    pub noise_force_std: f64,
    /// Standard deviation of the torque noise (N·m), per axis.
    #[serde(default = "default_torque_noise")]
    pub noise_torque_std: f64,
    /// Constant sensor bias added to every sample, in F.
    #[serde(default)]
    pub bias: [f64; 6],
    /// Samples whose |force| component exceeds this (N) are rejected as out of range.
    #[serde(default = "default_force_range")]
    pub force_range: f64,
    /// Samples whose |torque| component exceeds this (N·m) are rejected as out of range.
    #[serde(default = "default_torque_range")]
    pub torque_range: f64,
    /// Cutoff (Hz) of the second-order Butterworth low-pass applied to every sample at the
    /// control rate, after decimation; 0: off. Below half the control rate.
    #[serde(default)]
    pub cutoff_hz: f64,
    /// The `netft` backend's box.
    #[serde(default)]
    pub netft: Option<NetFtParams>,
    /// The `ur_rtde` backend's controller (the e-Series wrist sensor).
    #[serde(default)]
    pub ur_rtde: Option<UrSensorParams>,
    /// The `ros1_wrench` backend's topic (a WrenchStamped stream on a ROS 1 master).
    #[serde(default)]
    pub ros1_wrench: Option<Ros1WrenchParams>,
    /// The `ros2_wrench` backend's topic (a WrenchStamped stream over DDS).
    #[serde(default)]
    pub ros2_wrench: Option<Ros2WrenchParams>,
}

fn default_backend() -> String {
    "sim".into()
}
fn default_force_noise() -> f64 {
    0.35
}
fn default_torque_noise() -> f64 {
    0.005
}
fn default_force_range() -> f64 {
    500.0
}
fn default_torque_range() -> f64 {
    50.0
}

/// The most any F/T sensor reads (the largest read tens of kN and kN·m): the bound of the
/// manifest's ranges and bias.
pub const MAX_FORCE: f64 = 1e5;
pub const MAX_TORQUE: f64 = 1e4;

/// Known backends.
pub const BACKENDS: &[&str] = &["sim", "replay", "netft", "ur_rtde", "ros1_wrench", "ros2_wrench"];

impl SensorParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !BACKENDS.contains(&self.backend.as_str()) {
            return Err(("backend", format!("unknown backend `{}` (known: {})", self.backend, BACKENDS.join(", "))));
        }
        if self.backend == "netft" && self.netft.is_none() {
            return Err(("netft", "the netft backend needs a [sensor.netft] table with address = \"host\"".into()));
        }
        if let Some(u) = &self.ur_rtde {
            u.validate()?;
        }
        if let Some(r) = &self.ros1_wrench {
            r.validate()?;
        }
        if let Some(r) = &self.ros2_wrench {
            r.validate()?;
        }
        if self.backend == "replay" && self.replay_file.is_none() {
            return Err(("replay_file", "the replay backend needs replay_file = \"run.mcap\"".into()));
        }
        if !(self.noise_force_std >= 0.0 && self.noise_force_std.is_finite()) {
            return Err(("noise_force_std", "must be zero or positive".into()));
        }
        if !(self.noise_torque_std >= 0.0 && self.noise_torque_std.is_finite()) {
            return Err(("noise_torque_std", "must be zero or positive".into()));
        }
        if !self.bias.iter().all(|v| v.is_finite()) {
            return Err(("bias", "must be finite".into()));
        }
        if !(self.force_range > 0.0 && self.torque_range > 0.0) {
            return Err(("force_range", "ranges must be positive".into()));
        }
        cabwipe_params::within("force_range", self.force_range, 1e-3, MAX_FORCE, "N")?;
        cabwipe_params::within("torque_range", self.torque_range, 1e-4, MAX_TORQUE, "N·m")?;
        cabwipe_params::within("noise_force_std", self.noise_force_std, 0.0, 1e4, "N")?;
        cabwipe_params::within("noise_torque_std", self.noise_torque_std, 0.0, 1e3, "N·m")?;
        for (i, b) in self.bias.iter().enumerate() {
            let (range, unit) = if i < 3 { (MAX_FORCE, "N") } else { (MAX_TORQUE, "N·m") };
            if b.abs() > range {
                return Err((
                    "bias",
                    format!("entry {} is {b} {unit}: beyond what any F/T sensor reads ({range} {unit})", i + 1),
                ));
            }
        }
        Ok(())
    }
}

/// Why a sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    NonFinite,
    OutOfRange,
    Stale,
}

/// Validation shared by every backend; numbers the accepted samples and low-passes them (the
/// `[sensor] cutoff_hz` filter, at the control rate).
#[derive(Debug, Clone)]
pub struct SampleFilter {
    lowpass: Option<LowPass>,
    force_range: f64,
    torque_range: f64,
    last_stamp: Option<u64>,
    seq: u64,
    generation: u32,
    pub rejected_non_finite: u64,
    pub rejected_out_of_range: u64,
    pub rejected_stale: u64,
}

impl SampleFilter {
    /// `control_rate_hz`: the rate of the accepted samples (the low-pass is designed for it).
    pub fn new(p: &SensorParams, generation: u32, control_rate_hz: f64) -> Self {
        SampleFilter {
            lowpass: LowPass::new(p.cutoff_hz, control_rate_hz),
            force_range: p.force_range,
            torque_range: p.torque_range,
            last_stamp: None,
            seq: 0,
            generation,
            rejected_non_finite: 0,
            rejected_out_of_range: 0,
            rejected_stale: 0,
        }
    }

    /// Accepts a sample, or says why not. `stamp_ns`: the sample's time in the device's (or the
    /// simulation's) time base; `source_seq`: the device's own sample number, if it has one (the
    /// sim's), else `None` to number accepted samples from 0; `acquired_wall_ns`: CLOCK_MONOTONIC
    /// when this process got the sample (0 in a single-process simulation).
    pub fn accept(
        &mut self,
        wrench: [f64; 6],
        stamp_ns: u64,
        source_seq: Option<u64>,
        acquired_wall_ns: u64,
    ) -> Result<RawWrench, Rejection> {
        if !wrench.iter().all(|v| v.is_finite()) {
            self.rejected_non_finite += 1;
            return Err(Rejection::NonFinite);
        }
        if wrench[..3].iter().any(|v| v.abs() > self.force_range)
            || wrench[3..].iter().any(|v| v.abs() > self.torque_range)
        {
            self.rejected_out_of_range += 1;
            return Err(Rejection::OutOfRange);
        }
        if self.last_stamp.is_some_and(|t| stamp_ns <= t) {
            self.rejected_stale += 1;
            return Err(Rejection::Stale);
        }
        self.last_stamp = Some(stamp_ns);
        let mut wrench = wrench;
        if let Some(lp) = self.lowpass.as_mut() {
            lp.apply(&mut wrench);
        }
        let out = RawWrench {
            header: Header {
                seq: self.seq,
                source_seq: source_seq.unwrap_or(self.seq),
                source_stamp_ns: stamp_ns,
                origin_wall_ns: acquired_wall_ns,
                generation: self.generation,
                _reserved: 0,
            },
            wrench,
        };
        self.seq += 1;
        Ok(out)
    }

    pub fn rejected(&self) -> u64 {
        self.rejected_non_finite + self.rejected_out_of_range + self.rejected_stale
    }
}

/// The `sim` backend: noise-free wrench from the plant + bias + seeded Gaussian noise.
#[derive(Debug, Clone)]
pub struct SimSensor {
    rng: ChaCha8Rng,
    noise: [f64; 6],
    bias: [f64; 6],
    pub filter: SampleFilter,
}

impl SimSensor {
    pub fn new(p: &SensorParams, seed: u64, generation: u32, control_rate_hz: f64) -> Self {
        let (f, t) = (p.noise_force_std, p.noise_torque_std);
        SimSensor {
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise: [f, f, f, t, t, t],
            bias: p.bias,
            filter: SampleFilter::new(p, generation, control_rate_hz),
        }
    }

    /// One sample of the plant's true wrench (`truth.header.source_stamp_ns` is the sample time,
    /// `truth.header.seq` the plant's sample number, kept as the lineage of everything after).
    pub fn step(&mut self, truth: &RawWrench, acquired_wall_ns: u64) -> Result<RawWrench, Rejection> {
        let w = self.measure(&truth.wrench);
        self.filter.accept(w, truth.header.source_stamp_ns, Some(truth.header.seq), acquired_wall_ns)
    }

    /// What the sensor reads under `truth`: plus its bias and a fresh draw of its noise (the
    /// Net F/T emulator's device samples).
    pub fn measure(&mut self, truth: &[f64; 6]) -> [f64; 6] {
        let mut w = [0.0; 6];
        for (i, wi) in w.iter_mut().enumerate() {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            *wi = truth[i] + self.bias[i] + self.noise[i] * n;
        }
        w
    }
}

/// What a restarted replay sensor takes over from its predecessor: how many samples it played.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReplayResume {
    pub played: u64,
}

/// The `replay` backend: a recorded stream of F/T samples, played one per sample tick of the
/// graph (the tick's time and number become the sample's, so the rest of the graph pairs it
/// with the joint state of the same tick). When the recording is exhausted, nothing more is
/// published: the graph then stops the robot as it would for a dead sensor.
#[derive(Debug, Clone)]
pub struct ReplaySensor {
    samples: Vec<[f64; 6]>,
    next: usize,
    pub filter: SampleFilter,
}

impl ReplaySensor {
    pub fn new(p: &SensorParams, samples: Vec<[f64; 6]>, generation: u32, control_rate_hz: f64) -> Self {
        ReplaySensor { samples, next: 0, filter: SampleFilter::new(p, generation, control_rate_hz) }
    }

    /// Resumes where a predecessor was: its samples played are skipped.
    pub fn resume(&mut self, s: &ReplayResume) {
        self.next = (self.next as u64 + s.played).min(self.samples.len() as u64) as usize;
    }

    pub fn remaining(&self) -> usize {
        self.samples.len() - self.next
    }

    /// The next recorded sample at `tick`'s time, or `None` when the recording is exhausted.
    pub fn step(&mut self, tick: &RawWrench, acquired_wall_ns: u64) -> Option<Result<RawWrench, Rejection>> {
        let w = *self.samples.get(self.next)?;
        self.next += 1;
        Some(self.filter.accept(w, tick.header.source_stamp_ns, Some(tick.header.seq), acquired_wall_ns))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replay_plays_the_recorded_samples_in_order_on_the_graph_ticks_then_stops() {
        let rec = vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [f64::NAN; 6], [3.0, 0.0, 0.0, 0.0, 0.0, 0.0]];
        let mut s = ReplaySensor::new(&params(), rec, 0, 100.0);
        let tick = |seq: u64| RawWrench {
            header: Header { seq, source_stamp_ns: 100 + seq, ..Default::default() },
            wrench: [9.0; 6],
        };
        let a = s.step(&tick(5), 0).unwrap().unwrap();
        assert_eq!((a.wrench[0], a.header.source_seq, a.header.source_stamp_ns), (1.0, 5, 105), "the tick's lineage");
        assert_eq!(s.step(&tick(6), 0), Some(Err(Rejection::NonFinite)), "a bad recorded sample is still rejected");
        assert_eq!(s.step(&tick(7), 0).unwrap().unwrap().wrench[0], 3.0);
        assert_eq!(s.step(&tick(8), 0), None, "exhausted");
    }

    fn params() -> SensorParams {
        SensorParams {
            backend: "sim".into(),
            replay_file: None,
            noise_force_std: 0.35,
            noise_torque_std: 0.01,
            bias: [1.0, -2.0, 0.5, 0.01, 0.02, -0.03],
            force_range: 500.0,
            torque_range: 50.0,
            cutoff_hz: 0.0,
            netft: None,
            ur_rtde: None,
            ros1_wrench: None,
            ros2_wrench: None,
        }
    }

    fn truth(w: [f64; 6], t: u64) -> RawWrench {
        RawWrench { header: Header { source_stamp_ns: t, ..Default::default() }, wrench: w }
    }

    #[test]
    fn noise_has_the_configured_statistics_and_bias() {
        let mut s = SimSensor::new(&params(), 7, 0, 100.0);
        let n = 20_000;
        let mut sum = [0.0; 6];
        let mut sq = [0.0; 6];
        for k in 0..n {
            let w = s.step(&truth([0.0, 0.0, -10.0, 0.0, 0.0, 0.0], 1 + k as u64), 0).unwrap();
            for i in 0..6 {
                sum[i] += w.wrench[i];
                sq[i] += w.wrench[i] * w.wrench[i];
            }
        }
        let p = params();
        let want_mean = [p.bias[0], p.bias[1], p.bias[2] - 10.0, p.bias[3], p.bias[4], p.bias[5]];
        let want_std = [0.35, 0.35, 0.35, 0.01, 0.01, 0.01];
        for i in 0..6 {
            let mean = sum[i] / n as f64;
            let std = (sq[i] / n as f64 - mean * mean).sqrt();
            // 5 standard errors.
            assert!((mean - want_mean[i]).abs() < 5.0 * want_std[i] / (n as f64).sqrt(), "axis {i} mean {mean}");
            assert!((std / want_std[i] - 1.0).abs() < 0.03, "axis {i} std {std}");
        }
    }

    #[test]
    fn same_seed_same_stream_other_seed_other_stream() {
        let run = |seed| {
            let mut s = SimSensor::new(&params(), seed, 0, 100.0);
            (1..50).map(|t| s.step(&truth([0.0; 6], t), 0).unwrap().wrench[2]).collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn bad_samples_are_rejected_and_counted() {
        let mut f = SampleFilter::new(&params(), 0, 100.0);
        assert_eq!(f.accept([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0], 1, None, 0), Err(Rejection::NonFinite));
        assert_eq!(f.accept([0.0, 0.0, 900.0, 0.0, 0.0, 0.0], 1, None, 0), Err(Rejection::OutOfRange));
        let w = f.accept([0.0; 6], 10, None, 77).unwrap();
        assert_eq!(
            (w.header.seq, w.header.source_seq, w.header.source_stamp_ns, w.header.origin_wall_ns),
            (0, 0, 10, 77)
        );
        assert_eq!(f.accept([0.0; 6], 10, None, 0), Err(Rejection::Stale));
        let w = f.accept([0.0; 6], 11, Some(41), 0).unwrap();
        assert_eq!((w.header.seq, w.header.source_seq), (1, 41), "the device's numbering is kept as lineage");
        assert_eq!(f.rejected(), 3);
    }
}
