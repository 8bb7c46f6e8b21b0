//! The shipped all-hardware manifests (`launch/hardware/`) and the checks that guard a real cell.
//! Each hardware manifest validates as shipped (nothing is contacted); it is never launched as
//! shipped (its addresses are a real cell's): a loopback copy, its devices pointed at
//! `cabwipe emulate` on this machine, is launched instead, and drives the emulated arm and reads
//! the emulated sensor on the devices' own clocks, with no sim plant in the graph.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// `ur5_ros2` is launched against its emulator by `tests/ros2_cli.rs` (inside a loopback-only
/// network namespace, as every DDS test).
const HARDWARE: [&str; 5] =
    ["prototype_dynamixel_onrobot", "ur5e_wrist_sensor", "ur5_netft", "baxter_netft", "ur5_ros2"];

/// A loopback copy of a hardware manifest, written to `dir`: its URDF path absolute, the
/// missed-cycle limit relaxed (these tests check the wiring, not this machine's timing), and each
/// `(dotted key, value)` of `edits` set — the devices' addresses pointed at emulators on this
/// machine. The keys must be there already (the shipped file's addresses are replaced, never
/// used).
fn loopback_copy(name: &str, dir: &Path, edits: &[(&str, toml::Value)]) -> PathBuf {
    let text = std::fs::read_to_string(root().join(format!("launch/hardware/{name}.toml"))).unwrap();
    let mut t: toml::Table = toml::from_str(&text).unwrap();
    // Relative to the shipped file's folder, wherever the copy goes.
    let urdf = root().join("launch/hardware").join(t["robot"]["urdf"].as_str().unwrap());
    t["robot"]["urdf"] = string(&urdf.display().to_string());
    t["launch"].as_table_mut().unwrap().insert("max_missed_pct".into(), 100.0.into());
    for (key, value) in edits {
        let (parents, leaf) = key.rsplit_once('.').unwrap();
        let table = parents.split('.').fold(&mut t, |t, k| t[k].as_table_mut().unwrap_or_else(|| panic!("{key}")));
        assert!(table.contains_key(leaf) || leaf == "http", "{name}: `{key}` is not in the manifest");
        table.insert(leaf.to_string(), value.clone());
    }
    write(dir, "m.toml", &toml::to_string(&t).unwrap())
}

fn string(s: &str) -> toml::Value {
    toml::Value::String(s.to_string())
}

fn n(v: &Value, key: &str) -> u64 {
    v[key].as_u64().unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// A Net F/T emulator on loopback (free ports): the child, the `[sensor.netft]` keys that reach it.
fn netft_box() -> (std::process::Child, Vec<(&'static str, toml::Value)>) {
    let (rdt, http) = (free_port(), free_port());
    let (rdt, http) = (format!("127.0.0.1:{rdt}"), format!("127.0.0.1:{http}"));
    let child = spawn_cabwipe(&["emulate", "netft", "--rdt", &rdt, "--http", &http, "--duration", "30"]);
    let keys = vec![
        ("sensor.netft.address", string(&rdt)),
        ("sensor.netft.http", string(&http)),
        ("sensor.netft.calibration", string("fetch")),
    ];
    (child, keys)
}

fn stop(children: Vec<std::process::Child>) {
    for mut c in children {
        kill_int(c.id());
        let _ = c.wait();
    }
}

#[test]
fn every_hardware_manifest_validates_as_shipped_and_names_its_devices() {
    let _turn = busy_turn();
    for name in HARDWARE {
        let m = format!("launch/hardware/{name}.toml");
        let o = cabwipe(&["validate", &m]);
        assert!(o.status.success(), "{m}: {}", stderr(&o));
        let out = stdout(&o);
        assert!(out.contains("arm: the ") && !out.contains("simulation"), "{m}: {out}");
    }
}

/// The UR e-Series cell: arm and wrist sensor from `cabwipe emulate ur` on 127.0.0.6. Without
/// `--yes` and without a terminal the launch refuses before anything starts; with it, the arm is
/// driven and the sensor read at the control rate, and the banner said what was driven.
#[test]
fn the_ur_wrist_sensor_cell_runs_against_the_emulated_controller() {
    let _turn = realtime_turn();
    let host = "127.0.0.6";
    let m = loopback_copy(
        "ur5e_wrist_sensor",
        &scratch("hw-ur"),
        &[("actuator_bridge.ur_rtde.address", string(host)), ("actuator_bridge.ur_rtde.stall_ms", 1000.0.into())],
    );
    let mut emu =
        spawn_cabwipe(&["emulate", "ur", "--manifest", m.to_str().unwrap(), "--host", host, "--duration", "30"]);
    wait_for_tcp(&mut emu, host, 29999);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--duration", "3", "--json", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("--yes") && e.contains(&format!("the UR controller at {host}")), "{e}");
    assert_eq!(e.lines().filter(|l| l.starts_with("error:")).count(), 1, "{e}");
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]);
    // Real hardware runs on its own clock: --lockstep is refused, by name (after the preflight,
    // which needs the controller).
    let lockstep = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--lockstep", "--quiet"]);
    stop(vec![emu]);
    assert_eq!(lockstep.status.code(), Some(2));
    assert!(stderr(&lockstep).contains("--lockstep steps the sim plant's clock"), "{}", stderr(&lockstep));
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("about to drive REAL hardware") && e.contains("the UR wrist sensor at 127.0.0.6"), "{e}");
    let (b, s) = (device(&v, "actuator_bridge"), device(&v, "sensor"));
    assert!(n(b, "commands") >= 100 && n(b, "samples") >= 100, "{b}");
    assert!(n(s, "samples") >= 100, "{s}");
}

