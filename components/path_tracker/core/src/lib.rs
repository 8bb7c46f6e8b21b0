//! path_tracker stage (paper eq. 10–15) and the approach / retract phases around it.
//!
//! The pattern is a planar curve p(θ) in the plane P (origin and two orthonormal axes in G, from
//! the manifest). Each contact state is handled as follows:
//! 1. the contact point ᴳp_S is projected onto P: ᴾx (Sec. III);
//! 2. θ̂ = argmin |ᴾx − p(θ)| by a *local* search around the previous θ̂ (eq. 12), and
//!    p̂ = p(θ̂) (eq. 13);
//! 3. ᴾẋ = K_D dp/dθ(θ̂) + K_P (p̂ − ᴾx) (eq. 14, with the correction pointing towards the path);
//! 4. that planar velocity is lifted onto the tangent plane of the surface, spanned by S's x and
//!    y axes, as the tangential velocity whose projection onto P is ᴾẋ (eq. 11);
//! 5. it is normalised to the constant tangential speed C_v (eq. 15).
//!
//! The motion twist carries the task selection Ω for the ik_solver (eq. 1): during wiping
//! Ω = diag(1, 1, 0, 0, 0, 1) — the normal force and the tilt are force-controlled. Before that,
//! the tool moves over the pattern's start (parallel to P), then the approach advances along the tool axis at a set speed (all axes motion-controlled) until the
//! normal force crosses a threshold, as in the paper; after the pattern, the tool retracts along
//! its axis and stops. A pressing force above `max_force` pauses the pattern (phase `paused`): the
//! tool backs off along its axis until the force is at or below `resume_force`, then wiping goes on
//! from the same θ̂.

pub mod pattern;

use cabwipe_interfaces::{
    ContactState, Header, MotionTwist, TrackingStatus, CONTACT_FLAG_TARED, FAULT_CONTACT_LOST, FAULT_NO_SURFACE,
    FAULT_STALLED, FAULT_TILT, FAULT_TRACKING_ERROR, PHASE_ABORTED, PHASE_APPROACH, PHASE_DONE, PHASE_PAUSED,
    PHASE_RETRACT, PHASE_WIPING,
};
use cabwipe_params::{positive, within};
use nalgebra::{Matrix2, Quaternion, UnitQuaternion, Vector2, Vector3};
use pattern::{Pattern, PatternParams};
use serde::Deserialize;

/// The plane P: origin and two axes in G (made orthonormal by Gram–Schmidt on validation).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlaneParams {
    /// The plane's origin in G (m): the pattern's centre.
    pub origin: [f64; 3],
    /// P's x axis in G (normalised).
    pub x_axis: [f64; 3],
    /// P's y axis in G (made orthogonal to x; P's normal is x × y).
    pub y_axis: [f64; 3],
}

/// What a restarted tracker takes over from its predecessor (its last [`TrackingStatus`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResumeState {
    pub phase: u32,
    /// θ̂ (m along the pattern).
    pub theta: f64,
    pub fault: u32,
}

impl ResumeState {
    pub fn of(s: &TrackingStatus) -> ResumeState {
        ResumeState { phase: s.phase, theta: s.theta_hat, fault: s.fault }
    }
}

