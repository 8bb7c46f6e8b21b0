//! `cabwipe swap` end to end: make-before-break replacement of components of a running launch.
use crate::common::*;
use cabwipe_interfaces::{ContactState, RawWrench};
use cabwipe_recording::Recording;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

fn start_launch(args: &[&str], record: &Path) -> Child {
    let mut all = vec!["launch"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--json", "--quiet", "--record", record.to_str().unwrap()]);
    if !args.contains(&"--lockstep") {
        all.extend_from_slice(&NO_MISSED_LIMIT);
    }
    spawn_cabwipe(&all)
}

/// Waits until the launch is announced (its control service is up) and its sensor publishes.
fn graph_of(launcher: u32) -> String {
    let g = crate::common::graph_of(launcher);
    std::thread::sleep(Duration::from_millis(300));
    g
}

fn swap(graph: &str, args: &[&str]) -> (Value, std::process::Output) {
    let mut all = vec!["swap", "--graph", graph, "--json"];
    all.extend_from_slice(args);
    let o = cabwipe(&all);
    (serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null), o)
}

fn finish(child: Child) -> Value {
    json(&child.wait_with_output().unwrap())
}

/// 20 swaps of the simulated sensor during one run, alternating its noise between 0.35 N and
/// 0.6 N: every swap succeeds with at most one control cycle without a fresh sample; the other
/// stages are never restarted; frame_transform sees every sample once and in order; the noise
/// of each generation's samples (recorded sample − the plant's noise-free wrench − bias) is the
/// one that generation was given; the run meets the Table I acceptance bounds.
#[test]
fn twenty_sensor_swaps_during_a_run_keep_every_guarantee() {
    let _turn = busy_turn();
    let dir = scratch("twenty-swaps");
    let rec = dir.join("run.mcap");
    // The paper's law on the ideal plant: the samples as the sensor made them (the shipped
    // damped law low-passes them at 30 Hz; the realistic plant's F/T drifts).
    let ideal = ["--set", PAPER_IDEAL[0], "--set", PAPER_IDEAL[1]];
    let child = start_launch(&[&["launch/baxter_raster_3cm.toml", "--lockstep"][..], &ideal].concat(), &rec);
    let graph = graph_of(child.id());
    let mut noise = BTreeMap::new();
    noise.insert(0u32, 0.35);
    let t0 = Instant::now();
    for i in 0..20 {
        let n = if i % 2 == 0 { 0.6 } else { 0.35 };
        let (v, o) = swap(&graph, &["sensor", "--set", &format!("sensor.noise_force_std={n}")]);
        assert!(o.status.success(), "swap {i}: {v} {}", stderr(&o));
        assert_eq!(v["ok"], true, "swap {i}: {v}");
        // A gap over one cycle is judged below, with the recording to show where it was.
        noise.insert(v["new_generation"].as_u64().unwrap() as u32, n);
    }
    eprintln!("20 swaps in {:.2} s", t0.elapsed().as_secs_f64());
    let v = finish(child);
    eprintln!("run: {} s of wall time", v["wall_time_s"]);
    assert_eq!(v["completed"], true, "{v}");
    let swaps = v["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 20);
    assert!(swaps.iter().all(|s| s["ok"] == true), "{v}");
    for c in v["components"].as_array().unwrap() {
        assert_eq!(c["restarts"], 0, "{c}: nothing was restarted");
    }
    // Table I acceptance bounds for this row (paper: 3.92 / 3.36 mm, s_fz 1.45 N).
    assert!(f(&v, &["tracking_error_mm", "mean"]) < 3.92 && f(&v, &["tracking_error_mm", "std"]) < 3.36, "{v}");
    assert!((f(&v, &["force_z_n", "mean"]) + 10.0).abs() <= 0.3 && f(&v, &["force_z_n", "std"]) < 1.45, "{v}");
    assert!(f(&v, &["coverage_pct"]) >= 95.0, "{v}");
    assert_eq!(v["joint_limit_hits"], 0, "the plant's truth: no joint reached a hard stop");
    assert!(f(&v, &["max_joint_velocity_ratio"]) <= 1.0, "{v}");

    let r = Recording::open(&rec).unwrap();
    let contacts = r.topic::<ContactState>("/contact/state").unwrap();
    let raw = r.topic::<RawWrench>("/wrench/raw").unwrap();
    // What the sensor generations published around sample `a` (sample, generation), to tell a
    // sensor that skipped from a frame_transform that dropped.
    let around = |a: u64| -> Vec<(u64, u32)> {
        raw.iter()
            .map(|m| (m.msg.header.source_seq, m.msg.header.generation))
            .filter(|(s, _)| s + 3 >= a && *s <= a + 5)
            .collect()
    };
    for w in contacts.windows(2) {
        let (a, b) = (w[0].msg.header.source_seq, w[1].msg.header.source_seq);
        assert!(b > a, "frame_transform saw sample {b} after {a}: a duplicate or out of order");
        assert!(
            b - a <= 2,
            "a gap of {} samples downstream of the sensor at sample {a}; the sensor published {:?}",
            b - a - 1,
            around(a)
        );
    }
    assert!(
        swaps.iter().all(|s| s["gap_cycles"].as_u64().unwrap() <= 1),
        "the launcher measured a gap over one cycle where the recording shows none: {v}"
    );
    // Both generations published during each overlap (make-before-break), and each
    // generation's noise is the one asked for.
    let truth: BTreeMap<u64, [f64; 6]> =
        r.topic::<RawWrench>("/sim/wrench").unwrap().iter().map(|m| (m.msg.header.seq, m.msg.wrench)).collect();
    let bias = [1.2, -0.8, 2.5];
    let mut per_gen: BTreeMap<u32, Vec<f64>> = BTreeMap::new();
    let mut samples_per_gen: BTreeMap<u64, Vec<u32>> = BTreeMap::new();
    for m in &raw {
        let h = m.msg.header;
        samples_per_gen.entry(h.source_seq).or_default().push(h.generation);
        if let Some(t) = truth.get(&h.source_seq) {
            for i in 0..3 {
                per_gen.entry(h.generation).or_default().push(m.msg.wrench[i] - t[i] - bias[i]);
            }
        }
    }
    let overlapped = samples_per_gen.values().filter(|g| g.len() > 1).count();
    assert!(overlapped >= 20, "samples published by two generations: {overlapped}");
    // Not vacuous: every generation that ran long enough to measure was measured (at least two).
    assert!(per_gen.values().filter(|e| e.len() >= 300).count() >= 2, "{:?}", per_gen.keys());
    for (g, e) in &per_gen {
        if e.len() < 300 {
            continue;
        }
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let std = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (e.len() - 1) as f64).sqrt();
        let want = noise[g];
        assert!((std / want - 1.0).abs() < 0.15, "generation {g}: noise {std:.3} N, asked {want} N");
    }
}

