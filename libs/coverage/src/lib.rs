//! What was cleaned, from a run's own measurements alone — what an operator of a real arm has,
//! where no simulation knows the truth.
//!
//! Each control cycle of the wiping phase gives the contact frame S in G (the kinematics of the
//! measured joint positions and the tool) and the measured force f_z in S. From those:
//!
//! 1. **The surface** ([`surface::SurfaceEstimate`]): under the pad's centre the surface lies
//!    along S z at the pad's uncompressed face less its compression, and its normal is the tool
//!    axis (the controller keeps the two aligned). A first pass takes the compression as even
//!    (|f_z| / k); a second one ([`footprint`]) lays the pad's face points on that first surface
//!    and finds the offset at which the compressed points carry exactly the measured force — on a
//!    curved surface the rim lifts and the centre sinks deeper than |f_z| / k. The estimate is a
//!    height field over the pattern plane P, interpolated between the measured points with their
//!    slopes (Hermite–Shepard).
//! 2. **The footprint** of each cycle: the pad's face points that press into that surface, as the
//!    plant's own contact model decides it, projected onto P.
//! 3. **The maps** ([`maps::Maps`]): on the same 1 mm grid and with the same stamp as the
//!    simulation's truth-based coverage, per cell the time under the pad, the passes, the
//!    time-integrated force and the time within the force band.
//! 4. **The re-wipe** ([`rewipe`]): the planned cells not wiped within the band, grouped into
//!    regions, and a pattern that covers them.
//!
//! Pure: samples in, maps out. The same [`maps::Maps`] also accumulates a simulation's true
//! contact points and force, so the two coverages are counted the same way.

pub mod footprint;
pub mod grid;
pub mod maps;
pub mod rewipe;
pub mod surface;
#[cfg(test)]
mod tests;

use cabwipe_path_tracker::Plane;
use nalgebra::{UnitQuaternion, Vector2, Vector3};

/// One control cycle of a run in contact, as measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Which run (recording) it comes from: passes never join across runs.
    pub run: u32,
    /// The sample's time (s) and the run's control period (s).
    pub t: f64,
    pub dt: f64,
    /// S's origin and orientation in G.
    pub position_g: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
    /// Measured f_z in S (N; a pressing force is negative) and the run's set-point.
    pub fz: f64,
    pub set_point: f64,
    /// Measured torque about S's x and y axes (N·m): the pressure's centre off the pad's.
    pub torque_xy: [f64; 2],
}

impl Sample {
    /// A contact state as a sample of run `run`, whose control period is `dt` and force
    /// set-point `set_point`.
    pub fn from_contact(run: u32, c: &cabwipe_interfaces::ContactState, dt: f64, set_point: f64) -> Sample {
        let [x, y, z, w] = c.orientation_g;
        Sample {
            run,
            t: c.header.source_stamp_ns as f64 * 1e-9,
            dt,
            position_g: Vector3::from(c.position_g),
            rotation: UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
            fz: c.wrench_s[2],
            set_point,
            torque_xy: [c.wrench_s[3], c.wrench_s[4]],
        }
    }

    /// The pressing force (N, ≥ 0).
    pub fn pressing(&self) -> f64 {
        (-self.fz).max(0.0)
    }

    /// Whether the pad touches at all: |f_z| at least [`CONTACT_SHARE`] of the set-point's.
    pub fn touching(&self) -> bool {
        self.pressing() >= CONTACT_SHARE * self.set_point.abs()
    }

    /// Whether the pad sits square on the surface: the centre of pressure within
    /// [`ALIGNED_COP`] of the pad's centre. While the tool is still turning to the normal (the
    /// first seconds of a pattern on a slope), the tool axis is not the surface's normal and the
    /// cycle does not say where the surface is — only where the pad pressed on it.
    pub fn aligned(&self) -> bool {
        self.torque_xy[0].hypot(self.torque_xy[1]) <= ALIGNED_COP * self.pressing()
    }

    /// Whether the force is within `band` (a share: 0.3 = ±30 %) of the set-point.
    pub fn in_band(&self, band: f64) -> bool {
        (self.fz - self.set_point).abs() <= band * self.set_point.abs()
    }
}

/// Below this share of the set-point the pad is taken as not touching: with the paper's
/// sensor noise (0.35 N) and a 10 N set-point, 2 N is more than five standard deviations.
pub const CONTACT_SHARE: f64 = 0.2;

/// The largest offset (m) of the centre of pressure at which the tool axis is taken as the
/// surface normal: ~8° of misalignment on the paper's Baxter set-up, where the pad's damping and a
/// degree or two of tilt put it 4 mm off while wiping (the admittance's torque
/// loop brings it under 2° within a second or two).
pub const ALIGNED_COP: f64 = 0.01;

/// The pad as the manifest describes it (`[sim.pad]`: on a real cell, the pad you mounted).
#[derive(Debug, Clone, PartialEq)]
pub struct Pad {
    /// Radius of the face (m).
    pub radius: f64,
    /// Total normal stiffness under even compression (N/m).
    pub stiffness: f64,
    /// Where the uncompressed face sits along S z from S's origin (m).
    pub face_offset: f64,
    /// The face's sample points in S's x–y plane (m), each for an equal share of the face.
    pub layout: Vec<(f64, f64)>,
}

