//! Against surfaces and pads whose contact is computed here, independently: a spring per face
//! point, pressed into an analytic plane or sphere.

use crate::grid::Coverage;
use crate::maps::{Cycle, Maps};
use crate::*;
use cabwipe_path_tracker::pattern::{Pattern, PatternParams};
use cabwipe_path_tracker::{Plane, PlaneParams};
use nalgebra::{UnitQuaternion, Vector2, Vector3};

fn pad() -> Pad {
    let (radius, points) = (0.05, 91usize);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let layout = (0..points)
        .map(|j| {
            let r = radius * ((j as f64 + 0.5) / points as f64).sqrt();
            (r * (j as f64 * golden).cos(), r * (j as f64 * golden).sin())
        })
        .collect();
    Pad { radius, stiffness: 1000.0, face_offset: 0.01, layout }
}

fn plane_p() -> Plane {
    Plane::new(&PlaneParams { origin: [0.0; 3], x_axis: [1.0, 0.0, 0.0], y_axis: [0.0, 1.0, 0.0] }).unwrap()
}

/// A surface: signed distance (positive outside) and outward normal.
type Surf = dyn Fn(&Vector3<f64>) -> (f64, Vector3<f64>);

/// The sample of a pad whose axis is along −n at the surface point `on`, its face centre
/// pressed `depth` into the surface, and the force the springs carry (and which points press).
fn pressed(s: &Surf, pad: &Pad, on: Vector3<f64>, depth: f64, t: f64) -> (Sample, Vec<bool>) {
    let (_, n) = s(&on);
    let z = -n;
    let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &z)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let position_g = on + z * (depth - pad.face_offset);
    let k = pad.stiffness / pad.layout.len() as f64;
    let (mut force, mut torque_xy) = (0.0, [0.0; 2]);
    let pressing: Vec<bool> = pad
        .layout
        .iter()
        .map(|&(x, y)| {
            let (d, _) = s(&(position_g + rotation * Vector3::new(x, y, pad.face_offset)));
            let f = k * (-d).max(0.0);
            force += f;
            // The surface pushes the tool back along −z at (x, y): τ = r × f.
            torque_xy[0] -= y * f;
            torque_xy[1] += x * f;
            d < 0.0
        })
        .collect();
    (Sample { run: 0, t, dt: 0.01, position_g, rotation, fz: -force, set_point: -10.0, torque_xy }, pressing)
}

/// Samples 1 mm apart along raster lines `spacing` apart over [−w/2, w/2] × [−h/2, h/2].
fn raster(
    s: &Surf,
    height: &dyn Fn(f64, f64) -> f64,
    w: f64,
    h: f64,
    spacing: f64,
    depth: f64,
) -> Vec<(Sample, Vec<bool>)> {
    let mut out = Vec::new();
    let lines = (h / spacing).round() as usize + 1;
    for k in 0..lines {
        let y = -h / 2.0 + k as f64 * spacing;
        for i in 0..=(w * 1e3).round() as usize {
            let x = -w / 2.0 + i as f64 * 1e-3;
            let t = out.len() as f64 * 0.01;
            out.push(pressed(s, &pad(), Vector3::new(x, y, height(x, y)), depth, t));
        }
    }
    out
}

fn coverage(w: f64, h: f64, spacing: f64) -> Coverage {
    let pattern = Pattern::build(&PatternParams::Raster { width: w, height: h, spacing }).unwrap();
    Coverage::new(&pattern, 0.05 * (std::f64::consts::PI / 91.0).sqrt(), 0.05)
}

#[test]
fn on_a_tilted_plane_the_surface_is_exact_and_the_raster_covered() {
    // z = 0.2 x − 0.1 y − 0.02, the tool normal to it, pressed 1 cm (10 N, even).
    let n = Vector3::new(-0.2, 0.1, 1.0).normalize();
    let s = move |p: &Vector3<f64>| ((p.z - (0.2 * p.x - 0.1 * p.y - 0.02)) * n.z, n);
    let height = |x: f64, y: f64| 0.2 * x - 0.1 * y - 0.02;
    let data = raster(&s, &height, 0.1, 0.06, 0.03, 0.01);
    let samples: Vec<Sample> = data.iter().map(|d| d.0).collect();
    assert!((samples[0].fz + 10.0).abs() < 1e-9, "even compression carries k·δ: {}", samples[0].fz);
    let frame = Frame::facing(plane_p(), &(samples[0].rotation * Vector3::z()));
    let m = measure(&samples, &pad(), &frame, &coverage(0.1, 0.06, 0.03), 0.3);
    assert_eq!((m.used, m.steep), (samples.len(), 0));
    let mut checked = 0;
    for iy in 0..m.field.ny {
        for ix in 0..m.field.nx {
            let (uv, h) = m.field.node(ix, iy);
            if h.is_finite() && uv.x.abs() <= 0.05 && uv.y.abs() <= 0.03 {
                assert!((h - height(uv.x, uv.y)).abs() < 1e-6, "at {uv:?}: {h} vs {}", height(uv.x, uv.y));
                checked += 1;
            }
        }
    }
    assert!(checked > 300, "{checked} nodes");
    assert_eq!(m.maps.covered_pct(), 100.0);
    assert_eq!(m.maps.in_band_pct(), 100.0);
}

