//! Admittance stage (paper eq. 3–4): the S-frame velocity that drives the measured contact wrench
//! towards its set-point, `ẋ_f = K_p (f_d − f)`, per axis, with output saturation.
//!
//! With the paper's conventions (S z along the tool towards the surface, wrenches as exerted *on*
//! the tool) the gains are negative: `K_p = diag(0, 0, K_z, K_xy, K_xy, 0)`, `K_z = −0.03 m/(s·N)`,
//! `K_xy = −7 rad/(s·N·m)` for Baxter. A pressing force reads `f_z < 0`, so `F_z = −10 N` asks for
//! 10 N of pressure; a torque about S x or y rotates the tool so that it goes to zero, i.e. the
//! tool aligns with the surface normal.

use cabwipe_interfaces::{ContactState, ForceTwist, Header};
use cabwipe_params::within;
use serde::Deserialize;

/// The normal-force law (`admittance.law`).
#[derive(Debug, Clone, Copy, Default, Deserialize, schemars::JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Law {
    /// Eq. 3 on every axis: `ẋ = K (f_d − f)`.
    #[default]
    Paper,
    /// On the normal force only: the error of a low-passed force (`force_cutoff_hz`), with an
    /// integral (`ki`: the mean force exact on any surface stiffness) and a damping term on the
    /// force's rate (`kd`: the pad–arm resonance damped instead of excited);
    /// `ẋ_z = K_z e + K_i ∫e dt − K_d ḟ_z`. The tilt torques through their own low-pass
    /// (`torque_cutoff_hz`: the force noise, carried to S by the tool's lever arm, is what the
    /// tilt gain turns into wobble), plus a feed-forward of the tool's measured tilt rate
    /// (`curvature_ff`): on a curved surface the tool must keep turning at κ·v to stay normal,
    /// which eq. 3 only does with a standing torque error.
    Damped,
}

/// Parameters (the manifest's `[admittance]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AdmittanceParams {
    /// Normal force gain K_z (m/(s·N)).
    pub kz: f64,
    /// Tangential torque gain K_xy (rad/(s·N·m)).
    pub kxy: f64,
    /// Normal force set-point F_z (N); negative = pressing.
    pub fz: f64,
    /// Full gain diagonal `[x, y, z, rx, ry, rz]`, overriding `kz`/`kxy` when given.
    #[serde(default)]
    pub gains: Option<[f64; 6]>,
    /// Full set-point wrench in S, overriding `fz` when given.
    #[serde(default)]
    pub setpoint: Option<[f64; 6]>,
    /// Saturation of the linear part of the output (m/s), applied to its norm.
    #[serde(default = "default_max_linear")]
    pub max_linear: f64,
    /// Saturation of the angular part of the output (rad/s), applied to its norm.
    #[serde(default = "default_max_angular")]
    pub max_angular: f64,
    /// `paper` (default) or `damped` ([`Law`]).
    #[serde(default)]
    pub law: Law,
    /// `damped`: integral gain on the normal-force error (m/(s²·N)).
    #[serde(default)]
    pub ki: f64,
    /// `damped`: gain on the normal force's rate (m/N).
    #[serde(default)]
    pub kd: f64,
    /// `damped`: cutoff of the normal force's low-pass (Hz; 0: none).
    #[serde(default)]
    pub force_cutoff_hz: f64,
    /// `damped`: cutoff of the tilt torques' low-pass (Hz; 0: none).
    #[serde(default)]
    pub torque_cutoff_hz: f64,
    /// `damped`: share (0–1) of the tool's measured tilt rate (about S x and y, from the contact
    /// frame's orientation) fed forward into the tilt command (0: none).
    #[serde(default)]
    pub curvature_ff: f64,
    /// `damped`: time constant (s) over which that tilt rate is averaged.
    #[serde(default = "default_curvature_tau")]
    pub curvature_tau_s: f64,
}

fn default_curvature_tau() -> f64 {
    0.5
}

fn default_max_linear() -> f64 {
    0.05
}
fn default_max_angular() -> f64 {
    0.5
}

