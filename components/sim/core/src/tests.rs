use super::*;
use crate::surface::{SurfaceParams, WetPatchParams};
use cabwipe_kinematics::tool::PoseParams;
use cabwipe_kinematics::{ChainJoint, JointKind};
use nalgebra::{Translation3, Unit, UnitQuaternion};

fn tool() -> ToolParams {
    ToolParams {
        sensor: PoseParams { xyz: [0.0, 0.0, 0.02], rpy: [0.0; 3] },
        contact: PoseParams { xyz: [0.0, 0.0, 0.12], rpy: [0.0; 3] },
        mass: 0.0,
        com: [0.0; 3],
    }
}

fn pad() -> PadParams {
    PadParams {
        radius: 0.04,
        thickness: 0.03,
        stiffness: 1000.0,
        damping: 0.0,
        friction: 0.0,
        friction_velocity: 1e-3,
        face_offset: 0.0,
        points: 400,
        relaxation: None,
        relaxation_time: None,
        static_friction: None,
        stribeck_velocity: None,
        patches: None,
        ripple: None,
        ripple_hz: None,
    }
}

fn params(pad: PadParams) -> SimParams {
    SimParams {
        physics_rate_hz: 1000.0,
        servo_time_constant: 0.02,
        surface: SurfaceParams::Plane { pose: PoseParams::default() },
        bumps: Vec::new(),
        wet_patches: Vec::new(),
        pad,
        tool: Default::default(),
        gravity: [0.0, 0.0, -9.81],
        // Long enough for the tests that hold one set-point for seconds.
        command_timeout_s: 10.0,
        profile: Default::default(),
        joints: Default::default(),
        encoder: Default::default(),
        servo: Default::default(),
        ft: Default::default(),
    }
}

/// A chain with one prismatic joint along G x whose flange N is at `pose`: S = N·(0,0,0.12).
fn chain_at(pose: Isometry3<f64>) -> Chain {
    Chain::from_parts(
        "g",
        "n",
        vec![ChainJoint {
            name: "slide".into(),
            kind: JointKind::Prismatic,
            axis: Unit::new_normalize(Vector3::x()),
            limits: JointLimits { lower: -1.0, upper: 1.0, velocity: 0.5 },
            pre: Isometry3::identity(),
        }],
        pose,
    )
}

/// Flange pose such that the tool points down (S z = −G z), S at height `h` above the plane z=0,
/// tilted by `alpha` about S's x axis.
fn down_pose(h: f64, alpha: f64) -> Isometry3<f64> {
    let r = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
    // S = N · (0, 0, 0.12): put S at (0, 0, h).
    let s_in_g = Vector3::new(0.0, 0.0, h);
    let n_pos = s_in_g - r * Vector3::new(0.0, 0.0, 0.12);
    Isometry3::from_parts(Translation3::from(n_pos), r)
}

#[test]
fn flat_pad_on_a_plane_gives_k_delta_and_no_torque() {
    let delta = 0.004;
    let mut p = Plant::new(chain_at(down_pose(-delta, 0.0)), &tool(), &params(pad()), &[0.0]).unwrap();
    let w = p.true_wrench().wrench;
    // Force on the tool pushes it back up: +G z = −S z = −F z.
    assert!((w[2] + 1000.0 * delta).abs() < 1e-9, "{w:?}");
    assert!(w[0].abs() < 1e-9 && w[1].abs() < 1e-9);
    // Moment about F of a centred push 0.1 m below F: ~0 (sunflower sampling is nearly symmetric).
    assert!(w[3].abs() < 2e-3 * 4.0 && w[4].abs() < 2e-3 * 4.0, "{w:?}");
    assert_eq!(p.truth().points_in_contact, 400);
    assert!(p.truth().alignment_error() < 1e-9);
    assert!((p.truth().normal_force - 4.0).abs() < 1e-9);
}

