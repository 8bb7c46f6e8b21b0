//! The realistic plant (`[sim] profile`): with the paper's gains, the five Table I experiments
//! on the `baxter` and `prototype` profiles land in the paper's range — what the simulator is
//! for, telling whether gains that pass in simulation would work on the arm. The ideal plant
//! stays what it was.

use crate::common::*;
use serde_json::Value;

fn sim(manifest: &str, sets: &[&str]) -> Value {
    let mut args = vec!["sim", manifest, "--json", "--quiet", "--no-compare"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = cabwipe(&args);
    assert!(o.status.success(), "{manifest} {sets:?}: {}", stderr(&o));
    json(&o)
}

#[test]
fn the_realistic_profiles_put_the_five_experiments_in_the_papers_range() {
    let _turn = busy_turn();
    let runs = [
        ("launch/baxter_spiral.toml", "baxter"),
        ("launch/baxter_raster_3cm.toml", "baxter"),
        ("launch/baxter_raster_6cm.toml", "baxter"),
        ("launch/prototype_raster_1p5cm.toml", "prototype"),
        ("launch/prototype_raster_3cm.toml", "prototype"),
    ];
    for (m, profile) in runs {
        let paper = "admittance.law=\"paper\"";
        let v = sim(m, &[&format!("sim.profile=\"{profile}\""), paper]);
        let ideal = sim(m, &["sim.profile=\"ideal\"", paper]);
        assert_eq!(v["completed"], true, "{m}: {v}");
        let p = &v["paper"];
        let ratio = |k: &[&str], paper: &str| f(&v, k) / p[paper].as_f64().unwrap();
        let (mu, s, sf) = (
            ratio(&["tracking_error_mm", "mean"], "tracking_error_mean_mm"),
            ratio(&["tracking_error_mm", "std"], "tracking_error_std_mm"),
            ratio(&["force_z_n", "std"], "force_z_std_n"),
        );
        // The band: 0.5×–2× of Table I.
        for (what, r) in [("μ_ε", mu), ("s_ε", s), ("s_fz", sf)] {
            assert!((0.5..=2.0).contains(&r), "{m} on `{profile}`: {what} is {r:.2}× the paper's: {v}");
        }
        // The realistic arm tracks worse than the ideal one: the effects are in the loop.
        assert!(
            f(&v, &["tracking_error_mm", "mean"]) > 3.0 * f(&ideal, &["tracking_error_mm", "mean"]),
            "{m}: {} vs ideal {}",
            f(&v, &["tracking_error_mm", "mean"]),
            f(&ideal, &["tracking_error_mm", "mean"])
        );
    }
}

#[test]
fn bad_effect_settings_are_named() {
    let _turn = busy_turn();
    let dir = scratch("bad-effects");
    let base = std::fs::read_to_string(root().join("launch/baxter_spiral.toml"))
        .unwrap()
        .replace("\"../robots/", &format!("\"{}/", root().join("robots").display()));
    for (extra, field) in [
        ("[sim.joints]\nstiffness = [1.0, 2.0]\n", "sim.joints.stiffness"),
        ("[sim.servo]\nrate_hz = 100.0\njitter_s = 0.02\n", "sim.servo.jitter_s"),
        ("[sim.encoder]\nresolution = -1.0\n", "sim.encoder.resolution"),
    ] {
        let m = write(&dir, "m.toml", &format!("{base}\n{extra}"));
        let o = cabwipe(&["validate", m.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{extra}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("field `{field}`")), "{extra}: {}", stderr(&o));
    }
    let o = cabwipe(&["sim", "launch/baxter_spiral.toml", "--set", "sim.profile=\"titan\"", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("titan") && stderr(&o).contains("baxter"), "{}", stderr(&o));
}

/// The targets on the realistic plant, all five experiments (seed 1 here; seeds 1–5 in
/// README and BENCHMARKS.md): the tuned `damped` law (a PI-D normal force, low-passed tilt
/// torques, curvature feed-forward, a settle before the pattern; the manifests' `[law.damped.*]`
/// tables hold the settings, `scripts/beyond_paper.sh` runs them, and `scripts/targets.py` checks them) — μ_ε ≤ ½ Table I, s_fz ≤ 0.7 N,
/// |μ_fz − F_z| ≤ 0.1 N, alignment ≤ 2°, coverage ≥ 98 %; and the paper's law on the same plant
/// misses them (so the check can fail).
#[test]
fn the_tuned_damped_law_meets_the_targets_on_the_realistic_plant_where_the_papers_does_not() {
    let _turn = busy_turn();
    let run = |law: &str| {
        std::process::Command::new("bash")
            .arg(root().join("scripts/beyond_paper.sh"))
            .env("SEEDS", "1")
            .env("LAW", law)
            .env("BIN", env!("CARGO_BIN_EXE_cabwipe"))
            .output()
            .expect("bash")
    };
    let tuned = run("damped");
    let lines = stdout(&tuned);
    assert_eq!(lines.lines().filter(|l| l.ends_with("targets met")).count(), 5, "{lines}{}", stderr(&tuned));
    assert!(tuned.status.success(), "{lines}");
    let paper = run("paper");
    assert!(!paper.status.success(), "the paper's law meets the targets too?\n{}", stdout(&paper));
    assert!(stdout(&paper).contains("MISSED"), "{}", stdout(&paper));
}