/// Parameters (the manifest's `[path_tracker]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PathTrackerParams {
    pub pattern: PatternParams,
    pub plane: PlaneParams,
    /// Tangential speed C_v (m/s), eq. 15.
    pub cv: f64,
    /// K_D of eq. 14 (dimensionless: dp/dθ is a unit vector).
    #[serde(default = "cabwipe_params::one")]
    pub kd: f64,
    /// K_P of eq. 14 (1/s).
    pub kp: f64,
    /// Approach speed along the tool axis (m/s).
    #[serde(default = "default_approach_speed")]
    pub approach_speed: f64,
    /// Speed of the move over the pattern's start before the approach (m/s).
    #[serde(default = "default_transfer_speed")]
    pub transfer_speed: f64,
    /// The approach starts once the tool is this close to the pattern's start, in P (m).
    #[serde(default = "default_start_tolerance")]
    pub start_tolerance: f64,
    /// Contact is detected when the normal force f_z (S frame, negative = pressing) is at or
    /// below this value (N) for `contact_samples` consecutive samples.
    #[serde(default = "default_contact_force")]
    pub contact_force: f64,
    /// Consecutive samples at or below `contact_force` that make a contact.
    #[serde(default = "default_contact_samples")]
    pub contact_samples: u32,
    /// After contact, the tool stays on its spot under force control (the normal force and the
    /// alignment settle: the admittance's transient, 15–20° of tilt on a compliant arm, is over)
    /// for this long (s) before the pattern starts; still phase `approach`. 0 (the paper's):
    /// the pattern starts at contact.
    #[serde(default)]
    pub settle_s: f64,
    /// The approach gives up (phase `aborted`) after this travel without contact (m).
    #[serde(default = "default_approach_max")]
    pub approach_max_travel: f64,
    /// Retract speed (m/s) and distance (m) along the tool axis after the pattern.
    #[serde(default = "default_retract_speed")]
    pub retract_speed: f64,
    /// Retract distance along the tool axis after the pattern (m).
    #[serde(default = "default_retract_distance")]
    pub retract_distance: f64,
    /// Half-width of the closest-point search window in arc length (m); by default a quarter of
    /// the pattern's smallest feature, at most 1 cm.
    #[serde(default)]
    pub search_window: Option<f64>,
    /// Gain (1/s) of the tool's rotation about its own axis (Ω's motion-controlled rz): it holds
    /// the heading of S's x axis, projected onto P, at its value when wiping starts. With the
    /// paper's ω_z = 0 the heading drifts as the tool tilts around a curved surface (the
    /// rotations do not commute), and a long pattern can wind the wrist into its limits.
    /// 0 restores the paper's behaviour.
    #[serde(default = "cabwipe_params::one")]
    pub heading_gain: f64,
    /// Safety: a pressing force above this (N, magnitude of f_z) pauses the pattern and backs the
    /// tool off along its axis...
    #[serde(default = "default_max_force")]
    pub max_force: f64,
    /// ... until the force is at or below this again (N); then wiping resumes where it was.
    #[serde(default = "default_resume_force")]
    pub resume_force: f64,
    /// Safety: the run is abandoned (retract, then stop in phase `aborted`) when the tracking
    /// error exceeds this (m)...
    #[serde(default = "default_max_tracking_error")]
    pub max_tracking_error: f64,
    /// ... or when contact (f_z below a quarter of `contact_force`) is lost for this long (s)...
    #[serde(default = "default_contact_loss_timeout")]
    pub contact_loss_timeout_s: f64,
    /// ... or when the tool axis turns further than this from its approach direction (deg).
    #[serde(default = "default_max_tilt")]
    pub max_tilt_deg: f64,
    /// The pattern ends when θ̂ is within this arc length of its end (m).
    #[serde(default = "default_end_tolerance")]
    pub end_tolerance: f64,
    /// Safety: while in contact (wiping or paused by the force limit), θ̂ must advance by
    /// `stall_distance` (m of arc length) within `stall_timeout_s` (s); otherwise the arm cannot
    /// follow the pattern there and the run is abandoned (retract, fault `pattern stalled`)
    /// instead of pressing in place until the time limit.
    #[serde(default = "default_stall_distance")]
    pub stall_distance: f64,
    /// The time (s) within which θ̂ must advance `stall_distance`.
    #[serde(default = "default_stall_timeout")]
    pub stall_timeout_s: f64,
}

fn default_approach_speed() -> f64 {
    0.01
}
fn default_transfer_speed() -> f64 {
    0.02
}
fn default_start_tolerance() -> f64 {
    0.002
}
fn default_contact_force() -> f64 {
    -2.0
}
fn default_contact_samples() -> u32 {
    3
}
fn default_approach_max() -> f64 {
    0.3
}
fn default_retract_speed() -> f64 {
    0.02
}
fn default_retract_distance() -> f64 {
    0.03
}
fn default_max_force() -> f64 {
    30.0
}
fn default_resume_force() -> f64 {
    15.0
}
fn default_max_tracking_error() -> f64 {
    0.03
}
fn default_contact_loss_timeout() -> f64 {
    1.0
}
fn default_max_tilt() -> f64 {
    80.0
}
fn default_end_tolerance() -> f64 {
    1e-3
}
fn default_stall_distance() -> f64 {
    0.005
}
fn default_stall_timeout() -> f64 {
    10.0
}

