//! The tool's gravity wrench identified by linear least squares over static poses — the standard
//! gravity-compensation identification (e.g. Kubus, Kröger & Wahl, "On-line estimation of inertial
//! parameters using a recursive total least-squares approach", IROS 2008, its static part).
//!
//! At rest, the sensor in frame F measures the tool's weight plus its own bias:
//!
//! ```text
//! f = m g_F + b_f                 g_F = R_GFᵀ g_G  (gravity in F)
//! τ = (m c) × g_F + b_τ = −[g_F]× (m c) + b_τ
//! ```
//!
//! linear in x = (m, b_f) for the forces and in y = (p = m c, b_τ) for the torques: two separate
//! problems (no unknown is shared), solved by SVD; c = p / m. A sensor's bias drifts (a strain
//! gauge warming up: ~mN/s); the bias is modelled as b + ḃ (t − t_end), its drift identified
//! from the start pose sampled again at the end, and the bias reported is the one at the end. The mass needs two different
//! gravity directions in F; the centre of mass needs three whose differences are not parallel
//! (a gravity direction leaves p's component along it unseen). The condition numbers reported are
//! of the column-scaled regressors (each column to unit norm: the units of m and b differ).

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};

/// One static pose: the sensor's orientation in G, the wrench it measured (mean, F frame) and
/// when (s, any origin).
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub r_gf: UnitQuaternion<f64>,
    pub wrench: [f64; 6],
    pub t: f64,
}

/// The identified tool and bias, and how well the poses determined them.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Identified {
    /// kg
    pub mass: f64,
    /// Centre of mass in F (m).
    pub com: [f64; 3],
    /// The sensor's bias `[fx, fy, fz, tx, ty, tz]` (N, N·m), in F, at the last sample.
    pub bias: [f64; 6],
    /// Its drift (N/s, N·m/s).
    pub drift: [f64; 6],
    /// Condition numbers of the force and the torque problems (column-scaled).
    pub condition_force: f64,
    pub condition_torque: f64,
    /// RMS of the fit's residuals: force (N), torque (N·m).
    pub residual_force_rms: f64,
    pub residual_torque_rms: f64,
    /// Per pose: the norm of its force and torque residuals.
    pub residuals: Vec<[f64; 2]>,
}

/// Poses that cannot determine the tool, by name.
#[derive(Debug, Clone, PartialEq)]
pub enum IdentError {
    TooFewPoses(usize),
    IllConditioned { problem: &'static str, condition: f64, near: Vec<(usize, usize, f64)> },
    NoMass(f64),
}

/// Above this (column-scaled) condition number the poses are refused: a 0.35 N noise would move
/// the answer by more than the accuracy asked of it.
pub const MAX_CONDITION: f64 = 50.0;

/// Gravity directions closer than this (degrees) are named as near-duplicates when refusing.
const NEAR_DEG: f64 = 10.0;

impl std::fmt::Display for IdentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IdentError::TooFewPoses(n) => {
                write!(f, "{n} poses: at least 3 with different wrist orientations, and the first again at the end, are needed")
            }
            IdentError::IllConditioned { problem, condition, near } => {
                write!(f, "the poses are ill-conditioned for the {problem}: condition number {condition:.3e} (at most {MAX_CONDITION})")?;
                if near.is_empty() {
                    write!(
                        f,
                        "; the gravity directions in F lie (nearly) in one plane: tilt the wrist about a second axis"
                    )
                } else {
                    let pairs: Vec<String> =
                        near.iter().map(|(a, b, deg)| format!("{a} and {b} ({deg:.1}° apart)")).collect();
                    write!(f, "; poses with nearly the same gravity direction in F: {}", pairs.join(", "))
                }
            }
            IdentError::NoMass(m) => {
                write!(f, "the identified mass is {m:.4} kg: no tool weighs on the sensor, or gravity is mis-set")
            }
        }
    }
}

/// Gravity in F for the sensor's orientation `r_gf`.
pub fn gravity_in_f(r_gf: &UnitQuaternion<f64>, gravity_g: &Vector3<f64>) -> Vector3<f64> {
    r_gf.inverse() * gravity_g
}

fn skew(v: &Vector3<f64>) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The two regressors (force: 3N×7 for (m, b_f, ḃ_f); torque: 3N×9 for (p, b_τ, ḃ_τ)) of
/// gravity directions in F at times `t` (relative to the last sample).
pub fn regressors(g_f: &[Vector3<f64>], t: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = g_f.len();
    let (mut a, mut b) = (DMatrix::zeros(3 * n, 7), DMatrix::zeros(3 * n, 9));
    for (k, g) in g_f.iter().enumerate() {
        let s = -skew(g);
        for i in 0..3 {
            a[(3 * k + i, 0)] = g[i];
            a[(3 * k + i, 1 + i)] = 1.0;
            a[(3 * k + i, 4 + i)] = t[k];
            for j in 0..3 {
                b[(3 * k + i, j)] = s[(i, j)];
            }
            b[(3 * k + i, 3 + i)] = 1.0;
            b[(3 * k + i, 6 + i)] = t[k];
        }
    }
    (a, b)
}

