//! `cabwipe launch` end to end: real process graphs over iceoryx2.
use crate::common::*;
use serde_json::Value;
use std::process::Stdio;
use std::time::{Duration, Instant};

fn launch_json(args: &[&str]) -> (Value, std::process::Output) {
    let mut all = vec!["launch"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--json", "--quiet"]);
    if !args.contains(&"--lockstep") {
        all.extend_from_slice(&NO_MISSED_LIMIT);
    }
    let o = cabwipe(&all);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap_or_else(|e| panic!("{e}: {}\n{}", stdout(&o), stderr(&o)));
    (v, o)
}

/// Live processes whose environment names this graph.
fn graph_processes(prefix: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap_or_default();
        let state = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let zombie = state.rsplit(')').next().is_some_and(|r| r.trim_start().starts_with('Z'));
        if !zombie && String::from_utf8_lossy(&env).contains(&format!("CABWIPE_GRAPH={prefix}")) {
            out.push(pid);
        }
    }
    out
}

fn graph_prefix_of(pid: u32) -> String {
    let env = std::fs::read(format!("/proc/{pid}/environ")).unwrap();
    String::from_utf8_lossy(&env).split('\0').find_map(|kv| kv.strip_prefix("CABWIPE_GRAPH=")).unwrap().to_string()
}

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= (rel * b.abs()).max(abs)
}

/// Lockstep is `cabwipe sim` to the bit, for each of the five Table I experiments: every
/// metric of the summary is equal (the contact time to rounding: the launcher sums the periods).
#[test]
fn launched_graph_reproduces_the_single_process_run() {
    let _turn = busy_turn();
    let rows =
        ["baxter_spiral", "baxter_raster_3cm", "baxter_raster_6cm", "prototype_raster_1p5cm", "prototype_raster_3cm"];
    let mut spiral = Value::Null;
    for row in rows {
        let m = format!("launch/{row}.toml");
        let (g, o) = launch_json(&[&m, "--lockstep"]);
        assert!(o.status.success(), "{g}\n{}", stderr(&o));
        let s: Value =
            serde_json::from_str(&stdout(&cabwipe(&["sim", &m, "--json", "--quiet", "--no-compare"]))).unwrap();
        assert_eq!(g["completed"], true, "{row}");
        for k in [
            "tracking_error_mm",
            "force_z_n",
            "alignment_error_deg",
            "true_normal_force_n",
            "coverage_pct",
            "steps",
            "duration_s",
            "final_phase",
            "fault",
            "joint_limit_hits",
            "max_joint_velocity_ratio",
        ] {
            assert!(!s[k].is_null(), "{row}: `{k}` is not in the sim's summary: {s}");
            assert_eq!(g[k], s[k], "{row}: {k}: graph {} vs sim {}", g[k], s[k]);
        }
        let (a, b) = (f(&g, &["contact_duration_s"]), f(&s, &["contact_duration_s"]));
        assert!((a - b).abs() < 1e-9 && b > 10.0, "{row}: contact {a} s vs {b} s");
        if row == "baxter_spiral" {
            spiral = g;
        }
    }
    let g = spiral;
    assert_eq!(g["components"].as_array().unwrap().len(), 7);
    assert!(g["components"].as_array().unwrap().iter().all(|c| c["restarts"] == 0));
    assert!(f(&g, &["latency_sample_to_bridge", "count"]) > 1000.0, "latency measured per command: {g}");
    assert_eq!(g["stopped_cleanly"], true);
    // The component processes' heap calls per cycle in steady state (on inboxes, the default):
    // one per sample each publishes — iceoryx2 0.10's `Rc` per loan, measured in
    // libs/runtime/tests/allocations.rs — and nothing of our own; the account's own message
    // once a second adds a few ten-thousandths in lockstep.
    for (stage, sends) in [
        ("frame_transform", 1.0),
        ("admittance", 1.0),
        ("path_tracker", 2.0),
        ("ik_solver", 1.0),
        ("actuator_bridge", 3.0),
    ] {
        // contact; force twist; motion twist and status; command; joint state, status and the
        // plant's command.
        let a = f(component(&g, stage), &["allocations_per_cycle"]);
        assert!((0.0..0.01).contains(&(a - sends)), "{stage}: {a} heap calls per cycle for {sends} samples sent");
    }
}

