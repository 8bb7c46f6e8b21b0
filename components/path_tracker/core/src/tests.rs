use super::pattern::*;
use super::*;
use cabwipe_interfaces::{
    FAULT_CONTACT_LOST, FAULT_NO_SURFACE, FAULT_STALLED, FAULT_TILT, FAULT_TRACKING_ERROR, PHASE_PAUSED,
};
use std::f64::consts::PI;

fn raster(w: f64, h: f64, d: f64) -> PatternParams {
    PatternParams::Raster { width: w, height: h, spacing: d }
}

fn check_unit_tangent_by_finite_differences(p: &Pattern) {
    let l = p.length();
    let h = 1e-6;
    let mut t = h;
    while t < l - h {
        let (_, d) = p.eval(t);
        let fd = (p.point(t + h) - p.point(t - h)) / (2.0 * h);
        assert!((d.norm() - 1.0).abs() < 1e-9, "|dp/dθ| = {} at {t}", d.norm());
        // Segment joints are C1, so the central difference agrees everywhere but exactly at a
        // joint, where it may straddle two curvatures.
        assert!((fd - d).norm() < 1e-4, "dp/dθ {d:?} vs fd {fd:?} at θ={t}");
        t += l / 997.0;
    }
}

#[test]
fn raster_has_closed_form_length_and_unit_speed() {
    for d in [0.015, 0.03, 0.06] {
        let p = Pattern::build(&raster(0.2, 0.18, d)).unwrap();
        let n = (0.18f64 / d + 1e-9).floor() + 1.0;
        let expect = n * 0.2 + (n - 1.0) * PI * d / 2.0;
        assert!((p.length() - expect).abs() < 1e-12, "d={d}: {} vs {expect}", p.length());
        check_unit_tangent_by_finite_differences(&p);
        // Lines are `d` apart, centred on the origin.
        let (p0, t0) = p.eval(0.0);
        assert!((p0 - Vector2::new(-0.1, -(n - 1.0) * d / 2.0)).norm() < 1e-12);
        assert!((t0 - Vector2::new(1.0, 0.0)).norm() < 1e-12);
        let (p1, _) = p.eval(0.2 + PI * d / 2.0);
        assert!((p1 - Vector2::new(0.1, p0.y + d)).norm() < 1e-12);
    }
}

#[test]
fn spiral_length_matches_numerical_integration() {
    let (pitch, r0, r1) = (0.03, 0.015, 0.1);
    let p = Pattern::build(&PatternParams::Spiral { pitch, outer_radius: r1, inner_radius: Some(r0) }).unwrap();
    // Trapezoid rule of ∫ √(r² + b²) dφ, independent of the closed form used by the crate.
    let b = pitch / (2.0 * PI);
    let (f0, f1) = (r0 / b, r1 / b);
    let n = 200_000;
    let mut s = 0.0;
    for k in 0..n {
        let a = f0 + (f1 - f0) * k as f64 / n as f64;
        let c = f0 + (f1 - f0) * (k + 1) as f64 / n as f64;
        s += 0.5 * ((b * a).hypot(b) + (b * c).hypot(b)) * (c - a);
    }
    assert!((p.length() - s).abs() < 1e-8, "{} vs {s}", p.length());
    check_unit_tangent_by_finite_differences(&p);
    assert!((p.point(0.0).norm() - r0).abs() < 1e-9);
    assert!((p.point(p.length()).norm() - r1).abs() < 1e-9);
}

#[test]
fn rounded_square_polyline() {
    let r = 0.01;
    let p = Pattern::build(&PatternParams::Polyline {
        points: vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1], [0.0, 0.02]],
        corner_radius: r,
    })
    .unwrap();
    // Three 90° corners each replace 2r of straight line by a quarter circle.
    let expect = 0.1 + 0.1 + 0.1 + 0.08 - 3.0 * (2.0 * r - PI * r / 2.0);
    assert!((p.length() - expect).abs() < 1e-12);
    check_unit_tangent_by_finite_differences(&p);
    let e = Pattern::build(&PatternParams::Polyline {
        points: vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]],
        corner_radius: 0.2,
    });
    assert!(e.is_err());
    let e = Pattern::build(&PatternParams::Polyline {
        points: vec![[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]],
        corner_radius: 0.0,
    });
    assert!(e.is_err(), "a sharp corner has no dp/dθ");
}