#[test]
fn tilted_pad_restoring_torque_matches_the_closed_form() {
    // Centre compression δ0, tilt α about S x: compression δ(y) = δ0 − α y (to first order), so
    // F = k δ0 and the moment about S's x axis is −k α E[y²] = −k α R²/4 for a uniform disk.
    let (delta, alpha, k, r) = (0.006, 0.05, 1000.0, 0.04);
    let mut p = Plant::new(chain_at(down_pose(-delta, alpha)), &tool(), &params(pad()), &[0.0]).unwrap();
    let w = p.true_wrench().wrench;
    let fz = -k * delta * alpha.cos();
    assert!((w[2] / fz - 1.0).abs() < 0.01, "force {} vs {fz}", w[2]);
    // Move the moment from F to S by hand: F is 0.1 m above S, r_{F/S} = (0, 0, −0.1) in S, and
    // (0, 0, −0.1) × (f_x, f_y, f_z) = (0.1 f_y, −0.1 f_x, 0).
    let tau_x_s = w[3] + 0.1 * w[1];
    let expect = k * alpha * r * r / 4.0;
    assert!((tau_x_s.abs() / expect - 1.0).abs() < 0.03, "torque {tau_x_s} vs ±{expect}");
    // Restoring: the tool was turned by +α about its own x axis; the deeper side is pushed back
    // harder, so the moment about S x is negative — it turns the tool back towards alignment.
    // With the paper's K_xy < 0, eq. 3 gives ω_x = K_xy·(0 − τ_x) < 0: back towards alignment.
    assert!(tau_x_s < 0.0, "moment {tau_x_s} must oppose the tilt");
    assert!((p.truth().alignment_error() - alpha).abs() < 1e-9);
}

#[test]
fn sliding_pad_drags_with_coulomb_friction() {
    let mut pp = pad();
    pp.friction = 0.4;
    let delta = 0.005;
    let mut p = Plant::new(chain_at(down_pose(-delta, 0.0)), &tool(), &params(pp), &[0.0]).unwrap();
    p.set_command(&[0.05]);
    p.advance_to(300_000_000);
    let w = p.true_wrench().wrench;
    let fn_ = 1000.0 * delta;
    let v = 0.05 * (1.0 - (-0.3f64 / 0.02).exp());
    let expect = 0.4 * fn_ * v / (v * v + 1e-6).sqrt();
    // Moving +G x; F's x axis is G's x (rotation about x), so the drag reads −x in F.
    assert!((w[0] + expect).abs() < 1e-3, "{} vs {}", w[0], -expect);
}

#[test]
fn on_a_wet_patch_the_pad_presses_and_drags_by_the_patchs_shares() {
    let mut pp = pad();
    pp.friction = 0.4;
    let delta = 0.005;
    let wet = |centre: [f64; 2]| {
        let mut sp = params(pp.clone());
        sp.wet_patches = vec![WetPatchParams { centre, radius: 0.2, stiffness: 0.25, friction: 0.5 }];
        sp.validate().unwrap();
        Plant::new(chain_at(down_pose(-delta, 0.0)), &tool(), &sp, &[0.0]).unwrap()
    };
    // The pad (4 cm) well inside the patch: k·s·δ, and μ·f·N.
    let mut p = wet([0.0, 0.0]);
    p.set_command(&[0.05]);
    p.advance_to(300_000_000);
    let w = p.true_wrench().wrench;
    let fn_ = 1000.0 * 0.25 * delta;
    assert!((w[2] + fn_).abs() < 1e-9, "{w:?}");
    assert!((p.truth().normal_force - fn_).abs() < 1e-9);
    let v = 0.05 * (1.0 - (-0.3f64 / 0.02).exp());
    let expect = 0.4 * 0.5 * fn_ * v / (v * v + 1e-6).sqrt();
    assert!((w[0] + expect).abs() < 1e-3, "{} vs {}", w[0], -expect);
    // A patch beside the pad (its edge 1 cm off the pad's rim) changes nothing.
    let mut p = wet([0.25, 0.0]);
    assert!((p.true_wrench().wrench[2] + 1000.0 * delta).abs() < 1e-9);
    // More than the surface carries, or shares outside (0, 1], are refused by name.
    let mut sp = params(pp.clone());
    sp.wet_patches = vec![WetPatchParams { centre: [0.0; 2], radius: 0.1, stiffness: 0.0, friction: 1.0 }];
    assert_eq!(sp.validate().unwrap_err().0, "wet_patches.stiffness");
    sp.wet_patches = vec![WetPatchParams { centre: [0.0; 2], radius: 0.1, stiffness: 0.5, friction: 1.0 }; 9];
    assert_eq!(sp.validate().unwrap_err().0, "wet_patches");
}

