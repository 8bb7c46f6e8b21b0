//! ik_solver stage (paper eq. 1–2).
//!
//! 1. Task selection (eq. 1): `ˢu = Ω ˢu_motion + (I − Ω) ˢu_force`, Ω from the motion twist.
//! 2. The S-frame twist is expressed in G: `ᴳẋ = [ᴳR_S v; ᴳR_S ω]` (same point, the contact
//!    point).
//! 3. `q̇ = J⁺ ẋ` (eq. 2) for the contact point, by damped least squares
//!    `q̇ = Jᵀ (J Jᵀ + λ² I)⁻¹ ẋ` whose damping rises only near singularities:
//!    `λ² = λ_max² (1 − (σ_min/ε)²)` when the smallest singular value σ_min < ε, else 0.
//! 4. For redundant arms (n > 6), a posture term in the null space:
//!    `q̇ += (I − J⁺J) k (q_posture − q)`, secondary to the task: it is shrunk first when the
//!    sum would exceed a velocity limit; joints near a position limit are pushed away from it.
//! 5. Joint position limits are never crossed: a joint that would pass `limit − margin` within
//!    the look-ahead horizon is held to the velocity that just reaches it, and the task is
//!    re-solved with the remaining joints.
//! 6. Joint velocity limits by uniform scaling of the whole vector (its direction is kept).
//!
//! Allocation-free per step: all buffers are sized at construction.

use cabwipe_interfaces::{ForceTwist, Header, JointState, JointVelocityCommand, MotionTwist, MAX_JOINTS};
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::{Chain, ChainWorkspace};
use cabwipe_params::non_negative;
use nalgebra::{DVector, Isometry3, Matrix6, Matrix6xX, Vector3, Vector6};
use serde::Deserialize;

/// Parameters (the manifest's `[ik_solver]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IkParams {
    /// Maximum damping λ_max.
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// Singular-value threshold ε below which damping starts.
    #[serde(default = "default_threshold")]
    pub singular_threshold: f64,
    /// Null-space posture gain k (1/s); used only when n > 6.
    #[serde(default = "default_posture_gain")]
    pub posture_gain: f64,
    /// Distance kept from the URDF position limits (rad or m).
    #[serde(default = "default_margin")]
    pub limit_margin: f64,
    /// Look-ahead horizon for the position limits (s); covers the control period and the servo's
    /// response.
    #[serde(default = "default_horizon")]
    pub limit_horizon: f64,
    /// Redundant arms: within this distance of a position limit (inside the margin), the
    /// null-space term pushes the joint away from it (rad or m; 0 disables).
    #[serde(default = "default_limit_zone")]
    pub limit_zone: f64,
    /// Fraction of the URDF velocity limits the solver may use.
    #[serde(default = "default_velocity_scale")]
    pub velocity_scale: f64,
}

fn default_damping() -> f64 {
    0.05
}
fn default_threshold() -> f64 {
    0.05
}
fn default_posture_gain() -> f64 {
    0.5
}
fn default_margin() -> f64 {
    0.05
}
fn default_horizon() -> f64 {
    0.05
}
fn default_limit_zone() -> f64 {
    0.3
}
fn default_velocity_scale() -> f64 {
    0.8
}

impl Default for IkParams {
    fn default() -> Self {
        IkParams {
            damping: default_damping(),
            singular_threshold: default_threshold(),
            posture_gain: default_posture_gain(),
            limit_margin: default_margin(),
            limit_horizon: default_horizon(),
            limit_zone: default_limit_zone(),
            velocity_scale: default_velocity_scale(),
        }
    }
}

impl IkParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        non_negative("damping", self.damping)?;
        non_negative("posture_gain", self.posture_gain)?;
        cabwipe_params::within("posture_gain", self.posture_gain, 0.0, 1e4, "1/s")?;
        non_negative("limit_margin", self.limit_margin)?;
        non_negative("limit_zone", self.limit_zone)?;
        if !(self.singular_threshold > 0.0 && self.singular_threshold.is_finite()) {
            return Err(("singular_threshold", "must be positive".into()));
        }
        if !(self.limit_horizon > 0.0 && self.limit_horizon.is_finite()) {
            return Err(("limit_horizon", "must be positive".into()));
        }
        if !(self.velocity_scale > 0.0 && self.velocity_scale <= 1.0) {
            return Err(("velocity_scale", format!("must be in (0, 1], got {}", self.velocity_scale)));
        }
        Ok(())
    }
}

/// Bits of [`JointVelocityCommand::limited`] set by the solver.
pub use cabwipe_interfaces::{
    COMMAND_LIMITED_POSITION as LIMITED_POSITION, COMMAND_LIMITED_VELOCITY as LIMITED_VELOCITY,
};

