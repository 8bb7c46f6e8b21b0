//! What makes a real arm differ from the ideal plant, each a pure piece with its own state,
//! integrated by [`crate::Plant`] at the physics rate and unit-tested against an analytic case:
//!
//! - [`ElasticJoint`]: a series-elastic joint (Baxter's SEAs): the motor follows the velocity
//!   servo, the link is pulled by a torsion spring and damper, `I q̈ = k (θ − q) + d (θ̇ − q̇) + τ_ext`
//!   (joints decoupled: each link's effective inertia about its axis).
//! - [`Encoder`]: position quantized to the encoder's resolution plus white noise, velocity
//!   estimated from consecutive quantized readings (as a robot's driver does).
//! - [`CommandPath`]: the set-point's transport delay and the robot's own servo rate with jitter
//!   (Baxter's joint-command topic, an AX-12 bus cycle): a command takes effect at the first servo
//!   tick after it arrives, and is held until the next.
//! - [`Relaxing`]: a viscoelastic pad column (standard linear solid): a Maxwell branch beside the
//!   static spring, so a fast compression is stiffer and a held one relaxes — rate-dependent
//!   hysteresis.
//! - [`stribeck`] friction (static above kinetic: stick-slip) and [`Patches`] of different
//!   friction over the surface (wet and dry).
//! - [`FtSensor`]: the F/T sensor's own bandwidth (first order) and a bias that drifts with time.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// One series-elastic joint's link side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticJoint {
    /// Spring stiffness (N·m/rad, N/m for a prismatic joint).
    pub stiffness: f64,
    /// Damping across the spring (N·m·s/rad).
    pub damping: f64,
    /// The link's effective inertia about the joint axis (kg·m², kg).
    pub inertia: f64,
}

impl ElasticJoint {
    /// Undamped natural frequency of the link on its spring (Hz).
    pub fn natural_frequency_hz(&self) -> f64 {
        (self.stiffness / self.inertia).sqrt() / (2.0 * std::f64::consts::PI)
    }

    /// One step of `dt` (semi-implicit Euler, stable for ω·dt < 2): the link's new (q, q̇) given
    /// the motor's (θ, θ̇) and the external torque on the link.
    pub fn step(&self, motor: (f64, f64), link: (f64, f64), tau_ext: f64, dt: f64) -> (f64, f64) {
        let (theta, theta_dot) = motor;
        let (q, q_dot) = link;
        let acc = (self.stiffness * (theta - q) + self.damping * (theta_dot - q_dot) + tau_ext) / self.inertia;
        let q_dot = q_dot + acc * dt;
        (q + q_dot * dt, q_dot)
    }
}

/// Joint encoders: quantized, noisy positions, velocities from their differences.
#[derive(Debug, Clone)]
pub struct Encoder {
    resolution: f64,
    noise_std: f64,
    rng: ChaCha8Rng,
    /// When the last reading was, and its positions.
    last: Option<u64>,
    last_pos: Vec<f64>,
}

impl Encoder {
    /// `resolution` (rad per count; 0 = exact), `noise_std` (rad, white).
    pub fn new(resolution: f64, noise_std: f64, seed: u64) -> Encoder {
        Encoder {
            resolution,
            noise_std,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x0065_6e63_6f64_6572),
            last: None,
            last_pos: Vec::new(),
        }
    }

    /// One count's position, as the encoder reports `q`.
    pub fn quantize(&self, q: f64) -> f64 {
        if self.resolution > 0.0 {
            (q / self.resolution).round() * self.resolution
        } else {
            q
        }
    }

    /// The positions read at `t_ns` into `pos`, and the velocities estimated from the previous
    /// reading into `vel` (`fallback` — the true velocities — for the first one); the readings
    /// kept in a buffer of the encoder's own (no allocation per reading once it has one).
    pub fn read(&mut self, q: &[f64], fallback: &[f64], t_ns: u64, pos: &mut [f64], vel: &mut [f64]) {
        for (p, x) in pos.iter_mut().zip(q) {
            let n: f64 = if self.noise_std > 0.0 { StandardNormal.sample(&mut self.rng) } else { 0.0 };
            *p = self.quantize(x + n * self.noise_std);
        }
        match self.last {
            Some(t0) if t_ns > t0 => {
                let dt = (t_ns - t0) as f64 * 1e-9;
                for ((v, a), b) in vel.iter_mut().zip(pos.iter()).zip(&self.last_pos) {
                    *v = (a - b) / dt;
                }
            }
            _ => vel.iter_mut().zip(fallback).for_each(|(v, f)| *v = *f),
        }
        self.last = Some(t_ns);
        self.last_pos.clear();
        self.last_pos.extend_from_slice(pos);
    }
}