/// The UR arm with a Net F/T box: two emulators (the controller on 127.0.0.7, the box on
/// loopback ports), the calibration fetched from the box's page.
#[test]
fn the_ur_netft_cell_runs_against_two_emulators() {
    let _turn = realtime_turn();
    let host = "127.0.0.7";
    let (box_, mut edits) = netft_box();
    edits.push(("actuator_bridge.ur_rtde.address", string(host)));
    edits.push(("actuator_bridge.ur_rtde.stall_ms", 1000.0.into()));
    let m = loopback_copy("ur5_netft", &scratch("hw-ur-netft"), &edits);
    let mut emu =
        spawn_cabwipe(&["emulate", "ur", "--manifest", m.to_str().unwrap(), "--host", host, "--duration", "30"]);
    wait_for_tcp(&mut emu, host, 29999);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]);
    stop(vec![emu, box_]);
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    assert!(n(device(&v, "actuator_bridge"), "commands") >= 100, "{v}");
    assert!(n(device(&v, "sensor"), "records") >= 1000, "{v}");
}

/// The paper's cell: the Baxter from `cabwipe emulate baxter` (on a ROS master of its own, on
/// loopback), the ATI box from `cabwipe emulate netft`.
#[test]
fn the_baxter_netft_cell_runs_against_two_emulators() {
    let _turn = realtime_turn();
    let dir = scratch("hw-baxter");
    let (box_, mut edits) = netft_box();
    let first = loopback_copy("baxter_netft", &dir, &edits);
    let mut emu = std::process::Command::new(env!("CARGO_BIN_EXE_cabwipe"))
        .args(["emulate", "baxter", "--manifest", first.to_str().unwrap(), "--side", "left", "--duration", "30"])
        .env_remove("ROS_MASTER_URI")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut master = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(emu.stdout.as_mut().unwrap()), &mut master).unwrap();
    edits.push(("actuator_bridge.baxter.master_uri", string(master.trim())));
    let m = loopback_copy("baxter_netft", &dir, &edits);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]);
    stop(vec![emu, box_]);
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("about to drive REAL hardware") && e.contains("the Baxter on the ROS master"), "{e}");
    let b = device(&v, "actuator_bridge");
    assert!(n(b, "commands") >= 250 && n(b, "joint_states") >= 250, "{b}");
    assert!(n(device(&v, "sensor"), "records") >= 1000, "{v}");
}