#[test]
fn a_killed_stage_is_restarted_and_the_run_completes() {
    let _turn = busy_turn();
    for stage in ["sensor", "frame_transform", "admittance", "path_tracker", "ik_solver", "actuator_bridge"] {
        let rec = scratch(&format!("kill-{stage}")).join("run.mcap");
        let rec_arg = rec.to_str().unwrap();
        let child = spawn_cabwipe(&[
            "launch",
            "launch/baxter_spiral.toml",
            "--lockstep",
            "--json",
            "--quiet",
            "--record",
            rec_arg,
        ]);
        // Wait until the stage runs and the pattern is under way, then SIGKILL it.
        let pid = wait_for_child(child.id(), &format!("component {stage}"));
        std::thread::sleep(Duration::from_millis(900));
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        let out = child.wait_with_output().unwrap();
        let v: Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
        assert_eq!(v["completed"], true, "{stage}: {v}");
        let c = component(&v, stage).clone();
        assert_eq!(c["restarts"], 1, "{stage}: {v}");
        // The pattern resumed where it was: the Table I bounds still hold.
        assert!(f(&v, &["tracking_error_mm", "mean"]) < 2.44, "{stage}: {v}");
        assert!((f(&v, &["force_z_n", "mean"]) + 10.0).abs() < 0.3, "{stage}: {v}");
        assert!(f(&v, &["coverage_pct"]) > 95.0, "{stage}: {v}");
        // The recording lost nothing but what the dead process never produced, and reads back.
        let r = &v["recording"];
        assert_eq!(r["closed_cleanly"], true, "{stage}: {r}");
        for (topic, c) in r["channels"].as_object().unwrap().iter().filter(|(_, c)| c.get("received").is_some()) {
            assert_eq!(c["received"], c["written"], "{stage} {topic}");
            assert_eq!(c["lost_before_recorder"], 0, "{stage} {topic}");
        }
        if stage != "actuator_bridge" {
            // In lockstep the killed stage holds the sample: exactly its restart's gap, stopped.
            let gaps = stops_within_watchdog(&rec, stage);
            assert!(gaps <= 1, "{stage}: {gaps} gaps in the commands");
        }
        // The tracker took up the pattern where it was: θ̂ never went back (a tracker started
        // afresh would begin again at 0), and it advanced over the run to the pattern's end.
        let r = cabwipe_recording::Recording::open(&rec).unwrap();
        let st = r.topic::<cabwipe_interfaces::TrackingStatus>("/tracking/status").unwrap();
        let theta: Vec<f64> = st.iter().map(|s| s.msg.theta_hat).collect();
        let back = theta.windows(2).map(|w| w[0] - w[1]).fold(0.0f64, f64::max);
        assert!(back < 1e-3, "{stage}: θ̂ went back by {back} m");
        let end = st.last().unwrap().msg.path_length;
        assert!(theta.last().unwrap() / end > 0.99, "{stage}: θ̂ ended at {} of {end} m", theta.last().unwrap());
    }
}

