//! The tool mounted on the flange N: where the F/T sensor frame F and the contact frame S sit,
//! and the tool's mass below the sensor. Shared by frame_transform, ik_solver and the sim.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// A pose given as translation and URDF-style fixed-axis roll/pitch/yaw.
#[derive(Debug, Clone, Copy, Deserialize, schemars::JsonSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PoseParams {
    /// Translation (m).
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Rotation as roll, pitch, yaw about the fixed x, y, z axes (rad), as URDF writes it.
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl PoseParams {
    pub fn isometry(&self) -> Isometry3<f64> {
        let [x, y, z] = self.xyz;
        let [r, p, yaw] = self.rpy;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(r, p, yaw)),
        )
    }
    pub fn is_finite(&self) -> bool {
        self.xyz.iter().chain(self.rpy.iter()).all(|v| v.is_finite())
    }

    /// Finite, the translation within `reach` (m) of the origin and the angles within ±2π: why
    /// not, when it is not.
    pub fn check(&self, reach: f64) -> Result<(), String> {
        if !self.is_finite() {
            return Err("must be finite".into());
        }
        let d = Vector3::from(self.xyz).norm();
        if d > reach {
            return Err(format!("xyz is {d} m from the origin: at most {reach} m"));
        }
        if let Some(a) = self.rpy.iter().find(|a| a.abs() > 2.0 * std::f64::consts::PI) {
            return Err(format!("rpy {a} rad: each angle within ±2π"));
        }
        Ok(())
    }
}

/// The largest tool offset (m) a manifest may give: sensor and contact frame from the flange,
/// centre of mass from the sensor.
pub const MAX_TOOL_OFFSET: f64 = 2.0;
/// The heaviest tool (kg) below the sensor.
pub const MAX_TOOL_MASS: f64 = 100.0;

/// Tool geometry and mass (the manifest's `[tool]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolParams {
    /// Pose of the sensor frame F in the flange frame N.
    pub sensor: PoseParams,
    /// Pose of the contact frame S in N: its origin is the nominal contact point (the pad's face
    /// centre under the working force), its z axis the tool axis pointing towards the surface.
    pub contact: PoseParams,
    /// Mass of everything below the sensor (kg).
    #[serde(default)]
    pub mass: f64,
    /// Centre of mass of that part, in F (m).
    #[serde(default)]
    pub com: [f64; 3],
}

impl ToolParams {
    pub fn n_t_f(&self) -> Isometry3<f64> {
        self.sensor.isometry()
    }
    pub fn n_t_s(&self) -> Isometry3<f64> {
        self.contact.isometry()
    }
    /// Weight of the tool as a wrench at F, in F, for the rotation of F in G and gravity in G.
    pub fn weight_wrench_f(&self, r_gf: &UnitQuaternion<f64>, gravity_g: &Vector3<f64>) -> [f64; 6] {
        let f = r_gf.inverse() * (gravity_g * self.mass);
        let t = Vector3::from(self.com).cross(&f);
        [f.x, f.y, f.z, t.x, t.y, t.z]
    }
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        self.sensor.check(MAX_TOOL_OFFSET).map_err(|why| ("sensor", why))?;
        self.contact.check(MAX_TOOL_OFFSET).map_err(|why| ("contact", why))?;
        if !(0.0..=MAX_TOOL_MASS).contains(&self.mass) {
            return Err(("mass", format!("must be in [0, {MAX_TOOL_MASS}] kg, got {}", self.mass)));
        }
        if !self.com.iter().all(|v| v.is_finite()) {
            return Err(("com", "must be finite".into()));
        }
        let d = Vector3::from(self.com).norm();
        if d > MAX_TOOL_OFFSET {
            return Err(("com", format!("is {d} m from the sensor: at most {MAX_TOOL_OFFSET} m")));
        }
        Ok(())
    }
}

/// The robot chain a manifest names (the `[robot]` section).
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// URDF file, relative to the manifest.
    pub urdf: std::path::PathBuf,
    /// Base link (frame G).
    pub base: String,
    /// Tip link (flange frame N).
    pub tip: String,
    /// Initial joint positions (rad or m), chain order.
    pub q0: Vec<f64>,
    /// Null-space posture for redundant arms; defaults to `q0`.
    #[serde(default)]
    pub posture: Option<Vec<f64>>,
}

/// A wrench given in frame A re-expressed in frame B, with `b_in_a` the pose of B in A: the
/// force rotated, the torque rotated and moved to B's origin (τ_B = Rᵀ(τ_A − p × f_A)).
pub fn wrench_in(b_in_a: &Isometry3<f64>, w: [f64; 6]) -> [f64; 6] {
    let r = b_in_a.rotation.inverse();
    let p = b_in_a.translation.vector;
    let f = nalgebra::Vector3::new(w[0], w[1], w[2]);
    let t = nalgebra::Vector3::new(w[3], w[4], w[5]);
    let fb = r * f;
    let tb = r * (t - p.cross(&f));
    [fb.x, fb.y, fb.z, tb.x, tb.y, tb.z]
}

#[cfg(test)]
mod wrench_tests {
    use super::*;

    #[test]
    fn a_wrench_moves_between_frames_as_statics_says() {
        // F 0.1 m along N's z, turned 90° about z. A force of 10 N along N's x applied on the
        // z axis at F's origin: in F it is along −y (x_N = −y_F), with no torque about F.
        let f_in_n = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.1),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        // At N's origin the force 0.1 m up the z axis makes τ = p × f = (0,0,0.1) × (10,0,0) = (0,1,0).
        let at_n = [10.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let at_f = wrench_in(&f_in_n, at_n);
        let want = [0.0, -10.0, 0.0, 0.0, 0.0, 0.0];
        for (a, b) in at_f.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{at_f:?}");
        }
        // And back: F in N inverted is N in F.
        let back = wrench_in(&f_in_n.inverse(), at_f);
        for (a, b) in back.iter().zip(at_n) {
            assert!((a - b).abs() < 1e-12, "{back:?}");
        }
    }
}