#[test]
fn closest_point_search_never_jumps_to_the_neighbouring_line() {
    let d = 0.03;
    let p = Pattern::build(&raster(0.2, 0.12, d)).unwrap();
    let y0 = p.point(0.0).y;
    // On line 0 at x = 0 (θ = 0.1), then the tool drifts 0.6·d towards line 1: the global closest
    // point is on line 1 (0.4·d away), but the local search must stay on line 0.
    let x = Vector2::new(0.0, y0 + 0.6 * d);
    let w = d / 4.0;
    let th = p.closest_local(&x, 0.1, w, w);
    assert!((p.point(th).y - y0).abs() < 1e-9, "jumped to y={}", p.point(th).y);
    // Exact closest point when the true minimum is inside the window.
    let x = Vector2::new(0.0043, y0 + 0.002);
    let th = p.closest_local(&x, 0.1, w, w);
    assert!((th - (0.1 + 0.0043)).abs() < 1e-8);
    // Outside the window the search stops at the window's edge rather than looking further.
    let x = Vector2::new(0.05, y0);
    assert!((p.closest_local(&x, 0.1, w, w) - (0.1 + w)).abs() < 1e-8);
}

fn params(pattern: PatternParams) -> PathTrackerParams {
    PathTrackerParams {
        settle_s: 0.0,
        pattern,
        plane: PlaneParams { origin: [0.0; 3], x_axis: [1.0, 0.0, 0.0], y_axis: [0.0, 1.0, 0.0] },
        cv: 0.02,
        kd: 1.0,
        kp: 100.0,
        approach_speed: 0.01,
        transfer_speed: 0.02,
        start_tolerance: 0.002,
        contact_force: -2.0,
        contact_samples: 1,
        approach_max_travel: 0.3,
        retract_speed: 0.02,
        retract_distance: 0.03,
        search_window: None,
        heading_gain: 1.0,
        max_tracking_error: 0.03,
        max_force: 30.0,
        resume_force: 15.0,
        contact_loss_timeout_s: 1.0,
        max_tilt_deg: 80.0,
        end_tolerance: 1e-3,
        stall_distance: 0.005,
        stall_timeout_s: 10.0,
    }
}

/// Contact state at `p` with S rotated by `q` (S z = tool axis).
fn contact(p: [f64; 3], q: UnitQuaternion<f64>, fz: f64) -> ContactState {
    let c = q.coords;
    ContactState {
        wrench_s: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
        position_g: p,
        orientation_g: [c.x, c.y, c.z, c.w],
        flags: CONTACT_FLAG_TARED,
        ..Default::default()
    }
}

/// Tool pointing down (S z = −G z): rotation of π about G x.
fn down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
}

#[test]
fn approach_then_wiping_at_constant_speed_along_the_path() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    let (m, _) = t.step(&contact([p0.x, p0.y, 0.05], down(), 0.0)).unwrap();
    assert_eq!(m.phase, PHASE_APPROACH);
    assert_eq!(m.twist, [0.0, 0.0, 0.01, 0.0, 0.0, 0.0], "straight down the tool axis when above the start");
    assert_eq!(m.selection, [1.0; 6]);
    // Contact.
    let (m, s) = t.step(&contact([p0.x, p0.y, 0.0], down(), -3.0)).unwrap();
    assert_eq!(m.phase, PHASE_WIPING);
    assert_eq!(m.selection, WIPING_SELECTION);
    assert!(s.tracking_error < 1e-9);
    // On the path: the S velocity maps to +x in G (S x = G x, S y = −G y for the down tool).
    assert!((m.twist[0] - 0.02).abs() < 1e-12 && m.twist[1].abs() < 1e-12, "{:?}", m.twist);
    // 2 mm to the +y side of line 0: correction towards −y in P = +y in S, eq. 14 then eq. 15.
    let (m, s) = t.step(&contact([p0.x + 0.005, p0.y + 0.002, 0.0], down(), -10.0)).unwrap();
    assert!((s.tracking_error - 0.002).abs() < 1e-9);
    let v: Vector2<f64> = Vector2::new(1.0, -0.002 * 100.0);
    let expect = v / v.norm() * 0.02;
    assert!((m.twist[0] - expect.x).abs() < 1e-9 && (m.twist[1] + expect.y).abs() < 1e-9, "{:?} {expect:?}", m.twist);
}