#[test]
fn servo_is_a_first_order_lag_and_hard_stops_are_counted() {
    let mut p = Plant::new(chain_at(down_pose(0.5, 0.0)), &tool(), &params(pad()), &[0.0]).unwrap();
    p.set_command(&[0.2]);
    p.advance_to(20_000_000); // one time constant
    let v = p.joint_state().velocity[0];
    assert!((v / 0.2 - (1.0 - (-1f64).exp())).abs() < 1e-9, "{v}");
    p.set_command(&[0.5]);
    p.advance_to(5_000_000_000);
    assert!((p.q()[0] - 1.0).abs() < 1e-12, "stopped at the upper limit");
    assert!(p.truth().limit_hits > 0);
}

#[test]
fn tool_weight_appears_in_the_sensor_frame() {
    let mut t = tool();
    t.mass = 0.5;
    t.com = [0.0, 0.01, 0.05];
    let mut p = Plant::new(chain_at(down_pose(0.5, 0.0)), &t, &params(pad()), &[0.0]).unwrap();
    let w = p.true_wrench().wrench;
    // F z points down (= −G z): the weight reads +4.905 N along F z; com × f = (0.01·4.905, 0, 0).
    let expect = [0.0, 0.0, 4.905, 0.01 * 4.905, 0.0, 0.0];
    for i in 0..6 {
        assert!((w[i] - expect[i]).abs() < 1e-9, "{w:?}");
    }
}

#[test]
fn the_robot_stops_itself_when_set_points_stop_coming() {
    let mut sp = params(pad());
    sp.command_timeout_s = 0.1;
    let mut p = Plant::new(chain_at(down_pose(0.5, 0.0)), &tool(), &sp, &[0.0]).unwrap();
    p.set_command(&[0.2]);
    p.advance_to(90_000_000);
    assert!(p.joint_state().velocity[0] > 0.15, "still moving before the timeout");
    p.advance_to(400_000_000);
    assert!(p.joint_state().velocity[0].abs() < 1e-3, "stopped after the timeout");
    assert_eq!(p.truth().robot_watchdog_stops, 1);
    let q = p.q()[0];
    p.advance_to(600_000_000);
    assert!((p.q()[0] - q).abs() < 1e-4, "and stays stopped");
}

/// A chain with one prismatic joint along G z, its flange N with the tool pointing down (S z =
/// −G z) and S at height `h` when the joint is at 0: pressing is moving the joint negative.
fn vertical_chain(h: f64) -> Chain {
    Chain::from_parts(
        "g",
        "n",
        vec![ChainJoint {
            name: "lift".into(),
            kind: JointKind::Prismatic,
            axis: Unit::new_normalize(Vector3::z()),
            limits: JointLimits { lower: -1.0, upper: 1.0, velocity: 0.5 },
            pre: Isometry3::identity(),
        }],
        down_pose(h, 0.0),
    )
}