/// The set-point's way to the servos: a transport delay, then the robot's servo ticks.
#[derive(Debug, Clone)]
pub struct CommandPath {
    delay_ns: u64,
    period_ns: u64,
    jitter_ns: u64,
    rng: ChaCha8Rng,
    queue: VecDeque<(u64, Vec<f64>)>,
    /// Set-point buffers the servos have taken, reused by `send` (no allocation per command).
    spare: Vec<Vec<f64>>,
    held: Vec<f64>,
    /// The next tick's nominal time (a multiple of the period) and its jittered time.
    nominal_ns: u64,
    next_tick_ns: u64,
}

impl CommandPath {
    /// `delay_s` of transport; servo ticks every `1/rate_hz` s (0: every physics step), each
    /// moved by a uniform jitter in ±`jitter_s`.
    pub fn new(n: usize, delay_s: f64, rate_hz: f64, jitter_s: f64, seed: u64) -> CommandPath {
        let period_ns = if rate_hz > 0.0 { (1e9 / rate_hz).round() as u64 } else { 0 };
        CommandPath {
            delay_ns: (delay_s * 1e9).round() as u64,
            period_ns,
            jitter_ns: ((jitter_s * 1e9).round() as u64).min(period_ns / 2),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x0073_6572_766f),
            queue: VecDeque::new(),
            spare: Vec::new(),
            held: vec![0.0; n],
            nominal_ns: 0,
            next_tick_ns: 0,
        }
    }

    /// A command sent at `t_ns`.
    pub fn send(&mut self, t_ns: u64, cmd: &[f64]) {
        let mut c = self.spare.pop().unwrap_or_default();
        c.clear();
        c.extend_from_slice(cmd);
        self.queue.push_back((t_ns + self.delay_ns, c));
    }

    /// Stops at once (the robot's own watchdog acts at the servos, not through the path).
    pub fn stop(&mut self) {
        self.spare.extend(self.queue.drain(..).map(|(_, c)| c));
        self.held.iter_mut().for_each(|v| *v = 0.0);
    }

    /// The set-point the servos hold at `t_ns` (called with non-decreasing times).
    pub fn at(&mut self, t_ns: u64) -> &[f64] {
        if self.period_ns == 0 || t_ns >= self.next_tick_ns {
            // A servo tick: the newest command that has arrived is taken.
            while self.queue.front().is_some_and(|(arrive, _)| *arrive <= t_ns) {
                if let Some((_, c)) = self.queue.pop_front() {
                    self.spare.push(std::mem::replace(&mut self.held, c));
                }
            }
            if self.period_ns > 0 {
                // The next tick's nominal time is a period on (a late or early tick keeps the grid).
                self.nominal_ns += self.period_ns;
                while self.nominal_ns <= t_ns {
                    self.nominal_ns += self.period_ns;
                }
                let j = if self.jitter_ns > 0 { self.rng.next_u64() % (2 * self.jitter_ns + 1) } else { 0 };
                self.next_tick_ns = (self.nominal_ns + j).saturating_sub(self.jitter_ns).max(t_ns + 1);
            }
        }
        &self.held
    }
}

/// One viscoelastic pad column: a static spring `k` beside a Maxwell branch (spring `k_m` in
/// series with a damper `k_m τ`). Compressed by `x` (m), it pushes back with
/// `k x + k_m (x − x_d)`, where the damper's stretch `x_d` creeps towards `x` with time constant
/// `τ`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Relaxing {
    x_d: f64,
}

impl Relaxing {
    /// The column's force at compression `x` after a step of `dt` (exact for `x` held over it).
    pub fn force(&mut self, k: f64, k_m: f64, tau: f64, x: f64, dt: f64) -> f64 {
        if k_m <= 0.0 || tau <= 0.0 {
            return k * x;
        }
        self.x_d = x + (self.x_d - x) * (-dt / tau).exp();
        k * x + k_m * (x - self.x_d)
    }