#[test]
fn on_a_tilted_plane_the_lifted_velocity_projects_onto_the_planar_command() {
    // Surface tilted by α about G x: S is the down tool rotated by α about G x.
    for alpha in [0.2, 0.6, 1.0_f64] {
        let q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha) * down();
        let plane =
            Plane::new(&PlaneParams { origin: [0.0; 3], x_axis: [1.0, 0.0, 0.0], y_axis: [0.0, 1.0, 0.0] }).unwrap();
        let (sx, sy) = (q * Vector3::x(), q * Vector3::y());
        let v_p = Vector2::new(0.3, 0.8);
        let ab = lift_to_tangent_plane(&plane, &sx, &sy, &v_p);
        let v_g = sx * ab.x + sy * ab.y;
        // Projection onto P equals v_p; the 3D velocity is tangent to the tilted plane.
        assert!((plane.project(&v_g) - v_p).norm() < 1e-12);
        assert!(v_g.dot(&(q * Vector3::z())).abs() < 1e-12);
        // Closed form: y speed in 3D is v_y / cos α.
        assert!((v_g.y.hypot(v_g.z) - 0.8 / alpha.cos()).abs() < 1e-12);
    }
}

#[test]
fn pattern_end_retracts_then_stops() {
    let mut p = params(PatternParams::Polyline { points: vec![[0.0, 0.0], [0.01, 0.0]], corner_radius: 0.0 });
    p.retract_distance = 0.02;
    let mut t = PathTracker::new(&p, 0).unwrap();
    t.step(&contact([0.0, 0.0, 0.0], down(), -5.0)).unwrap();
    assert_eq!(t.phase(), PHASE_WIPING);
    for x in [0.002, 0.004, 0.006, 0.008] {
        let (m, _) = t.step(&contact([x, 0.0, 0.0], down(), -5.0)).unwrap();
        assert_eq!(m.phase, PHASE_WIPING);
    }
    let (m, _) = t.step(&contact([0.0095, 0.0, 0.0], down(), -5.0)).unwrap();
    assert_eq!(m.phase, PHASE_RETRACT);
    assert_eq!(m.twist, [0.0, 0.0, -0.02, 0.0, 0.0, 0.0]);
    let (m, _) = t.step(&contact([0.0095, 0.0, 0.01], down(), 0.0)).unwrap();
    assert_eq!(m.phase, PHASE_RETRACT);
    let (m, _) = t.step(&contact([0.0095, 0.0, 0.021], down(), 0.0)).unwrap();
    assert_eq!(m.phase, PHASE_DONE);
    assert_eq!(m.twist, [0.0; 6]);
}

#[test]
fn transfer_over_the_start_then_descend() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    // 5 cm away in +x of P: move towards −x (S x = G x for the down tool) at the transfer speed.
    let (m, _) = t.step(&contact([p0.x + 0.05, p0.y, 0.05], down(), 0.0)).unwrap();
    assert_eq!(m.phase, PHASE_APPROACH);
    assert!((m.twist[0] + 0.02).abs() < 1e-12 && m.twist[1].abs() < 1e-12 && m.twist[2] == 0.0, "{:?}", m.twist);
    // Over the start: descend.
    let (m, _) = t.step(&contact([p0.x + 0.001, p0.y, 0.05], down(), 0.0)).unwrap();
    assert_eq!(m.twist[2], 0.01);
}

#[test]
fn approach_without_surface_aborts() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    t.step(&contact([p0.x, p0.y, 0.5], down(), 0.0)).unwrap();
    let (m, s) = t.step(&contact([p0.x, p0.y, 0.1], down(), 0.0)).unwrap();
    assert_eq!(m.phase, PHASE_ABORTED);
    assert_eq!(s.fault, FAULT_NO_SURFACE);
    assert_eq!(m.twist, [0.0; 6]);
}

#[test]
fn bad_parameters_are_named() {
    let mut p = params(raster(0.2, 0.06, 0.03));
    p.cv = 0.0;
    assert_eq!(p.validate().unwrap_err().0, "cv");
    let mut p = params(raster(0.2, 0.06, -0.03));
    assert_eq!(p.validate().unwrap_err().0, "pattern.spacing");
    p.pattern = raster(0.2, 0.06, 0.03);
    p.plane.y_axis = [2.0, 0.0, 0.0];
    assert_eq!(p.validate().unwrap_err().0, "plane");
}