impl AdmittanceParams {
    /// The paper's K_p = diag(0, 0, K_z, K_xy, K_xy, 0) unless `gains` overrides it.
    pub fn gain_diagonal(&self) -> [f64; 6] {
        self.gains.unwrap_or([0.0, 0.0, self.kz, self.kxy, self.kxy, 0.0])
    }
    pub fn setpoint_wrench(&self) -> [f64; 6] {
        self.setpoint.unwrap_or([0.0, 0.0, self.fz, 0.0, 0.0, 0.0])
    }
    /// Checks values a manifest can get wrong; returns the field and the reason.
    ///
    /// Signs: wrenches are what the surface exerts on the tool, so a pressing force reads
    /// f_z < 0, the set-point is negative and every gain is negative or zero (a positive gain
    /// reverses the loop: the arm pushes harder the harder it presses). Ranges: what a wiping
    /// loop can mean — a gain whose answer to a 1 N (or 1 N·m) error alone is beyond 1 m/s
    /// (10 rad/s) saturates in one sample whatever the surface.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        for (name, v) in [("kz", self.kz), ("kxy", self.kxy), ("fz", self.fz)] {
            if !v.is_finite() {
                return Err((name, format!("must be finite, got {v}")));
            }
        }
        if self.kz >= 0.0 {
            return Err((
                "kz",
                format!("must be negative, got {} ({SIGNS}; the paper's Baxter: -0.03 m/(s·N))", self.kz),
            ));
        }
        if self.kxy > 0.0 {
            return Err((
                "kxy",
                format!("must be negative or 0, got {} ({SIGNS}; the paper's Baxter: -7 rad/(s·N·m))", self.kxy),
            ));
        }
        if self.fz >= 0.0 {
            return Err(("fz", format!("must be negative (a pressing force), got {} N ({SIGNS})", self.fz)));
        }
        within("kz", self.kz, -1.0, 0.0, "m/(s·N)")?;
        within("kxy", self.kxy, -100.0, 0.0, "rad/(s·N·m)")?;
        if let Some(g) = self.gains {
            if !finite(&g) {
                return Err(("gains", "must be finite".into()));
            }
            if let Some(i) = g.iter().position(|v| *v > 0.0) {
                return Err((
                    "gains",
                    format!("entry {} is {}: every gain must be negative or 0 ({SIGNS})", i + 1, g[i]),
                ));
            }
            let (lin, ang) = (
                g[..3].iter().fold(0.0_f64, |m, v| m.max(v.abs())),
                g[3..].iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            );
            if lin > 1.0 || ang > 100.0 {
                return Err((
                    "gains",
                    "must be within [-1, 0] m/(s·N) (force axes) and [-100, 0] rad/(s·N·m) (torque axes)".into(),
                ));
            }
        }
        if let Some(w) = self.setpoint {
            if !finite(&w) {
                return Err(("setpoint", "must be finite".into()));
            }
            if w[2] >= 0.0 {
                return Err((
                    "setpoint",
                    format!("its f_z (entry 3) must be negative (a pressing force), got {} ({SIGNS})", w[2]),
                ));
            }
        }
        self.validate_damped()
    }

    /// The output limits and the `damped` law's terms (refused under `law = "paper"`).
    fn validate_damped(&self) -> Result<(), (&'static str, String)> {
        within("max_linear", self.max_linear, 1e-6, 1.0, "m/s")?;
        within("max_angular", self.max_angular, 1e-6, 10.0, "rad/s")?;
        for (name, v) in [
            ("ki", self.ki),
            ("kd", self.kd),
            ("force_cutoff_hz", self.force_cutoff_hz),
            ("torque_cutoff_hz", self.torque_cutoff_hz),
            ("curvature_ff", self.curvature_ff),
            ("curvature_tau_s", self.curvature_tau_s),
        ] {
            if !v.is_finite() {
                return Err((name, format!("must be finite, got {v}")));
            }
        }
        if self.ki > 0.0 || self.kd > 0.0 {
            let (name, v) = if self.ki > 0.0 { ("ki", self.ki) } else { ("kd", self.kd) };
            return Err((name, format!("must be negative or 0 (as kz), got {v} ({SIGNS})")));
        }
        within("ki", self.ki, -100.0, 0.0, "m/(s²·N)")?;
        within("kd", self.kd, -1.0, 0.0, "m/N")?;
        for (name, v) in [("force_cutoff_hz", self.force_cutoff_hz), ("torque_cutoff_hz", self.torque_cutoff_hz)] {
            if v < 0.0 {
                return Err((name, format!("must be 0 (off) or positive, got {v}")));
            }
        }
        if !(0.0..=1.0).contains(&self.curvature_ff) {
            return Err(("curvature_ff", format!("must be within 0–1, got {}", self.curvature_ff)));
        }
        if self.curvature_tau_s <= 0.0 {
            return Err(("curvature_tau_s", format!("must be positive, got {}", self.curvature_tau_s)));
        }
        within("curvature_tau_s", self.curvature_tau_s, 1e-3, 60.0, "s")?;
        let damped_only = self.ki != 0.0
            || self.kd != 0.0
            || self.force_cutoff_hz != 0.0
            || self.torque_cutoff_hz != 0.0
            || self.curvature_ff != 0.0;
        if self.law == Law::Paper && damped_only {
            return Err((
                "law",
                "ki, kd, force_cutoff_hz, torque_cutoff_hz and curvature_ff belong to law = \"damped\"".into(),
            ));
        }
        Ok(())
    }
}