#[test]
fn on_a_sphere_the_rim_lifts_and_the_force_locates_the_surface() {
    // A sphere of 12 cm: the 5 cm pad's rim falls 10.4 mm below its centre, more than the
    // 8 mm the centre is pressed in — the rim lifts, the compression is far from even.
    let (r, c) = (0.12, Vector3::new(0.0, 0.0, -0.12));
    let s = move |p: &Vector3<f64>| ((p - c).norm() - r, (p - c).normalize());
    let height = move |x: f64, y: f64| c.z + (r * r - x * x - y * y).sqrt();
    let data = raster(&s, &height, 0.06, 0.06, 0.015, 0.008);
    let samples: Vec<Sample> = data.iter().map(|d| d.0).collect();
    let pad = pad();
    let frame = Frame::facing(plane_p(), &(samples[0].rotation * Vector3::z()));
    // The even-compression estimate is off by millimetres at the centre ...
    let centre = &samples[data.len() / 2];
    let even = footprint::even_point(centre, &pad, &frame).unwrap();
    let even_err = (even.h - height(even.uv.x, even.uv.y)).abs();
    assert!(even_err > 1e-3, "even compression: {even_err}");
    // ... the fitted one within a few tenths over the wiped area.
    let m = measure(&samples, &pad, &frame, &coverage(0.06, 0.06, 0.015), 0.3);
    let mut worst: f64 = 0.0;
    for iy in 0..m.field.ny {
        for ix in 0..m.field.nx {
            let (uv, h) = m.field.node(ix, iy);
            if h.is_finite() && uv.x.abs() <= 0.03 && uv.y.abs() <= 0.03 {
                worst = worst.max((h - height(uv.x, uv.y)).abs());
            }
        }
    }
    eprintln!("sphere: fitted surface within {worst} m; even compression off by {even_err} m");
    assert!(worst < 3e-4, "fitted surface off by {worst} m (even compression: {even_err})");
    // And the pressing points are the springs that press, nearly all of them.
    let field = &m.field;
    let (mut wrong, mut total) = (0, 0);
    for (smp, truth) in &data {
        let mut pts = Vec::new();
        footprint::footprint(smp, &pad, &frame, field, &mut pts).unwrap();
        let measured: Vec<Vector2<f64>> = pts;
        let want = truth.iter().filter(|b| **b).count();
        wrong += want.abs_diff(measured.len());
        total += want;
    }
    assert!((wrong as f64) < 0.03 * total as f64, "{wrong} of {total} pressing points differ");
    assert!(data.iter().any(|d| d.1.iter().any(|b| !b)), "the rim must lift somewhere, or this proves nothing");
}

#[test]
fn passes_band_and_mean_force_per_cell() {
    let cov = coverage(0.1, 0.04, 0.02);
    let mut maps = Maps::new(&cov, 0.05);
    let here = [Vector2::new(0.0, 0.0)];
    let cycle = |travelled: f64, force: f64, in_band: bool| Cycle {
        run: 0,
        travelled,
        dt: 0.01,
        force,
        in_band,
        points: &here,
    };
    // Three visits to the same spot: two 5 cm of travel apart (one pass: less than the 10 cm
    // pad's diameter), one 15 cm later (another).
    for (k, t) in [0.0, 0.05, 0.2].iter().enumerate() {
        maps.stamp(&cycle(*t, [10.0, 12.0, 2.0][k], k != 2));
    }
    let i = (0..maps.planned.len())
        .min_by(|&a, &b| maps.grid.centre(a).norm().total_cmp(&maps.grid.centre(b).norm()))
        .unwrap();
    assert_eq!(maps.passes[i], 2);
    assert!((maps.mean_force(i) - 8.0).abs() < 1e-9);
    assert!(maps.in_band(i), "2 of 3 cycles in the band");
    maps.stamp(&cycle(0.21, 1.0, false));
    assert!(maps.in_band(i), "2 of 4: half");
    maps.stamp(&cycle(0.22, 1.0, false));
    assert!(!maps.in_band(i), "2 of 5: less than half");
    // A new run is a new pass even at once.
    maps.stamp(&Cycle { run: 1, ..cycle(0.0, 10.0, true) });
    assert_eq!(maps.passes[i], 3);
}

