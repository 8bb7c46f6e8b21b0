//! Every robot of `robots/`: forward kinematics and point Jacobians against an independent
//! implementation (tests/reference/fk_reference.py, plain Python), and the Jacobian against
//! central finite differences of this crate's forward kinematics.
use cabwipe_kinematics::Chain;
use nalgebra::{Matrix3, Vector3};
use std::path::PathBuf;

fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

#[derive(serde::Deserialize)]
struct Case {
    urdf: String,
    base: String,
    tip: String,
    q: Vec<f64>,
    tip_position: [f64; 3],
    tip_rotation: [f64; 9],
    point: [f64; 3],
    point_position: [f64; 3],
    point_jacobian: Vec<Vec<f64>>,
}

fn cases() -> Vec<Case> {
    let text =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/reference/fk_reference.json"))
            .unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn forward_kinematics_and_jacobian_match_independent_reference() {
    let cases = cases();
    assert_eq!(cases.len(), 35, "7 chains x 5 configurations");
    for c in &cases {
        let chain = Chain::from_urdf_file(&robots_dir().join(&c.urdf), &c.base, &c.tip).unwrap();
        let mut ws = chain.workspace();
        let t = chain.forward(&c.q, &mut ws).unwrap();
        let m = t.rotation.to_rotation_matrix();
        for i in 0..3 {
            assert!((t.translation.vector[i] - c.tip_position[i]).abs() < 1e-9, "{} {} q={:?}", c.urdf, c.tip, c.q);
            for k in 0..3 {
                assert!((m[(i, k)] - c.tip_rotation[3 * i + k]).abs() < 1e-9, "{} rotation", c.urdf);
            }
        }
        let mut jac = chain.jacobian_buffer();
        let p = chain.jacobian(&ws, &Vector3::from(c.point), &mut jac).unwrap();
        for i in 0..3 {
            assert!((p[i] - c.point_position[i]).abs() < 1e-9);
        }
        for r in 0..6 {
            for k in 0..chain.dof() {
                assert!((jac[(r, k)] - c.point_jacobian[r][k]).abs() < 1e-9, "{} J[{r},{k}]", c.urdf);
            }
        }
    }
}

/// Rotation vector of a small rotation: vee((R - R^T) / 2) = sin(angle) * axis, which equals
/// angle * axis to O(angle^3) and, unlike acos of the trace, keeps full precision for tiny angles.
fn rot_vec(r: &Matrix3<f64>) -> Vector3<f64> {
    let a = (r - r.transpose()) * 0.5;
    Vector3::new(a[(2, 1)], a[(0, 2)], a[(1, 0)])
}

#[test]
fn jacobian_matches_central_finite_differences() {
    let point = Vector3::new(0.02, -0.01, 0.12);
    let h = 1e-6;
    for c in cases() {
        let chain = Chain::from_urdf_file(&robots_dir().join(&c.urdf), &c.base, &c.tip).unwrap();
        let mut ws = chain.workspace();
        chain.forward(&c.q, &mut ws).unwrap();
        let mut jac = chain.jacobian_buffer();
        chain.jacobian(&ws, &point, &mut jac).unwrap();
        for k in 0..chain.dof() {
            let mut qp = c.q.clone();
            let mut qm = c.q.clone();
            qp[k] += h;
            qm[k] -= h;
            let tp = chain.tip_pose(&qp).unwrap();
            let tm = chain.tip_pose(&qm).unwrap();
            let dp = (tp * nalgebra::Point3::from(point) - tm * nalgebra::Point3::from(point)) / (2.0 * h);
            let dr = tp.rotation.to_rotation_matrix().into_inner()
                * tm.rotation.to_rotation_matrix().into_inner().transpose();
            let w = rot_vec(&dr) / (2.0 * h);
            for i in 0..3 {
                assert!(
                    (jac[(i, k)] - dp[i]).abs() < 1e-8,
                    "{} {}: linear J[{i},{k}] {} vs fd {}",
                    c.urdf,
                    c.tip,
                    jac[(i, k)],
                    dp[i]
                );
                assert!(
                    (jac[(3 + i, k)] - w[i]).abs() < 1e-8,
                    "{} {}: angular J[{},{k}] {} vs fd {}",
                    c.urdf,
                    c.tip,
                    3 + i,
                    jac[(3 + i, k)],
                    w[i]
                );
            }
        }
    }
}

#[test]
fn chains_have_the_documented_joints() {
    let expect: &[(&str, &str, &str, usize, &str)] = &[
        ("baxter.urdf", "base", "left_gripper", 7, "left_s0"),
        ("baxter.urdf", "base", "right_gripper", 7, "right_s0"),
        ("panda.urdf", "panda_link0", "panda_hand_tcp", 7, "panda_joint1"),
        ("iiwa7.urdf", "world", "iiwa_link_ee", 7, "iiwa_joint_1"),
        ("iiwa14.urdf", "world", "iiwa_link_ee", 7, "iiwa_joint_1"),
        ("ur5.urdf", "base_link", "tool0", 6, "shoulder_pan_joint"),
        ("z1.urdf", "world", "link06", 6, "joint1"),
    ];
    for &(f, b, t, n, first) in expect {
        let chain = Chain::from_urdf_file(&robots_dir().join(f), b, t).unwrap();
        assert_eq!(chain.dof(), n, "{f}");
        assert_eq!(chain.joint_names().next(), Some(first));
        for l in chain.limits() {
            assert!(l.lower < l.upper && l.velocity > 0.0 && l.velocity.is_finite(), "{f}: {l:?}");
        }
    }
}

/// The link tree's per-joint transforms (what a 3D view draws), composed from the tip link up to
/// the base, reproduce the reference tip pose: the two code paths share only the URDF parser.
#[test]
fn link_tree_transforms_compose_to_the_reference_tip_pose() {
    use cabwipe_kinematics::tree::LinkTree;
    use std::collections::HashMap;
    for c in &cases() {
        let path = robots_dir().join(&c.urdf);
        let text = std::fs::read_to_string(&path).unwrap();
        let tree = LinkTree::from_urdf_str(&text, &path).unwrap();
        let chain = Chain::from_urdf_file(&path, &c.base, &c.tip).unwrap();
        let q: HashMap<&str, f64> = chain.joint_names().zip(c.q.iter().copied()).collect();
        let by_child: HashMap<String, (String, nalgebra::Isometry3<f64>)> =
            tree.transforms(|n| q.get(n).copied()).map(|(j, t)| (j.child.clone(), (j.parent.clone(), t))).collect();
        let mut link = c.tip.clone();
        let mut t = nalgebra::Isometry3::identity();
        while link != c.base {
            let (parent, tj) = by_child.get(&link).unwrap_or_else(|| panic!("{}: no parent of {link}", c.urdf));
            t = tj * t;
            link = parent.clone();
        }
        let m = t.rotation.to_rotation_matrix();
        for i in 0..3 {
            assert!((t.translation.vector[i] - c.tip_position[i]).abs() < 1e-9, "{} {}", c.urdf, c.tip);
            for k in 0..3 {
                assert!((m[(i, k)] - c.tip_rotation[3 * i + k]).abs() < 1e-9, "{} rotation", c.urdf);
            }
        }
    }
}

/// `reach()` bounds the tip's distance on every robot, checked against the independent
/// reference's tip positions and against many configurations of this crate's forward kinematics;
/// and it is not loose by more than the folding of the arm allows (within 2× of the farthest seen).
#[test]
fn reach_bounds_every_tip_position() {
    for c in &cases() {
        let chain = Chain::from_urdf_file(&robots_dir().join(&c.urdf), &c.base, &c.tip).unwrap();
        let d = Vector3::from(c.tip_position).norm();
        assert!(d <= chain.reach() + 1e-9, "{} {}: {d} > {}", c.urdf, c.tip, chain.reach());
    }
    let chain = Chain::from_urdf_file(&robots_dir().join("ur5.urdf"), "base_link", "tool0").unwrap();
    let mut ws = chain.workspace();
    let mut farthest: f64 = 0.0;
    // A deterministic sweep (a 7-point grid per joint over ±π on the first four joints).
    let steps = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0];
    for a in steps {
        for b in steps {
            for e in steps {
                for w in steps {
                    let q = [a, b, e, w, 0.5, 0.0];
                    let t = chain.forward(&q, &mut ws).unwrap();
                    farthest = farthest.max(t.translation.vector.norm());
                }
            }
        }
    }
    assert!(farthest <= chain.reach(), "{farthest} > {}", chain.reach());
    assert!(chain.reach() < 2.0 * farthest, "reach {} is loose: farthest seen {farthest}", chain.reach());
}