    /// Out of contact the column springs back (its damper too, in the time the pad is lifted).
    pub fn release(&mut self) {
        self.x_d = 0.0;
    }
}

/// Friction coefficient at tangential speed `v` (m/s): static `mu_s` at rest falling to kinetic
/// `mu_k` above the Stribeck speed `v_s` (`mu_s = mu_k`: Coulomb).
pub fn stribeck(mu_k: f64, mu_s: f64, v_s: f64, v: f64) -> f64 {
    if mu_s <= mu_k || v_s <= 0.0 {
        return mu_k;
    }
    mu_k + (mu_s - mu_k) * (-(v / v_s).powi(2)).exp()
}

/// Patches of other friction over the surface (wet and dry): a square grid of `size` in G's x-y,
/// each cell wet with probability `fraction` (fixed by the seed), where friction is scaled by
/// `factor`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patches {
    pub size: f64,
    pub fraction: f64,
    pub factor: f64,
    pub seed: u64,
}

impl Patches {
    /// The friction scale at `(x, y)` (1 outside wet cells).
    pub fn scale(&self, x: f64, y: f64) -> f64 {
        if self.size <= 0.0 || self.fraction <= 0.0 {
            return 1.0;
        }
        let (i, j) = ((x / self.size).floor() as i64, (y / self.size).floor() as i64);
        // A cell's own number, mixed (SplitMix64) into a uniform draw in [0, 1).
        let mut z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (j as u64).rotate_left(32) ^ self.seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        if u < self.fraction {
            self.factor
        } else {
            1.0
        }
    }
}

/// The F/T sensor's own dynamics: a first-order response of `bandwidth_hz` (0: instant) and a
/// bias drifting by `drift_rate` per second (per axis) plus a random walk of `drift_walk` per √s
/// on the forces (N) and a hundredth of it on the torques (N·m).
#[derive(Debug, Clone)]
pub struct FtSensor {
    bandwidth_hz: f64,
    rate: [f64; 6],
    walk: f64,
    rng: ChaCha8Rng,
    state: Option<[f64; 6]>,
    bias: [f64; 6],
}

