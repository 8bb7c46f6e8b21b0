//! `cabwipe sim` end to end: the paper's five experiments against their acceptance bounds,
//! reproducibility, a short pattern on an analytic surface, and bad manifests.
use crate::common::*;
use serde_json::Value;

fn sim_json(manifest: &str, extra: &[&str]) -> (Value, std::process::Output) {
    let mut args = vec!["sim", manifest, "--json", "--quiet"];
    args.extend_from_slice(extra);
    let o = cabwipe(&args);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap_or_else(|e| panic!("{manifest}: {e}\n{}", stderr(&o)));
    (v, o)
}

/// The paper's law on the ideal plant, as `--set` arguments ([`PAPER_IDEAL`]).
const IDEAL: [&str; 4] = ["--set", PAPER_IDEAL[0], "--set", PAPER_IDEAL[1]];

/// The acceptance bounds of the control-stages issue (the paper's law on the ideal plant), for
/// one Table I experiment.
fn check_table_i_row(manifest: &str, fz_setpoint: f64) {
    let (v, o) = sim_json(manifest, &IDEAL);
    assert!(o.status.success(), "{manifest}: {v}");
    assert_table_i_bounds(&v, manifest, fz_setpoint);
    for key in ["duration_s", "steps"] {
        assert!(v[key].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn table_i_baxter_spiral() {
    let _turn = busy_turn();
    check_table_i_row("launch/baxter_spiral.toml", -10.0);
}
#[test]
fn table_i_baxter_raster_3cm() {
    let _turn = busy_turn();
    check_table_i_row("launch/baxter_raster_3cm.toml", -10.0);
}
#[test]
fn table_i_baxter_raster_6cm() {
    let _turn = busy_turn();
    check_table_i_row("launch/baxter_raster_6cm.toml", -10.0);
}
#[test]
fn table_i_prototype_raster_1p5cm() {
    let _turn = busy_turn();
    check_table_i_row("launch/prototype_raster_1p5cm.toml", -4.0);
}
#[test]
fn table_i_prototype_raster_3cm() {
    let _turn = busy_turn();
    check_table_i_row("launch/prototype_raster_3cm.toml", -4.0);
}

#[test]
fn short_pattern_on_a_tilted_plane_aligns_the_tool_and_is_reproducible() {
    let _turn = busy_turn();
    let m = "launch/examples/ur5_tilted_plane.toml";
    let (a, o) = sim_json(m, &["--seed", "7"]);
    assert!(o.status.success(), "{a}");
    let (b, _) = sim_json(m, &["--seed", "7"]);
    assert_eq!(a, b, "same manifest and seed, same output");
    let (c, _) = sim_json(m, &["--seed", "8"]);
    assert_ne!(a["force_z_n"], c["force_z_n"], "another seed, other noise");
    // The plane is tilted 20°; the tool starts vertical. Once wiping, it must hold the plane's
    // normal: the mean over the contact phase includes the initial 20° transient.
    assert!(f(&a, &["alignment_error_deg", "mean"]) < 3.0, "{a}");
    assert!(f(&a, &["tracking_error_mm", "max"]) < 3.0, "{a}");
}

fn baxter_6cm_with_pad_radius(r: &str, name: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("launch/baxter_raster_6cm.toml"))
        .unwrap()
        .replace("radius = 0.05 ", &format!("radius = {r} "))
        .replace(
            "\"../robots/baxter.urdf\"",
            &format!("{:?}", root().join("robots/baxter.urdf").display().to_string()),
        );
    assert!(text.contains(&format!("radius = {r} ")));
    write(&scratch(name), "m.toml", &text)
}

#[test]
fn coverage_drops_when_the_pad_is_narrower_than_the_line_spacing() {
    let _turn = busy_turn();
    // 4 lines 6 cm apart wiped by a 5 cm pad leave strips between the lines unwiped.
    let p = baxter_6cm_with_pad_radius("0.025", "narrow-pad");
    let (v, _) = sim_json(p.to_str().unwrap(), &IDEAL);
    assert_eq!(v["completed"], true, "{v}");
    let cov = f(&v, &["coverage_pct"]);
    assert!(cov > 60.0 && cov < 92.0, "{cov}");
}

#[test]
fn a_pad_too_small_to_align_is_abandoned_safely() {
    let _turn = busy_turn();
    // A 2.4 cm pad meets the 34°-tilted first corner on its rim and cannot align: the tracker
    // must give up, retract and stop rather than push on.
    let p = baxter_6cm_with_pad_radius("0.012", "tiny-pad");
    let (v, o) = sim_json(p.to_str().unwrap(), &IDEAL);
    assert_eq!(o.status.code(), Some(1), "not completed → exit code 1");
    assert_eq!(v["completed"], false);
    assert_eq!(v["final_phase"], "aborted", "{v}");
    assert_ne!(v["fault"], "none");
    assert!(f(&v, &["duration_s"]) < 60.0, "stopped early: {v}");
}

#[test]
fn a_tight_force_limit_pauses_the_pattern_which_still_completes() {
    let _turn = busy_turn();
    // 11 N against a 10 N set-point with 0.35 N of noise: the limit is crossed now and then; each
    // time the tool backs off, then wiping carries on from where it was.
    let text = std::fs::read_to_string(root().join("launch/baxter_spiral.toml"))
        .unwrap()
        .replace("contact_force = -3.0", "contact_force = -3.0\nmax_force = 11.0\nresume_force = 9.5")
        .replace(
            "\"../robots/baxter.urdf\"",
            &format!("{:?}", root().join("robots/baxter.urdf").display().to_string()),
        );
    let p = write(&scratch("force-limit"), "m.toml", &text);
    let (v, o) = sim_json(p.to_str().unwrap(), &IDEAL);
    assert!(o.status.success(), "{v}");
    assert!(f(&v, &["force_limit_pauses"]) > 0.0, "{v}");
    assert!(f(&v, &["coverage_pct"]) >= 95.0, "{v}");
}

#[test]
fn human_output_shows_the_table_i_row_beside_the_paper() {
    let _turn = busy_turn();
    let o = cabwipe(&["sim", "launch/baxter_spiral.toml", "--quiet"]);
    let s = stdout(&o);
    assert!(o.status.success());
    assert!(s.contains("paper Table I") && s.contains("2.44") && s.contains("coverage"), "{s}");
    // As shipped (the damped law on the realistic plant), beside it the paper's law on the same
    // plant: its row is the paper's-law run's own figures.
    let row = |s: &str, name: &str| -> Vec<f64> {
        let line = s.lines().find(|l| l.trim_start().starts_with(name)).unwrap_or_else(|| panic!("{name}: {s}"));
        line[line.find(name).unwrap() + name.len()..].split_whitespace().map(|x| x.parse().unwrap()).collect()
    };
    assert_eq!(row(&s, "this run (damped law)").len(), 5, "{s}");
    let paper = stdout(&cabwipe(&["sim", "launch/baxter_spiral.toml", "--quiet", "--set", "admittance.law=\"paper\""]));
    assert_eq!(row(&s, "paper's law"), row(&paper, "this run (paper law)"), "{s}\n{paper}");
    assert!(!paper.contains("paper's law"), "no comparison when the law is the paper's: {paper}");
}

fn assert_manifest_error(name: &str, text: &str, must_contain: &[&str]) {
    let dir = scratch(name);
    let p = write(&dir, "m.toml", text);
    let o = cabwipe(&["sim", p.to_str().unwrap(), "--quiet"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{name}: one line: {e}");
    assert!(e.contains("m.toml"), "{name}: the file: {e}");
    assert!(stdout(&o).is_empty(), "{name}: nothing ran");
    for m in must_contain {
        assert!(e.contains(m), "{name}: `{m}` missing from: {e}");
    }
}

#[test]
fn bad_manifests_name_file_line_and_field() {
    let _turn = busy_turn();
    let good = example_manifest_text();
    let line_of = |needle: &str| good.lines().position(|l| l.contains(needle)).unwrap() + 1;
    let cases: Vec<(&str, String, Vec<String>)> = vec![
        (
            "unknown-key",
            good.replace("cv = 0.02", "cv = 0.02\nspeeed = 3"),
            vec!["speeed".into(), format!(":{}", line_of("cv = 0.02") + 1)],
        ),
        (
            "wrong-type",
            good.replace("rate_hz = 100.0", "rate_hz = \"fast\""),
            vec!["invalid type".into(), format!(":{}", line_of("rate_hz"))],
        ),
        (
            "missing-urdf",
            good.replace("ur5.urdf", "ur5_missing.urdf"),
            vec!["ur5_missing.urdf".into(), "robot.urdf".into()],
        ),
        (
            "unknown-pattern",
            good.replace("type = \"polyline\"", "type = \"zigzag\""),
            vec!["zigzag".into(), format!(":{}", line_of("type = \"polyline\""))],
        ),
        (
            "unknown-surface",
            good.replace("type = \"plane\"", "type = \"torus\""),
            vec!["torus".into(), format!(":{}", line_of("type = \"plane\""))],
        ),
        (
            "tip-not-in-urdf",
            good.replace("tip = \"tool0\"", "tip = \"tool9\""),
            vec!["tool9".into(), "robot.tip".into(), format!(":{}", line_of("tip = \"tool0\""))],
        ),
        (
            "zero-rate",
            good.replace("rate_hz = 100.0", "rate_hz = 0.0"),
            vec!["run.rate_hz".into(), "positive".into(), format!(":{}", line_of("rate_hz"))],
        ),
        (
            "negative-radius",
            good.replace("radius = 0.04", "radius = -0.04"),
            vec!["sim.pad.radius".into(), "positive".into(), format!(":{}", line_of("radius = 0.04"))],
        ),
        (
            "zero-speed",
            good.replace("cv = 0.02", "cv = 0.0"),
            vec!["path_tracker.cv".into(), format!(":{}", line_of("cv = 0.02"))],
        ),
        (
            "q0-count",
            good.replace("q0 = [0.0, -1.4, 1.6, -1.77, -1.57, 0.0]", "q0 = [0.0, -1.4]"),
            vec!["robot.q0".into(), "6 joints".into()],
        ),
        ("not-toml", "this is = = not toml".into(), vec![":1".into()]),
        ("missing-section", good.replace("[admittance]", "[admittance_typo]"), vec!["admittance".into()]),
    ];
    for (name, text, want) in cases {
        let want: Vec<&str> = want.iter().map(|s| s.as_str()).collect();
        assert_manifest_error(name, &text, &want);
    }
    // A missing manifest file.
    let o = cabwipe(&["sim", "launch/nope.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope.toml"));
}

/// `sim --set` changes the one value: the same run as the manifest edited by hand; a bad key or
/// value is one clear error.
#[test]
fn set_overrides_a_value_like_editing_the_manifest() {
    let _turn = busy_turn();
    let text = std::fs::read_to_string(root().join("launch/baxter_spiral.toml")).unwrap().replace(
        "\"../robots/baxter.urdf\"",
        &format!("{:?}", root().join("robots/baxter.urdf").display().to_string()),
    );
    assert!(text.contains("kz = -0.03 "));
    let dir = scratch("sim-set");
    let original = write(&dir, "m.toml", &text);
    let edited = write(&dir, "e.toml", &text.replacen("kz = -0.03 ", "kz = -0.02 ", 1));
    let (a, o) = sim_json(original.to_str().unwrap(), &["--set", "admittance.kz=-0.02"]);
    assert!(o.status.success(), "{a}");
    let (b, _) = sim_json(edited.to_str().unwrap(), &[]);
    for k in ["force_z_n", "tracking_error_mm", "alignment_error_deg", "coverage_pct"] {
        assert_eq!(a[k], b[k], "{k}");
    }
    let (c, _) = sim_json(original.to_str().unwrap(), &[]);
    assert_ne!(a["force_z_n"], c["force_z_n"], "the gain did change the run");
    // Relative paths stay relative to the manifest's own directory.
    let (d, o) = sim_json("launch/baxter_spiral.toml", &["--set", "admittance.kz=-0.02"]);
    assert!(o.status.success(), "{d}");
    assert_eq!(d["force_z_n"], a["force_z_n"]);
    for (set, named) in [("admittance.kz=\"soft\"", "kz"), ("admitance.kz=-0.02", "admitance")] {
        let o = cabwipe(&["sim", "launch/baxter_spiral.toml", "--quiet", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}");
        let e = stderr(&o);
        assert!(e.lines().count() == 1 && e.contains(named), "{set}: {e}");
    }
}
