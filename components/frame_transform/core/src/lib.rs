//! frame_transform stage (paper eq. 5–9).
//!
//! From the joint state: the flange pose `(ᴳp_N, ᴳR_N) = f(q)` (eq. 5) and the contact point
//! `ᴳp_S = ᴳp_N + ᴳR_N ᴺp_S` (eq. 6). From the raw wrench in F: the tool's weight (its mass and
//! centre of mass, turned with the current orientation of F) and the sensor bias (tared out of
//! contact at start-up) are taken out, and the wrench is moved to the contact frame S (eq. 8–9) in
//! the general case where F and S are rotated with respect to each other:
//!
//! `ˢf = ˢR_F ᶠf`, `ˢτ = ˢR_F (ᶠτ + ᶠp_{F/S} × ᶠf)`, with `ᶠp_{F/S} = −ᶠp_S` the position of F
//! relative to S. For aligned frames this is the paper's `ˢP_F` of eq. 9.

use cabwipe_interfaces::{ContactState, Header, JointState, RawWrench, CONTACT_FLAG_TARED};
use cabwipe_kinematics::tool::ToolParams;
use cabwipe_kinematics::{Chain, ChainWorkspace};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;

/// Parameters (the manifest's `[frame_transform]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrameTransformParams {
    /// Number of out-of-contact samples averaged at start-up to estimate the sensor bias
    /// (0: no tare, use `bias`).
    #[serde(default = "default_tare_samples")]
    pub tare_samples: u32,
    /// Known sensor bias in F, subtracted when `tare_samples = 0`.
    #[serde(default)]
    pub bias: [f64; 6],
    /// Gravity in G (m/s²), for the tool-weight compensation.
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Compensate the tool's weight (mass and centre of mass from `[tool]`).
    #[serde(default = "default_true")]
    pub compensate_weight: bool,
    /// The start-up sign check: over the tare, the tool's weight must read along gravity — the
    /// mean measured force along the predicted weight at least (1 − `weight_check_tolerance`) ×
    /// its size — or the stage stops with a named error before publishing a tared sample (a
    /// sensor frame turned over would reverse the force loop). Unset: on for the real-device
    /// sensor backends whose readings carry the tool's weight (`netft` without `box_bias`,
    /// `ros1_wrench`, `ros2_wrench`), off for `sim`, `replay` and `ur_rtde` (the controller takes
    /// the payload out). Needs a tool of at least 0.05 kg; `false` is the override.
    #[serde(default)]
    pub weight_check: Option<bool>,
    /// How much of the tool's weight the reading may lack along gravity (0–2; 1: any positive
    /// reading along it passes, the default, for a sensor whose zero offset is not known).
    #[serde(default = "default_weight_tolerance")]
    pub weight_check_tolerance: f64,
}

fn default_weight_tolerance() -> f64 {
    1.0
}

/// The lightest tool whose weight the start-up sign check judges (kg): below it a sensor's
/// offset decides.
pub const WEIGHT_CHECK_MIN_MASS: f64 = 0.05;

fn default_tare_samples() -> u32 {
    50
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}
fn default_true() -> bool {
    true
}

impl Default for FrameTransformParams {
    fn default() -> Self {
        FrameTransformParams {
            tare_samples: default_tare_samples(),
            bias: [0.0; 6],
            gravity: default_gravity(),
            compensate_weight: true,
            weight_check: None,
            weight_check_tolerance: default_weight_tolerance(),
        }
    }
}

impl FrameTransformParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !self.bias.iter().all(|v| v.is_finite()) {
            return Err(("bias", "must be finite".into()));
        }
        if !self.gravity.iter().all(|v| v.is_finite()) {
            return Err(("gravity", "must be finite".into()));
        }
        cabwipe_params::within("weight_check_tolerance", self.weight_check_tolerance, 0.0, 2.0, "")?;
        Ok(())
    }
}