impl PathTrackerParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if !(self.contact_force < 0.0 && self.contact_force.is_finite()) {
            return Err(("contact_force", format!("must be negative (a pressing force), got {}", self.contact_force)));
        }
        within("cv", self.cv, 1e-4, 1.0, "m/s")?;
        within("approach_speed", self.approach_speed, 1e-5, 1.0, "m/s")?;
        within("transfer_speed", self.transfer_speed, 1e-5, 1.0, "m/s")?;
        within("retract_speed", self.retract_speed, 1e-5, 1.0, "m/s")?;
        within("approach_max_travel", self.approach_max_travel, 1e-4, 5.0, "m")?;
        within("retract_distance", self.retract_distance, 0.0, 5.0, "m")?;
        within("max_tracking_error", self.max_tracking_error, 1e-5, 5.0, "m")?;
        within("contact_force", self.contact_force, -1e5, 0.0, "N")?;
        positive("start_tolerance", self.start_tolerance)?;
        positive("retract_speed", self.retract_speed)?;
        positive("approach_max_travel", self.approach_max_travel)?;
        within("settle_s", self.settle_s, 0.0, 60.0, "s")?;
        positive("end_tolerance", self.end_tolerance)?;
        positive("max_tracking_error", self.max_tracking_error)?;
        positive("max_force", self.max_force)?;
        positive("resume_force", self.resume_force)?;
        if self.resume_force >= self.max_force {
            return Err(("resume_force", format!("must be below max_force ({})", self.max_force)));
        }
        if self.max_force <= -self.contact_force {
            return Err(("max_force", format!("must be above the contact force ({})", -self.contact_force)));
        }
        positive("contact_loss_timeout_s", self.contact_loss_timeout_s)?;
        positive("stall_distance", self.stall_distance)?;
        positive("stall_timeout_s", self.stall_timeout_s)?;
        if !(self.max_tilt_deg > 0.0 && self.max_tilt_deg <= 180.0) {
            return Err(("max_tilt_deg", format!("must be in (0, 180], got {}", self.max_tilt_deg)));
        }
        if !(self.kp >= 0.0 && self.kp.is_finite()) {
            return Err(("kp", format!("must be zero or positive, got {}", self.kp)));
        }
        within("kp", self.kp, 0.0, 1e5, "1/s")?;
        within("heading_gain", self.heading_gain, 0.0, 1e5, "1/s")?;
        within("kd", self.kd, 0.0, 100.0, "")?;
        within("stall_timeout_s", self.stall_timeout_s, 1e-3, 3600.0, "s")?;
        within("contact_loss_timeout_s", self.contact_loss_timeout_s, 1e-3, 3600.0, "s")?;
        if !(self.heading_gain >= 0.0 && self.heading_gain.is_finite()) {
            return Err(("heading_gain", format!("must be zero or positive, got {}", self.heading_gain)));
        }
        if !(self.kd > 0.0 && self.kd.is_finite()) {
            return Err(("kd", format!("must be positive, got {}", self.kd)));
        }
        if !(self.retract_distance >= 0.0 && self.retract_distance.is_finite()) {
            return Err(("retract_distance", "must be zero or positive".into()));
        }
        if let Some(w) = self.search_window {
            positive("search_window", w)?;
        }
        cabwipe_params::scoped("pattern", || self.pattern.validate()).map_err(|(f, why)| (pattern_field(f), why))?;
        Plane::new(&self.plane).map_err(|e| ("plane", e))?;
        Ok(())
    }
}

fn pattern_field(f: &'static str) -> &'static str {
    match f {
        "pitch" => "pattern.pitch",
        "outer_radius" => "pattern.outer_radius",
        "inner_radius" => "pattern.inner_radius",
        "width" => "pattern.width",
        "height" => "pattern.height",
        "spacing" => "pattern.spacing",
        "points" => "pattern.points",
        "corner_radius" => "pattern.corner_radius",
        _ => "pattern",
    }
}

/// The plane P with orthonormal axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub origin: Vector3<f64>,
    pub e1: Vector3<f64>,
    pub e2: Vector3<f64>,
}

