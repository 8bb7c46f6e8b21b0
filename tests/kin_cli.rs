//! `cabwipe kin` as a user runs it.
use crate::common::*;

#[test]
fn kin_prints_fk_and_jacobian_matching_the_independent_reference() {
    let _turn = busy_turn();
    // First UR5 case of the independent Python reference (q = 0), point (0.013, −0.021, 0.087).
    let refs: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("libs/kinematics/tests/reference/fk_reference.json")).unwrap(),
    )
    .unwrap();
    let case = refs.as_array().unwrap().iter().find(|c| c["urdf"] == "ur5.urdf").unwrap();
    let q: Vec<String> = case["q"].as_array().unwrap().iter().map(|v| v.to_string()).collect();
    let o = cabwipe(&[
        "kin",
        "--urdf",
        "robots/ur5.urdf",
        "--base",
        "base_link",
        "--tip",
        "tool0",
        "--point",
        "0.013,-0.021,0.087",
        "--q",
        &q.join(","),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["joint_names"].as_array().unwrap().len(), 6);
    for i in 0..3 {
        assert!((v["position"][i].as_f64().unwrap() - case["point_position"][i].as_f64().unwrap()).abs() < 1e-9);
        for k in 0..3 {
            assert!(
                (v["rotation"][i][k].as_f64().unwrap() - case["tip_rotation"][3 * i + k].as_f64().unwrap()).abs()
                    < 1e-9
            );
        }
    }
    for r in 0..6 {
        for k in 0..6 {
            assert!(
                (v["jacobian"][r][k].as_f64().unwrap() - case["point_jacobian"][r][k].as_f64().unwrap()).abs() < 1e-9
            );
        }
    }
}

#[test]
fn kin_negative_joint_values_parse() {
    let _turn = busy_turn();
    let o = cabwipe(&[
        "kin",
        "--urdf",
        "robots/z1.urdf",
        "--base",
        "world",
        "--tip",
        "link06",
        "--q",
        "-0.1,0.5,-0.7,0.2,-0.3,0.4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn assert_user_error(args: &[&str], must_contain: &[&str]) {
    let o = cabwipe(args);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: {}", stderr(&o));
    let e = stderr(&o);
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    for m in must_contain {
        assert!(e.contains(m), "`{m}` missing from: {e}");
    }
}

#[test]
fn kin_bad_input_is_one_clear_error_with_exit_code_2() {
    let _turn = busy_turn();
    let dir = scratch("kin-bad");
    let bad = write(&dir, "bad.urdf", "<robot name='x'><link name='a'/>");
    let bad_s = bad.display().to_string();
    assert_user_error(
        &["kin", "--urdf", "robots/ur5.urdf", "--base", "base_link", "--tip", "tool0", "--q", "0,0"],
        &["ur5.urdf", "6 joints", "2 values"],
    );
    assert_user_error(
        &["kin", "--urdf", "robots/ur5.urdf", "--base", "base_link", "--tip", "nope", "--q", "0"],
        &["ur5.urdf", "`nope`"],
    );
    assert_user_error(
        &["kin", "--urdf", "robots/ur5.urdf", "--base", "tool0", "--tip", "base_link", "--q", "0"],
        &["ur5.urdf", "no serial chain", "tool0"],
    );
    assert_user_error(
        &["kin", "--urdf", "robots/missing.urdf", "--base", "a", "--tip", "b", "--q", "0"],
        &["missing.urdf"],
    );
    assert_user_error(&["kin", "--urdf", &bad_s, "--base", "a", "--tip", "b", "--q", "0"], &["bad.urdf", "malformed"]);
    assert_user_error(
        &["kin", "--urdf", "robots/ur5.urdf", "--base", "base_link", "--tip", "tool0", "--q", "0,0,x,0,0,0"],
        &["--q", "`x`"],
    );
    // Baxter: link and joint names coincide (left_hand is both); the chain is still found.
    let o = cabwipe(&[
        "kin",
        "--urdf",
        "robots/baxter.urdf",
        "--base",
        "base",
        "--tip",
        "left_hand",
        "--q",
        "0,0,0,0,0,0,0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}