/// Moves a wrench given at F in F coordinates to S in S coordinates; `s_t_f` is the pose of F in S.
pub fn wrench_f_to_s(s_t_f: &Isometry3<f64>, w_f: &[f64; 6]) -> [f64; 6] {
    let f_f = Vector3::new(w_f[0], w_f[1], w_f[2]);
    let t_f = Vector3::new(w_f[3], w_f[4], w_f[5]);
    let r = s_t_f.rotation;
    let f_s = r * f_f;
    // Moment about S = moment about F + (p_F − p_S) × f, all in S coordinates.
    let p_fs = s_t_f.translation.vector; // position of F relative to S, in S
    let t_s = r * t_f + p_fs.cross(&f_s);
    [f_s.x, f_s.y, f_s.z, t_s.x, t_s.y, t_s.z]
}

/// What a restarted frame_transform takes over from its predecessor: the bias it tared.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResumeState {
    /// In F, `[fx, fy, fz, tx, ty, tz]`.
    pub bias: [f64; 6],
}

/// The frame_transform stage.
#[derive(Debug, Clone)]
pub struct FrameTransform {
    chain: Chain,
    ws: ChainWorkspace,
    tool: ToolParams,
    n_t_f: Isometry3<f64>,
    n_t_s: Isometry3<f64>,
    s_t_f: Isometry3<f64>,
    gravity: Vector3<f64>,
    compensate_weight: bool,
    tare_target: u32,
    tare_count: u32,
    tare_sum: [f64; 6],
    /// The predicted weight (F) summed over the tare, for the sign check.
    tare_weight: Vector3<f64>,
    /// The sign check's tolerance when it runs.
    weight_check: Option<f64>,
    /// Why the start-up sign check failed (the stage stops on it).
    pub sign_fault: Option<String>,
    bias: [f64; 6],
    last_joints: Option<JointState>,
    seq: u64,
    generation: u32,
    /// Inputs rejected (non-finite values, wrong joint count).
    pub rejected: u64,
}

impl FrameTransform {
    /// The sign check over the tare just done: why it fails, if it does.
    fn sign_check(&self, tolerance: f64) -> Option<String> {
        let n = self.tare_target as f64;
        let w = self.tare_weight / n;
        // The mean reading: the tared bias is the mean of reading − predicted weight.
        let reading = Vector3::new(self.bias[0], self.bias[1], self.bias[2]) + w;
        let along = reading.dot(&w.normalize());
        let need = (1.0 - tolerance) * w.norm();
        (along < need).then(|| {
            format!(
                "the tool's weight reads against gravity: over the tare the sensor measured {along:.2} N along the \
                 tool's predicted weight ({:.2} N for {} kg, in F: [{:.2}, {:.2}, {:.2}] N), at least {need:.2} N \
                 needed — the sensor's frame ([tool] sensor rpy) or its sign is wrong, which would reverse the \
                 force loop (docs/frames.md); check the mounting and the frame, or set [frame_transform] \
                 weight_check = false to skip this check",
                w.norm(),
                self.tool.mass,
                w.x,
                w.y,
                w.z
            )
        })
    }

    pub fn new(chain: Chain, tool: &ToolParams, p: &FrameTransformParams, generation: u32) -> Self {
        let n_t_f = tool.n_t_f();
        let n_t_s = tool.n_t_s();
        FrameTransform {
            ws: chain.workspace(),
            chain,
            tool: tool.clone(),
            n_t_f,
            n_t_s,
            s_t_f: n_t_s.inverse() * n_t_f,
            gravity: Vector3::from(p.gravity),
            compensate_weight: p.compensate_weight,
            tare_target: p.tare_samples,
            tare_count: 0,
            tare_sum: [0.0; 6],
            tare_weight: Vector3::zeros(),
            weight_check: None,
            sign_fault: None,
            bias: if p.tare_samples == 0 { p.bias } else { [0.0; 6] },
            last_joints: None,
            seq: 0,
            generation,
            rejected: 0,
        }
    }