#[test]
fn two_graphs_at_once_do_not_interfere() {
    let _turn = busy_turn();
    let spawn = |seed: &str| {
        cabwipe_command()
            .args(["launch", "launch/baxter_spiral.toml", "--lockstep", "--json", "--quiet", "--seed", seed])
            .current_dir(root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("3"), spawn("4"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let va: Value = serde_json::from_slice(&a.stdout).unwrap();
    let vb: Value = serde_json::from_slice(&b.stdout).unwrap();
    assert_eq!(va["completed"], true, "{va}");
    assert_eq!(vb["completed"], true, "{vb}");
    // Each graph saw only its own samples: its cycle count is its own run's, and each reproduces
    // the single-process run with its seed.
    for (v, seed) in [(&va, "3"), (&vb, "4")] {
        let s: Value = serde_json::from_str(&stdout(&cabwipe(&[
            "sim",
            "launch/baxter_spiral.toml",
            "--json",
            "--quiet",
            "--seed",
            seed,
        ])))
        .unwrap();
        assert!(close(f(v, &["force_z_n", "std"]), f(&s, &["force_z_n", "std"]), 0.1, 0.1), "seed {seed}: {v}");
        assert!(close(f(v, &["steps"]), f(&s, &["steps"]), 0.1, 10.0));
    }
}

#[test]
fn killing_the_launcher_leaves_no_process_behind() {
    let _turn = busy_turn();
    let mut child = cabwipe_command()
        .args(["launch", "launch/baxter_spiral.toml", "--quiet"])
        .args(NO_MISSED_LIMIT)
        .current_dir(root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let sim = wait_for_child(child.id(), "component sim");
    let prefix = graph_prefix_of(sim);
    assert_eq!(graph_processes(&prefix).len(), 7, "seven components running");
    std::thread::sleep(Duration::from_millis(500));
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let t0 = Instant::now();
    while !graph_processes(&prefix).is_empty() {
        assert!(t0.elapsed() < Duration::from_secs(10), "left behind: {:?}", graph_processes(&prefix));
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn invalid_graphs_are_rejected_before_anything_starts() {
    let _turn = busy_turn();
    let dir = scratch("bad-graph");
    let good = example_manifest_text();
    let cases = [
        (
            "no-producer",
            format!("{good}\n[launch.components.sensor]\nenabled = false\n"),
            vec!["wrench/raw", "frame_transform", "no producer"],
        ),
        (
            "unknown-component",
            format!("{good}\n[launch.components.vision]\nenabled = false\n"),
            vec!["vision", "unknown component"],
        ),
        (
            "missing-command",
            format!("{good}\n[launch.components.admittance]\ncommand = [\"./no-such-exe\"]\n"),
            vec!["no-such-exe", "launch.components.admittance.command"],
        ),
        ("bad-policy", format!("{good}\n[launch]\nrestart = \"sometimes\"\n"), vec!["sometimes"]),
        ("bad-cpu", format!("{good}\n[launch]\ncpus = [4096]\n"), vec!["launch.cpus", "4096"]),
    ];
    for (name, text, want) in cases {
        let p = write(&dir, &format!("{name}.toml"), &text);
        let o = cabwipe(&["launch", p.to_str().unwrap(), "--quiet"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {e}");
        assert!(e.contains(&format!("{name}.toml")), "{name}: {e}");
        for w in want {
            assert!(e.contains(w), "{name}: `{w}` missing from {e}");
        }
        // validate says the same, and graph too.
        let o = cabwipe(&["validate", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}");
    }
    let o = cabwipe(&["validate", "launch/baxter_spiral.toml"]);
    assert!(o.status.success() && stdout(&o).contains("7 components"), "{}", stdout(&o));
    let o = cabwipe(&["graph", "launch/baxter_spiral.toml", "--dot"]);
    let dot = stdout(&o);
    assert!(
        dot.contains("\"sensor\" -> \"frame_transform\"") && dot.contains("\"ik_solver\" -> \"actuator_bridge\""),
        "{dot}"
    ); // One output format at a time: both asked for is an error, not one of them silently.
    let o = cabwipe(&["graph", "launch/baxter_spiral.toml", "--dot", "--json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--dot") && stderr(&o).contains("--json"), "{}", stderr(&o));
}

#[test]
fn real_time_run_reports_cycles_latency_and_stops_at_the_duration() {
    let _turn = busy_turn();
    let (v, o) = launch_json(&["launch/baxter_spiral.toml", "--duration", "2"]);
    assert_eq!(o.status.code(), Some(1), "not completed in 2 s → exit code 1");
    assert_eq!(v["end"], "duration reached");
    assert_eq!(v["mode"], "realtime");
    // About 2 s of simulated time at 100 Hz (not asserting the machine's speed, only that the
    // plant ran in real time rather than as fast as possible).
    let steps = f(&v, &["steps"]);
    assert!(steps > 50.0 && steps < 400.0, "{v}");
    assert!(v["missed_cycles"].is_u64());
    assert!(f(&v, &["latency_sample_to_bridge", "count"]) > 0.0, "{v}");
    assert_eq!(v["stopped_cleanly"], true);
}

#[test]
fn a_user_executable_can_stand_in_for_a_stage() {
    let _turn = busy_turn();
    // The manifest names an executable for the admittance stage — here cabwipe itself, run as a
    // user's program would be: it only has to speak the same services.
    let dir = scratch("custom-exe");
    let exe = env!("CARGO_BIN_EXE_cabwipe");
    let m = dir.join("m.toml");
    let text = format!(
        "{}\n[launch.components.admittance]\ncommand = [{exe:?}, \"component\", \"admittance\", \"--manifest\", {:?}]\n",
        example_manifest_text(),
        m.display().to_string()
    );
    std::fs::write(&m, text).unwrap();
    let (v, o) = launch_json(&[m.to_str().unwrap(), "--lockstep"]);
    assert!(o.status.success(), "{v}");
    assert_eq!(v["completed"], true);
    // A user component that opens its ports late (after the lockstep plant's first sample): its
    // ready notice moves the plant on; the run completes, with that one sample missed.
    let late = dir.join("late.toml");
    let text = format!(
        "{}\n[launch.components.admittance]\ncommand = [\"sh\", \"-c\", \"sleep 0.5; exec {exe} component admittance --manifest {}\"]\n",
        example_manifest_text(),
        late.display()
    );
    std::fs::write(&late, text).unwrap();
    let (v, o) = launch_json(&[late.to_str().unwrap(), "--lockstep"]);
    assert!(o.status.success(), "{v}");
    assert_eq!(v["completed"], true);
    assert!(v["components"].as_array().unwrap().iter().all(|c| c["restarts"] == 0), "{v}");
}

#[test]
fn a_stage_that_keeps_crashing_stops_the_graph_with_its_error() {
    let _turn = busy_turn();
    let dir = scratch("crash-loop");
    let m = dir.join("m.toml");
    let text = format!(
        "{}\n[launch]\nmax_restarts = 3\nbackoff_ms = 10\n[launch.components.admittance]\ncommand = [\"sh\", \"-c\", \"echo 'admittance: cannot open the F/T device' >&2; exit 3\"]\n",
        example_manifest_text()
    );
    std::fs::write(&m, text).unwrap();
    let (v, o) = launch_json(&[m.to_str().unwrap(), "--lockstep"]);
    assert_eq!(o.status.code(), Some(1), "{v}");
    assert_eq!(v["completed"], false);
    let c = component(&v, "admittance").clone();
    assert_eq!(c["restarts"], 3, "{v}");
    assert_eq!(c["state"], "failed");
    let e = stderr(&o);
    assert!(e.contains("admittance") && e.contains("cannot open the F/T device"), "{e}");
    assert_eq!(v["stopped_cleanly"], true);
}

/// In real time, a killed ik_solver leaves the bridge without commands for many cycles (the
/// restart takes its backoff plus a process start): the robot is stopped within the watchdog
/// time, the stage comes back and commands resume.
#[test]
fn a_killed_stage_in_real_time_leaves_the_robot_stopped_until_it_is_back() {
    let _turn = busy_turn();
    let rec = scratch("kill-realtime").join("run.mcap");
    let r = rec.to_str().unwrap();
    let (spiral, limit) = ("launch/baxter_spiral.toml", NO_MISSED_LIMIT);
    let child =
        spawn_cabwipe(&["launch", spiral, "--duration", "5", "--json", "--quiet", "--record", r, limit[0], limit[1]]);
    let pid = wait_for_child(child.id(), "component ik_solver");
    std::thread::sleep(Duration::from_millis(2500));
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let out = child.wait_with_output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = component(&v, "ik_solver").clone();
    assert_eq!(c["restarts"], 1, "{v}");
    // The restart's gap at least (in real time a busy machine's late commands make others).
    assert!(stops_within_watchdog(&rec, "ik_solver") >= 1, "no gap in the commands: no restart?");
}

/// `launch.wakeup = "inbox"` (each component sleeps on one futex word; the default): in lockstep
/// the same run as with `wait-set`, to the bit (lockstep depends on the data only); in real time a killed
/// ik_solver still leaves the robot stopped by the bridge's deadline until it is back; and no
/// inbox word of the graph is left in /dev/shm.
#[test]
fn futex_inboxes_give_the_same_run_and_keep_the_watchdog() {
    let _turn = busy_turn();
    let text = std::fs::read_to_string(root().join("launch/baxter_spiral.toml"))
        .unwrap()
        .replace("\"../robots/", &format!("\"{}/", root().join("robots").display()));
    let dir = scratch("inbox");
    let m = write(&dir, "m.toml", &format!("{text}\n[launch]\nwakeup = \"inbox\"\n"));
    let plain = write(&dir, "plain.toml", &format!("{text}\n[launch]\nwakeup = \"wait-set\"\n"));
    let (a, o) = launch_json(&[m.to_str().unwrap(), "--lockstep"]);
    assert!(o.status.success(), "{a}\n{}", stderr(&o));
    let (b, _) = launch_json(&[plain.to_str().unwrap(), "--lockstep"]);
    assert_eq!(a["completed"], true, "{a}");
    for k in ["tracking_error_mm", "force_z_n", "alignment_error_deg", "true_normal_force_n", "steps"] {
        assert_eq!(a[k], b[k], "{k}: inboxes {} vs wait sets {}", a[k], b[k]);
    }
    let rec = dir.join("run.mcap");
    let child = spawn_cabwipe(&[
        "launch",
        m.to_str().unwrap(),
        "--duration",
        "5",
        "--json",
        "--quiet",
        "--record",
        rec.to_str().unwrap(),
        NO_MISSED_LIMIT[0],
        NO_MISSED_LIMIT[1],
    ]);
    let launcher = child.id();
    let pid = wait_for_child(launcher, "component ik_solver");
    std::thread::sleep(Duration::from_millis(2500));
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let out = child.wait_with_output().unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(component(&v, "ik_solver")["restarts"], 1, "{v}");
    assert!(f(&v, &["steps"]) > 400.0, "{v}");
    // The restart's gap at least (in real time a busy machine's late commands make others).
    assert!(stops_within_watchdog(&rec, "ik_solver") >= 1, "no gap in the commands: no restart?");
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&format!("cw{launcher}x")))
        .collect();
    assert!(left.is_empty(), "files of the graph left behind: {left:?}");
}

/// The median of a list, written again here (the library's is what is checked).
fn median_of(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    }
}

/// `cabwipe bench`: every variant repeated in rotated order, medians over the repeats, and each
/// ratio's paired bootstrap interval — recomputed here from the repeats the JSON reports (the
/// 27 resamples of three repeats enumerated by nested loops).
#[test]
fn bench_repeats_every_variant_and_its_ratios_follow_from_the_repeats() {
    let _turn = busy_turn();
    let plots = scratch("bench-plots");
    let o = cabwipe(&[
        "bench",
        "launch/baxter_spiral.toml",
        "--rate",
        "100",
        "--seconds",
        "1",
        "--repeat",
        "3",
        "--observers",
        "2",
        "--plot",
        plots.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let repeats = |w: &Value, key: &str| -> Vec<f64> {
        let r = w["repeats"].as_array().unwrap();
        assert_eq!(r.len(), 3, "{w}");
        r.iter().map(|x| x["latency_sample_to_bridge"][key].as_f64().or(x[key].as_f64()).unwrap()).collect()
    };
    for k in ["in_process", "iceoryx2_graph", "iceoryx2_inbox_graph", "unix_socket_graph"] {
        let w = &v[k];
        for r in w["repeats"].as_array().unwrap() {
            assert!(r["cycles"].as_u64().unwrap() >= 80, "{k}: {r}");
            let l = &r["latency_sample_to_bridge"];
            let (p50, p99, max) = (f(l, &["p50_us"]), f(l, &["p99_us"]), f(l, &["max_us"]));
            assert!(p50 > 0.0 && p50 <= p99 && p99 <= max, "{k}: {l}");
            // Every hop is timed from the sensor sample, and the bridge is downstream of them
            // all: for each sample it arrives last, so its median is the largest.
            let hops = r["hops"].as_array().unwrap();
            assert_eq!(hops.len(), 6, "{k}");
            let p50s: Vec<f64> = hops.iter().map(|h| f(h, &["latency", "p50_us"])).collect();
            let bridge = *p50s.last().unwrap();
            assert!(p50s.iter().all(|p| *p >= 0.0 && *p <= bridge), "{k}: {p50s:?}");
        }
        for key in ["p50_us", "p99_us", "cpu_us_per_cycle"] {
            let x = repeats(w, key);
            assert_eq!(f(w, &["median", key]), median_of(&x), "{k}.{key}");
            let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(w["spread"][key], serde_json::json!([lo, hi]), "{k}.{key}");
        }
    }
    // Each repeat ran the floors, the four variants and both loaded graphs, each once, and each
    // repeat's order is the one before rotated by one.
    let orders: Vec<Vec<String>> = serde_json::from_value(v["orders"].clone()).unwrap();
    assert_eq!(orders.len(), 3);
    assert_eq!(orders[0].len(), 8, "{orders:?}");
    for r in 1..3 {
        let mut want = orders[r - 1].clone();
        want.rotate_left(1);
        assert_eq!(orders[r], want);
    }
    // "best" is the iceoryx2 variant with the lower median p99.
    let best = v["best"].as_str().unwrap();
    let med99 = |k: &str| median_of(&repeats(&v[k], "p99_us"));
    let want =
        if med99("iceoryx2_inbox_graph") < med99("iceoryx2_graph") { "iceoryx2_inbox_graph" } else { "iceoryx2_graph" };
    assert_eq!(best, want);
    // The ratios, recomputed: median over median, and the exact paired bootstrap over the 27
    // resamples (the 2.5 % and 97.5 % points: the 1st and the 27th of them sorted).
    let (a, b) = (repeats(&v["unix_socket_graph"], "p99_us"), repeats(&v[best], "p99_us"));
    let r = &v["ratios"]["sockets_to_best_p99"];
    assert!((f(r, &["median"]) - median_of(&a) / median_of(&b)).abs() < 1e-12, "{r}");
    let mut boot = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                let pick = |v: &[f64]| [v[i], v[j], v[k]];
                boot.push(median_of(&pick(&a)) / median_of(&pick(&b)));
            }
        }
    }
    boot.sort_by(f64::total_cmp);
    assert_eq!(r["ci95"], serde_json::json!([boot[0], boot[26]]), "{r}");
    assert_eq!(r["resolved"], boot[0] > 1.0 || boot[26] < 1.0, "{r}");
    // A hop against the futex floor: (best p50 − in-process p50) / 4 hops / futex p50.
    let hop = (median_of(&repeats(&v[best], "p50_us")) - median_of(&repeats(&v["in_process"], "p50_us")))
        / 4.0
        / median_of(&repeats(&v["futex_floor"], "p50_us"));
    assert!((f(&v, &["ratios", "hop_to_futex_floor_p50", "median"]) - hop).abs() < 1e-9 * hop.abs(), "{v}");
    for name in ["sockets_to_best_p50", "best_to_in_process_p99", "best_to_in_process_cpu"] {
        let r = &v["ratios"][name];
        let (lo, m, hi) = (r["ci95"][0].as_f64().unwrap(), f(r, &["median"]), r["ci95"][1].as_f64().unwrap());
        assert!(lo <= m && m <= hi, "{name}: {r}");
    }
    // The machine's floors, measured in each repeat.
    for x in v["timer_floor"]["repeats"].as_array().unwrap() {
        assert!(x["slots"].as_u64().unwrap() >= 100, "{x}");
        assert!((0.0..=100.0).contains(&f(x, &["overrun_pct"])), "{x}");
    }
    assert!(repeats(&v["futex_floor"], "p50_us").iter().all(|p| *p > 0.0), "{v}");
    // The growth sweep: 2 observers, against the same graph's base runs, paired by repeat.
    let sweep = v["sweep"].as_array().unwrap();
    assert_eq!(sweep.len(), 1, "{v}");
    let (with, base) =
        (repeats(&sweep[0]["iceoryx2_graph"], "cpu_us_per_cycle"), repeats(&v["iceoryx2_graph"], "cpu_us_per_cycle"));
    let g = f(&sweep[0], &["growth_over_base", "iceoryx2", "cpu", "median"]);
    assert!((g - median_of(&with) / median_of(&base)).abs() < 1e-12, "{}", sweep[0]);
    assert!(sweep[0]["unix_socket_graph"]["repeats"][0]["cycles"].as_u64().unwrap() >= 80);
    // Each variant's repeats (p50, p99, CPU) and the growth against N (p99, CPU), PNG and SVG.
    assert_eq!(v["plots"].as_array().unwrap().len(), 10, "{v}");
    for p in v["plots"].as_array().unwrap() {
        assert!(std::fs::metadata(p.as_str().unwrap()).unwrap().len() > 1000, "{p}");
    }
    let o = cabwipe(&["bench", "--rate", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let o = cabwipe(&["bench", "--repeat", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--repeat 0"), "{}", stderr(&o));
}

/// Passive observers (`--observers`, for `cabwipe bench`): each reads every service of the loop,
/// over iceoryx2 (polled subscribers) and over Unix sockets (one more datagram per message) —
/// counted against the messages the graph published (12 services, one message each per cycle,
/// give or take the start and the end); observer 0 also reads the sensor's 1 MiB frames of
/// `--payload-bytes` (in place, or off a stream socket), each checked whole; too many, a stream
/// without its reader, or in lockstep, refused.
#[test]
fn observers_read_every_service_in_both_transports() {
    let _turn = busy_turn();
    // Six over iceoryx2: more than the services' own subscriber capacity leaves room for, so
    // the graph's services must have been made with room for them.
    for (transport, n) in [(None, 6), (Some("--unix-sockets"), 2)] {
        let n_arg = n.to_string();
        let mut args =
            vec!["launch/baxter_spiral.toml", "--duration", "2", "--observers", &n_arg, "--payload-bytes", "1048576"];
        args.extend(transport);
        let (v, o) = launch_json(&args);
        let steps = f(&v, &["steps"]);
        let e = stderr(&o);
        // "observerK: N messages taken from S of 12 services".
        let taken: Vec<(f64, String)> = e
            .lines()
            .filter_map(|l| {
                let (n, from) = l.strip_prefix("observer")?.split_once(": ")?.1.split_once(" messages taken from ")?;
                Some((n.parse().unwrap(), from.to_string()))
            })
            .collect();
        assert_eq!(taken.len(), n, "{transport:?}: {e}");
        let frames: Vec<f64> = e
            .lines()
            .filter_map(|l| l.strip_prefix("observer0: ")?.strip_suffix(" frames taken"))
            .map(|n| n.parse().unwrap())
            .collect();
        // Over iceoryx2 a reader that polls every 10 ms may find its 4-frame buffer overwritten
        // (it wants the newest frame); at 100 Hz it is not.
        assert!(frames.len() == 1 && frames[0] > 0.5 * steps, "{transport:?}: {frames:?} frames for {steps} cycles");
        // Every service read; never more than was published (12 a cycle, give or take the
        // start and the end). In real time a reader polling every 10 ms on a shared 2-core
        // machine may find a queue overwritten when it is late (10.9 a cycle on a clean CI clone):
        // at least three quarters taken, not a count real time cannot promise.
        for (t, from) in taken {
            assert_eq!(from, "12 of 12 services", "{transport:?}: {e}");
            assert!(t / steps < 13.0 && t / steps >= 9.0, "{transport:?}: {t} messages for {steps} cycles");
        }
    }
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--observers", "17", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("at most 16"), "{}", stderr(&o));
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--payload-bytes", "1024", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("needs --observers"), "{}", stderr(&o));
    let o = cabwipe(&["bench", "--payload-bytes", "1000000000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--observers", "1", "--lockstep", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("real-time runs"), "{}", stderr(&o));
}

/// A sensor whose torque range is below some contact samples (0.1 N·m: the tilt torques and the
/// friction's lever arm at F exceed it while wiping; a force range below the set-point is
/// refused by `validate`): the samples it rejects are counted
/// in the summary, and the recording agrees — every plant sample either became a published raw
/// wrench or was rejected.
#[test]
fn rejected_inputs_are_counted_in_the_summary() {
    let _turn = busy_turn();
    let dir = scratch("rejected");
    let text = std::fs::read_to_string(root().join("launch/baxter_spiral.toml"))
        .unwrap()
        .replace("\"../robots/baxter.urdf\"", &format!("{:?}", root().join("robots/baxter.urdf").display().to_string()))
        .replacen("[sensor]\n", "[sensor]\ntorque_range = 0.1\n", 1);
    let m = write(&dir, "m.toml", &text);
    let rec = dir.join("run.mcap");
    // On the ideal plant with the paper's law, where a few samples in a cycle are rejected (on
    // the realistic one nearly all are, and a lockstep cycle with none accepted holds the graph).
    let mut args = vec![m.to_str().unwrap(), "--lockstep", "--record", rec.to_str().unwrap()];
    for s in &PAPER_IDEAL {
        args.extend(["--set", s]);
    }
    let (v, o) = launch_json(&args);
    assert!(o.status.success(), "{v}");
    let sensor = component(&v, "sensor").clone();
    let rejected = sensor["rejected_inputs"].as_u64().unwrap();
    assert!(rejected > 0, "{sensor}");
    let total: u64 = v["components"].as_array().unwrap().iter().map(|c| c["rejected_inputs"].as_u64().unwrap()).sum();
    assert_eq!(v["rejected_inputs"].as_u64().unwrap(), total);
    let r = cabwipe_recording::Recording::open(&rec).unwrap();
    let plant = r.topic::<cabwipe_interfaces::RawWrench>("/sim/wrench").unwrap();
    let raw = r.topic::<cabwipe_interfaces::RawWrench>("/wrench/raw").unwrap();
    let last = raw.last().unwrap().msg.header.source_seq;
    let offered = plant.iter().filter(|p| p.msg.header.seq <= last).count() as u64;
    assert_eq!(raw.len() as u64 + rejected, offered, "published + rejected = samples offered");
}