/// A replacement that cannot start, and one that never publishes, are abandoned with a clear
/// error and the old process keeps running; then the simulated sensor is swapped for the replay
/// backend playing a recorded F/T stream, and the wiping goes on.
#[test]
fn failed_replacements_are_abandoned_and_the_sensor_can_become_a_replay() {
    let _turn = busy_turn();
    let dir = scratch("failed-swaps");
    // A short recording to replay: 3 s of the spiral.
    let first = dir.join("first.mcap");
    let o = cabwipe(&[
        "launch",
        "launch/baxter_spiral.toml",
        "--duration",
        "3",
        "--quiet",
        "--record",
        first.to_str().unwrap(),
    ]);
    assert!(first.is_file(), "{}", stderr(&o));
    let rec = dir.join("run.mcap");
    // Long enough for four swaps on a loaded machine (the replayed stream runs out before the end:
    // every cycle after it is missed).
    let child = start_launch(&["launch/baxter_spiral.toml", "--duration", "20"], &rec);
    let graph = graph_of(child.id());
    let garbage = write(&dir, "garbage.mcap", "not an mcap file");
    let (v, o) = swap(
        &graph,
        &["sensor", "--backend", "replay", "--set", &format!("sensor.replay_file={:?}", garbage.display().to_string())],
    );
    assert_eq!(o.status.code(), Some(1), "{v}");
    assert_eq!(v["ok"], false);
    let msg = v["message"].as_str().unwrap();
    assert!(
        msg.contains("exited") && msg.contains("not an MCAP") && msg.contains("old process keeps running"),
        "{msg}"
    );
    // All samples out of range (every torque beyond 0.1 mN·m; a force range below the set-point is
    // refused by validation): it runs but never publishes.
    let (v, o) = swap(&graph, &["sensor", "--set", "sensor.torque_range=0.0001", "--timeout", "1"]);
    assert_eq!(o.status.code(), Some(1), "{v}");
    assert!(v["message"].as_str().unwrap().contains("did not publish within 1.0 s"), "{v}");
    // A bad override is the caller's error (exit 2), not a failed replacement.
    let (v, o) = swap(&graph, &["sensor", "--set", "sensor.nope=1"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(v["refused"], true, "{v}");
    assert!(v["message"].as_str().unwrap().contains("nope"), "{v}");
    // The replay backend takes over.
    let (v, o) = swap(
        &graph,
        &["sensor", "--backend", "replay", "--set", &format!("sensor.replay_file={:?}", first.display().to_string())],
    );
    assert!(o.status.success(), "{v} {}", stderr(&o));
    assert!(v["gap_cycles"].as_u64().unwrap() <= 1, "{v}");
    let v = finish(child);
    // Once the replayed stream runs out the sensor is silent and every cycle is missed: the
    // run ends at its duration (the launcher's limit on misses is off, NO_MISSED_LIMIT).
    assert_eq!(v["end"], "duration reached", "{v}");
    let swaps = v["swaps"].as_array().unwrap();
    assert_eq!(swaps.iter().map(|s| s["ok"] == true).collect::<Vec<_>>(), [false, false, false, true], "{v}");
    assert!(swaps[2]["message"].as_str().unwrap().contains("nope"), "{v}");
    for c in v["components"].as_array().unwrap() {
        assert_eq!(c["restarts"], 0, "{c}");
    }
    // The sensor kept publishing throughout: no gap downstream longer than a cycle or two.
    let r = Recording::open(&rec).unwrap();
    let contacts = r.topic::<ContactState>("/contact/state").unwrap();
    let worst = contacts.windows(2).map(|w| w[1].msg.header.source_seq - w[0].msg.header.source_seq).max().unwrap();
    assert!(worst <= 3, "a gap of {worst} samples");
}

#[test]
fn swap_errors_are_clear() {
    let _turn = busy_turn();
    let o = cabwipe(&["swap", "sensor", "--graph", "cwnosuchgraph_"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no such launch"), "{}", stderr(&o));
    let o = cabwipe(&["swap", "sensor", "--timeout", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

/// The old process dies while its replacement is starting, and the replacement never publishes:
/// nothing is restarted during the swap (that would collide with the replacement's generation);
/// once the swap is abandoned, the old component is restarted as after any crash and the graph
/// goes on.
#[test]
fn a_component_that_dies_during_a_failing_swap_is_restarted_after_it() {
    let _turn = busy_turn();
    let dir = scratch("die-during-swap");
    let rec = dir.join("run.mcap");
    let child = start_launch(&["launch/baxter_spiral.toml", "--duration", "7"], &rec);
    let graph = graph_of(child.id());
    let old = children(child.id(), "component sensor");
    assert_eq!(old.len(), 1);
    let g = graph.clone();
    let swapper =
        std::thread::spawn(move || swap(&g, &["sensor", "--set", "sensor.torque_range=0.0001", "--timeout", "1.5"]));
    std::thread::sleep(Duration::from_millis(400));
    kill9(old[0]);
    let (v, o) = swapper.join().unwrap();
    assert_eq!(o.status.code(), Some(1), "{v}");
    let v = finish(child);
    let sensor = component(&v, "sensor").clone();
    assert_eq!(sensor["restarts"], 1, "{v}");
    // Samples reached frame_transform again after the restart.
    let r = Recording::open(&rec).unwrap();
    let gens: std::collections::BTreeSet<u32> =
        r.topic::<RawWrench>("/wrench/raw").unwrap().iter().map(|m| m.msg.header.generation).collect();
    assert!(gens.iter().any(|g| *g >= 2), "the restarted sensor (past the abandoned generation 1) published: {gens:?}");
}