    /// Runs the start-up sign check with this tolerance (see `weight_check`) at the end of the
    /// tare, when the tool is heavy enough to judge and its weight is compensated.
    pub fn with_weight_check(mut self, tolerance: f64) -> Self {
        if self.compensate_weight && self.tool.mass >= WEIGHT_CHECK_MIN_MASS && self.tare_target > 0 {
            self.weight_check = Some(tolerance);
        }
        self
    }

    /// Resumes with a known bias (from the last tared contact state of a previous instance):
    /// no tare.
    pub fn resume(&mut self, s: &ResumeState) {
        self.bias = s.bias;
        self.tare_count = self.tare_target;
    }

    /// The current bias estimate (F frame).
    pub fn bias(&self) -> [f64; 6] {
        self.bias
    }

    pub fn tared(&self) -> bool {
        self.tare_count >= self.tare_target
    }

    /// Stores the latest joint state (eq. 5 is evaluated on the next wrench).
    pub fn on_joint_state(&mut self, js: &JointState) -> bool {
        let n = js.count as usize;
        if n != self.chain.dof() || !js.position[..n].iter().all(|v| v.is_finite()) {
            self.rejected += 1;
            return false;
        }
        self.last_joints = Some(*js);
        true
    }

    /// One step on a new wrench sample, with the latest joint state. `None` until a joint state
    /// has arrived, or when the wrench holds non-finite values (counted in `rejected`).
    pub fn step(&mut self, w: &RawWrench) -> Option<ContactState> {
        if !w.wrench.iter().all(|v| v.is_finite()) {
            self.rejected += 1;
            return None;
        }
        let js = self.last_joints?;
        let n = js.count as usize;
        let t_gn = self.chain.forward(&js.position[..n], &mut self.ws)?;
        let t_gs = t_gn * self.n_t_s;
        let t_gf = t_gn * self.n_t_f;
        let weight =
            if self.compensate_weight { self.tool.weight_wrench_f(&t_gf.rotation, &self.gravity) } else { [0.0; 6] };
        let mut unbiased = [0.0; 6];
        for i in 0..6 {
            unbiased[i] = w.wrench[i] - weight[i];
        }
        if !self.tared() {
            for (s, u) in self.tare_sum.iter_mut().zip(unbiased.iter()) {
                *s += u;
            }
            self.tare_count += 1;
            self.tare_weight += Vector3::new(weight[0], weight[1], weight[2]);
            if self.tared() {
                for (b, s) in self.bias.iter_mut().zip(self.tare_sum.iter()) {
                    *b = s / self.tare_target as f64;
                }
                if let Some(why) = self.weight_check.and_then(|tol| self.sign_check(tol)) {
                    // Never tared: nothing is published as measured, and a restarted stage
                    // tares (and checks) again instead of resuming this bias.
                    self.sign_fault = Some(why);
                    self.tare_count = 0;
                    self.tare_sum = [0.0; 6];
                    self.tare_weight = Vector3::zeros();
                    self.bias = [0.0; 6];
                }
            }
        }
        let mut comp = [0.0; 6];
        for i in 0..6 {
            comp[i] = unbiased[i] - self.bias[i];
        }
        let wrench_s = if self.tared() { wrench_f_to_s(&self.s_t_f, &comp) } else { [0.0; 6] };
        let q = t_gs.rotation.coords;
        let out = ContactState {
            header: Header::descend(self.seq, self.generation, &w.header),
            wrench_seq: w.header.seq,
            joint_state_seq: js.header.seq,
            wrench_s,
            position_g: [t_gs.translation.x, t_gs.translation.y, t_gs.translation.z],
            orientation_g: [q.x, q.y, q.z, q.w],
            bias_f: self.bias,
            flags: if self.tared() { CONTACT_FLAG_TARED } else { 0 },
            _reserved: 0,
        };
        self.seq += 1;
        Some(out)
    }
}

#[cfg(test)]
mod tests;
