use super::*;
use cabwipe_kinematics::tool::PoseParams;
use nalgebra::DMatrix;
use std::path::PathBuf;

fn robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../robots")
}

fn tool() -> ToolParams {
    ToolParams {
        sensor: PoseParams { xyz: [0.0, 0.0, 0.02], rpy: [0.0; 3] },
        contact: PoseParams { xyz: [0.01, -0.02, 0.15], rpy: [0.1, -0.2, 0.3] },
        mass: 0.0,
        com: [0.0; 3],
    }
}

fn js(q: &[f64]) -> JointState {
    let mut s = JointState { count: q.len() as u32, ..Default::default() };
    s.position[..q.len()].copy_from_slice(q);
    s
}

fn twists(motion: [f64; 6], sel: [f64; 6], force: [f64; 6]) -> (ForceTwist, MotionTwist) {
    (
        ForceTwist { twist: force, ..Default::default() },
        MotionTwist { twist: motion, selection: sel, ..Default::default() },
    )
}

/// ᴳẋ from the S twist, by hand from the contact frame's FK (independent of the solver's path).
fn expected_xdot(chain: &Chain, q: &[f64], u: [f64; 6]) -> (Vector6<f64>, DMatrix<f64>) {
    let t = chain.tip_pose(q).unwrap() * tool().n_t_s();
    let r = t.rotation.to_rotation_matrix();
    let v = r * Vector3::new(u[0], u[1], u[2]);
    let w = r * Vector3::new(u[3], u[4], u[5]);
    let mut ws = chain.workspace();
    chain.forward(q, &mut ws).unwrap();
    let mut j = chain.jacobian_buffer();
    chain.jacobian(&ws, &tool().n_t_s().translation.vector, &mut j).unwrap();
    let jd = DMatrix::from_iterator(6, chain.dof(), j.iter().copied());
    (Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z), jd)
}

#[test]
fn seven_dof_solution_is_the_minimum_norm_pseudo_inverse() {
    let chain = Chain::from_urdf_file(&robots().join("baxter.urdf"), "base", "left_gripper").unwrap();
    let q = [0.1, -0.5, -0.3, 1.2, 0.4, 0.9, -0.2];
    let p = IkParams { posture_gain: 0.0, ..Default::default() };
    let mut ik = IkSolver::new(chain.clone(), &tool(), &q, &p, 0).unwrap();
    let u = [0.01, -0.02, 0.005, 0.03, -0.01, 0.02];
    let (f, m) = twists(u, [1.0; 6], [0.0; 6]);
    let cmd = ik.step(&js(&q), &f, &m).unwrap();
    assert_eq!(ik.last_damping_sq, 0.0, "far from singularities: no damping");
    let (xdot, j) = expected_xdot(&chain, &q, u);
    // Second method: nalgebra's SVD pseudo-inverse.
    let pinv = j.clone().pseudo_inverse(1e-12).unwrap();
    let qd_ref = &pinv * DMatrix::from_column_slice(6, 1, xdot.as_slice());
    for i in 0..7 {
        assert!((cmd.velocity[i] - qd_ref[i]).abs() < 1e-9, "joint {i}: {} vs {}", cmd.velocity[i], qd_ref[i]);
    }
    assert_eq!(cmd.limited, 0);
}

#[test]
fn posture_term_stays_in_the_null_space() {
    let chain = Chain::from_urdf_file(&robots().join("iiwa7.urdf"), "world", "iiwa_link_ee").unwrap();
    let q = [0.3, 0.6, -0.2, -1.1, 0.4, 0.7, 0.1];
    let posture = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0];
    let p = IkParams { posture_gain: 1.0, ..Default::default() };
    let mut ik = IkSolver::new(chain.clone(), &tool(), &posture, &p, 0).unwrap();
    let u = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
    let (f, m) = twists(u, [1.0; 6], [0.0; 6]);
    let cmd = ik.step(&js(&q), &f, &m).unwrap();
    let (xdot, j) = expected_xdot(&chain, &q, u);
    let qd = DMatrix::from_column_slice(7, 1, &cmd.velocity[..7]);
    let achieved = &j * &qd;
    for i in 0..6 {
        assert!((achieved[i] - xdot[i]).abs() < 1e-9, "task row {i}: {} vs {}", achieved[i], xdot[i]);
    }
    // And it moves towards the posture: the null-space part has positive projection on it.
    let pinv = j.clone().pseudo_inverse(1e-12).unwrap();
    let minimal = &pinv * DMatrix::from_column_slice(6, 1, xdot.as_slice());
    let extra = &qd - minimal;
    let target = DMatrix::from_iterator(7, 1, posture.iter().zip(q.iter()).map(|(a, b)| a - b));
    assert!(extra.dot(&target) > 0.0);
}