/// Why the gains and the set-point are negative, for the refusals that say so.
const SIGNS: &str = "wrenches are what the surface exerts on the tool: a pressing force reads f_z < 0, \
                     so the set-point and the gains are negative";

/// The admittance stage.
#[derive(Debug, Clone)]
pub struct Admittance {
    gains: [f64; 6],
    setpoint: [f64; 6],
    max_linear: f64,
    max_angular: f64,
    law: Law,
    ki: f64,
    kd: f64,
    cutoff_hz: f64,
    /// `damped`: the filtered normal force, its integral of the error, and the previous
    /// sample (time ns, filtered force).
    filtered: Option<f64>,
    integral: f64,
    last: Option<(u64, f64)>,
    torque_cutoff_hz: f64,
    curvature_ff: f64,
    curvature_tau_s: f64,
    /// `damped`: the filtered tilt torques, the averaged tilt rate, and the previous
    /// orientation of S (time ns).
    torques: Option<[f64; 2]>,
    tilt_rate: [f64; 2],
    last_pose: Option<(u64, nalgebra::UnitQuaternion<f64>)>,
    last_tilt_ns: Option<u64>,
    seq: u64,
    generation: u32,
}

impl Admittance {
    pub fn new(p: &AdmittanceParams, generation: u32) -> Self {
        Admittance {
            gains: p.gain_diagonal(),
            setpoint: p.setpoint_wrench(),
            max_linear: p.max_linear,
            max_angular: p.max_angular,
            law: p.law,
            ki: p.ki,
            kd: p.kd,
            cutoff_hz: p.force_cutoff_hz,
            filtered: None,
            integral: 0.0,
            last: None,
            torque_cutoff_hz: p.torque_cutoff_hz,
            curvature_ff: p.curvature_ff,
            curvature_tau_s: p.curvature_tau_s,
            torques: None,
            tilt_rate: [0.0; 2],
            last_pose: None,
            last_tilt_ns: None,
            seq: 0,
            generation,
        }
    }

    /// The `damped` law's normal velocity for the force `f_z` sampled at `t_ns`.
    fn damped_z(&mut self, f_z: f64, t_ns: u64) -> f64 {
        let dt = self.last.map_or(0.0, |(t0, _)| t_ns.saturating_sub(t0) as f64 * 1e-9);
        let f = match self.filtered {
            Some(y) if self.cutoff_hz > 0.0 && dt > 0.0 => y + smoothing(self.cutoff_hz, dt) * (f_z - y),
            _ => f_z,
        };
        self.filtered = Some(f);
        let rate = match self.last {
            Some((_, f0)) if dt > 0.0 => (f - f0) / dt,
            _ => 0.0,
        };
        self.last = Some((t_ns, f));
        let e = self.setpoint[2] - f;
        // The integral's share of the output stays within the saturation (no wind-up).
        if self.ki != 0.0 {
            let limit = self.max_linear / self.ki.abs();
            self.integral = (self.integral + e * dt).clamp(-limit, limit);
        }
        self.gains[2] * e + self.ki * self.integral - self.kd * rate
    }

