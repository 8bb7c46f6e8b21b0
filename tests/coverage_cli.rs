//! `cabwipe report`'s maps of what was cleaned, from the measured contact alone, against the
//! simulation's truth (true contact points, true surface) on recorded lockstep runs: the five
//! Table I experiments, a run cut short, and its re-wipe.
use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A lockstep run of `manifest` with `sets`, recorded into `dir/name.mcap`.
fn record(dir: &Path, name: &str, manifest: &str, sets: &[&str]) -> PathBuf {
    let file = dir.join(format!("{name}.mcap"));
    let mut args = vec!["launch", manifest, "--lockstep", "--json", "--quiet", "--record", file.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    let o = cabwipe(&args);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null);
    // Done, abandoned at an obstacle, or cut short on purpose: not a failed graph.
    let ended =
        ["pattern done", "run abandoned", "max_duration_s of simulated time reached"].iter().any(|e| v["end"] == *e);
    assert!(file.is_file() && ended, "{name}: {}\n{}", stdout(&o), stderr(&o));
    file
}

/// `cabwipe report FILES --json` and more arguments; the exit code is the first run's
/// completion, so it is not asserted here.
fn report(files: &[&Path], out: &Path, more: &[&str]) -> Value {
    let mut args = vec!["report"];
    args.extend(files.iter().map(|f| f.to_str().unwrap()));
    args.extend(["--out", out.to_str().unwrap(), "--json"]);
    args.extend(more);
    let o = cabwipe(&args);
    assert!(o.status.code().is_some_and(|c| c <= 1), "{}", stderr(&o));
    json(&o)
}

/// A shipped Table I manifest's text, its URDF path made absolute (to be written elsewhere).
fn shipped_text(name: &str) -> String {
    std::fs::read_to_string(root().join(format!("launch/{name}.toml")))
        .unwrap()
        .replace("\"../robots/", &format!("\"{}/robots/", root().display()))
}

/// The measured figures agree with the truth's within 2 percentage points.
fn assert_agrees(v: &Value, what: &str) {
    let (m, t) = (f(v, &["measured_coverage_pct"]), f(v, &["truth_coverage_pct"]));
    assert!((m - t).abs() <= 2.0, "{what}: measured coverage {m:.2} % vs truth {t:.2} %");
    let (m, t) = (f(v, &["force_band_coverage_pct"]), f(v, &["truth_force_band_coverage_pct"]));
    assert!((m - t).abs() <= 2.0, "{what}: within the band {m:.2} % vs truth {t:.2} %");
}

#[test]
fn on_the_table_i_runs_the_measured_maps_agree_with_the_truth() {
    let _turn = timed();
    let dir = scratch("coverage-table-i");
    let runs =
        ["baxter_spiral", "baxter_raster_3cm", "baxter_raster_6cm", "prototype_raster_1p5cm", "prototype_raster_3cm"];
    std::thread::scope(|s| {
        for name in runs {
            let dir = &dir;
            s.spawn(move || {
                // The paper's law on the ideal plant, where these bounds were measured (on the
                // realistic one the estimate carries the elastic joints' deflection: 1.06 mm on
                // the 6 cm raster).
                let file = record(dir, name, &format!("launch/{name}.toml"), &PAPER_IDEAL);
                let out = dir.join(format!("{name}_report"));
                let v = report(&[&file], &out, &[]);
                assert_agrees(&v, name);
                // The runs wipe their whole planned area within the band.
                assert!(f(&v, &["measured_coverage_pct"]) >= 99.0, "{name}: {v}");
                assert!(f(&v, &["force_band_coverage_pct"]) >= 99.0, "{name}: {v}");
                // The surface from the measured contact within 1 mm RMS of the true one.
                let e = f(&v, &["surface_error_rms_mm"]);
                assert!(e > 0.0 && e <= 1.0, "{name}: surface error {e} mm");
                assert_eq!(v["missed_regions"], serde_json::json!([]), "{name}");
                // The estimate reaches over the planned area (the spiral's 10 cm radius, the rasters').
                let u = &v["surface_extent"]["u_m"];
                assert!(u[1].as_f64().unwrap() - u[0].as_f64().unwrap() > 0.1, "{name}: {u}");
                for fig in ["coverage_passes", "coverage_force", "coverage_surface"] {
                    let png = std::fs::read(out.join(format!("{fig}.png"))).unwrap();
                    assert_eq!(&png[1..4], b"PNG", "{name}: {fig}");
                }
                let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
                assert!(md.contains("## What was cleaned") && md.contains("coverage_passes.png"), "{md}");
            });
        }
    });
}

