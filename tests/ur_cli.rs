//! The `ur_rtde` backends end to end, against the UR controller the sim plant emulates on
//! loopback (RTDE, the secondary interface, the dashboard over real TCP sockets): the UR5 example
//! within the sim backend's bounds (and, with the acceleration unbounded, the very run of the sim
//! backend), the wrist sensor as the sensor, a killed bridge, a protective stop, a dropped
//! connection, a stalled stream, bad set-ups; and the open-source `ur_rtde` Python client,
//! unchanged, against `cabwipe emulate ur`.

use crate::common::*;
use serde_json::Value;
use std::path::PathBuf;
use std::time::Duration;

/// The UR5 example (driven through the emulated controller) with `extra` appended.
fn ur_manifest(name: &str, extra: &str) -> PathBuf {
    let text = format!("{}\n{extra}\n", ur_example_manifest_text());
    write(&scratch(name), "m.toml", &text)
}

/// The real-time tests take turns, and their bridges allow a second of silence (`stall_ms`) and ten
/// seconds for the set-up (`timeout_s`, the program's start among it): they
/// check the wire and the watchdog, not this VM's real-time performance while the lockstep tests
/// load its two cores (the stall itself is tested in lockstep).
const PATIENT: &str = "stall_ms = 1000.0\ntimeout_s = 10.0\n";

/// A real (here: externally emulated) arm with the simulated sensor: a dry run the manifest must
/// ask for (appended after the manifest's last table).
const DRY_RUN: &str = "\n[launch]\nallow_mixed_sim = true\n";