    /// The `damped` law's tilt command (about S x, y) for the contact state `c`.
    fn damped_tilt(&mut self, c: &ContactState) -> [f64; 2] {
        let t_ns = c.header.source_stamp_ns;
        let [qx, qy, qz, qw] = c.orientation_g;
        let raw = nalgebra::Quaternion::new(qw, qx, qy, qz);
        // No usable orientation (not finite, or not near unit length): no tilt rate from it.
        let q = (raw.norm().is_finite() && (raw.norm() - 1.0).abs() < 1e-3)
            .then(|| nalgebra::UnitQuaternion::from_quaternion(raw));
        let dt = self.last_tilt_ns.map_or(0.0, |t0| t_ns.saturating_sub(t0) as f64 * 1e-9);
        self.last_tilt_ns = Some(t_ns);
        let tau = [c.wrench_s[3], c.wrench_s[4]];
        let y = match self.torques {
            Some(y) if self.torque_cutoff_hz > 0.0 && dt > 0.0 => {
                let a = smoothing(self.torque_cutoff_hz, dt);
                [y[0] + a * (tau[0] - y[0]), y[1] + a * (tau[1] - y[1])]
            }
            _ => tau,
        };
        self.torques = Some(y);
        if let (Some((t0, q0)), Some(q)) = (self.last_pose, q) {
            let dt = t_ns.saturating_sub(t0) as f64 * 1e-9;
            if dt > 0.0 {
                // The rotation since the last sample, in S (body) axes, as a rate.
                let w = (q0.inverse() * q).scaled_axis() / dt;
                let a = 1.0 - (-dt / self.curvature_tau_s).exp();
                self.tilt_rate[0] += a * (w.x - self.tilt_rate[0]);
                self.tilt_rate[1] += a * (w.y - self.tilt_rate[1]);
            }
        }
        self.last_pose = q.map(|q| (t_ns, q));
        [0, 1].map(|i| self.gains[3 + i] * (self.setpoint[3 + i] - y[i]) + self.curvature_ff * self.tilt_rate[i])
    }

    /// One step: eq. 3 with saturation. Returns `None` for a contact state carrying non-finite
    /// values (rejected, nothing published).
    pub fn step(&mut self, c: &ContactState) -> Option<ForceTwist> {
        if !c.wrench_s.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut u = [0.0; 6];
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = self.gains[i] * (self.setpoint[i] - c.wrench_s[i]);
        }
        if self.law == Law::Damped {
            u[2] = self.damped_z(c.wrench_s[2], c.header.source_stamp_ns);
            [u[3], u[4]] = self.damped_tilt(c);
        }
        saturate(&mut u[0..3], self.max_linear);
        saturate(&mut u[3..6], self.max_angular);
        let out = ForceTwist {
            header: Header::descend(self.seq, self.generation, &c.header),
            contact_seq: c.header.seq,
            twist: u,
        };
        self.seq += 1;
        Some(out)
    }
}

/// The step of a first-order low-pass with cutoff `hz` over a sample of `dt` seconds
/// (`y += α (x − y)`).
fn smoothing(hz: f64, dt: f64) -> f64 {
    1.0 - (-2.0 * std::f64::consts::PI * hz * dt).exp()
}