/// The prototype's cell: the Dynamixel bus from `cabwipe emulate dynamixel` on a pty, the
/// OnRobot box from `cabwipe emulate netft`.
#[test]
fn the_prototype_cell_runs_against_the_emulated_bus_and_box() {
    let _turn = realtime_turn();
    let dir = scratch("hw-dxl");
    let link: PathBuf = dir.join("bus");
    let (box_, mut edits) = netft_box();
    edits.push(("actuator_bridge.dynamixel.port", string(&link.display().to_string())));
    let m = loopback_copy("prototype_dynamixel_onrobot", &dir, &edits);
    let bus = emulated_bus(&m, &link);
    std::thread::sleep(Duration::from_millis(300));
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]);
    stop(vec![bus, box_]);
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let b = device(&v, "actuator_bridge");
    assert!(n(b, "cycles") >= 100 && n(b, "transactions") > n(b, "cycles"), "{b}");
    assert!(n(device(&v, "sensor"), "records") >= 1000, "{v}");
}

/// The refusals that guard a real cell, each by name and with what to change: a real arm on
/// simulated forces, the README's half-converted graph (the plant disabled, the rest as it was),
/// gains and set-points of the wrong sign. `--set` reaches `validate` and `launch` alike.
#[test]
fn a_real_arm_on_simulated_forces_and_wrong_signs_are_refused() {
    let _turn = busy_turn();
    let dir = scratch("hw-refuse");
    let mixed = ur_example_manifest_text().replacen("\nemulate = true\n", "\naddress = \"127.0.0.2\"\n", 1);
    let m = write(&dir, "mixed.toml", &mixed);
    for cmd in ["validate", "launch"] {
        let o = cabwipe(&[cmd, m.to_str().unwrap(), "--yes"][..if cmd == "launch" { 3 } else { 2 }]);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("mixed.toml:") && e.contains("field `sensor.backend`"), "{cmd}: {e}");
        assert!(e.contains("the UR controller at 127.0.0.2") && e.contains("allow_mixed_sim"), "{cmd}: {e}");
    }
    // Said explicitly: a dry run validates (and says what runs).
    let o = cabwipe(&["validate", m.to_str().unwrap(), "--set", "launch.allow_mixed_sim=true"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("sensor: the simulation"), "{}", stdout(&o));

    // The README's old steps for a real graph: the plant disabled, the rest left as it was.
    let half = example_manifest_text() + "\n[launch.components.sim]\nenabled = false\n";
    let m = write(&dir, "half.toml", &half);
    let e = stderr(&cabwipe(&["validate", m.to_str().unwrap()]));
    assert!(e.contains("field `actuator_bridge.backend`") && e.contains("enabled = false"), "{e}");
    assert!(!e.contains("no producer"), "{e}");

    // Signs: a positive gain or set-point reverses the force loop on a real arm.
    let m = write(&dir, "ok.toml", &example_manifest_text());
    for (set, field) in [
        ("admittance.fz=10.0", "admittance.fz"),
        ("admittance.kz=0.03", "admittance.kz"),
        ("admittance.kxy=7.0", "admittance.kxy"),
        ("admittance.kxy=-1e308", "admittance.kxy"),
        ("tool.contact.xyz=[0.0, 0.0, 1e308]", "tool.contact"),
        ("sim.pad.stiffness=1e-320", "sim.pad.stiffness"),
        ("path_tracker.plane.origin=[1e3, 0.0, 0.0]", "path_tracker.plane"),
    ] {
        let o = cabwipe(&["validate", m.to_str().unwrap(), "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(&format!("`{field}`")), "{set}: {}", stderr(&o));
    }
    let e = stderr(&cabwipe(&["validate", m.to_str().unwrap(), "--set", "admittance.kz=0.03"]));
    assert!(e.contains("f_z < 0"), "the convention is in the message: {e}");
    // And a good override is checked and accepted, as `launch --set` takes it.
    assert!(cabwipe(&["validate", m.to_str().unwrap(), "--set", "admittance.kz=-0.02"]).status.success());
}