impl FtSensor {
    pub fn new(bandwidth_hz: f64, drift_rate: [f64; 6], drift_walk: f64, seed: u64) -> FtSensor {
        FtSensor {
            bandwidth_hz,
            rate: drift_rate,
            walk: drift_walk,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6674_7365_6e73),
            state: None,
            bias: [0.0; 6],
        }
    }

    /// What the sensor's element reads after `dt` of `truth`.
    pub fn step(&mut self, truth: &[f64; 6], dt: f64) -> [f64; 6] {
        let a = if self.bandwidth_hz > 0.0 {
            1.0 - (-2.0 * std::f64::consts::PI * self.bandwidth_hz * dt).exp()
        } else {
            1.0
        };
        let s = self.state.get_or_insert(*truth);
        for i in 0..6 {
            s[i] += a * (truth[i] - s[i]);
            let n: f64 = if self.walk > 0.0 { StandardNormal.sample(&mut self.rng) } else { 0.0 };
            // Torques (N·m) wander a hundredth as far as forces (N): a ~1 cm lever.
            let walk = if i < 3 { self.walk } else { self.walk * 0.01 };
            self.bias[i] += self.rate[i] * dt + walk * dt.sqrt() * n;
        }
        let mut out = *s;
        for i in 0..6 {
            out[i] += self.bias[i];
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_elastic_joint_rings_at_its_natural_frequency_and_decays_at_its_damping_ratio() {
        // k = 843 N·m/rad (Baxter's shoulder SEA), I = 1 kg·m²: f = √(k/I)/2π = 4.62 Hz.
        let j = ElasticJoint { stiffness: 843.0, damping: 2.0, inertia: 1.0 };
        let dt = 1e-4;
        let (mut q, mut qd) = (0.0, 0.0);
        // The motor steps to 0.01 rad and holds: the link rings about it.
        let mut crossings = Vec::new();
        let mut peaks = Vec::new();
        let mut prev = q - 0.01;
        let mut prev_qd = qd;
        for k in 0..40_000 {
            (q, qd) = j.step((0.01, 0.0), (q, qd), 0.0, dt);
            let e = q - 0.01;
            if prev < 0.0 && e >= 0.0 {
                crossings.push(k as f64 * dt);
            }
            if prev_qd > 0.0 && qd <= 0.0 {
                peaks.push(e);
            }
            prev = e;
            prev_qd = qd;
        }
        let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
        let zeta = 2.0 / (2.0 * (843.0f64).sqrt());
        let fd = j.natural_frequency_hz() * (1.0 - zeta * zeta).sqrt();
        assert!((1.0 / period - fd).abs() / fd < 2e-3, "{} Hz vs {fd} Hz", 1.0 / period);
        // Log decrement between successive peaks: 2πζ/√(1−ζ²).
        let delta = (peaks[0] / peaks[1]).ln();
        let want = 2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
        assert!((delta - want).abs() / want < 0.02, "{delta} vs {want}");
        // A static load τ deflects it by τ/k.
        let (mut q, mut qd) = (0.0, 0.0);
        let j = ElasticJoint { damping: 60.0, ..j };
        for _ in 0..100_000 {
            (q, qd) = j.step((0.0, 0.0), (q, qd), 5.0, dt);
        }
        assert!((q - 5.0 / 843.0).abs() < 1e-9, "{q}");
    }

    #[test]
    fn encoder_readings_are_within_half_a_count_and_velocity_is_the_difference() {
        let res = 2.0 * std::f64::consts::PI / 4096.0;
        let mut e = Encoder::new(res, 0.0, 1);
        let mut worst: f64 = 0.0;
        let mut sum = 0.0;
        let n = 10_000;
        for k in 0..n {
            let q = 0.3 + k as f64 * 1.234e-5;
            let (mut p, mut v) = ([0.0], [0.0]);
            e.read(&[q], &[0.0], k as u64 * 1_000_000, &mut p, &mut v);
            let err = p[0] - q;
            worst = worst.max(err.abs());
            sum += err * err;
        }
        assert!(worst <= res / 2.0 + 1e-15, "{worst} vs {}", res / 2.0);
        // Uniform quantization noise: rms = res/√12.
        let rms = (sum / n as f64).sqrt();
        assert!((rms - res / 12f64.sqrt()).abs() / (res / 12f64.sqrt()) < 0.05, "{rms}");
        // Velocity from two readings 10 ms apart: the difference of the quantized positions.
        let mut e = Encoder::new(res, 0.0, 1);
        let (mut p, mut v) = ([0.0], [0.0]);
        e.read(&[0.0], &[0.0], 0, &mut p, &mut v);
        e.read(&[0.02], &[0.0], 10_000_000, &mut p, &mut v);
        assert_eq!(v[0], p[0] / 0.01);
        assert!((v[0] - 2.0).abs() <= res / 0.01);
    }

    #[test]
    fn a_command_takes_effect_at_the_first_servo_tick_after_its_delay() {
        // 100 Hz servo, 5 ms transport delay, no jitter; physics at 1 kHz.
        let mut p = CommandPath::new(1, 0.005, 100.0, 0.0, 1);
        let mut first = None;
        for t in 0..100u64 {
            let t_ns = t * 1_000_000;
            if t == 12 {
                p.send(t_ns, &[1.0]);
            }
            if p.at(t_ns)[0] == 1.0 && first.is_none() {
                first = Some(t);
            }
        }
        // Sent at 12 ms, arrives at 17 ms, the next tick is at 20 ms.
        assert_eq!(first, Some(20));
        // Without a servo rate it takes effect on arrival.
        let mut p = CommandPath::new(1, 0.005, 0.0, 0.0, 1);
        p.send(12_000_000, &[1.0]);
        assert_eq!(p.at(16_000_000)[0], 0.0);
        assert_eq!(p.at(17_000_000)[0], 1.0);
        // With jitter the ticks stay within it of their period.
        let mut p = CommandPath::new(1, 0.0, 100.0, 0.002, 3);
        let mut ticks = Vec::new();
        let mut last = f64::NAN;
        for t in 0..2000u64 {
            p.send(t * 1_000_000, &[t as f64]);
            let v = p.at(t * 1_000_000)[0];
            if v != last {
                ticks.push(t);
                last = v;
            }
        }
        let gaps: Vec<u64> = ticks.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps.iter().all(|g| (6..=14).contains(g)), "{gaps:?}");
        let mean = gaps.iter().sum::<u64>() as f64 / gaps.len() as f64;
        assert!((mean - 10.0).abs() < 0.3, "{mean}");
    }

    #[test]
    fn a_pad_column_relaxes_with_its_time_constant() {
        // Compressed by 1 mm and held: (k + k_m) x at once, k x in the end, e-folding in τ.
        let (k, k_m, tau, x, dt) = (1000.0, 500.0, 0.2, 1e-3, 1e-3);
        let mut c = Relaxing::default();
        let f0 = c.force(k, k_m, tau, x, dt);
        assert!((f0 - (k * x + k_m * x * (-dt / tau).exp())).abs() < 1e-12);
        let mut f = f0;
        for _ in 1..200 {
            f = c.force(k, k_m, tau, x, dt);
        }
        // After 200 ms = τ: k x + k_m x e^{−1}.
        let want = k * x + k_m * x * (-1.0f64).exp();
        assert!((f - want).abs() < 1e-9, "{f} vs {want}");
        // Compressed and released at a rate: more force loading than unloading (hysteresis).
        let mut c = Relaxing::default();
        let up: Vec<f64> = (0..100).map(|i| c.force(k, k_m, tau, i as f64 * 1e-5, dt)).collect();
        let down: Vec<f64> = (0..100).rev().map(|i| c.force(k, k_m, tau, i as f64 * 1e-5, dt)).collect();
        // At the same compression (0.5 mm): stiffer than the static spring when loading fast,
        // less force when unloading.
        assert!(up[50] > k * 50e-5 && down[49] < up[50], "{} {}", up[50], down[49]);
        // Loading and unloading enclose an area: energy lost in the pad.
        let work: f64 = up.iter().sum::<f64>() - down.iter().sum::<f64>();
        assert!(work > 0.0, "{work}");
    }

    #[test]
    fn friction_is_static_at_rest_kinetic_when_sliding_and_patchy() {
        assert_eq!(stribeck(0.3, 0.5, 0.01, 0.0), 0.5);
        assert!((stribeck(0.3, 0.5, 0.01, 0.01) - (0.3 + 0.2 * (-1.0f64).exp())).abs() < 1e-15);
        assert!((stribeck(0.3, 0.5, 0.01, 0.1) - 0.3).abs() < 1e-12);
        assert_eq!(stribeck(0.3, 0.3, 0.01, 0.0), 0.3);
        let p = Patches { size: 0.05, fraction: 0.3, factor: 0.2, seed: 7 };
        // Constant within a cell; about `fraction` of the cells wet.
        assert_eq!(p.scale(0.011, 0.021), p.scale(0.049, 0.001));
        let cells = 100;
        let wet = (0..cells * cells)
            .filter(|k| p.scale((k % cells) as f64 * 0.05 + 0.01, (k / cells) as f64 * 0.05 + 0.01) == 0.2)
            .count();
        assert!((wet as f64 / (cells * cells) as f64 - 0.3).abs() < 0.02, "{wet}");
    }

    #[test]
    fn the_sensor_answers_a_step_in_its_time_constant_and_drifts_at_its_rate() {
        let fc = 50.0;
        let mut s = FtSensor::new(fc, [0.0; 6], 0.0, 1);
        let dt = 1e-4;
        s.step(&[0.0; 6], dt);
        let tau = 1.0 / (2.0 * std::f64::consts::PI * fc);
        let steps = (tau / dt).round() as usize;
        let mut y = [0.0; 6];
        for _ in 0..steps {
            y = s.step(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], dt);
        }
        assert!((y[0] - (1.0 - (-1.0f64).exp())).abs() < 5e-3, "{}", y[0]);
        let mut s = FtSensor::new(0.0, [0.01, 0.0, -0.02, 0.0, 0.0, 0.0], 0.0, 1);
        let mut y = [0.0; 6];
        for _ in 0..10_000 {
            y = s.step(&[0.0; 6], 1e-3);
        }
        assert!((y[0] - 0.1).abs() < 1e-9 && (y[2] + 0.2).abs() < 1e-9, "{y:?}");
    }
}