/// Scales `v` down (direction kept) so that its norm is at most `max`.
pub fn saturate(v: &mut [f64], max: f64) {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n > max {
        let s = max / n;
        v.iter_mut().for_each(|x| *x *= s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> AdmittanceParams {
        AdmittanceParams {
            kz: -0.03,
            kxy: -7.0,
            fz: -10.0,
            gains: None,
            setpoint: None,
            max_linear: 0.05,
            max_angular: 0.5,
            law: Law::Paper,
            ki: 0.0,
            kd: 0.0,
            force_cutoff_hz: 0.0,
            torque_cutoff_hz: 0.0,
            curvature_ff: 0.0,
            curvature_tau_s: 0.5,
        }
    }

    fn contact(w: [f64; 6]) -> ContactState {
        ContactState { wrench_s: w, ..Default::default() }
    }

    #[test]
    fn pressing_harder_than_the_setpoint_backs_off() {
        let mut a = Admittance::new(&params(), 0);
        // 12 N of pressure (f_z = -12) vs 10 N asked: v_z = -0.03 * (-10 + 12) = -0.06 → saturated at 0.05.
        let t = a.step(&contact([0.0, 0.0, -12.0, 0.0, 0.0, 0.0])).unwrap();
        assert!((t.twist[2] + 0.05).abs() < 1e-12);
        // 9 N: v_z = -0.03 * (-10 + 9) = +0.03, towards the surface.
        let t = a.step(&contact([0.0, 0.0, -9.0, 0.0, 0.0, 0.0])).unwrap();
        assert!((t.twist[2] - 0.03).abs() < 1e-12);
        assert_eq!(t.header.seq, 1);
    }

    #[test]
    fn contact_torque_rotates_to_cancel_it_and_other_axes_stay_zero() {
        let mut a = Admittance::new(&params(), 0);
        let t = a.step(&contact([3.0, -2.0, -10.0, 0.01, -0.02, 0.5])).unwrap();
        assert_eq!(t.twist[0], 0.0);
        assert_eq!(t.twist[1], 0.0);
        assert!((t.twist[3] - 0.07).abs() < 1e-12);
        assert!((t.twist[4] + 0.14).abs() < 1e-12);
        assert_eq!(t.twist[5], 0.0);
    }

    #[test]
    fn saturation_keeps_direction() {
        let mut p = params();
        p.max_angular = 0.1;
        let mut a = Admittance::new(&p, 0);
        let t = a.step(&contact([0.0, 0.0, -10.0, 0.3, 0.4, 0.0])).unwrap();
        // unsaturated (2.1, 2.8): norm 3.5 → scaled to 0.1 with ratio 3:4 kept.
        assert!((t.twist[3] - 0.06).abs() < 1e-12 && (t.twist[4] - 0.08).abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_is_rejected() {
        let mut a = Admittance::new(&params(), 0);
        assert!(a.step(&contact([0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0])).is_none());
        assert!(a.step(&contact([0.0, 0.0, 0.0, f64::INFINITY, 0.0, 0.0])).is_none());
    }

    fn at(t_ms: u64, fz: f64) -> ContactState {
        let mut c = contact([0.0, 0.0, fz, 0.0, 0.0, 0.0]);
        c.header.source_stamp_ns = t_ms * 1_000_000;
        c
    }

    #[test]
    fn the_damped_law_integrates_the_error_and_damps_the_force_rate() {
        let mut p = params();
        p.law = Law::Damped;
        p.ki = -0.02;
        p.kd = -0.001;
        let mut a = Admittance::new(&p, 0);
        // A constant 1 N short of the set-point (f_z = −9 N): the integral grows by e·dt each
        // 10 ms; no rate.
        let v0 = a.step(&at(0, -9.0)).unwrap().twist[2];
        assert!((v0 - (-0.03 * -1.0)).abs() < 1e-12, "{v0}");
        let v1 = a.step(&at(10, -9.0)).unwrap().twist[2];
        // e = −1 N for 10 ms, then 20 ms: ∫e = −0.01, −0.02 N·s.
        assert!((v1 - (0.03 + -0.02 * -0.01)).abs() < 1e-12, "{v1}");
        let v2 = a.step(&at(20, -9.0)).unwrap().twist[2];
        assert!((v2 - (0.03 + -0.02 * -0.02)).abs() < 1e-12, "{v2}");
        // The force rising by 0.1 N in 10 ms: −K_d·ḟ = 0.001 · 10 = +0.01 towards the surface.
        let mut p = params();
        p.law = Law::Damped;
        p.kd = -0.001;
        let mut a = Admittance::new(&p, 0);
        a.step(&at(0, -10.0));
        let v = a.step(&at(10, -9.9)).unwrap().twist[2];
        assert!((v - (-0.03 * -0.1 + 0.001 * 10.0)).abs() < 1e-9, "{v}");
        // The torques keep eq. 3.
        let t = a.step(&contact([0.0, 0.0, -10.0, 0.01, 0.0, 0.0])).unwrap();
        assert!((t.twist[3] - 0.07).abs() < 1e-12);
    }

    #[test]
    fn the_damped_law_low_passes_the_force_it_regulates() {
        let mut p = params();
        p.law = Law::Damped;
        p.force_cutoff_hz = 5.0;
        let mut a = Admittance::new(&p, 0);
        a.step(&at(0, -10.0));
        // A 2 N step: after one 10 ms sample the filter has moved α = 1 − e^{−2π·5·0.01} of it.
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI * 5.0 * 0.01f64).exp();
        let v = a.step(&at(10, -12.0)).unwrap().twist[2];
        assert!((v - (-0.03 * (-10.0 - (-10.0 - 2.0 * alpha)))).abs() < 1e-12, "{v}");
        // The paper's law refuses the damped law's keys.
        let mut q = params();
        q.ki = -0.1;
        assert_eq!(q.validate().unwrap_err().0, "law");
    }

    /// A contact state at `t_ms` with tilt torques `tau` and S rotated by `angle` about its x axis.
    fn tilted(t_ms: u64, tau: [f64; 2], angle: f64) -> ContactState {
        let mut c = at(t_ms, -10.0);
        c.wrench_s[3] = tau[0];
        c.wrench_s[4] = tau[1];
        let (s, co) = (angle / 2.0).sin_cos();
        c.orientation_g = [s, 0.0, 0.0, co];
        c
    }

    #[test]
    fn the_damped_law_low_passes_the_tilt_torques() {
        let mut p = params();
        p.law = Law::Damped;
        p.torque_cutoff_hz = 2.0;
        let mut a = Admittance::new(&p, 0);
        a.step(&tilted(0, [0.0, 0.0], 0.0));
        // A 0.1 N·m step about x: after one 10 ms sample, α = 1 − e^{−2π·2·0.01} of it, times K_xy.
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI * 2.0 * 0.01f64).exp();
        let w = a.step(&tilted(10, [0.1, 0.0], 0.0)).unwrap().twist;
        assert!((w[3] - (-7.0 * (0.0 - 0.1 * alpha))).abs() < 1e-12, "{w:?}");
        assert_eq!(w[4], 0.0);
    }

    #[test]
    fn the_curvature_feed_forward_keeps_a_steady_turn_without_a_torque_error() {
        let mut p = params();
        p.law = Law::Damped;
        p.curvature_ff = 0.8;
        p.curvature_tau_s = 0.2;
        let mut a = Admittance::new(&p, 0);
        // S turns at 0.1 rad/s about its own x axis (a surface curving under a moving tool), no torque.
        let rate = 0.1;
        let mut w = [0.0; 6];
        for k in 0..300u64 {
            w = a.step(&tilted(10 * k, [0.0, 0.0], rate * 0.01 * k as f64)).unwrap().twist;
        }
        // After 3 s ≫ τ the averaged rate is the true one: the command is ff · rate about x.
        assert!((w[3] - 0.8 * rate).abs() < 1e-6, "{w:?}");
        assert!(w[4].abs() < 1e-9, "{w:?}");
        // An orientation that is not a rotation (all zeros) feeds nothing forward, and no NaN.
        let mut b = Admittance::new(&p, 0);
        for k in 0..3u64 {
            let mut c = tilted(10 * k, [0.0, 0.0], 0.0);
            c.orientation_g = [0.0; 4];
            let t = b.step(&c).unwrap().twist;
            assert!(t.iter().all(|x| x.is_finite()) && t[3] == 0.0, "{t:?}");
        }
    }

    #[test]
    fn the_damped_laws_new_keys_are_checked_by_name() {
        let mut p = params();
        p.law = Law::Damped;
        p.curvature_ff = 1.5;
        assert_eq!(p.validate().unwrap_err().0, "curvature_ff");
        p.curvature_ff = 0.5;
        p.torque_cutoff_hz = -1.0;
        assert_eq!(p.validate().unwrap_err().0, "torque_cutoff_hz");
        let mut q = params();
        q.torque_cutoff_hz = 2.0;
        assert_eq!(q.validate().unwrap_err().0, "law", "the paper's law has no torque filter");
    }

    /// A gain or set-point of the wrong sign reverses the force loop on a real arm: refused, with
    /// the convention in the message; so are values no wiping loop can mean.
    #[test]
    fn wrong_signs_and_unphysical_values_are_refused_by_name() {
        assert_eq!(params().validate(), Ok(()));
        type Mutation = fn(&mut AdmittanceParams);
        let cases: [(&str, Mutation); 12] = [
            ("kz", |p| p.kz = 0.03),
            ("kz", |p| p.kz = 0.0),
            ("kxy", |p| p.kxy = 7.0),
            ("fz", |p| p.fz = 10.0),
            ("fz", |p| p.fz = 0.0),
            ("kxy", |p| p.kxy = -1e308),
            ("kz", |p| p.kz = -5.0),
            ("gains", |p| p.gains = Some([0.0, 0.0, -0.03, 7.0, -7.0, 0.0])),
            ("gains", |p| p.gains = Some([0.0, 0.0, -3.0, -7.0, -7.0, 0.0])),
            ("setpoint", |p| p.setpoint = Some([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])),
            ("max_linear", |p| p.max_linear = 1e308),
            ("kd", |p| {
                p.law = Law::Damped;
                p.kd = 0.002
            }),
        ];
        for (field, mutate) in cases {
            let mut p = params();
            mutate(&mut p);
            let (f, why) = p.validate().unwrap_err();
            assert_eq!(f, field, "{why}");
        }
        let mut p = params();
        p.kz = 0.03;
        let why = p.validate().unwrap_err().1;
        assert!(why.contains("f_z < 0") && why.contains("negative"), "the convention is in the message: {why}");
        // kxy = 0 (no alignment) and the tuned damped law's negative ki, kd are accepted.
        let mut p = params();
        p.kxy = 0.0;
        assert_eq!(p.validate(), Ok(()));
        p.law = Law::Damped;
        (p.ki, p.kd) = (-0.02, -0.002);
        assert_eq!(p.validate(), Ok(()));
    }
}
