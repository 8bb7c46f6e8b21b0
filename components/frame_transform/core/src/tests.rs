use super::*;
use cabwipe_kinematics::tool::PoseParams;
use cabwipe_kinematics::{ChainJoint, JointKind, JointLimits};
use nalgebra::{Unit, UnitQuaternion};
use std::f64::consts::FRAC_PI_2;

/// A single revolute joint about base y at the origin; the flange N is at +0.5 m along x of the
/// moving link.
fn one_joint_chain() -> Chain {
    Chain::from_parts(
        "g",
        "n",
        vec![ChainJoint {
            name: "j".into(),
            kind: JointKind::Revolute,
            axis: Unit::new_normalize(Vector3::y()),
            limits: JointLimits { lower: -3.0, upper: 3.0, velocity: 1.0 },
            pre: Isometry3::identity(),
        }],
        Isometry3::translation(0.5, 0.0, 0.0),
    )
}

fn joints(q: f64) -> JointState {
    let mut js = JointState { count: 1, ..Default::default() };
    js.position[0] = q;
    js
}

fn wrench(w: [f64; 6]) -> RawWrench {
    RawWrench { wrench: w, ..Default::default() }
}

#[test]
fn paper_example_contact_torque_is_sensor_torque_plus_lever_times_friction() {
    // Aligned F and S, S at L_F = 0.12 m below F along z: m_c = ᶠτ_y + L_F f_f (paper, Sec. II-E),
    // with f_f along +x (tool axis z towards the surface).
    let tool = ToolParams {
        sensor: PoseParams::default(),
        contact: PoseParams { xyz: [0.0, 0.0, 0.12], rpy: [0.0; 3] },
        mass: 0.0,
        com: [0.0; 3],
    };
    let p = FrameTransformParams { tare_samples: 0, ..Default::default() };
    let mut ft = FrameTransform::new(one_joint_chain(), &tool, &p, 0);
    ft.on_joint_state(&joints(0.0));
    let (tau_y, f_f) = (0.3, 2.0);
    let c = ft.step(&wrench([f_f, 0.0, -10.0, 0.0, tau_y, 0.0])).unwrap();
    // Sign by hand: the moment about S of a force f_x applied at F, which is 0.12 m *above* S
    // (−z in S): r × f = (0, 0, −0.12) × (f_f, 0, 0) = (0, −0.12 f_f, 0).
    assert!((c.wrench_s[4] - (tau_y - 0.12 * f_f)).abs() < 1e-12);
    assert!((c.wrench_s[2] + 10.0).abs() < 1e-12);
}

#[test]
fn rotated_sensor_frame_general_case_matches_hand_computation() {
    // F rotated +90° about z relative to S (and N); S 0.1 m below F.
    let tool = ToolParams {
        sensor: PoseParams { xyz: [0.0, 0.0, 0.05], rpy: [0.0, 0.0, FRAC_PI_2] },
        contact: PoseParams { xyz: [0.0, 0.0, 0.15], rpy: [0.0; 3] },
        mass: 0.0,
        com: [0.0; 3],
    };
    let p = FrameTransformParams { tare_samples: 0, ..Default::default() };
    let mut ft = FrameTransform::new(one_joint_chain(), &tool, &p, 0);
    ft.on_joint_state(&joints(0.0));
    // In F: force (1, 0, -5). F's x axis is S's y axis, so in S: (0, 1, -5).
    let c = ft.step(&wrench([1.0, 0.0, -5.0, 0.0, 0.0, 0.2])).unwrap();
    let expect_f = [0.0, 1.0, -5.0];
    // Moment about S: torque (0,0,0.2) plus r_{F/S} × f = (0,0,-0.1) × (0,1,-5) = (0.1, 0, 0).
    let expect_t = [0.1, 0.0, 0.2];
    for i in 0..3 {
        assert!((c.wrench_s[i] - expect_f[i]).abs() < 1e-12, "f{i}: {:?}", c.wrench_s);
        assert!((c.wrench_s[3 + i] - expect_t[i]).abs() < 1e-12, "t{i}: {:?}", c.wrench_s);
    }
}

#[test]
fn contact_point_in_g_follows_eq_6() {
    let tool = ToolParams {
        sensor: PoseParams::default(),
        contact: PoseParams { xyz: [0.0, 0.0, 0.2], rpy: [0.0; 3] },
        mass: 0.0,
        com: [0.0; 3],
    };
    let mut ft = FrameTransform::new(
        one_joint_chain(),
        &tool,
        &FrameTransformParams { tare_samples: 0, ..Default::default() },
        0,
    );
    let q = 0.4;
    ft.on_joint_state(&joints(q));
    let c = ft.step(&wrench([0.0; 6])).unwrap();
    // Rotation about y by q: x → (cos q, 0, −sin q), z → (sin q, 0, cos q).
    let expect = [0.5 * q.cos() + 0.2 * q.sin(), 0.0, -0.5 * q.sin() + 0.2 * q.cos()];
    for i in 0..3 {
        assert!((c.position_g[i] - expect[i]).abs() < 1e-12);
    }
    let rq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        c.orientation_g[3],
        c.orientation_g[0],
        c.orientation_g[1],
        c.orientation_g[2],
    ));
    assert!((rq.angle() - q).abs() < 1e-12);
}

