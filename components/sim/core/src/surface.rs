//! Surfaces hidden from the controller: signed distance (positive on the tool's side) and the
//! outward normal.

use cabwipe_kinematics::tool::PoseParams;
use cabwipe_params::{positive, within};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::Deserialize;

/// A surface as the manifest gives it (`[sim.surface]`). Every surface has a `pose` in G; its
/// shape is written in that local frame, with local +z the side the tool comes from.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceParams {
    /// The plane z = 0 (tilt it with the pose's rpy).
    Plane { pose: PoseParams },
    /// Sphere of `radius` centred on the pose's origin, the tool outside.
    Sphere {
        pose: PoseParams,
        /// The sphere's radius (m).
        radius: f64,
    },
    /// Cylinder of `radius` about the local x axis, the tool outside.
    Cylinder {
        pose: PoseParams,
        /// The cylinder's radius (m).
        radius: f64,
    },
    /// A smooth cab front: z = −x²/(2·nose_radius) − side_slope·side_width·ln cosh(y/side_width).
    /// Across y the inclination goes from −atan(side_slope) to +atan(side_slope) (asymptotically),
    /// flat in the middle; along x it curves gently with `nose_radius`.
    CabFront {
        pose: PoseParams,
        /// Curvature radius along x (m).
        nose_radius: f64,
        /// Width of the flat middle across y (m).
        side_width: f64,
        /// The sides' asymptotic slope (dimensionless: tan of their inclination).
        side_slope: f64,
    },
}

impl SurfaceParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let pose = match self {
            SurfaceParams::Plane { pose } => pose,
            SurfaceParams::Sphere { pose, radius } | SurfaceParams::Cylinder { pose, radius } => {
                positive("radius", *radius)?;
                within("radius", *radius, 1e-3, 1e3, "m")?;
                pose
            }
            SurfaceParams::CabFront { pose, nose_radius, side_width, side_slope } => {
                positive("nose_radius", *nose_radius)?;
                within("nose_radius", *nose_radius, 1e-3, 1e4, "m")?;
                positive("side_width", *side_width)?;
                within("side_width", *side_width, 1e-3, 1e3, "m")?;
                positive("side_slope", *side_slope)?;
                within("side_slope", *side_slope, 1e-6, 1e3, "")?;
                pose
            }
        };
        // Where it stands against the arm's reach is the manifest's check (it knows the arm).
        pose.check(f64::MAX).map_err(|why| ("pose", why))
    }

    /// The surface's pose in G.
    pub fn pose(&self) -> &PoseParams {
        match self {
            SurfaceParams::Plane { pose }
            | SurfaceParams::Sphere { pose, .. }
            | SurfaceParams::Cylinder { pose, .. }
            | SurfaceParams::CabFront { pose, .. } => pose,
        }
    }
}

/// A raised feature on a plane or a cab front (`[[sim.bumps]]`): a plateau of `height` over a
/// disk of `radius` about `centre` (the surface's local x, y), falling to the surface over `ramp`
/// along a half cosine — a horn grille or a wiper's base, something the pad rides over.
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BumpParams {
    /// The feature's centre in the surface's local x, y (m).
    pub centre: [f64; 2],
    /// Radius of its plateau (m).
    pub radius: f64,
    /// Its height over the surface (m; negative: a recess).
    pub height: f64,
    /// Width of the half-cosine ramp from the plateau to the surface (m).
    pub ramp: f64,
}

/// A feature's centre on the surface (its local x, y) must be finite and within 10 m of the
/// surface's origin.
fn centre_within(name: &'static str, centre: &[f64; 2]) -> Result<(), (&'static str, String)> {
    if centre.iter().all(|v| v.is_finite() && v.abs() <= 10.0) {
        Ok(())
    } else {
        Err((name, "must be finite, within ±10 m".into()))
    }
}

/// The most bumps a surface may carry.
pub const MAX_BUMPS: usize = 8;