impl Plane {
    pub fn new(p: &PlaneParams) -> Result<Plane, String> {
        let o = Vector3::from(p.origin);
        let a = Vector3::from(p.x_axis);
        let b = Vector3::from(p.y_axis);
        if !(o.iter().chain(a.iter()).chain(b.iter()).all(|v| v.is_finite())) {
            return Err("origin and axes must be finite".into());
        }
        if a.norm() < 1e-9 || b.norm() < 1e-9 {
            return Err("x_axis and y_axis must be non-zero".into());
        }
        // Directions: any length is one, but a length no one writes (or that overflows) is a typo.
        if a.norm() > 1e3 || b.norm() > 1e3 || !(a.norm().is_finite() && b.norm().is_finite()) {
            return Err("x_axis and y_axis are directions: give them a length of about 1".into());
        }
        let e1 = a.normalize();
        let b2 = b - e1 * e1.dot(&b);
        if b2.norm() < 1e-6 * b.norm() {
            return Err("x_axis and y_axis are parallel".into());
        }
        Ok(Plane { origin: o, e1, e2: b2.normalize() })
    }
    /// ᴾx: coordinates in P of the projection of a G point.
    pub fn project(&self, p: &Vector3<f64>) -> Vector2<f64> {
        let d = p - self.origin;
        Vector2::new(d.dot(&self.e1), d.dot(&self.e2))
    }
    pub fn normal(&self) -> Vector3<f64> {
        self.e1.cross(&self.e2)
    }
    pub fn to_world(&self, x: &Vector2<f64>) -> Vector3<f64> {
        self.origin + self.e1 * x.x + self.e2 * x.y
    }
}

/// Eq. 11: the tangential velocity (S x, y components) whose projection onto P is `v_p`, with
/// S's x and y axes `sx`, `sy` given in G. Near-degenerate cases (the tangent plane almost
/// perpendicular to P) are damped instead of blowing up.
pub fn lift_to_tangent_plane(plane: &Plane, sx: &Vector3<f64>, sy: &Vector3<f64>, v_p: &Vector2<f64>) -> Vector2<f64> {
    let m = Matrix2::new(sx.dot(&plane.e1), sy.dot(&plane.e1), sx.dot(&plane.e2), sy.dot(&plane.e2));
    let det = m.determinant();
    if det.abs() > 0.1 {
        if let Some(inv) = m.try_inverse() {
            return inv * v_p;
        }
    }
    // Damped least squares: Mᵀ (M Mᵀ + λ² I)⁻¹ v.
    let a = m * m.transpose() + Matrix2::identity() * 0.01;
    match a.try_inverse() {
        Some(inv) => m.transpose() * (inv * v_p),
        None => Vector2::zeros(),
    }
}

/// The path_tracker stage.
#[derive(Debug, Clone)]
pub struct PathTracker {
    p: PathTrackerParams,
    pattern: Pattern,
    plane: Plane,
    window: f64,
    phase: u32,
    theta: f64,
    contact_count: u32,
    /// When contact was made (settling since), with `settle_s`.
    settled_from: Option<u64>,
    approach_start: Option<Vector3<f64>>,
    retract_start: Option<Vector3<f64>>,
    heading_ref: Option<f64>,
    descending: bool,
    approach_axis: Option<Vector3<f64>>,
    last_contact_ns: u64,
    /// θ̂ and time of the last advance by `stall_distance` while in contact.
    progress: Option<(f64, u64)>,
    fault: u32,
    resumed: bool,
    /// Times the force limit paused the pattern.
    pub pauses: u64,
    seq: u64,
    generation: u32,
    /// Inputs rejected (non-finite values).
    pub rejected: u64,
}