#[test]
fn selection_matrix_of_eq_1() {
    let (f, m) =
        twists([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [1.0, 1.0, 0.0, 0.0, 0.0, 1.0], [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]);
    assert_eq!(IkSolver::select(&m, &f), [1.0, 2.0, -3.0, -4.0, -5.0, 6.0]);
}

#[test]
fn six_dof_exact_inverse_and_damping_at_a_singularity() {
    let chain = Chain::from_urdf_file(&robots().join("ur5.urdf"), "base_link", "tool0").unwrap();
    let q = [0.2, -1.2, 1.4, -1.5, -1.3, 0.4];
    let mut ik = IkSolver::new(chain.clone(), &tool(), &q, &IkParams::default(), 0).unwrap();
    let u = [0.0, 0.01, -0.01, 0.02, 0.0, 0.0];
    let (f, m) = twists(u, [1.0; 6], [0.0; 6]);
    let cmd = ik.step(&js(&q), &f, &m).unwrap();
    let (xdot, j) = expected_xdot(&chain, &q, u);
    let qd_ref = j.clone().try_inverse().unwrap() * DMatrix::from_column_slice(6, 1, xdot.as_slice());
    for i in 0..6 {
        assert!((cmd.velocity[i] - qd_ref[i]).abs() < 1e-9);
    }
    // Wrist singularity of the UR5: q5 = 0 aligns the wrist 1 and wrist 3 axes.
    let qs = [0.2, -1.2, 1.4, -1.5, 0.0, 0.4];
    let cmd = ik.step(&js(&qs), &f, &m).unwrap();
    assert!(ik.last_damping_sq > 0.0, "damping rises at the singularity");
    assert!(cmd.velocity[..6].iter().all(|v| v.is_finite()));
}

#[test]
fn velocity_limits_scale_uniformly() {
    let chain = Chain::from_urdf_file(&robots().join("ur5.urdf"), "base_link", "tool0").unwrap();
    let vmax: Vec<f64> = chain.limits().map(|l| l.velocity * 0.8).collect();
    let q = [0.2, -1.2, 1.4, -1.5, -1.3, 0.4];
    let p = IkParams { limit_margin: 0.0, ..Default::default() };
    let mut ik = IkSolver::new(chain.clone(), &tool(), &q, &p, 0).unwrap();
    let (f, m) = twists([0.001, 0.002, -0.001, 0.0, 0.003, 0.0], [1.0; 6], [0.0; 6]);
    let slow = ik.step(&js(&q), &f, &m).unwrap();
    let (f, m) = twists([10.0, 20.0, -10.0, 0.0, 30.0, 0.0], [1.0; 6], [0.0; 6]);
    let fast = ik.step(&js(&q), &f, &m).unwrap();
    assert_eq!(fast.limited & LIMITED_VELOCITY, LIMITED_VELOCITY);
    let ratio = (0..6).map(|i| fast.velocity[i].abs() / vmax[i]).fold(0.0, f64::max);
    assert!((ratio - 1.0).abs() < 1e-12, "the fastest joint runs exactly at its limit");
    // Same direction as the unsaturated solution (10000× the slow one).
    let k = fast.velocity[0] / slow.velocity[0];
    for i in 0..6 {
        assert!((fast.velocity[i] - k * slow.velocity[i]).abs() < 1e-9 * k.abs());
    }
}

#[test]
fn position_limits_are_never_crossed() {
    let chain = Chain::from_urdf_file(&robots().join("panda.urdf"), "panda_link0", "panda_hand_tcp").unwrap();
    let lim: Vec<_> = chain.limits().copied().collect();
    let p = IkParams::default();
    let mut q = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.7];
    q[3] = lim[3].upper - p.limit_margin - 0.001; // joint 4 just inside its upper margin
    let mut ik = IkSolver::new(chain.clone(), &tool(), &q, &p, 0).unwrap();
    // Try many task directions: joint 4 never ends up beyond its limit within the horizon.
    let dirs =
        [[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05], [-0.05, 0.0, 0.0], [0.0, -0.05, 0.0], [0.0, 0.0, -0.05]];
    let mut held = 0;
    for d in dirs {
        let (f, m) = twists([d[0], d[1], d[2], 0.0, 0.0, 0.0], [1.0; 6], [0.0; 6]);
        let cmd = ik.step(&js(&q), &f, &m).unwrap();
        for i in 0..7 {
            let next = q[i] + cmd.velocity[i] * p.limit_horizon;
            assert!(
                next <= lim[i].upper - p.limit_margin + 1e-12 && next >= lim[i].lower + p.limit_margin - 1e-12,
                "joint {i}"
            );
        }
        held += (cmd.limited & LIMITED_POSITION != 0) as u32;
    }
    assert!(held > 0, "some direction pushed joint 4 into its limit");
}

#[test]
fn bad_input_is_rejected() {
    let chain = Chain::from_urdf_file(&robots().join("ur5.urdf"), "base_link", "tool0").unwrap();
    let q = [0.2, -1.2, 1.4, -1.5, -1.3, 0.4];
    let mut ik = IkSolver::new(chain, &tool(), &q, &IkParams::default(), 0).unwrap();
    let (f, mut m) = twists([0.0; 6], [1.0; 6], [0.0; 6]);
    m.twist[2] = f64::NAN;
    assert!(ik.step(&js(&q), &f, &m).is_none());
    m.twist[2] = 0.0;
    assert!(ik.step(&js(&q[..5]), &f, &m).is_none());
    assert_eq!(ik.rejected, 2);
}