/// Condition number of `a` with its columns scaled to unit norm (∞ when rank-deficient).
pub fn scaled_condition(a: &DMatrix<f64>) -> f64 {
    let mut s = a.clone();
    for mut c in s.column_iter_mut() {
        let n = c.norm();
        if n > 0.0 {
            c /= n;
        }
    }
    let sv = s.singular_values();
    let (max, min) = (sv.max(), sv.min());
    if min <= max * 1e-12 {
        f64::INFINITY
    } else {
        max / min
    }
}

/// Whether gravity directions `g_f` at times `t` determine the tool (and the drift): the
/// refusal names the problem, its condition number and the near-duplicate poses.
pub fn check_conditioning(g_f: &[Vector3<f64>], t: &[f64]) -> Result<(f64, f64), IdentError> {
    if g_f.len() < 4 {
        return Err(IdentError::TooFewPoses(g_f.len()));
    }
    let (a, b) = regressors(g_f, t);
    let (ca, cb) = (scaled_condition(&a), scaled_condition(&b));
    for (problem, c) in [("mass and force bias", ca), ("centre of mass and torque bias", cb)] {
        if c.is_nan() || c > MAX_CONDITION {
            return Err(IdentError::IllConditioned { problem, condition: c, near: near_duplicates(g_f) });
        }
    }
    Ok((ca, cb))
}

/// Pairs of poses whose gravity directions in F are within [`NEAR_DEG`].
fn near_duplicates(g_f: &[Vector3<f64>]) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    for i in 0..g_f.len() {
        for j in i + 1..g_f.len() {
            let deg = g_f[i].angle(&g_f[j]).to_degrees();
            if deg < NEAR_DEG {
                out.push((i, j, deg));
            }
        }
    }
    out
}

fn solve(a: &DMatrix<f64>, y: &DVector<f64>) -> DVector<f64> {
    a.clone().svd(true, true).solve(y, 1e-12).expect("SVD with U and V")
}