impl BumpParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        centre_within("bumps.centre", &self.centre)?;
        if !(self.radius >= 0.0 && self.radius <= 1.0) {
            return Err(("bumps.radius", format!("must be in [0, 1] m, got {}", self.radius)));
        }
        within("bumps.height", self.height, -0.1, 0.1, "m")?;
        positive("bumps.ramp", self.ramp)?;
        within("bumps.ramp", self.ramp, 1e-3, 1.0, "m")?;
        Ok(())
    }

    /// Height and its gradient at local (x, y).
    fn at(&self, x: f64, y: f64) -> (f64, f64, f64) {
        let (dx, dy) = (x - self.centre[0], y - self.centre[1]);
        let rho = dx.hypot(dy);
        if rho <= self.radius {
            return (self.height, 0.0, 0.0);
        }
        let s = (rho - self.radius) / self.ramp;
        if s >= 1.0 {
            return (0.0, 0.0, 0.0);
        }
        let pi = std::f64::consts::PI;
        let h = self.height * 0.5 * (1.0 + (pi * s).cos());
        let dh = -self.height * 0.5 * pi / self.ramp * (pi * s).sin();
        (h, dh * dx / rho, dh * dy / rho)
    }
}

/// A wet patch on the surface (`[[sim.wet_patches]]`): a disk of `radius` about `centre` (the
/// surface's local x, y) where a film of water and soap lies under the sponge, softening the
/// contact (its stiffness and damping × `stiffness`) and lowering its friction (× `friction`). The
/// pad, pressed to the set-point on the dry surface, sinks further in before it presses as hard,
/// so the force drops as it enters and comes back at the force loop's pace — the run an operator
/// must see on the force map. The edge is a step: the film has no ramp.
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WetPatchParams {
    /// The patch's centre in the surface's local x, y (m).
    pub centre: [f64; 2],
    /// Its radius (m).
    pub radius: f64,
    /// The contact's stiffness and damping on it, as a share of the dry surface's.
    pub stiffness: f64,
    /// The friction on it, as a share of the dry surface's.
    #[serde(default = "cabwipe_params::one")]
    pub friction: f64,
}

/// The most wet patches a surface may carry.
pub const MAX_WET_PATCHES: usize = 8;

impl WetPatchParams {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        centre_within("wet_patches.centre", &self.centre)?;
        within("wet_patches.radius", self.radius, 0.0, 1.0, "m")?;
        within("wet_patches.stiffness", self.stiffness, 0.01, 1.0, "(share of the dry contact's)")?;
        within("wet_patches.friction", self.friction, 0.0, 1.0, "(share of the dry contact's)")?;
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Plane,
    Sphere(f64),
    Cylinder(f64),
    CabFront { rx: f64, w: f64, k: f64 },
}

/// A surface ready for queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pose: Isometry3<f64>,
    inv: Isometry3<f64>,
    shape: Shape,
    bumps: [Option<BumpParams>; MAX_BUMPS],
    wet: [Option<WetPatchParams>; MAX_WET_PATCHES],
}

impl Surface {
    pub fn new(p: &SurfaceParams) -> Surface {
        let (pose, shape) = match p {
            SurfaceParams::Plane { pose } => (pose, Shape::Plane),
            SurfaceParams::Sphere { pose, radius } => (pose, Shape::Sphere(*radius)),
            SurfaceParams::Cylinder { pose, radius } => (pose, Shape::Cylinder(*radius)),
            SurfaceParams::CabFront { pose, nose_radius, side_width, side_slope } => {
                (pose, Shape::CabFront { rx: *nose_radius, w: *side_width, k: *side_slope })
            }
        };
        let iso = pose.isometry();
        Surface { pose: iso, inv: iso.inverse(), shape, bumps: [None; MAX_BUMPS], wet: [None; MAX_WET_PATCHES] }
    }