#[test]
fn a_run_cut_short_is_mapped_as_such_and_its_rewipe_completes_the_area() {
    let _turn = busy_turn();
    let dir = scratch("coverage-rewipe");
    // The 3 cm raster stopped at 50 s of its 92: about the first two thirds wiped.
    let cut = record(&dir, "cut", "launch/baxter_raster_3cm.toml", &["run.max_duration_s=50"]);
    let rewipe = dir.join("rewipe.toml");
    let v = report(&[&cut], &dir.join("cut_report"), &["--rewipe", rewipe.to_str().unwrap()]);
    assert_agrees(&v, "cut short");
    let measured = f(&v, &["measured_coverage_pct"]);
    assert!((50.0..90.0).contains(&measured), "cut short: {measured} %");
    let regions = v["missed_regions"].as_array().unwrap();
    assert_eq!(regions.len(), 1, "one region, the raster's last third: {v}");
    // The region is the top of the rectangle (P's y up to 9 cm), its full width.
    let (lo, hi) = (&regions[0]["lo"], &regions[0]["hi"]);
    assert!(hi[1].as_f64().unwrap() > 0.085 && lo[1].as_f64().unwrap() > 0.0, "{}", regions[0]);
    assert!(hi[0].as_f64().unwrap() - lo[0].as_f64().unwrap() > 0.17, "{}", regions[0]);
    assert_eq!(v["rewipe"], rewipe.to_str().unwrap());
    // The re-wipe manifest is a manifest (it runs where it is written: its URDF beside it).
    let text = std::fs::read_to_string(&rewipe).unwrap();
    assert!(text.starts_with("# Re-wipe of `baxter_raster_3cm`"), "{text}");
    let o = cabwipe(&["validate", rewipe.to_str().unwrap()]);
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    // Run it, and map both runs together over the first one's planned area.
    let again = record(&dir, "again", rewipe.to_str().unwrap(), &[]);
    let v = report(&[&cut, &again], &dir.join("both_report"), &[]);
    assert_agrees(&v, "cut short + re-wipe");
    assert!(f(&v, &["measured_coverage_pct"]) >= 98.0, "after the re-wipe: {v}");
    assert!(v["max_passes"].as_u64().unwrap() >= 2, "the two runs overlap: {v}");
    assert_eq!(v["runs"].as_array().unwrap().len(), 2);
    // The first run's Table I row stays its own.
    let alone = report(&[&cut], &dir.join("cut_again"), &[]);
    assert_eq!(alone["tracking_error_mm"], v["tracking_error_mm"]);
}