/// P with the side the tool works from: heights are measured along `out`, the normal of P
/// that points towards the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub plane: Plane,
    pub out: Vector3<f64>,
}

impl Frame {
    /// P, facing the tool whose axis (S z, pointing into the surface) is `tool_axis`.
    pub fn facing(plane: Plane, tool_axis: &Vector3<f64>) -> Frame {
        let n = plane.normal();
        Frame { plane, out: if tool_axis.dot(&n) <= 0.0 { n } else { -n } }
    }

    /// A G point as (coordinates in P, height above P towards the tool).
    pub fn to_p(&self, g: &Vector3<f64>) -> (Vector2<f64>, f64) {
        (self.plane.project(g), (g - self.plane.origin).dot(&self.out))
    }

    /// The G point at `uv` in P, `h` above it.
    pub fn to_g(&self, uv: &Vector2<f64>, h: f64) -> Vector3<f64> {
        self.plane.to_world(uv) + self.out * h
    }

    /// The slope (∂h/∂u, ∂h/∂v) of a surface whose outward normal is `n`, and the cosine between
    /// `n` and the height axis; `None` where the surface is too steep for a height field over P
    /// (more than ~78° from it).
    pub fn slope(&self, n: &Vector3<f64>) -> Option<(Vector2<f64>, f64)> {
        let g = n.dot(&self.out);
        (g > 0.2).then(|| (Vector2::new(-n.dot(&self.plane.e1) / g, -n.dot(&self.plane.e2) / g), g))
    }
}

/// What [`measure`] found: the maps, the surface estimate, and how many cycles it used.
#[derive(Debug, Clone)]
pub struct Measured {
    pub maps: maps::Maps,
    pub surface: surface::SurfaceEstimate,
    /// The surface fitted over the measured points and the pad's reach beyond them.
    pub field: surface::HeightField,
    /// Cycles in contact that were used, and those skipped because the surface was too steep
    /// for a height field over P there.
    pub used: usize,
    pub steep: usize,
    /// Of the cycles used, those with the pad not square on the surface ([`Sample::aligned`]):
    /// in the maps, not in the surface estimate.
    pub tilted: usize,
    /// Cycles that pressed too lightly to count as touching but skimmed the surface
    /// ([`footprint::light`]): in the maps as time under the pad (outside the force band for a
    /// band under ±80 %), not in the surface estimate.
    pub light: usize,
}

/// Times the surface is refitted from the footprints on the previous fit before the maps are
/// drawn (each pass shrinks what the even-compression start got wrong; two leave less than a
/// tenth of a millimetre on a 12 cm sphere).
pub const REFINE: usize = 2;

/// The maps and the surface of `samples` (every run's wiping cycles, in order) on `coverage`'s
/// grid, with the force band `band` (a share of the set-point). The surface comes from the
/// cycles touching the surface; the maps also count those skimming it ([`footprint::light`]).
pub fn measure(samples: &[Sample], pad: &Pad, frame: &Frame, coverage: &grid::Coverage, band: f64) -> Measured {
    let touching = || samples.iter().filter(|s| s.touching());
    // Where the surface is: from the cycles with the pad square on it.
    let aligned = || touching().filter(|s| s.aligned());
    let margin = pad.radius + 0.01;
    let mut estimate = surface::SurfaceEstimate::default();
    for p in aligned().filter_map(|s| footprint::even_point(s, pad, frame)) {
        estimate.push(p.uv, p.h, p.grad);
    }
    let mut points = Vec::with_capacity(pad.layout.len());
    for _ in 0..REFINE {
        let field = estimate.fit(margin);
        estimate = Default::default();
        for s in aligned() {
            points.clear();
            if let Some(p) = footprint::footprint(s, pad, frame, &field, &mut points) {
                estimate.push(p.uv, p.h, p.grad);
            }
        }
    }
    let field = estimate.fit(margin);
    let mut out = Measured {
        maps: maps::Maps::new(coverage, pad.radius),
        surface: Default::default(),
        field: Default::default(),
        used: 0,
        steep: 0,
        tilted: 0,
        light: 0,
    };
    let (mut travelled, mut last) = (0.0, None::<&Sample>);
    for s in samples {
        if let Some(l) = last.filter(|l| l.run == s.run) {
            travelled += (s.position_g - l.position_g).norm();
        }
        last = Some(s);
        points.clear();
        if s.touching() {
            let Some(p) = footprint::footprint(s, pad, frame, &field, &mut points) else {
                out.steep += 1;
                continue;
            };
            out.used += 1;
            if s.aligned() {
                out.surface.push(p.uv, p.h, p.grad);
            } else {
                out.tilted += 1;
            }
        } else {
            footprint::light(s, pad, frame, &field, &mut points);
            if points.is_empty() {
                continue;
            }
            out.light += 1;
        }
        out.maps.stamp(&maps::Cycle {
            run: s.run,
            travelled,
            dt: s.dt,
            force: s.pressing(),
            in_band: s.in_band(band),
            points: &points,
        });
    }
    out.field = out.surface.fit(margin);
    out
}
