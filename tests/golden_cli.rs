//! The summaries of `cabwipe sim` pinned: every shipped Table I experiment on the ideal plant,
//! and on its realistic profile with the paper's law and with the tuned `damped` law (seed 1),
//! compared with the reviewed files in `tests/golden/` — every field, so that a change of any
//! result (a 1 % regression as well as a 10× one) fails here instead of passing under the
//! paper's bounds. `cabwipe sim` is deterministic (seeded noise, no wall clock), and lockstep
//! equals it (`launch_cli`), so these pin the launched graph too.
//!
//! After a change that is meant to move the results, review the new figures and write them:
//! `CABWIPE_BLESS=1 cargo test --release --test e2e golden_cli::`, then `python3
//! scripts/results_tables.py --write` puts them into README's results table.

use crate::common::*;
use serde_json::Value;
use std::path::PathBuf;

const ROWS: [&str; 5] =
    ["baxter_spiral", "baxter_raster_3cm", "baxter_raster_6cm", "prototype_raster_1p5cm", "prototype_raster_3cm"];

/// (snapshot name, manifest, --set values) for every pinned run: each manifest as shipped (its
/// realistic profile, the damped law), with the paper's law, and the paper's law on the ideal plant.
fn runs() -> Vec<(String, String, Vec<String>)> {
    let mut out = Vec::new();
    let paper = "admittance.law=\"paper\"".to_string();
    for row in ROWS {
        let profile = if row.starts_with("prototype") { "prototype" } else { "baxter" };
        let manifest = format!("launch/{row}.toml");
        out.push((format!("{row}.ideal"), manifest.clone(), vec!["sim.profile=\"ideal\"".into(), paper.clone()]));
        out.push((format!("{row}.{profile}.paper"), manifest.clone(), vec![paper.clone()]));
        out.push((format!("{row}.{profile}.damped"), manifest, vec![]));
    }
    out
}

/// A damped run's `paper_law` (what `sim` prints beside it) is the paper's-law run on the same
/// plant and seed: every field of that run's summary. Taken out of `got`.
fn paper_law_is_the_paper_run(name: &str, got: &mut Value, all: &[(String, Value)], out: &mut Vec<String>) {
    let Some(compare) = got.as_object_mut().and_then(|o| o.remove("paper_law")) else {
        return out.push(format!("{name}: no paper_law beside the damped law's run"));
    };
    let paper = name.replace(".damped", ".paper");
    let (_, run) = all.iter().find(|(n, _)| *n == paper).expect("every row has its paper run");
    let mut run = run.clone();
    for k in ["name", "seed", "paper"] {
        run.as_object_mut().unwrap().remove(k);
    }
    differences(&run, &compare, &format!("{name}.paper_law"), out);
}

fn golden(name: &str) -> PathBuf {
    root().join("tests/golden").join(format!("{name}.json"))
}

/// Where `got` differs from `want`: every leaf of `want` must be in `got` and equal (numbers to
/// 1e-9 relative, which only a different floating-point library could use), and `got` must
/// have no field that `want` lacks.
fn differences(want: &Value, got: &Value, at: &str, out: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(w), Value::Object(g)) => {
            for (k, wv) in w {
                match g.get(k) {
                    Some(gv) => differences(wv, gv, &format!("{at}.{k}"), out),
                    None => out.push(format!("{at}.{k}: missing (was {wv})")),
                }
            }
            for k in g.keys().filter(|k| !w.contains_key(*k)) {
                out.push(format!("{at}.{k}: new field ({})", g[k]));
            }
        }
        (Value::Number(w), Value::Number(g)) => {
            let (w, g) = (w.as_f64().unwrap(), g.as_f64().unwrap());
            if (w - g).abs() > 1e-9 * w.abs().max(1.0) {
                out.push(format!("{at}: {g} (was {w}, {:+.3} %)", 100.0 * (g - w) / w.abs().max(1e-300)));
            }
        }
        (w, g) if w != g => out.push(format!("{at}: {g} (was {w})")),
        _ => {}
    }
}

#[test]
fn every_shipped_experiment_matches_its_reviewed_summary() {
    let _turn = busy_turn();
    let bless = std::env::var_os("CABWIPE_BLESS").is_some_and(|v| v == "1");
    let all = runs();
    assert_eq!(all.len(), 15);
    // Two at a time (two cores); each run takes about a second.
    let results: Vec<(String, Value)> = all
        .chunks(2)
        .flat_map(|pair| {
            let children: Vec<_> = pair
                .iter()
                .map(|(name, m, sets)| {
                    let mut args = vec!["sim", m.as_str(), "--seed", "1", "--json", "--quiet"];
                    for s in sets {
                        args.extend(["--set", s.as_str()]);
                    }
                    (name.clone(), spawn_cabwipe(&args))
                })
                .collect();
            children.into_iter().map(|(name, c)| (name, json(&c.wait_with_output().unwrap()))).collect::<Vec<_>>()
        })
        .collect();
    let mut failures = Vec::new();
    for (name, got) in &results {
        let mut got = got.clone();
        if name.ends_with(".damped") {
            paper_law_is_the_paper_run(name, &mut got, &results, &mut failures);
        }
        let got = &got;
        let path = golden(name);
        if bless {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, serde_json::to_string_pretty(got).unwrap() + "\n").unwrap();
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!("{}: {e}: write the snapshots with CABWIPE_BLESS=1 (after reviewing them)", path.display())
        });
        let want: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut d = Vec::new();
        differences(&want, got, name, &mut d);
        failures.extend(d);
    }
    assert!(
        failures.is_empty(),
        "the results moved from tests/golden/ (review them; CABWIPE_BLESS=1 writes the new ones):\n{}",
        failures.join("\n")
    );
}

/// README's results table is the one `scripts/results_tables.py` makes from the snapshots.
#[test]
fn readme_results_table_is_made_from_the_snapshots() {
    let _turn = busy_turn();
    let o = python().arg(root().join("scripts/results_tables.py")).arg("--check").current_dir(root()).output().unwrap();
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
}

/// The comparison itself can fail: a 1 % change of one figure, a renamed field, a new one.
#[test]
fn the_comparison_names_what_moved() {
    let _turn = busy_turn();
    let want: Value = serde_json::json!({"a": {"mean": 1.0, "n": 3}, "end": "done"});
    let mut d = Vec::new();
    differences(&want, &serde_json::json!({"a": {"mean": 1.01, "n": 3}, "end": "done"}), "x", &mut d);
    assert_eq!(d.len(), 1, "{d:?}");
    assert!(d[0].starts_with("x.a.mean: 1.01 (was 1"), "{d:?}");
    d.clear();
    differences(&want, &serde_json::json!({"a": {"avg": 1.0, "n": 3}, "end": "done"}), "x", &mut d);
    assert_eq!(d.len(), 2, "{d:?}");
    d.clear();
    differences(&want, &want.clone(), "x", &mut d);
    assert!(d.is_empty());
}
