//! The plant's settings as the manifest gives them (`[sim]`, `[sim.pad]`), and their checks.

use crate::profile;
use crate::surface::{BumpParams, SurfaceParams, WetPatchParams, MAX_BUMPS, MAX_WET_PATCHES};
use cabwipe_params::positive;
use serde::Deserialize;

/// The compliant pad (the manifest's `[sim.pad]`).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PadParams {
    /// Radius of the pad's face (m).
    pub radius: f64,
    /// Uncompressed thickness (m).
    pub thickness: f64,
    /// Total normal stiffness when the whole face is compressed evenly (N/m).
    pub stiffness: f64,
    /// Total normal damping (N·s/m).
    #[serde(default = "default_pad_damping")]
    pub damping: f64,
    /// Coulomb friction coefficient against the surface.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Regularisation speed of the friction law (m/s): F_t = −μ F_n v / √(|v|² + v_ε²).
    #[serde(default = "default_friction_velocity")]
    pub friction_velocity: f64,
    /// Where the uncompressed face sits along S z, relative to S's origin (m). S is the
    /// controller's nominal contact point; with `face_offset = |F_z| / stiffness` the pad's face
    /// reaches S exactly at the set-point force.
    pub face_offset: f64,
    /// Number of sample points on the face.
    #[serde(default = "default_points")]
    pub points: u32,
    /// Viscoelastic pad: a Maxwell branch of this share of `stiffness` (its default: the profile's).
    #[serde(default)]
    pub relaxation: Option<f64>,
    /// ... relaxing with this time constant (s).
    #[serde(default)]
    pub relaxation_time: Option<f64>,
    /// Static friction (≥ `friction`, the kinetic one): stick-slip.
    #[serde(default)]
    pub static_friction: Option<f64>,
    /// Speed (m/s) over which friction falls from static to kinetic.
    #[serde(default)]
    pub stribeck_velocity: Option<f64>,
    /// Wet and dry patches over the surface.
    #[serde(default)]
    pub patches: Option<profile::PatchParams>,
    /// A rotating brush: its normal force ripples by this share ...
    #[serde(default)]
    pub ripple: Option<f64>,
    /// ... at this frequency (Hz; the tufts passing under the axis).
    #[serde(default)]
    pub ripple_hz: Option<f64>,
}

impl PadParams {
    /// Spacing of the face's sample points (m): each stands for a patch about this wide (the
    /// coverage map's stamp, in the plant and in the metrics alike).
    pub fn sample_spacing(&self) -> f64 {
        self.radius * (std::f64::consts::PI / self.points as f64).sqrt()
    }

    /// Where the face's sample points sit in S's x–y plane (m): a sunflower (Vogel) spiral, so
    /// each stands for the same share of the face's area.
    pub fn layout(&self) -> Vec<(f64, f64)> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let np = self.points as usize;
        (0..np)
            .map(|j| {
                let r = self.radius * ((j as f64 + 0.5) / np as f64).sqrt();
                let a = j as f64 * golden;
                (r * a.cos(), r * a.sin())
            })
            .collect()
    }
}

fn default_pad_damping() -> f64 {
    20.0
}
fn default_friction() -> f64 {
    0.3
}
fn default_friction_velocity() -> f64 {
    2e-3
}
/// Most sample points on the pad's face: each is integrated at the physics rate.
pub const MAX_PAD_POINTS: u32 = 2000;

fn default_points() -> u32 {
    91
}

/// Parameters of the plant (the manifest's `[sim]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimParams {
    /// Rate the plant integrates at (Hz): at least the control rate.
    #[serde(default = "default_physics_rate")]
    pub physics_rate_hz: f64,
    /// Joint velocity servo time constant (s).
    #[serde(default = "default_servo_tau")]
    pub servo_time_constant: f64,
    pub surface: SurfaceParams,
    /// Raised features on the surface (a plane or a cab front only).
    #[serde(default)]
    pub bumps: Vec<BumpParams>,
    /// Wet patches on the surface, where the contact is softer and slipperier.
    #[serde(default)]
    pub wet_patches: Vec<WetPatchParams>,
    pub pad: PadParams,
    /// The tool as it really is (`[sim.tool]`), where it differs from the controller's belief
    /// `[tool]` — a wrongly weighed tool, as on a real set-up before `cabwipe calibrate tool`.
    #[serde(default)]
    pub tool: SimToolParams,
    /// Gravity in G (m/s²), for the tool's weight on the sensor.
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// The robot controller's own watchdog, as industrial arms have: with no new set-point for
    /// this long (s), the servos are commanded to zero velocity.
    #[serde(default = "default_command_timeout")]
    pub command_timeout_s: f64,
    /// Whose effects the plant models by default (`ideal`: none; see [`profile`]).
    #[serde(default)]
    pub profile: profile::Profile,
    #[serde(default)]
    pub joints: profile::JointsParams,
    #[serde(default)]
    pub encoder: profile::EncoderParams,
    #[serde(default)]
    pub servo: profile::ServoParams,
    #[serde(default)]
    pub ft: profile::FtParams,
}