/// The tool and bias that best explain `samples` under gravity `gravity_g` (in G).
pub fn identify(samples: &[Sample], gravity_g: &Vector3<f64>) -> Result<Identified, IdentError> {
    let g_f: Vec<Vector3<f64>> = samples.iter().map(|s| gravity_in_f(&s.r_gf, gravity_g)).collect();
    let end = samples.iter().map(|s| s.t).fold(f64::NEG_INFINITY, f64::max);
    let t: Vec<f64> = samples.iter().map(|s| s.t - end).collect();
    let (condition_force, condition_torque) = check_conditioning(&g_f, &t)?;
    let (a, b) = regressors(&g_f, &t);
    let n = samples.len();
    let fy = DVector::from_iterator(3 * n, samples.iter().flat_map(|s| s.wrench[..3].to_vec()));
    let ty = DVector::from_iterator(3 * n, samples.iter().flat_map(|s| s.wrench[3..].to_vec()));
    let (x, y) = (solve(&a, &fy), solve(&b, &ty));
    let mass = x[0];
    if mass.is_nan() || mass <= 1e-3 {
        return Err(IdentError::NoMass(mass));
    }
    let (rf, rt) = (&a * &x - &fy, &b * &y - &ty);
    let residuals = (0..n).map(|k| [rf.rows(3 * k, 3).norm(), rt.rows(3 * k, 3).norm()]).collect();
    Ok(Identified {
        mass,
        com: [y[0] / mass, y[1] / mass, y[2] / mass],
        bias: [x[1], x[2], x[3], y[3], y[4], y[5]],
        drift: [x[4], x[5], x[6], y[6], y[7], y[8]],
        condition_force,
        condition_torque,
        residual_force_rms: (rf.norm_squared() / (3 * n) as f64).sqrt(),
        residual_torque_rms: (rt.norm_squared() / (3 * n) as f64).sqrt(),
        residuals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cabwipe_kinematics::tool::ToolParams;

    const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

    fn orientations() -> Vec<UnitQuaternion<f64>> {
        let mut v = vec![UnitQuaternion::identity()];
        for (axis, angle) in [(Vector3::x(), 0.6), (Vector3::x(), -0.6), (Vector3::y(), 0.7), (Vector3::y(), -0.5)] {
            v.push(UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle));
        }
        v.push(UnitQuaternion::from_euler_angles(0.4, 0.3, 1.2));
        v.push(v[0]); // the first pose again at the end: the drift
        v
    }

    /// The measured wrench, computed independently of the identification: the kinematics
    /// crate's weight wrench of a tool (which the frame_transform stage subtracts), plus a bias.
    fn measured(tool: &ToolParams, r: &UnitQuaternion<f64>, bias: &[f64; 6]) -> [f64; 6] {
        let w = tool.weight_wrench_f(r, &G);
        std::array::from_fn(|i| w[i] + bias[i])
    }

    fn tool(mass: f64, com: [f64; 3]) -> ToolParams {
        ToolParams { mass, com, ..toml_tool() }
    }

    fn toml_tool() -> ToolParams {
        toml::from_str("sensor = { xyz = [0.0, 0.0, 0.02] }\ncontact = { xyz = [0.0, 0.0, 0.11] }\nmass = 0.0\ncom = [0.0, 0.0, 0.0]")
            .unwrap()
    }

    #[test]
    fn exact_data_gives_back_the_tool_the_bias_and_its_drift() {
        let (t, bias) = (tool(0.3, [0.004, -0.002, 0.05]), [1.2, -0.8, 2.5, 0.03, -0.02, 0.01]);
        let drift = [0.002, -0.002, 0.004, 1e-5, 0.0, -2e-5];
        let rs = orientations();
        let end = 3.0 * (rs.len() - 1) as f64;
        let s: Vec<Sample> = rs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let tk = 3.0 * k as f64;
                let b: [f64; 6] = std::array::from_fn(|i| bias[i] + drift[i] * (tk - end));
                Sample { r_gf: *r, wrench: measured(&t, r, &b), t: tk }
            })
            .collect();
        let id = identify(&s, &G).unwrap();
        for i in 0..6 {
            assert!((id.drift[i] - drift[i]).abs() < 1e-10, "{id:?}");
        }
        assert!((id.mass - 0.3).abs() < 1e-10, "{id:?}");
        for i in 0..3 {
            assert!((id.com[i] - t.com[i]).abs() < 1e-10, "{id:?}");
        }
        for i in 0..6 {
            assert!((id.bias[i] - bias[i]).abs() < 1e-10, "{id:?}");
        }
        assert!(id.residual_force_rms < 1e-10 && id.residual_torque_rms < 1e-12);
    }

    #[test]
    fn noise_moves_the_answer_by_what_least_squares_predicts() {
        // 0.35 N / 0.005 N·m per sample averaged over 100 samples: ~0.035 N per pose; with six
        // poses the mass is within a few grams, the CoM within a millimetre.
        let (t, bias) = (tool(0.3, [0.0, 0.0, 0.05]), [0.0; 6]);
        let mut rng = 12345u64;
        let mut noise = |std: f64| {
            // A sum of 12 uniforms: close enough to Gaussian for a bound.
            let mut s = 0.0;
            for _ in 0..12 {
                rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                s += (rng >> 11) as f64 / (1u64 << 53) as f64;
            }
            (s - 6.0) * std
        };
        let s: Vec<Sample> = orientations()
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let w = measured(&t, r, &bias);
                let wrench = std::array::from_fn(|i| w[i] + noise(if i < 3 { 0.035 } else { 0.0005 }));
                Sample { r_gf: *r, wrench, t: 3.0 * k as f64 }
            })
            .collect();
        let id = identify(&s, &G).unwrap();
        assert!((id.mass - 0.3).abs() < 0.006, "{id:?}");
        assert!((Vector3::from(id.com) - Vector3::from(t.com)).norm() < 0.002, "{id:?}");
    }

    #[test]
    fn poses_about_one_axis_are_refused_by_name() {
        // Rotations about F's z only: gravity stays along z in F; the mass and bias are confounded.
        let t = tool(0.3, [0.0, 0.0, 0.05]);
        let s: Vec<Sample> = [0.0, 0.5, 1.0, 1.5, 0.0]
            .iter()
            .enumerate()
            .map(|(k, a)| {
                let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), *a);
                Sample { r_gf: r, wrench: measured(&t, &r, &[0.0; 6]), t: k as f64 }
            })
            .collect();
        let e = identify(&s, &G).unwrap_err();
        let IdentError::IllConditioned { problem, condition, ref near } = e else { panic!("{e:?}") };
        assert_eq!(problem, "mass and force bias");
        assert!(condition > MAX_CONDITION);
        assert_eq!(near.len(), 10, "every pair: the same direction");
        assert!(e.to_string().contains("0 and 1 (0.0° apart)"), "{e}");
        assert_eq!(identify(&s[..3], &G).unwrap_err(), IdentError::TooFewPoses(3));
    }

    #[test]
    fn the_force_regressor_matches_the_weight_wrench_by_finite_parts() {
        // Column 0 of the force regressor is ∂f/∂m, columns 0..3 of the torque one ∂τ/∂p:
        // checked against differences of the weight wrench.
        let r = UnitQuaternion::from_euler_angles(0.3, -0.7, 0.2);
        let g = gravity_in_f(&r, &G);
        let (a, b) = regressors(&[g], &[0.0]);
        let (m, h) = (0.4, 1e-6);
        let base = tool(m, [0.01, 0.02, 0.03]).weight_wrench_f(&r, &G);
        let dm = tool(m + h, [0.01, 0.02, 0.03]).weight_wrench_f(&r, &G);
        for i in 0..3 {
            assert!(((dm[i] - base[i]) / h - a[(i, 0)]).abs() < 1e-6);
        }
        for j in 0..3 {
            let mut c = [0.01, 0.02, 0.03];
            c[j] += h / m; // p_j += h
            let w = tool(m, c).weight_wrench_f(&r, &G);
            for i in 0..3 {
                assert!(((w[3 + i] - base[3 + i]) / h - b[(i, j)]).abs() < 1e-6, "{i} {j}");
            }
        }
    }
}