#[test]
fn bad_report_arguments_are_clear_errors() {
    let _turn = busy_turn();
    let dir = scratch("coverage-bad");
    for band in ["0", "100", "-5", "nan"] {
        let o = cabwipe(&["report", "nonexistent.mcap", &format!("--force-band={band}")]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "--force-band {band}: {e}");
        assert!(e.contains("force-band") || e.contains("force_band"), "--force-band {band}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
    let o = cabwipe(&["report"]);
    assert_eq!(o.status.code(), Some(2));
    let _ = dir;
}

/// An obstacle region: a recess 12 cm across and 5 cm deep in the middle of the 3 cm raster, with
/// walls a few millimetres wide. The pad falls in and hits its walls, the tracker gives up
/// (tracking error over its limit) and the rest of the area is left: the measured map says how
/// much: within about two points of the truth (34.4 against 33.2 % now), the step rounded off by
/// the fit.
#[test]
fn a_run_stopped_by_an_obstacle_is_mapped_within_about_two_points() {
    let _turn = busy_turn();
    let dir = scratch("coverage-obstacle");
    let text = shipped_text("baxter_raster_3cm");
    let m = write(
        &dir,
        "recess.toml",
        &format!("{text}\n[[sim.bumps]]\ncentre = [0.0, 0.0]\nradius = 0.06\nheight = -0.05\nramp = 0.005\n"),
    );
    let file = record(&dir, "recess", m.to_str().unwrap(), &[]);
    let v = report(&[&file], &dir.join("report"), &[]);
    assert_eq!(v["completed"], false, "{v}");
    let (m, t) = (f(&v, &["measured_coverage_pct"]), f(&v, &["truth_coverage_pct"]));
    assert!(t < 90.0, "the obstacle must leave part of the area, or this proves nothing: {t} %");
    assert!((m - t).abs() <= 2.1, "measured {m:.2} % vs truth {t:.2} %");
    // The step is where the estimate is poor: say so, do not hide it.
    assert!(f(&v, &["surface_error_rms_mm"]) > 2.0, "{v}");
}

/// A wet patch that makes the force drop: a disk 14 cm across in the middle of the 6 cm raster,
/// laid on a plane, where a film of water leaves the contact a quarter of its stiffness and
/// half its friction (`[[sim.wet_patches]]`). The pad must sink three times as deep there to
/// press as hard; with a force loop ten times slower than the shipped one (kz / 10) at five
/// times the speed (the paper's law, the ideal plant) it does not keep up where the pad crosses
/// the patch's edge — under-pressed going in, over-pressed coming out. The measured map must
/// say so as the truth does (measured 90.0 %, truth 88.3 % within the band), and the same run
/// without the patch stays in the band (99.9 %): the patch is what the map sees.
#[test]
fn a_wet_patch_that_makes_the_force_drop_is_mapped_within_two_points() {
    let _turn = timed();
    let dir = scratch("coverage-wet");
    let text = shipped_text("baxter_raster_6cm");
    let cab = "surface = { type = \"cab_front\", pose = { xyz = [0.555, 0.45, 0.17] }, nose_radius = 0.6, side_width = 0.1, side_slope = 1.2 }";
    assert_eq!(text.matches(cab).count(), 1, "the 6 cm raster's surface line");
    let plane = text.replace(cab, "surface = { type = \"plane\", pose = { xyz = [0.555, 0.45, 0.17] } }");
    let dry = write(&dir, "dry.toml", &plane);
    let wet = write(
        &dir,
        "wet.toml",
        &format!(
            "{plane}\n[[sim.wet_patches]]\ncentre = [0.0, 0.0]\nradius = 0.07\nstiffness = 0.25\nfriction = 0.5\n"
        ),
    );
    let sets = [PAPER_IDEAL[0], PAPER_IDEAL[1], "path_tracker.cv=0.1", "admittance.kz=-0.003"];
    std::thread::scope(|s| {
        let control = s.spawn(|| {
            let file = record(&dir, "dry", dry.to_str().unwrap(), &sets);
            report(&[&file], &dir.join("dry_report"), &[])
        });
        let file = record(&dir, "wet", wet.to_str().unwrap(), &sets);
        let v = report(&[&file], &dir.join("wet_report"), &[]);
        assert_eq!(v["completed"], true, "{v}");
        assert_agrees(&v, "wet patch");
        let t = f(&v, &["truth_force_band_coverage_pct"]);
        assert!(t < 95.0, "the patch must push the force out of its band, or this proves nothing: {t} %");
        assert!(f(&v, &["measured_coverage_pct"]) >= 99.0, "wiped, if not within the band: {v}");
        assert!(!v["missed_regions"].as_array().unwrap().is_empty(), "{v}");
        let c = control.join().unwrap();
        assert_agrees(&c, "the same run without the patch");
        assert!(f(&c, &["force_band_coverage_pct"]) >= 99.0, "without the patch: {c}");
    });
}