#[test]
fn the_missed_rectangle_becomes_one_region_and_its_raster() {
    let cov = coverage(0.1, 0.04, 0.02);
    let mut maps = Maps::new(&cov, 0.05);
    // Everything wiped except x ∈ [0.01, 0.03], y ∈ [−0.01, 0.005].
    let pts: Vec<Vector2<f64>> = (0..maps.planned.len())
        .map(|i| maps.grid.centre(i))
        .filter(|c| !(c.x >= 0.01 - 1e-9 && c.x <= 0.03 + 1e-9 && c.y >= -0.01 - 1e-9 && c.y <= 0.005 + 1e-9))
        .collect();
    maps.stamp(&Cycle { run: 0, travelled: 0.0, dt: 0.01, force: 10.0, in_band: true, points: &pts });
    let rs = rewipe::regions(&maps, 0.005);
    assert_eq!(rs.len(), 1, "{rs:?}");
    let r = rs[0];
    // The stamp's radius eats a little into the hole.
    let stamp = cov.stamp_radius();
    assert!((r.lo - Vector2::new(0.01, -0.01)).abs().max() <= stamp + 1e-3, "{r:?}");
    assert!((r.hi - Vector2::new(0.03, 0.005)).abs().max() <= stamp + 1e-3, "{r:?}");
    match rewipe::plan(&rs, 0.02).unwrap() {
        rewipe::Rewipe::Raster { centre, width, height, spacing } => {
            assert!((centre - (r.lo + r.hi) / 2.0).norm() < 1e-9);
            assert!(width >= r.hi.x - r.lo.x && height >= r.hi.y - r.lo.y && spacing == 0.02);
        }
        other => panic!("one region, one raster: {other:?}"),
    }
}

#[test]
fn a_pad_skimming_the_surface_counts_as_wiped_outside_the_band_and_a_lifted_one_not_at_all() {
    // The plane z = −0.02: two lines pressed 1 cm (10 N), then a line at y = 2 cm pressed 1 mm
    // (1 N: under the touching threshold, 2 N) or held 5 mm above the surface (0 N).
    let s = |p: &Vector3<f64>| (p.z + 0.02, Vector3::z());
    let height = |_: f64, _: f64| -0.02;
    let line = |y: f64, depth: f64, t0: f64| -> Vec<Sample> {
        (0..=100)
            .map(|i| {
                let x = -0.05 + i as f64 * 1e-3;
                pressed(&s, &pad(), Vector3::new(x, y, height(x, y)), depth, t0 + i as f64 * 0.01).0
            })
            .collect()
    };
    let mut base = line(-0.03, 0.01, 0.0);
    base.extend(line(0.0, 0.01, 1.01));
    let frame = Frame::facing(plane_p(), &(base[0].rotation * Vector3::z()));
    let cov = coverage(0.1, 0.12, 0.03);
    let run = |last: Vec<Sample>| {
        let mut all = base.clone();
        all.extend(last);
        measure(&all, &pad(), &frame, &cov, 0.3)
    };
    let light = line(0.02, 0.001, 2.02);
    assert!(!light[0].touching() && light[0].pressing() > 0.5, "{}", light[0].fz);
    let (pressed_cell, skimmed_cell) = (Vector2::new(0.0, 0.0), Vector2::new(0.0, 0.055));
    let m = run(light);
    let at = |m: &Measured, p: &Vector2<f64>| m.maps.grid.cell_at(p).unwrap();
    assert_eq!(m.light, 101);
    assert!(m.maps.covered(at(&m, &pressed_cell)) && m.maps.in_band(at(&m, &pressed_cell)));
    // Only the light line reaches 5.5 cm (the pressed one at y = 0 reaches 5): under the pad,
    // with its 1 N, and outside the band.
    let i = at(&m, &skimmed_cell);
    assert!(m.maps.covered(i) && !m.maps.in_band(i), "{}", m.maps.time[i]);
    assert!((m.maps.mean_force(i) - 1.0).abs() < 0.05, "{}", m.maps.mean_force(i));
    // The pad lifted off: nothing.
    let m = run(line(0.02, -0.005, 2.02));
    assert_eq!(m.light, 0);
    assert!(!m.maps.covered(at(&m, &skimmed_cell)));
}
