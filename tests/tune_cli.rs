//! `cabwipe tune`: a short search on the realistic Baxter plant. The objective is recomputed here
//! from `cabwipe sim`'s own summaries by the documented formula (not read from tune's report),
//! so a tuned manifest must really run better than its start; the check rows equal what
//! `cabwipe sim` gives for the written manifest; a search restarted on its state file ends where
//! it ended without running a candidate again; bad requests are named.

use crate::common::*;
use serde_json::Value;
use std::path::Path;

/// The documented objective of one run (libs/tune/src/objective.rs), from `cabwipe sim --json`.
fn objective(v: &Value) -> f64 {
    let mut c = f(v, &["tracking_error_mm", "mean"]) / f(v, &["paper", "tracking_error_mean_mm"])
        + f(v, &["force_z_n", "std"]) / f(v, &["paper", "force_z_std_n"])
        + f(v, &["alignment_error_deg", "mean"]) / 2.0;
    if v["completed"] != true {
        c += 100.0;
    }
    c += 10.0 * f(v, &["force_limit_pauses"]).min(5.0);
    if f(v, &["joint_limit_hits"]) > 0.0 {
        c += 10.0;
    }
    let off = (f(v, &["force_z_n", "mean"]) + 10.0).abs();
    if off > 0.1 {
        c += 10.0 * (off - 0.1) / 0.1 + 10.0;
    }
    c
}

fn sim(m: &Path, seed: &str, sets: &[&str]) -> Value {
    let mut args = vec!["sim", m.to_str().unwrap(), "--seed", seed, "--json", "--quiet", "--no-compare"];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = cabwipe(&args);
    assert!(o.status.success() || o.status.code() == Some(1), "{}", stderr(&o));
    json(&o)
}

const PLANT: &str = "sim.profile=\"baxter\"";

#[test]
fn a_force_gain_ten_times_too_low_is_tuned_up_and_the_tuned_manifest_runs_better() {
    let _turn = busy_turn();
    // The damped law on the realistic plant with its force gain 10× too low: slow to press,
    // the mean force and the tracking error suffer.
    let (dir, m) = manifest_copy("tune_kz", "launch/baxter_spiral.toml", "");
    let sets = [PLANT, "admittance.law=\"damped\"", "admittance.ki=-0.02", "admittance.kz=-0.003"];
    let mut args = vec!["tune", m.to_str().unwrap(), "--params", "admittance.kz", "--seeds", "1", "--check-seeds", "2"];
    args.extend(["--budget", "6", "--robust", "stiffness2", "--json"]);
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = cabwipe(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = json(&o);
    let kz = r["tuned"][0].as_f64().unwrap();
    assert!(kz < -0.004, "the force gain moved up in magnitude: {r}");
    // Recomputed from `cabwipe sim` of the tuned manifest, on the seed it was checked on: the
    // objective (the manifest's plant plus the perturbed one) is lower than the start's.
    let tuned = dir.join("m.tuned.toml");
    let (mut before, mut after) = (0.0, 0.0);
    for plant_sets in [&[][..], &["sim.pad.stiffness=2000.0"][..]] {
        let mut start: Vec<&str> = sets.to_vec();
        start.extend(plant_sets);
        before += objective(&sim(&m, "2", &start));
        // The tuned manifest holds the tuning's own --sets (plant, law) and the tuned gain.
        let after_v = sim(&tuned, "2", plant_sets);
        after += objective(&after_v);
        // The report's check row for that plant is `cabwipe sim`'s summary of the written manifest.
        let plant = if plant_sets.is_empty() { "manifest" } else { "stiffness2" };
        let row = r["after"].as_array().unwrap().iter().find(|x| x["plant"] == plant).unwrap();
        assert_eq!(f(row, &["tracking_error_mean_mm"]), f(&after_v, &["tracking_error_mm", "mean"]), "{row}");
        assert_eq!(f(row, &["force_z_std_n"]), f(&after_v, &["force_z_n", "std"]), "{row}");
    }
    assert!(after < before, "objective {before} → {after}");
    // The objective's course and the before/after rows on every plant, as figures.
    let plots: Vec<&str> = r["plot"].as_array().unwrap().iter().map(|p| p.as_str().unwrap()).collect();
    for name in ["objective", "tracking", "force_spread"] {
        let png =
            plots.iter().find(|p| p.ends_with(&format!("{name}.png"))).unwrap_or_else(|| panic!("{name}: {plots:?}"));
        assert_eq!(&std::fs::read(png).unwrap()[1..4], b"PNG", "{png}");
    }
    let text = std::fs::read_to_string(&tuned).unwrap();
    assert!(text.starts_with("# cabwipe tune: admittance.kz tuned for seeds [1]"), "{text}");
    assert!(text.contains("# Baxter, spiral pattern"), "the manifest's comments kept");
    // Restarted on its state file: the same result, and no candidate run again (the file holds
    // as many candidates as before).
    let state = dir.join("m.tune-state.jsonl");
    let lines = std::fs::read_to_string(&state).unwrap().lines().count();
    let again = json(&cabwipe(&args));
    assert_eq!(again["tuned"], r["tuned"]);
    assert_eq!(std::fs::read_to_string(&state).unwrap().lines().count(), lines);
    // Another tuning on the same state file is refused by name.
    let mut other = args.clone();
    other[3] = "admittance.kxy";
    let o = cabwipe(&other);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("the state of another tuning"), "{}", stderr(&o));
}

#[test]
fn bad_requests_are_named() {
    let _turn = busy_turn();
    let (_dir, m) = manifest_copy("tune_bad", "launch/baxter_spiral.toml", "");
    let m = m.to_str().unwrap();
    for (args, want) in [
        (vec!["tune", m, "--params", "admittance.nope"], "`admittance.nope` is not tunable"),
        (vec!["tune", m, "--seeds", "1-3", "--check-seeds", "3-4"], "--check-seeds must differ from --seeds"),
        (vec!["tune", m, "--seeds", "x"], "--seeds x: give seeds as"),
        (vec!["tune", m, "--robust", "wind"], "unknown perturbation `wind`"),
    ] {
        let o = cabwipe(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(want) && !e.contains("panicked"), "{args:?}: {e}");
    }
}