#[test]
fn tool_weight_and_bias_are_removed_for_any_orientation() {
    // A 0.5 kg tool with its centre of mass 0.06 m below F; a sensor bias; tare at q = 0, then
    // the reading at other orientations must compensate to zero out of contact.
    let tool = ToolParams {
        sensor: PoseParams { xyz: [0.0, 0.0, 0.02], rpy: [0.0; 3] },
        contact: PoseParams { xyz: [0.0, 0.0, 0.12], rpy: [0.0; 3] },
        mass: 0.5,
        com: [0.0, 0.0, 0.06],
    };
    let bias = [0.7, -0.3, 1.1, 0.02, 0.01, -0.03];
    let p = FrameTransformParams { tare_samples: 10, ..Default::default() };
    let mut ft = FrameTransform::new(one_joint_chain(), &tool, &p, 0);
    // What the sensor reads out of contact: bias + weight, weight written by hand for a rotation
    // q about G's y axis: gravity (0, 0, −9.81·m) seen in F is (9.81 m sin q, 0, −9.81 m cos q).
    let reading = |q: f64| {
        let (fx, fz) = (9.81 * 0.5 * q.sin(), -9.81 * 0.5 * q.cos());
        // τ = c × f with c = (0, 0, 0.06): (−0.06 f_y, 0.06 f_x, 0)
        [bias[0] + fx, bias[1], bias[2] + fz, bias[3], bias[4] + 0.06 * fx, bias[5]]
    };
    ft.on_joint_state(&joints(0.0));
    for _ in 0..10 {
        let c = ft.step(&wrench(reading(0.0))).unwrap();
        assert_eq!(c.flags & CONTACT_FLAG_TARED != 0, ft.tared());
    }
    assert!(ft.tared());
    for q in [0.3, -0.8, 1.4] {
        ft.on_joint_state(&joints(q));
        let c = ft.step(&wrench(reading(q))).unwrap();
        assert_eq!(c.flags, CONTACT_FLAG_TARED);
        assert!(c.wrench_s.iter().all(|v| v.abs() < 1e-9), "q={q}: {:?}", c.wrench_s);
    }
}

#[test]
fn non_finite_and_mismatched_inputs_are_rejected() {
    let tool = ToolParams { sensor: PoseParams::default(), contact: PoseParams::default(), mass: 0.0, com: [0.0; 3] };
    let mut ft = FrameTransform::new(one_joint_chain(), &tool, &FrameTransformParams::default(), 0);
    assert!(ft.step(&wrench([0.0; 6])).is_none(), "no joint state yet");
    let mut js = joints(0.0);
    js.count = 2;
    assert!(!ft.on_joint_state(&js));
    assert!(ft.on_joint_state(&joints(0.0)));
    assert!(ft.step(&wrench([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])).is_none());
    assert_eq!(ft.rejected, 2);
}

/// The start-up sign check against readings written by hand: a 0.5 kg tool under a sensor
/// whose F is G's frame at q = 0 weighs (0, 0, −4.905) N in F. Read that way (with an offset) the
/// tare completes; read turned over (+4.905 N) the check fails with its words and nothing is
/// published as tared — and a tolerance of 2 lets even that through (the override's degree).
#[test]
fn the_tools_weight_must_read_along_gravity_over_the_tare() {
    let tool = ToolParams { sensor: PoseParams::default(), contact: PoseParams::default(), mass: 0.5, com: [0.0; 3] };
    let p = FrameTransformParams { tare_samples: 5, ..Default::default() };
    let run = |fz: f64, tol: f64| {
        let mut ft = FrameTransform::new(one_joint_chain(), &tool, &p, 0).with_weight_check(tol);
        ft.on_joint_state(&joints(0.0));
        let mut fault = None;
        for _ in 0..5 {
            let c = ft.step(&wrench([0.4, -0.2, fz, 0.0, 0.0, 0.0])).unwrap();
            fault = fault.or(ft.sign_fault.take());
            if fault.is_some() {
                assert_eq!(c.flags & CONTACT_FLAG_TARED, 0, "a failed check publishes nothing as tared");
                assert!(!ft.tared() && ft.bias() == [0.0; 6]);
            }
        }
        fault
    };
    // Along gravity, with a 1.5 N offset against it: 3.4 N of 4.9 along the weight.
    assert_eq!(run(-4.905 + 1.5, 1.0), None);
    assert_eq!(run(-4.905 + 1.5, 0.5), None, "3.4 N ≥ 0.5 × 4.9");
    assert!(run(-4.905 + 3.0, 0.5).is_some(), "1.9 N < 0.5 × 4.9");
    let why = run(4.905, 1.0).expect("the weight turned over is refused");
    assert!(why.contains("reads against gravity") && why.contains("weight_check = false"), "{why}");
    assert!(why.contains("measured -4.9"), "the measured component named: {why}");
    assert_eq!(run(4.905, 2.0), None);
    // Not judged: a tool too light, or its weight not compensated.
    let light = ToolParams { mass: 0.01, ..tool.clone() };
    let mut ft = FrameTransform::new(one_joint_chain(), &light, &p, 0).with_weight_check(1.0);
    ft.on_joint_state(&joints(0.0));
    for _ in 0..5 {
        ft.step(&wrench([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]));
    }
    assert!(ft.tared() && ft.sign_fault.is_none());
}