/// Wiping selection Ω = diag(1, 1, 0, 0, 0, 1) of eq. 1.
pub const WIPING_SELECTION: [f64; 6] = [1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
const ALL_MOTION: [f64; 6] = [1.0; 6];

impl PathTracker {
    /// Builds the tracker; the parameters must have passed [`PathTrackerParams::validate`].
    pub fn new(p: &PathTrackerParams, generation: u32) -> Result<Self, String> {
        let pattern = Pattern::build(&p.pattern)?;
        let plane = Plane::new(&p.plane)?;
        let window = p.search_window.unwrap_or((pattern.min_feature() / 4.0).min(0.01));
        Ok(PathTracker {
            p: p.clone(),
            pattern,
            plane,
            window,
            phase: PHASE_APPROACH,
            theta: 0.0,
            contact_count: 0,
            settled_from: None,
            approach_start: None,
            retract_start: None,
            heading_ref: None,
            descending: false,
            approach_axis: None,
            last_contact_ns: 0,
            progress: None,
            fault: 0,
            resumed: false,
            pauses: 0,
            seq: 0,
            generation,
            rejected: 0,
        })
    }

    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }
    pub fn plane(&self) -> &Plane {
        &self.plane
    }
    pub fn phase(&self) -> u32 {
        self.phase
    }
    pub fn theta(&self) -> f64 {
        self.theta
    }
    /// Why the run was abandoned (`FAULT_*`), 0 if it was not.
    pub fn fault(&self) -> u32 {
        self.fault
    }

    /// Resumes where a previous instance of this stage stopped (its last [`TrackingStatus`]):
    /// phase, θ̂ and fault. The heading reference, approach axis and contact timer are taken
    /// afresh from the next contact state.
    pub fn resume(&mut self, s: &ResumeState) {
        self.phase = s.phase;
        self.theta = s.theta.clamp(0.0, self.pattern.length());
        self.fault = s.fault;
        self.descending = s.phase != PHASE_APPROACH;
        self.resumed = true;
    }

    /// Abandons the run: retract along the tool axis, then stop (phase `aborted`).
    fn abort(&mut self, fault: u32) {
        if self.fault == 0 {
            self.fault = fault;
        }
        self.phase = PHASE_RETRACT;
    }

    /// Rotation rate about S z that drives the projected heading of S x back to its reference.
    fn heading_rate(&mut self, sx: &Vector3<f64>, sy: &Vector3<f64>) -> f64 {
        if self.p.heading_gain == 0.0 {
            return 0.0;
        }
        let (a, b) = (sx.dot(&self.plane.e1), sx.dot(&self.plane.e2));
        let norm2 = a * a + b * b;
        if norm2 < 1e-6 {
            return 0.0;
        }
        let heading = b.atan2(a);
        let reference = *self.heading_ref.get_or_insert(heading);
        let err =
            (reference - heading + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        // dφ/dδ for a rotation δ about S z: sx → sx + δ sy.
        let c = (a * sy.dot(&self.plane.e2) - b * sy.dot(&self.plane.e1)) / norm2;
        let c = if c.abs() < 0.3 { 0.3 * c.signum() } else { c };
        self.p.heading_gain * err / c
    }

    /// One step on a contact state.
    pub fn step(&mut self, c: &ContactState) -> Option<(MotionTwist, TrackingStatus)> {
        let finite = c.wrench_s.iter().chain(c.position_g.iter()).chain(c.orientation_g.iter()).all(|v| v.is_finite());
        if !finite {
            self.rejected += 1;
            return None;
        }
        let r = self.read(c);
        if self.resumed {
            self.resumed = false;
            self.approach_axis.get_or_insert(r.axis);
            self.last_contact_ns = r.now;
            self.progress = None;
        }
        let mut out = Command { twist: [0.0; 6], selection: ALL_MOTION, closest: self.pattern.point(self.theta) };
        if self.phase == PHASE_APPROACH {
            self.approach(&r, &mut out);
        }
        if self.phase == PHASE_PAUSED {
            self.paused(&r, &mut out);
        }
        if self.phase == PHASE_WIPING {
            self.wiping(&r, &mut out);
        }
        if self.phase == PHASE_RETRACT {
            self.retract(&r, &mut out);
        }
        let Command { twist, selection, closest } = out;
        let x = r.x;
        let header = Header::descend(self.seq, self.generation, &c.header);
        self.seq += 1;
        let motion =
            MotionTwist { header, contact_seq: c.header.seq, twist, selection, phase: self.phase, _reserved: 0 };
        let status = TrackingStatus {
            header,
            contact_seq: c.header.seq,
            phase: self.phase,
            fault: self.fault,
            theta_hat: self.theta,
            path_length: self.pattern.length(),
            tracking_error: (x - closest).norm(),
            projected: [x.x, x.y],
            closest: [closest.x, closest.y],
        };
        Some((motion, status))
    }
}

mod phases;
use phases::Command;

#[cfg(test)]
mod tests;
