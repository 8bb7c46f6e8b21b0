//! The manifest loader against values no one can mean: every number of every shipped manifest,
//! set one at a time to a huge value (and for the positive-only ones a vanishing one), must be
//! refused by name — the loader's checks, found by mutating the files, not by listing fields.

use crate::manifest::Manifest;
use std::path::{Path, PathBuf};

/// Every shipped manifest.
fn shipped() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch");
    let mut out = Vec::new();
    for dir in [root.clone(), root.join("examples"), root.join("hardware")] {
        let Ok(rd) = std::fs::read_dir(&dir) else { continue };
        for e in rd.flatten() {
            if e.path().extension().is_some_and(|x| x == "toml") {
                out.push(e.path());
            }
        }
    }
    out.sort();
    assert!(out.len() >= 10, "{out:?}");
    out
}

/// The dotted paths (array entries as numbers) of every float in `v`, but a user node's own
/// parameters (the node's to check, not cabwipe's).
fn floats(v: &toml::Value, at: String, out: &mut Vec<String>) {
    match v {
        toml::Value::Float(_) => out.push(at),
        toml::Value::Table(t) => {
            for (k, v) in t {
                if k != "params" {
                    floats(v, if at.is_empty() { k.clone() } else { format!("{at}.{k}") }, out);
                }
            }
        }
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                floats(v, format!("{at}.{i}"), out);
            }
        }
        _ => {}
    }
}

fn set(v: &mut toml::Value, path: &[&str], x: impl Into<toml::Value> + Clone) {
    let (first, rest) = path.split_first().expect("a path");
    let next = match v {
        toml::Value::Table(t) => t.get_mut(*first),
        toml::Value::Array(a) => first.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
        _ => None,
    }
    .expect("the path exists");
    if rest.is_empty() {
        *next = x.into();
    } else {
        set(next, rest, x);
    }
}

/// `table` written beside `original` (so relative paths hold) and loaded.
fn load(original: &Path, table: &toml::Value, tag: &str) -> Result<Manifest, crate::manifest::ManifestError> {
    let file = original.with_file_name(format!(".mutated-{}-{tag}.toml", std::process::id()));
    std::fs::write(&file, toml::to_string(table).unwrap()).unwrap();
    let r = Manifest::load(&file);
    let _ = std::fs::remove_file(&file);
    r
}

/// Whether `original` with the float at `path` set to `x` is refused.
fn refused(original: &Path, table: &toml::Value, path: &str, x: f64) -> bool {
    let mut t = table.clone();
    set(&mut t, &path.split('.').collect::<Vec<_>>(), x);
    load(original, &t, path).map_err(anyhow::Error::from).and_then(|m| crate::launch::plan(&m)).is_err()
}

#[test]
fn every_number_of_every_shipped_manifest_refuses_1e308() {
    let mut accepted = Vec::new();
    let mut tried = 0;
    for m in shipped() {
        let text = std::fs::read_to_string(&m).unwrap();
        let mut table: toml::Value = toml::from_str(&text).unwrap();
        // A user node's program may not be built yet: any program on PATH stands in for it.
        if let Some(nodes) = table.get_mut("launch").and_then(|l| l.get_mut("node")).and_then(|n| n.as_array_mut()) {
            for n in nodes.iter_mut().filter_map(|n| n.get_mut("command")) {
                *n = toml::Value::Array(vec![toml::Value::String("true".into())]);
            }
        }
        if let Err(e) = load(&m, &table, "as-shipped") {
            panic!("the shipped manifest is refused: {e}");
        }
        let mut paths = Vec::new();
        floats(&table, String::new(), &mut paths);
        // A value the running law's table sets over (`[law.damped.admittance] kxy`) is not the
        // one that runs: that table's own is tried instead.
        let law = table.get("admittance").and_then(|a| a.get("law")).and_then(|l| l.as_str()).unwrap_or("paper");
        let shadowed = |p: &str| format!("law.{law}.{p}").split('.').try_fold(&table, |t, k| t.get(k)).is_some();
        let paths: Vec<String> = paths.iter().filter(|p| !shadowed(p)).cloned().collect();
        for p in paths {
            for x in [1e308, -1e308] {
                tried += 1;
                if !refused(&m, &table, &p, x) {
                    accepted.push(format!("{}: {p} = {x:e}", m.file_name().unwrap().to_string_lossy()));
                }
            }
        }
    }
    assert!(tried > 500, "{tried}");
    assert!(accepted.is_empty(), "{} of {tried} accepted:\n{}", accepted.len(), accepted.join("\n"));
}