/// The ik_solver stage.
#[derive(Debug, Clone)]
pub struct IkSolver {
    chain: Chain,
    ws: ChainWorkspace,
    n_t_s: Isometry3<f64>,
    p: IkParams,
    posture: DVector<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    vmax: DVector<f64>,
    jac: Matrix6xX<f64>,
    jac_free: Matrix6xX<f64>,
    qdot: DVector<f64>,
    z: DVector<f64>,
    null: DVector<f64>,
    held: Vec<bool>,
    seq: u64,
    generation: u32,
    /// Inputs rejected (non-finite values, wrong joint count).
    pub rejected: u64,
    /// λ² used in the last step (for diagnostics and tests).
    pub last_damping_sq: f64,
}

impl IkSolver {
    /// `posture` (chain order) is the null-space target for redundant arms.
    pub fn new(
        chain: Chain,
        tool: &ToolParams,
        posture: &[f64],
        p: &IkParams,
        generation: u32,
    ) -> Result<Self, String> {
        let n = chain.dof();
        if n > MAX_JOINTS {
            return Err(format!("the chain has {n} joints; messages carry at most {MAX_JOINTS}"));
        }
        if posture.len() != n {
            return Err(format!("posture has {} values, the chain {n} joints", posture.len()));
        }
        let lower = DVector::from_iterator(n, chain.limits().map(|l| l.lower + p.limit_margin));
        let upper = DVector::from_iterator(n, chain.limits().map(|l| l.upper - p.limit_margin));
        let vmax = DVector::from_iterator(n, chain.limits().map(|l| l.velocity * p.velocity_scale));
        Ok(IkSolver {
            ws: chain.workspace(),
            jac: chain.jacobian_buffer(),
            jac_free: chain.jacobian_buffer(),
            n_t_s: tool.n_t_s(),
            chain,
            p: p.clone(),
            posture: DVector::from_column_slice(posture),
            lower,
            upper,
            vmax,
            qdot: DVector::zeros(n),
            z: DVector::zeros(n),
            null: DVector::zeros(n),
            held: vec![false; n],
            seq: 0,
            generation,
            rejected: 0,
            last_damping_sq: 0.0,
        })
    }

    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Eq. 1: the selected S-frame twist.
    pub fn select(motion: &MotionTwist, force: &ForceTwist) -> [f64; 6] {
        let mut u = [0.0; 6];
        for (i, ui) in u.iter_mut().enumerate() {
            let w = motion.selection[i];
            *ui = w * motion.twist[i] + (1.0 - w) * force.twist[i];
        }
        u
    }

    /// One step.
    pub fn step(&mut self, js: &JointState, force: &ForceTwist, motion: &MotionTwist) -> Option<JointVelocityCommand> {
        let n = self.dof();
        let ok = js.count as usize == n
            && js.position[..n].iter().all(|v| v.is_finite())
            && force.twist.iter().chain(motion.twist.iter()).chain(motion.selection.iter()).all(|v| v.is_finite());
        if !ok {
            self.rejected += 1;
            return None;
        }
        let q = &js.position[..n];
        let u = Self::select(motion, force);
        let t_gn = self.chain.forward(q, &mut self.ws)?;
        let r_gs = (t_gn * self.n_t_s).rotation;
        let v = r_gs * Vector3::new(u[0], u[1], u[2]);
        let w = r_gs * Vector3::new(u[3], u[4], u[5]);
        let xdot = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        self.chain.jacobian(&self.ws, &self.n_t_s.translation.vector, &mut self.jac)?;
        let limited = self.solve(q, &xdot);
        let mut out = JointVelocityCommand {
            // Both twists descend from the same sample when the graph pairs them; otherwise the
            // newer one is the command's lineage.
            header: Header::descend(
                self.seq,
                self.generation,
                if motion.header.source_seq >= force.header.source_seq { &motion.header } else { &force.header },
            ),
            joint_state_seq: js.header.seq,
            force_twist_seq: force.header.seq,
            motion_twist_seq: motion.header.seq,
            count: n as u32,
            limited,
            ..Default::default()
        };
        out.velocity[..n].copy_from_slice(self.qdot.as_slice());
        self.seq += 1;
        Some(out)
    }