#[test]
fn heading_is_held_about_the_tool_axis() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    t.step(&contact([p0.x, p0.y, 0.0], down(), -5.0)).unwrap();
    // Reference heading set at the first wiping step; now the tool has spun by +0.1 rad about its
    // own (downward) axis: the command spins it back, at rate gain × error.
    let spun = down() * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.1);
    let (m, _) = t.step(&contact([p0.x, p0.y, 0.0], spun, -5.0)).unwrap();
    assert!((m.twist[5] + 0.1).abs() < 1e-9, "{:?}", m.twist);
    assert_eq!(m.selection[5], 1.0);
}

fn contact_at(p: [f64; 3], q: UnitQuaternion<f64>, fz: f64, t_ns: u64) -> ContactState {
    let mut c = contact(p, q, fz);
    c.header.source_stamp_ns = t_ns;
    c
}

#[test]
fn faults_abandon_the_run_with_a_retract() {
    // Tracking error over the limit.
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    t.step(&contact_at([p0.x, p0.y, 0.0], down(), -5.0, 0)).unwrap();
    let (m, s) = t.step(&contact_at([p0.x, p0.y + 0.05, 0.0], down(), -5.0, 10_000_000)).unwrap();
    assert_eq!((m.phase, s.fault), (PHASE_RETRACT, FAULT_TRACKING_ERROR));
    assert_eq!(m.twist, [0.0, 0.0, -0.02, 0.0, 0.0, 0.0]);
    let (m, _) = t.step(&contact_at([p0.x, p0.y + 0.05, 0.05], down(), 0.0, 20_000_000)).unwrap();
    assert_eq!(m.phase, PHASE_ABORTED);
    assert_eq!(m.twist, [0.0; 6]);

    // Contact lost for longer than the timeout (1 s of sample time), not for shorter.
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    t.step(&contact_at([p0.x, p0.y, 0.0], down(), -5.0, 0)).unwrap();
    let (m, _) = t.step(&contact_at([p0.x + 0.001, p0.y, 0.0], down(), 0.0, 900_000_000)).unwrap();
    assert_eq!(m.phase, PHASE_WIPING);
    let (m, s) = t.step(&contact_at([p0.x + 0.002, p0.y, 0.0], down(), 0.0, 1_100_000_000)).unwrap();
    assert_eq!((m.phase, s.fault), (PHASE_RETRACT, FAULT_CONTACT_LOST));

    // Tool tilted 85° from its approach direction.
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    t.step(&contact_at([p0.x, p0.y, 0.0], down(), -5.0, 0)).unwrap();
    let tilted = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 85f64.to_radians()) * down();
    let (_, s) = t.step(&contact_at([p0.x, p0.y, 0.0], tilted, -5.0, 10_000_000)).unwrap();
    assert_eq!(s.fault, FAULT_TILT);
}

#[test]
fn resume_continues_from_the_previous_theta() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    t.resume(&ResumeState { phase: PHASE_WIPING, theta: 0.05, fault: 0 });
    let p = t.pattern().point(0.05);
    let (m, s) = t.step(&contact_at([p.x, p.y, 0.0], down(), -10.0, 5_000_000_000)).unwrap();
    assert_eq!(m.phase, PHASE_WIPING);
    assert!((s.theta_hat - 0.05).abs() < 1e-6, "{}", s.theta_hat);
    assert!((m.twist[0] - 0.02).abs() < 1e-9, "{:?}", m.twist);
}

#[test]
fn force_over_the_limit_pauses_backs_off_and_resumes() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    t.step(&contact_at([p0.x, p0.y, 0.0], down(), -10.0, 0)).unwrap();
    let (m, s) = t.step(&contact_at([p0.x + 0.001, p0.y, 0.0], down(), -35.0, 10_000_000)).unwrap();
    assert_eq!(m.phase, PHASE_PAUSED);
    assert_eq!(m.twist, [0.0, 0.0, -0.02, 0.0, 0.0, 0.0], "backs off along the tool axis");
    assert_eq!(m.selection, [1.0; 6], "no force control while backing off");
    let theta = s.theta_hat;
    // Still too hard (20 N > resume 15 N): keep backing off, for longer than the contact timeout.
    let (m, _) = t.step(&contact_at([p0.x + 0.001, p0.y, 0.0], down(), -20.0, 2_000_000_000)).unwrap();
    assert_eq!(m.phase, PHASE_PAUSED);
    // Back in range: wiping resumes where it was, with no fault.
    let (m, s) = t.step(&contact_at([p0.x + 0.001, p0.y, 0.0], down(), -12.0, 2_010_000_000)).unwrap();
    assert_eq!((m.phase, s.fault), (PHASE_WIPING, 0));
    assert!((s.theta_hat - theta).abs() < 1e-9);
    assert_eq!(t.pauses, 1);
    let mut bad = params(raster(0.2, 0.06, 0.03));
    bad.resume_force = 40.0;
    assert_eq!(bad.validate().unwrap_err().0, "resume_force");
}