fn n(v: &Value, key: &str) -> u64 {
    v[key].as_u64().unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn lockstep(m: &std::path::Path) -> (Value, std::process::Output) {
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--json", "--quiet"]);
    (json(&o), o)
}

/// The bounds the sim backend's test holds the example to (tests/sim_cli.rs).
fn assert_example_bounds(v: &Value, what: &str) {
    assert_eq!(v["completed"], true, "{what}: {v}");
    assert!(f(v, &["alignment_error_deg", "mean"]) < 3.0, "{what}: {v}");
    assert!(f(v, &["tracking_error_mm", "max"]) < 3.0, "{what}: {v}");
    assert!((f(v, &["force_z_n", "mean"]) + 10.0).abs() < 0.3, "{what}: {v}");
    assert!(f(v, &["coverage_pct"]) > 95.0, "{what}: {v}");
}

#[test]
fn the_ur5_example_over_rtde_meets_the_sim_backends_bounds() {
    let _turn = busy_turn();
    let (v, o) = lockstep(&root().join("launch/examples/ur5_tilted_plane.toml"));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_example_bounds(&v, "UR5 over RTDE");
    let (b, e) = (device(&v, "actuator_bridge"), device(&v, "sim"));
    assert_eq!(n(e, "programs"), 1, "{e}");
    assert_eq!((n(e, "protective_stops"), n(e, "watchdog_stops"), n(e, "skipped")), (0, 0, 0), "{e}");
    // Every command written reached the controller; every sample sent was read.
    assert_eq!(n(e, "input_packages"), n(b, "commands"), "{b} {e}");
    assert!(n(e, "samples") - n(b, "samples") <= 2, "all but the last read: {b} {e}");
    assert_eq!(n(b, "stale_ticks"), 0, "{b}");
    // The same graph on the sim backend: the controller's speedj with its acceleration bound
    // unbounded moves the arm exactly as the sim backend's commands do (an independent path to
    // the same numbers), and the bound is what costs the extra path error.
    let sim = write(&scratch("ur-vs-sim"), "m.toml", &example_manifest_text());
    let (s, _) = lockstep(&sim);
    let (u, _) = lockstep(&ur_manifest("ur-again", ""));
    let unbounded = std::fs::read_to_string(root().join("launch/examples/ur5_tilted_plane.toml"))
        .unwrap()
        .replace("accel = 40.0", "accel = 1e9")
        .replace("\"../../robots/ur5.urdf\"", &format!("{:?}", root().join("robots/ur5.urdf").display().to_string()));
    let (x, _) = lockstep(&write(&scratch("ur-unbounded2"), "m.toml", &unbounded));
    // (To rounding: speedj's step `v + (target − v)` is the target only to the last bit.)
    for k in [
        ["tracking_error_mm", "mean"],
        ["tracking_error_mm", "max"],
        ["force_z_n", "std"],
        ["alignment_error_deg", "mean"],
    ] {
        let (a, b) = (f(&x, &k), f(&s, &k));
        assert!(
            (a - b).abs() <= 1e-6 * b.abs().max(1e-3),
            "{k:?}: the unbounded controller {a} vs the sim backend {b}"
        );
    }
    assert!(
        f(&v, &["tracking_error_mm", "mean"]) > f(&s, &["tracking_error_mm", "mean"]),
        "the bound costs path error"
    );
    assert_eq!(u["tracking_error_mm"], v["tracking_error_mm"], "lockstep depends on the data only");
}

#[test]
fn the_wrist_sensor_as_the_sensor_backend() {
    let _turn = busy_turn();
    let (v, o) = lockstep(&root().join("launch/examples/ur5_wrist_sensor.toml"));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_example_bounds(&v, "UR5 with its wrist sensor");
    let s = device(&v, "sensor");
    // A fresh RTDE sample at every graph tick (and the samples of the start and the end).
    assert_eq!(n(s, "stale_ticks"), 0, "{s}");
    assert!(n(s, "samples") as f64 >= f(&v, &["steps"]), "{s} {v}");
}

#[test]
fn a_ur10_over_rtde_meets_the_same_bounds() {
    let _turn = busy_turn();
    let (v, o) = lockstep(&root().join("launch/examples/ur10_tilted_plane.toml"));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_example_bounds(&v, "UR10 over RTDE");
    assert_eq!(n(device(&v, "sim"), "protective_stops"), 0);
}

#[test]
fn a_protective_stop_mid_run_ends_the_run_named() {
    let _turn = busy_turn();
    let (v, o) = lockstep(&ur_manifest("ur-pstop", "[actuator_bridge.ur_rtde.faults]\nprotective_stop_at_s = 3.0"));
    assert!(!o.status.success());
    assert_eq!(v["completed"], false, "{v}");
    let b = component(&v, "actuator_bridge");
    assert!(b["last_error"].as_str().unwrap().contains("protective stop"), "{b}");
    assert_eq!(b["restarts"], 0, "a UR bridge is not restarted by default: {b}");
    assert!(f(&v, &["duration_s"]) < 3.5, "the run ends at the stop: {v}");
    assert_eq!(n(device(&v, "sim"), "protective_stops"), 1);
}

#[test]
fn a_dropped_connection_stops_the_arm_and_is_named() {
    let _turn = busy_turn();
    let (v, o) = lockstep(&ur_manifest("ur-drop", "[actuator_bridge.ur_rtde.faults]\ndrop_connections_at_s = 3.0"));
    assert!(!o.status.success());
    let b = component(&v, "actuator_bridge");
    assert!(b["last_error"].as_str().unwrap().contains("connection to the robot was lost"), "{v}\n{}", stderr(&o));
    assert_eq!(n(device(&v, "sim"), "dropped_connections"), 1);
    assert!(f(&v, &["duration_s"]) < 3.5, "{v}");
}

#[test]
fn a_stalled_stream_stops_the_arm_and_is_named() {
    let _turn = busy_turn();
    let (v, o) =
        lockstep(&ur_manifest("ur-stall", "[actuator_bridge.ur_rtde.faults]\nstall_at_s = 3.0\nstall_for_s = 1.0"));
    assert!(!o.status.success());
    let b = component(&v, "actuator_bridge");
    assert!(b["last_error"].as_str().unwrap().contains("RTDE stream stalled"), "{b}");
    assert!(n(&b["device"], "stale_ticks") >= 1, "{b}");
}

/// SIGKILL of the bridge in real time: no zero-velocity stop, no stopj — the program's own
/// watchdog (100 ms) stops the arm: after the last command, not before the watchdog's time.
#[test]
fn a_killed_bridge_leaves_the_arm_stopped_by_the_programs_watchdog() {
    let _turn = realtime_turn();
    let text = ur_example_manifest_text().replacen("\nemulate = true\n", &format!("\nemulate = true\n{PATIENT}"), 1);
    let m = write(&scratch("ur-kill"), "m.toml", &format!("{text}\n[launch]\nmax_missed_pct = 100.0\n"));
    let child = spawn_cabwipe(&["launch", m.to_str().unwrap(), "--json", "--quiet"]);
    std::thread::sleep(Duration::from_secs(4));
    kill9(wait_for_child(child.id(), "component actuator_bridge"));
    let v = json(&child.wait_with_output().unwrap());
    assert_eq!(v["completed"], false, "{v}");
    let e = device(&v, "sim");
    assert_eq!(n(e, "watchdog_stops"), 1, "{e}");
    let ms = n(e, "watchdog_stop_ms");
    assert!((100..=250).contains(&ms), "stopped {ms} ms after the last command (watchdog 100 ms): {e}");
}

#[test]
fn bad_set_ups_are_one_clear_error_before_anything_moves() {
    let _turn = busy_turn();
    // No robot at the address: the preflight says so, exit 2. (127.0.0.2: loopback, and no
    // `cabwipe emulate ur` of another test listens there.)
    let m = ur_manifest("ur-refused", "");
    let text =
        std::fs::read_to_string(&m).unwrap().replacen("\nemulate = true\n", "\naddress = \"127.0.0.2\"\n", 1) + DRY_RUN;
    let m = write(&scratch("ur-refused2"), "m.toml", &text);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--quiet"]);
    {
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.lines().filter(|l| l.starts_with("error:")).count(), 1, "{e}");
        assert!(
            e.contains("actuator_bridge (ur_rtde)") && e.contains("cannot connect to RTDE at 127.0.0.2:30004"),
            "{e}"
        );
    }
    // A CB3 has no wrist sensor: the sensor names the field.
    let cb3 = ur_manifest("ur-cb3", "[actuator_bridge.ur_rtde.emulator]\nversion = [3, 15, 0, 0]");
    let text = std::fs::read_to_string(&cb3)
        .unwrap()
        .replace("[sensor]\nbackend = \"sim\"", "[sensor]\nbackend = \"ur_rtde\"");
    let o =
        cabwipe(&["launch", write(&scratch("ur-cb3b"), "m.toml", &text).to_str().unwrap(), "--lockstep", "--quiet"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("no `ft_raw_wrench`"), "{}", stderr(&o));
    // A manifest that asks the emulated CB3 for 500 Hz: the manifest's line.
    let fast = std::fs::read_to_string(&cb3).unwrap().replace("rate_hz = 100.0", "rate_hz = 500.0");
    let o = cabwipe(&["validate", write(&scratch("ur-cb3c"), "m.toml", &fast).to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("125 Hz"), "{}", stderr(&o));
}

/// A real robot's set-up found wrong by the preflight, against `cabwipe emulate ur` on loopback
/// addresses of their own (127.0.0.3, .4): software the bridge does not drive, a pendant in local
/// control. One `error:` line, exit 2, before any component starts.
#[test]
fn the_preflight_refuses_a_wrong_version_and_local_control() {
    // The controller's fixed ports: taken in turn with every other test on the machine.
    let _turn = realtime_turn();
    for (host, emulator, want) in [
        ("127.0.0.3", "version = [1, 8, 0, 0]", "runs software 1.8.0"),
        ("127.0.0.4", "remote_control = false", "in local control"),
    ] {
        let text = ur_example_manifest_text().replacen("\nemulate = true\n", &format!("\naddress = \"{host}\"\n"), 1)
            + &format!("\n[actuator_bridge.ur_rtde.emulator]\n{emulator}\n")
            + DRY_RUN;
        let m = write(&scratch(&format!("ur-pre-{host}")), "m.toml", &text);
        let mut emu =
            spawn_cabwipe(&["emulate", "ur", "--manifest", m.to_str().unwrap(), "--host", host, "--duration", "20"]);
        wait_for_tcp(&mut emu, host, 29999);
        let o = cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--quiet"]);
        let _ = emu.kill();
        let _ = emu.wait();
        assert_eq!(o.status.code(), Some(2), "{host}: {}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.lines().filter(|l| l.starts_with("error:")).count(), 1, "{e}");
        assert!(e.contains("actuator_bridge (ur_rtde)") && e.contains(want), "{host}: {e}");
    }
}

/// A graph without the sim plant, as on a real UR e-Series: the arm and its wrist sensor both from
/// `cabwipe emulate ur` (on 127.0.0.5), the bridge and the sensor paced by their own timers
/// (`pace = "device"`). Commands flow, the program runs, every tick reads the controller.
#[test]
fn a_graph_without_the_plant_drives_an_external_controller() {
    let _turn = realtime_turn();
    let host = "127.0.0.5";
    let text = std::fs::read_to_string(root().join("launch/examples/ur5_wrist_sensor.toml"))
        .unwrap()
        .replace("\"../../robots/ur5.urdf\"", &format!("{:?}", root().join("robots/ur5.urdf").display().to_string()))
        .replacen("\nemulate = true\n", &format!("\naddress = \"{host}\"\npace = \"device\"\n{PATIENT}"), 1)
        .replacen("\n[admittance]", "\n[sensor.ur_rtde]\npace = \"device\"\n\n[admittance]", 1)
        + "\n[launch]\nmax_missed_pct = 100.0\n\n[launch.components.sim]\nenabled = false\n";
    let m = write(&scratch("ur-noplant"), "m.toml", &text);
    let mut emu = spawn_cabwipe(&[
        "emulate",
        "ur",
        "--manifest",
        m.to_str().unwrap(),
        "--host",
        host,
        "--duration",
        "30",
        "--json",
    ]);
    wait_for_tcp(&mut emu, host, 29999);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]);
    kill_int(emu.id());
    let e: Value = serde_json::from_slice(&emu.wait_with_output().unwrap().stdout).unwrap();
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let (b, s) = (device(&v, "actuator_bridge"), device(&v, "sensor"));
    // 100 Hz for 3 s, give or take the start.
    assert!(n(b, "commands") >= 200 && n(b, "samples") >= 200, "{b}");
    assert!(n(s, "samples") >= 200, "{s}");
    assert_eq!(n(&e, "programs"), 1, "{e}");
    assert!(n(&e, "input_packages") >= n(b, "commands") - 1, "{e} {b}");
    assert_eq!(n(&e, "protective_stops"), 0, "{e}");
}

/// The open-source `ur_rtde` client (SDU, PyPI 1.6.5), unchanged, reads `cabwipe emulate ur`:
/// actual_q is the manifest's q0 (read from the file here), timestamps advance, the dashboard
/// answers. It connects to the standard ports, which only this test uses.
#[test]
fn the_ur_rtde_python_client_reads_the_standalone_emulator() {
    // The controller's fixed ports: taken in turn with every other test on the machine.
    let _turn = realtime_turn();
    let m = root().join("launch/examples/ur5_tilted_plane.toml");
    let mut emu = spawn_cabwipe(&["emulate", "ur", "--manifest", m.to_str().unwrap(), "--duration", "8", "--json"]);
    wait_for_tcp(&mut emu, "127.0.0.1", 29999);
    let o = python().arg(root().join("tests/reference/ur_rtde_check.py")).output().unwrap();
    let _ = emu.kill();
    let _ = emu.wait();
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let text = std::fs::read_to_string(&m).unwrap();
    let q0: Vec<f64> = text
        .lines()
        .find_map(|l| l.strip_prefix("q0 = "))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap();
    let q: Vec<f64> = v["actual_q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (a, b) in q.iter().zip(&q0) {
        assert!((a - b).abs() < 1e-9, "actual_q {q:?} vs q0 {q0:?}");
    }
    assert!(f(&v, &["timestamp_advance_s"]) > 0.1, "{v}");
    assert_eq!(v["robot_mode"], 7);
    assert_eq!(v["safety_mode"], 1);
    assert_eq!(v["dashboard_robotmode"], "Robotmode: RUNNING");
    assert_eq!(v["remote"], true);
}