#[test]
fn an_elastic_joint_and_the_pad_share_the_compression_as_springs_in_series() {
    // The motor is driven 10 mm into the plane (S starts on it). Rigid: the pad takes all of it,
    // F = k_pad·x. Series-elastic (k_j): F = k_j k_pad / (k_j + k_pad) · x.
    let (k_pad, k_j, x) = (1000.0, 3000.0, 0.01);
    let mut sp = params(pad());
    let mut rigid = Plant::new(vertical_chain(0.0), &tool(), &sp, &[0.0]).unwrap();
    sp.joints =
        profile::JointsParams { stiffness: Some(vec![k_j]), damping: Some(vec![200.0]), inertia: Some(vec![2.0]) };
    let mut soft = Plant::new(vertical_chain(0.0), &tool(), &sp, &[0.0]).unwrap();
    for p in [&mut rigid, &mut soft] {
        p.set_command(&[-0.02]);
        p.advance_to(500_000_000); // 0.5 s: the servo has gone 10 mm (and a bit of lag)
        p.set_command(&[0.0]);
    }
    // Hold until the motor and the link have settled, then read the force.
    for p in [&mut rigid, &mut soft] {
        for k in 1..=40 {
            p.set_command(&[0.0]);
            p.advance_to(500_000_000 + k * 50_000_000);
        }
    }
    let x_rigid = -rigid.q()[0];
    assert!((rigid.truth().normal_force - k_pad * x_rigid).abs() < 1e-6, "rigid: {}", rigid.truth().normal_force);
    // The soft plant's motor went as far as the rigid one's joint (same servo, same commands).
    let series = k_j * k_pad / (k_j + k_pad);
    let f = soft.truth().normal_force;
    assert!((f - series * x_rigid).abs() / (series * x_rigid) < 0.01, "{f} vs {}", series * x_rigid);
    // The link lags the motor by F/k_j.
    assert!((-soft.q()[0] - (x_rigid - f / k_j)).abs() < 1e-4, "link {} vs {}", soft.q()[0], x_rigid - f / k_j);
    assert!((x_rigid - x).abs() < 2e-3, "{x_rigid}");
}

#[test]
fn the_encoder_quantizes_and_the_sensor_lags_with_its_bandwidth() {
    let mut sp = params(pad());
    sp.encoder = profile::EncoderParams { resolution: Some(1e-3), noise_std: None };
    sp.ft = profile::FtParams { bandwidth_hz: Some(20.0), drift_rate: None, drift_walk: None };
    // In the air, moving up at 0.1 m/s: positions in whole millimetres.
    let mut p = Plant::new(vertical_chain(0.3), &tool(), &sp, &[0.0]).unwrap();
    p.set_command(&[0.1]);
    for k in 1..=50u64 {
        p.advance_to(k * 10_000_000);
        let js = p.joint_state();
        let q = js.position[0];
        assert!(((q / 1e-3).round() - q / 1e-3).abs() < 1e-9, "{q}");
        assert!((q - p.q()[0]).abs() <= 0.5e-3 + 1e-12);
    }
    // Pressed into the plane at 0.5 m/s, the force rises faster than a 20 Hz sensor follows.
    let mut p = Plant::new(vertical_chain(0.3), &tool(), &sp, &[0.0]).unwrap();
    p.advance_to(1_000_000);
    assert!(p.true_wrench().wrench[2].abs() < 1e-9, "in the air");
    p.set_command(&[-0.5]);
    // The first-order response to the true force, computed here step by step.
    let a = 1.0 - (-2.0 * std::f64::consts::PI * 20.0 * 1e-3f64).exp();
    let (mut y, mut worst_lag) = (0.0, 0.0f64);
    for k in 2..=700u64 {
        p.advance_to(k * 1_000_000);
        let truth = -p.truth().normal_force;
        y += a * (truth - y);
        let read = p.true_wrench().wrench[2];
        assert!((read - y).abs() < 1e-9 * (1.0 + y.abs()), "step {k}: {read} vs {y}");
        worst_lag = worst_lag.max((read - truth).abs());
    }
    assert!(worst_lag > 1.0, "the pad was pressed: {worst_lag}");
}

#[test]
fn a_rotating_brush_ripples_the_normal_force_at_its_frequency() {
    let mut pp = pad();
    pp.ripple = Some(0.3);
    pp.ripple_hz = Some(5.0);
    let delta = 0.004;
    let mut p = Plant::new(chain_at(down_pose(-delta, 0.0)), &tool(), &params(pp), &[0.0]).unwrap();
    // A quarter period (50 ms) on: (1 + 0.3)·k·δ; half a period: k·δ; three quarters: 0.7·k·δ.
    for (t_ms, factor) in [(50u64, 1.3), (100, 1.0), (150, 0.7)] {
        p.advance_to(t_ms * 1_000_000);
        let f = p.truth().normal_force;
        assert!((f - factor * 1000.0 * delta).abs() < 1e-9, "{t_ms} ms: {f}");
    }
}