/// An arm held in place while pressing (a joint limit on a far turn): θ̂ stops advancing, and
/// after `stall_timeout_s` of sample time the tracker retracts with the stall fault. An arm that
/// advances slowly but by more than `stall_distance` per timeout is not stalled.
#[test]
fn a_pattern_that_stops_advancing_while_in_contact_is_abandoned() {
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    let p0 = t.pattern().point(0.0);
    let at = |dx: f64, t_s: f64| contact_at([p0.x + dx, p0.y, 0.0], down(), -10.0, (t_s * 1e9) as u64);
    t.step(&at(0.0, 0.0)).unwrap();
    // Stuck 2 mm along the path, pressing, sampled at 10 Hz for 9.9 s: still wiping.
    for k in 1..100 {
        let (m, s) = t.step(&at(0.002, k as f64 * 0.1)).unwrap();
        assert_eq!((m.phase, s.fault), (PHASE_WIPING, 0), "at {} s", k as f64 * 0.1);
    }
    let (m, s) = t.step(&at(0.002, 10.2)).unwrap();
    assert_eq!((m.phase, s.fault), (PHASE_RETRACT, FAULT_STALLED));
    assert_eq!(m.twist, [0.0, 0.0, -0.02, 0.0, 0.0, 0.0], "retracts along the tool axis");

    // 6 mm every 9 s: slow, but advancing.
    let mut t = PathTracker::new(&params(raster(0.2, 0.06, 0.03)), 0).unwrap();
    t.step(&at(0.0, 0.0)).unwrap();
    for k in 1..=40 {
        let (m, s) = t.step(&at(0.006 * (k / 9) as f64 + 1e-4, k as f64)).unwrap();
        assert_eq!((m.phase, s.fault), (PHASE_WIPING, 0), "at {k} s");
    }
    let mut bad = params(raster(0.2, 0.06, 0.03));
    bad.stall_timeout_s = f64::NAN;
    assert_eq!(bad.validate().unwrap_err().0, "stall_timeout_s");
}

#[test]
fn with_settle_s_the_tool_holds_its_spot_under_force_control_before_the_pattern() {
    let mut p = params(raster(0.2, 0.06, 0.03));
    p.settle_s = 0.5;
    let mut t = PathTracker::new(&p, 0).unwrap();
    let p0 = t.pattern().point(0.0);
    let at = |ms: u64, fz: f64| contact_at([p0.x, p0.y, 0.0], down(), fz, ms * 1_000_000);
    // Contact at 0 ms, then 490 ms of settling: approach, no motion, force-controlled axes free.
    for ms in (0..500).step_by(10) {
        let (m, _) = t.step(&at(ms, -10.0)).unwrap();
        assert_eq!(m.phase, PHASE_APPROACH, "at {ms} ms");
        assert_eq!(m.twist, [0.0; 6], "at {ms} ms");
        assert_eq!(m.selection, WIPING_SELECTION, "at {ms} ms");
    }
    // 0.5 s after contact the pattern starts.
    let (m, _) = t.step(&at(500, -10.0)).unwrap();
    assert_eq!(m.phase, PHASE_WIPING);
    assert!((m.twist[0] - 0.02).abs() < 1e-12, "{:?}", m.twist);
    // Losing contact while settling starts the count again.
    let mut t = PathTracker::new(&p, 0).unwrap();
    t.step(&at(0, -10.0)).unwrap();
    let (m, _) = t.step(&at(300, 0.0)).unwrap();
    assert_eq!((m.phase, m.selection), (PHASE_APPROACH, [1.0; 6]), "descending again");
    for ms in [310, 600] {
        let (m, _) = t.step(&at(ms, -10.0)).unwrap();
        assert_eq!(m.phase, PHASE_APPROACH, "settling again from 310 ms, at {ms} ms");
    }
    assert_eq!(t.step(&at(810, -10.0)).unwrap().0.phase, PHASE_WIPING);
}