/// `[sim.tool]`: the plant's true tool; each key left out is the controller's `[tool]` value.
#[derive(Debug, Clone, Default, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimToolParams {
    /// kg
    #[serde(default)]
    pub mass: Option<f64>,
    /// Centre of mass in F (m).
    #[serde(default)]
    pub com: Option<[f64; 3]>,
}

fn default_command_timeout() -> f64 {
    0.1
}

fn default_physics_rate() -> f64 {
    1000.0
}
fn default_servo_tau() -> f64 {
    0.02
}
fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

impl SimParams {
    /// The effects the plant models for a chain of `n` joints: the profile's, overridden by the
    /// manifest's tables.
    pub fn effects(&self, n: usize) -> Result<profile::Effects, (&'static str, String)> {
        profile::resolve(self.profile, n, &self.joints, &self.encoder, &self.servo, &self.ft, &self.pad)
    }

    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        cabwipe_params::within("physics_rate_hz", self.physics_rate_hz, 1000.0, 100_000.0, "Hz")?;
        positive("servo_time_constant", self.servo_time_constant)?;
        cabwipe_params::within("servo_time_constant", self.servo_time_constant, 1e-5, 10.0, "s")?;
        positive("command_timeout_s", self.command_timeout_s)?;
        cabwipe_params::within("command_timeout_s", self.command_timeout_s, 1e-4, 60.0, "s")?;
        let p = &self.pad;
        positive("pad.radius", p.radius)?;
        cabwipe_params::within("pad.radius", p.radius, 1e-3, 0.5, "m")?;
        positive("pad.thickness", p.thickness)?;
        cabwipe_params::within("pad.thickness", p.thickness, 1e-4, 0.5, "m")?;
        positive("pad.stiffness", p.stiffness)?;
        // From a soft foam (1 N/m would sink a 1 N press by a metre) to a stiff rubber.
        cabwipe_params::within("pad.stiffness", p.stiffness, 1.0, 1e7, "N/m")?;
        positive("pad.friction_velocity", p.friction_velocity)?;
        cabwipe_params::within("pad.friction_velocity", p.friction_velocity, 1e-6, 10.0, "m/s")?;
        if !(p.damping >= 0.0 && p.damping.is_finite()) {
            return Err(("pad.damping", "must be zero or positive".into()));
        }
        cabwipe_params::within("pad.damping", p.damping, 0.0, 1e5, "N·s/m")?;
        if !(p.friction >= 0.0 && p.friction.is_finite()) {
            return Err(("pad.friction", "must be zero or positive".into()));
        }
        cabwipe_params::within("pad.friction", p.friction, 0.0, 10.0, "")?;
        if !p.face_offset.is_finite() {
            return Err(("pad.face_offset", "must be finite".into()));
        }
        cabwipe_params::within("pad.face_offset", p.face_offset, -p.thickness, p.thickness, "m (± pad.thickness)")?;
        if !(1..=MAX_PAD_POINTS).contains(&p.points) {
            return Err(("pad.points", format!("must be in [1, {MAX_PAD_POINTS}], got {}", p.points)));
        }
        if self.tool.mass.is_some_and(|m| !(0.0..=cabwipe_kinematics::tool::MAX_TOOL_MASS).contains(&m)) {
            return Err(("tool.mass", format!("must be in [0, {}] kg", cabwipe_kinematics::tool::MAX_TOOL_MASS)));
        }
        if self
            .tool
            .com
            .is_some_and(|c| !c.iter().all(|v| v.is_finite() && v.abs() <= cabwipe_kinematics::tool::MAX_TOOL_OFFSET))
        {
            return Err((
                "tool.com",
                format!("must be finite, each within ±{} m", cabwipe_kinematics::tool::MAX_TOOL_OFFSET),
            ));
        }
        cabwipe_params::scoped("surface", || self.surface.validate()).map_err(|(f, why)| (surface_field(f), why))?;
        if self.bumps.len() > MAX_BUMPS {
            return Err(("bumps", format!("{} bumps: at most {MAX_BUMPS}", self.bumps.len())));
        }
        if !self.bumps.is_empty()
            && !matches!(self.surface, SurfaceParams::Plane { .. } | SurfaceParams::CabFront { .. })
        {
            return Err(("bumps", "bumps go on a plane or a cab front surface only".into()));
        }
        self.bumps.iter().try_for_each(|b| b.validate())?;
        if self.wet_patches.len() > MAX_WET_PATCHES {
            return Err(("wet_patches", format!("{} wet patches: at most {MAX_WET_PATCHES}", self.wet_patches.len())));
        }
        self.wet_patches.iter().try_for_each(|w| w.validate())
    }

    /// The surface with its bumps and wet patches.
    pub fn surface(&self) -> crate::surface::Surface {
        crate::surface::Surface::new(&self.surface).with_bumps(&self.bumps).with_wet_patches(&self.wet_patches)
    }
}

fn surface_field(f: &'static str) -> &'static str {
    match f {
        "radius" => "surface.radius",
        "pose" => "surface.pose",
        "nose_radius" => "surface.nose_radius",
        "side_width" => "surface.side_width",
        "side_slope" => "surface.side_slope",
        _ => "surface",
    }
}
