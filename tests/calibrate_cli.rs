//! `cabwipe calibrate tool`: the arm moved through static wrist poses by its own actuator bridge,
//! the tool's mass, centre of mass and the sensor's bias identified, and a calibrated manifest
//! written — checked against the sim plant's truth (`[sim.tool]`, which the controller's `[tool]`
//! gets wrong by 50 %), with the Baxter profile's sensor noise, drift and joint elasticity on;
//! and through the emulated Baxter (TCPROS) and Net F/T (RDT) unchanged.

use crate::common::*;
use serde_json::Value;
use std::path::Path;

fn calibrate(m: &Path, args: &[&str]) -> (Value, std::process::Output) {
    let mut all = vec!["calibrate", "tool", m.to_str().unwrap(), "--json"];
    all.extend_from_slice(args);
    let o = cabwipe(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    (json(&o), o)
}

/// The identified values against a truth the test states (not the command's own figures).
fn assert_identified(v: &Value, mass: f64, com: [f64; 3], what: &str) {
    let id = &v["identified"];
    let m = f(id, &["mass"]);
    assert!((m - mass).abs() / mass <= 0.02, "{what}: mass {m} kg, truth {mass}: {v}");
    let c: Vec<f64> = (0..3).map(|i| id["com"][i].as_f64().unwrap()).collect();
    let err = ((c[0] - com[0]).powi(2) + (c[1] - com[1]).powi(2) + (c[2] - com[2]).powi(2)).sqrt();
    assert!(err <= 0.002, "{what}: com {c:?}, truth {com:?}: {v}");
}

#[test]
fn a_tool_weighed_wrong_by_half_is_identified_on_the_realistic_plant() {
    let _turn = realtime_turn();
    // The controller believes 0.45 kg at 75 mm; the plant's tool is 0.3 kg at 50 mm.
    let (dir, m) = manifest_copy(
        "calibrate_sim",
        "launch/baxter_spiral.toml",
        "\n[sim.tool]\nmass = 0.3\ncom = [0.0, 0.0, 0.05]\n",
    );
    let text = std::fs::read_to_string(&m).unwrap();
    let wrong = text.replacen("mass = 0.3  ", "mass = 0.45 ", 1).replacen(
        "com = [0.0, 0.0, 0.05] ",
        "com = [0.0, 0.0, 0.075]",
        1,
    );
    assert_ne!(wrong, text, "the [tool] lines");
    std::fs::write(&m, &wrong).unwrap();
    let (v, _) =
        calibrate(&m, &["--poses", "8", "--samples", "60", "--speed", "1.0", "--set", "sim.profile=\"baxter\""]);
    assert_identified(&v, 0.3, [0.0, 0.0, 0.05], "baxter profile");
    // The sensor's bias as the plant's sensor has it ([sensor] bias, plus its drift: within 0.3 N).
    let bias = [1.2, -0.8, 2.5, 0.03, -0.02, 0.01];
    for (i, b) in bias.iter().enumerate() {
        let got = v["identified"]["bias"][i].as_f64().unwrap();
        assert!((got - b).abs() <= if i < 3 { 0.3 } else { 0.005 }, "bias[{i}] {got}, truth {b}: {v}");
    }
    assert_eq!(f(&v, &["poses"]), 9.0, "8 poses and the first again: {v}");
    // The calibrated manifest: the identified values in [tool], the rest as written, valid.
    let out = dir.join("m.calibrated.toml");
    assert_eq!(v["out"].as_str(), Some(out.to_str().unwrap()));
    let cal: toml::Table = std::fs::read_to_string(&out).unwrap().parse().unwrap();
    let mass = cal["tool"]["mass"].as_float().unwrap();
    assert!((mass - f(&v, &["identified", "mass"])).abs() < 1e-4, "{cal:?}");
    assert_eq!(cal["sim"]["tool"]["mass"].as_float(), Some(0.3));
    assert!(std::fs::read_to_string(&out).unwrap().contains("# Baxter, spiral pattern"), "comments kept");
    let o = cabwipe(&["validate", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn the_emulated_baxter_and_net_ft_are_driven_unchanged() {
    let _turn = realtime_turn();
    // Baxter over TCPROS and the Net F/T over RDT, both emulated by the sim plant on loopback.
    let (_dir, m) = manifest_copy("calibrate_ros1", "launch/baxter_ros1.toml", "");
    let (v, _) = calibrate(&m, &["--poses", "6", "--samples", "40", "--speed", "0.5"]);
    assert_identified(&v, 0.3, [0.0, 0.0, 0.05], "baxter over ROS 1");
}

#[test]
fn bad_requests_are_named_before_anything_moves() {
    let _turn = busy_turn();
    let (dir, m) = manifest_copy("calibrate_bad", "launch/baxter_spiral.toml", "");
    let other = scratch("calibrate_elsewhere").join("x.toml");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--poses".into(), "2".into()], "3 poses: at least 3 with different wrist orientations"),
        (vec!["--out".into(), other.display().to_string()], "into the manifest's folder"),
        (vec!["--lift".into(), "0.9".into()], "--lift must be in [0, 0.5] m"),
        (vec!["--set".into(), "tool.mass=-1.0".into()], "mass"),
    ];
    for (args, want) in cases {
        let mut all = vec!["calibrate", "tool", m.to_str().unwrap()];
        all.extend(args.iter().map(|s| s.as_str()));
        let o = cabwipe(&all);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(want) && !e.contains("panicked"), "{args:?}: {e}");
    }
    assert!(!dir.join("m.calibrated.toml").exists(), "nothing written");
}