    /// Solves for `self.qdot` from `self.jac` and returns the `LIMITED_*` bits.
    fn solve(&mut self, q: &[f64], xdot: &Vector6<f64>) -> u32 {
        let n = self.dof();
        self.held.iter_mut().for_each(|h| *h = false);
        let mut flags = 0;
        let h = self.p.limit_horizon;
        for _ in 0..=n {
            // Residual task after the held joints' contribution.
            let mut x = *xdot;
            self.jac_free.copy_from(&self.jac);
            for i in 0..n {
                if self.held[i] {
                    x -= self.jac.column(i) * self.qdot[i];
                    self.jac_free.column_mut(i).fill(0.0);
                }
            }
            // A = J Jᵀ as a sum of column outer products: no temporary matrices.
            let mut a = Matrix6::zeros();
            for c in self.jac_free.column_iter() {
                a.ger(1.0, &c, &c, 1.0);
            }
            let sigma_min_sq = a.symmetric_eigenvalues().min().max(0.0);
            let eps_sq = self.p.singular_threshold * self.p.singular_threshold;
            let lambda_sq = if sigma_min_sq < eps_sq {
                self.p.damping * self.p.damping * (1.0 - sigma_min_sq / eps_sq)
            } else {
                0.0
            };
            self.last_damping_sq = lambda_sq;
            let reg = a + Matrix6::identity() * lambda_sq.max(1e-12);
            let chol = match reg.cholesky() {
                Some(c) => c,
                None => {
                    self.qdot.fill(0.0);
                    return flags | LIMITED_POSITION;
                }
            };
            let y = chol.solve(&x);
            // q̇_free = J_freeᵀ y
            for i in 0..n {
                if !self.held[i] {
                    self.qdot[i] = self.jac_free.column(i).dot(&y);
                }
            }
            self.add_posture(q, &chol);
            let changed = self.hold_at_limits(q, h);
            if changed {
                flags |= LIMITED_POSITION;
            } else {
                break;
            }
        }
        // Velocity limits: uniform scaling keeps the direction of q̇ (and so of the task motion).
        let mut s: f64 = 1.0;
        for i in 0..n {
            let a = self.qdot[i].abs();
            if a > self.vmax[i] {
                s = s.min(self.vmax[i] / a);
            }
        }
        if s < 1.0 {
            self.qdot *= s;
            flags |= LIMITED_VELOCITY;
        }
        flags
    }
    /// The null-space posture pull (n > 6), with a push away from near position limits, added
    /// to `self.qdot` shrunk first so that task + posture fit the velocity limits.
    fn add_posture(&mut self, q: &[f64], chol: &nalgebra::Cholesky<f64, nalgebra::U6>) {
        let n = self.dof();
        self.null.fill(0.0);
        if n > 6 && self.p.posture_gain > 0.0 {
            for i in 0..n {
                // Posture pull plus a push away from a position limit closer than
                // `limit_zone`, capped at a fifth of the joint's velocity limit.
                let cap = 0.2 * self.vmax[i];
                let zone = self.p.limit_zone;
                let mut push = 0.0;
                if zone > 0.0 {
                    let (du, dl) = (self.upper[i] - q[i], q[i] - self.lower[i]);
                    if du < zone {
                        push -= cap * (1.0 - du.max(0.0) / zone);
                    }
                    if dl < zone {
                        push += cap * (1.0 - dl.max(0.0) / zone);
                    }
                }
                let pull = self.p.posture_gain * (self.posture[i] - q[i]);
                self.z[i] = if self.held[i] { 0.0 } else { (pull + push).clamp(-cap, cap) };
            }
            // (I − J⁺J) z = z − Jᵀ (JJᵀ + λ²I)⁻¹ J z
            let jz: Vector6<f64> = &self.jac_free * &self.z;
            let yz = chol.solve(&jz);
            for i in 0..n {
                if !self.held[i] {
                    self.null[i] = self.z[i] - self.jac_free.column(i).dot(&yz);
                }
            }
            // The posture is secondary: shrink it first so that task + posture fits the
            // velocity limits, before the task itself is ever scaled.
            let mut s_null: f64 = 1.0;
            for i in 0..n {
                let (t, v, m) = (self.qdot[i], self.null[i], self.vmax[i]);
                if (t + v).abs() > m && v != 0.0 {
                    // largest s in [0, 1] with |t + s v| <= m (0 when the task alone exceeds m)
                    let s_i = if t.abs() >= m { 0.0 } else { ((m * v.signum() - t) / v).clamp(0.0, 1.0) };
                    s_null = s_null.min(s_i);
                }
            }
            for i in 0..n {
                self.qdot[i] += s_null * self.null[i];
            }
        }
    }

    /// Position limits: holds any joint that would pass its margin within the horizon `h`;
    /// whether one was newly held.
    fn hold_at_limits(&mut self, q: &[f64], h: f64) -> bool {
        let n = self.dof();
        // Position limits: hold any joint that would pass its margin within the horizon.
        let mut changed = false;
        for i in 0..n {
            if self.held[i] {
                continue;
            }
            let next = q[i] + self.qdot[i] * h;
            if next > self.upper[i] && self.qdot[i] > 0.0 {
                self.held[i] = true;
                self.qdot[i] = ((self.upper[i] - q[i]) / h).max(0.0);
                changed = true;
            } else if next < self.lower[i] && self.qdot[i] < 0.0 {
                self.held[i] = true;
                self.qdot[i] = ((self.lower[i] - q[i]) / h).min(0.0);
                changed = true;
            }
        }
        changed
    }
}

#[cfg(test)]
mod tests;