/// The mutation helper itself: a harmless change loads, so a refusal above is the value's.
#[test]
fn a_harmless_mutation_loads() {
    let m = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/baxter_spiral.toml");
    let table: toml::Value = toml::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    let mut t = table.clone();
    set(&mut t, &["admittance", "kz"], -0.02);
    let loaded = load(&m, &t, "harmless").unwrap();
    assert_eq!(loaded.raw.admittance.kz, -0.02);
    assert!(refused(&m, &table, "admittance.kz", 0.02), "a positive gain is refused");
}

/// The checks across sections, each by the field it names: a set-point the force limit would
/// pause on, a force limit the sensor cannot read, a filter above the Nyquist limit, a pattern
/// plane beyond the arm's reach.
#[test]
fn limits_across_sections_are_named() {
    let m = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/baxter_spiral.toml");
    let table: toml::Value = toml::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    let refusal = |edits: &[(&str, toml::Value)]| {
        let mut t = table.clone();
        for (k, v) in edits {
            let path: Vec<&str> = k.split('.').collect();
            let (leaf, parents) = path.split_last().unwrap();
            let parent = parents.iter().fold(&mut t, |t, k| t.get_mut(*k).unwrap());
            parent.as_table_mut().unwrap().insert(leaf.to_string(), v.clone());
        }
        let e = load(&m, &t, "across").expect_err("refused");
        (e.field.unwrap_or_default(), e.reason)
    };
    let (field, why) = refusal(&[("admittance.fz", (-35.0).into())]);
    assert_eq!(field, "admittance.fz", "{why}");
    assert!(why.contains("max_force"), "{why}");
    let (field, why) = refusal(&[("sensor.force_range", 20.0.into())]);
    assert_eq!(field, "path_tracker.max_force", "{why}");
    let (field, why) = refusal(&[("path_tracker.max_force", 12.0.into()), ("sensor.force_range", 8.0.into())]);
    assert_eq!(field, "admittance.fz", "{why}");
    assert!(why.contains("sensor's range"), "{why}");
    let (field, why) = refusal(&[("admittance.law", "damped".into()), ("admittance.force_cutoff_hz", 50.0.into())]);
    assert_eq!(field, "admittance.force_cutoff_hz", "{why}");
    let far = toml::Value::Array(vec![5.0.into(), 0.0.into(), 0.0.into()]);
    let (field, why) = refusal(&[("path_tracker.plane.origin", far)]);
    assert_eq!(field, "path_tracker.plane", "{why}");
}

/// A mistake in a section of a manifest that keeps a law's settings (`[law.damped.*]`, as every
/// Table I manifest does) is named with its line, as in one without; one in the law's table
/// names the law.
#[test]
fn a_mistake_beside_a_law_table_keeps_its_line() {
    let original = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../launch/baxter_spiral.toml");
    let text = std::fs::read_to_string(&original).unwrap();
    assert!(text.contains("\n[law.damped.admittance]\n"), "the shipped manifest keeps the damped law's settings");
    let load_text = |tag: &str, t: String| {
        let file = original.with_file_name(format!(".mutated-{}-{tag}.toml", std::process::id()));
        std::fs::write(&file, t).unwrap();
        let r = Manifest::load(&file);
        let _ = std::fs::remove_file(&file);
        r.unwrap_err()
    };
    let e = load_text("section", text.replacen("\nkz = -0.03", "\nkzz = -0.03", 1));
    let line = text.lines().position(|l| l.starts_with("kz = -0.03")).unwrap() + 1;
    assert_eq!(e.line, Some(line), "{}", e.what());
    assert!(e.reason.contains("kzz"), "{}", e.what());
    let e = load_text("law", text.replacen("\nki = -0.02", "\nkii = -0.02", 1));
    assert!(e.reason.contains("kii") && e.reason.contains("[law.damped]"), "{}", e.what());
}