    /// The same surface with `bumps` on it (at most [`MAX_BUMPS`]; a plane or a cab front: the
    /// manifest's check refuses others).
    pub fn with_bumps(mut self, bumps: &[BumpParams]) -> Surface {
        for (slot, b) in self.bumps.iter_mut().zip(bumps) {
            *slot = Some(*b);
        }
        self
    }

    /// The same surface with `patches` of water on it (at most [`MAX_WET_PATCHES`]).
    pub fn with_wet_patches(mut self, patches: &[WetPatchParams]) -> Surface {
        for (slot, w) in self.wet.iter_mut().zip(patches) {
            *slot = Some(*w);
        }
        self
    }

    /// The contact's (stiffness, friction) shares at a G point: those of the first wet patch
    /// under it, else (1, 1).
    pub fn wetness(&self, p_g: &Point3<f64>) -> (f64, f64) {
        if self.wet[0].is_none() {
            return (1.0, 1.0);
        }
        let p = self.inv * p_g;
        self.wet
            .iter()
            .flatten()
            .find(|w| (p.x - w.centre[0]).hypot(p.y - w.centre[1]) <= w.radius)
            .map_or((1.0, 1.0), |w| (w.stiffness, w.friction))
    }

    /// The bumps' height and gradient at local (x, y).
    fn bumps_at(&self, x: f64, y: f64) -> (f64, f64, f64) {
        self.bumps.iter().flatten().map(|b| b.at(x, y)).fold((0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
    }

    /// Signed distance of a G point (positive on the tool's side) and the outward unit normal in
    /// G at the nearest surface point. For the cab front and a plane with bumps, the distance is the first-order
    /// height-field estimate (z − h)/√(1 + |∇h|²), exact on its tangent plane and accurate to
    /// O(d²·curvature) — ample for millimetre pad compressions.
    pub fn query(&self, p_g: &Point3<f64>) -> (f64, Vector3<f64>) {
        let p = self.inv * p_g;
        let (d, n) = match self.shape {
            Shape::Plane => {
                let (h, hx, hy) = self.bumps_at(p.x, p.y);
                let g = Vector3::new(-hx, -hy, 1.0);
                let l = g.norm();
                ((p.z - h) / l, g / l)
            }
            Shape::Sphere(r) => {
                let v = p.coords;
                let l = v.norm();
                (l - r, if l > 1e-12 { v / l } else { Vector3::z() })
            }
            Shape::Cylinder(r) => {
                let v = Vector3::new(0.0, p.y, p.z);
                let l = v.norm();
                (l - r, if l > 1e-12 { v / l } else { Vector3::z() })
            }
            Shape::CabFront { rx, w, k } => {
                let (h, hx, hy) = cab_height(p.x, p.y, rx, w, k);
                let (b, bx, by) = self.bumps_at(p.x, p.y);
                let (h, hx, hy) = (h + b, hx + bx, hy + by);
                let g = Vector3::new(-hx, -hy, 1.0);
                let l = g.norm();
                ((p.z - h) / l, g / l)
            }
        };
        (d, self.pose.rotation * n)
    }
}

/// Cab-front height and gradient, using a ln cosh that does not overflow for large |y|/w.
fn cab_height(x: f64, y: f64, rx: f64, w: f64, k: f64) -> (f64, f64, f64) {
    let u = y / w;
    let a = u.abs();
    let ln_cosh = a + (-2.0 * a).exp().ln_1p() - std::f64::consts::LN_2;
    (-x * x / (2.0 * rx) - k * w * ln_cosh, -x / rx, -k * u.tanh())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> PoseParams {
        PoseParams { xyz, rpy }
    }

    #[test]
    fn tilted_plane_distance_and_normal() {
        let a: f64 = 0.4;
        let s = Surface::new(&SurfaceParams::Plane { pose: pose([0.0, 0.0, 1.0], [a, 0.0, 0.0]) });
        // Normal of a plane rolled by a about x: (0, −sin a, cos a).
        let (d, n) = s.query(&Point3::new(0.3, 0.0, 1.2));
        assert!((n - Vector3::new(0.0, -a.sin(), a.cos())).norm() < 1e-12);
        assert!((d - 0.2 * a.cos()).abs() < 1e-12);
    }

    #[test]
    fn a_bump_raises_the_plane_and_its_normal_matches_finite_differences() {
        let b = BumpParams { centre: [0.1, -0.05], radius: 0.02, height: 0.01, ramp: 0.03 };
        let s = Surface::new(&SurfaceParams::Plane { pose: pose([0.0; 3], [0.0; 3]) }).with_bumps(&[b]);
        // On the plateau, beyond the ramp, and half way down it (half the height).
        assert!((s.query(&Point3::new(0.11, -0.05, 0.01)).0).abs() < 1e-12);
        assert!((s.query(&Point3::new(0.3, 0.0, 0.004)).0 - 0.004).abs() < 1e-12);
        let h = |x: f64, y: f64| b.at(x, y).0;
        assert!((h(0.1 + 0.035, -0.05) - 0.005).abs() < 1e-12);
        for &(x, y) in &[(0.13, -0.05), (0.1, -0.02), (0.08, -0.07)] {
            let e = 1e-7;
            let hx = (h(x + e, y) - h(x - e, y)) / (2.0 * e);
            let hy = (h(x, y + e) - h(x, y - e)) / (2.0 * e);
            let (_, n) = s.query(&Point3::new(x, y, h(x, y)));
            assert!((n - Vector3::new(-hx, -hy, 1.0).normalize()).norm() < 1e-6, "at ({x}, {y})");
        }
    }

    #[test]
    fn sphere_and_cylinder() {
        let s = Surface::new(&SurfaceParams::Sphere { pose: pose([1.0, 0.0, 0.0], [0.0; 3]), radius: 0.5 });
        let (d, n) = s.query(&Point3::new(1.0, 0.6, 0.0));
        assert!((d - 0.1).abs() < 1e-12 && (n - Vector3::y()).norm() < 1e-12);
        let c = Surface::new(&SurfaceParams::Cylinder { pose: pose([0.0; 3], [0.0; 3]), radius: 0.2 });
        let (d, n) = c.query(&Point3::new(5.0, 0.0, -0.1));
        assert!((d + 0.1).abs() < 1e-12 && (n + Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn cab_front_normal_matches_finite_differences_and_inclination_range() {
        let (rx, w, k) = (0.5, 0.05, 1.0);
        let s = Surface::new(&SurfaceParams::CabFront {
            pose: pose([0.0; 3], [0.0; 3]),
            nose_radius: rx,
            side_width: w,
            side_slope: k,
        });
        let h = |x: f64, y: f64| cab_height(x, y, rx, w, k).0;
        for &(x, y) in &[(0.0, 0.0), (0.05, 0.03), (-0.08, -0.09), (0.02, 0.2)] {
            let e = 1e-6;
            let hx = (h(x + e, y) - h(x - e, y)) / (2.0 * e);
            let hy = (h(x, y + e) - h(x, y - e)) / (2.0 * e);
            let want = Vector3::new(-hx, -hy, 1.0).normalize();
            let (d, n) = s.query(&Point3::new(x, y, h(x, y)));
            assert!(d.abs() < 1e-12);
            assert!((n - want).norm() < 1e-8);
        }
        // ln cosh without overflow far out, and the inclination at y = ±2w is ±atan(k tanh 2).
        assert!(h(0.0, 100.0).is_finite());
        let (_, n) = s.query(&Point3::new(0.0, 2.0 * w, h(0.0, 2.0 * w)));
        assert!((n.z.acos() - (k * 2f64.tanh()).atan()).abs() < 1e-9);
    }
}
