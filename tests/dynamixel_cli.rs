//! The actuator bridge's `dynamixel` backend end to end, against the emulated bus the sim plant
//! serves on a pseudo-terminal (its servos are the plant's joints): the prototype rasters on
//! Protocol 1.0 (AX-12) and 2.0 (XM430) within the Table I bounds, a killed bridge, faults on
//! the bus, a port that is not there, a graph without the plant, and ROBOTIS' own DynamixelSDK
//! (Python, unchanged) against `cabwipe emulate dynamixel`.

use crate::common::*;
use serde_json::Value;
use std::path::PathBuf;
use std::time::Duration;

/// `launch/<row>.toml` with the bridge on an emulated Dynamixel bus (`protocol` 1 or 2) and
/// `extra` lines in its `[actuator_bridge.dynamixel]` table.
fn dxl_manifest(row: &str, name: &str, protocol: u8, extra: &str) -> PathBuf {
    let dir = scratch(name);
    let text = std::fs::read_to_string(root().join(format!("launch/{row}.toml"))).unwrap();
    let robots = root().join("robots");
    let text = text.replace("\"../robots/", &format!("\"{}/", robots.display())).replacen(
        "[actuator_bridge]\nbackend = \"sim\"",
        "[actuator_bridge]\nbackend = \"dynamixel\"",
        1,
    );
    let table = format!("\n[actuator_bridge.dynamixel]\nprotocol = {protocol}\nemulate = true\n{extra}\n");
    let text = text.replacen("\n[sim]", &format!("{table}\n[sim]"), 1) + LENIENT;
    write(&dir, "m.toml", &text)
}

/// What these tests check is the bus, not this machine's real-time performance: the launcher's
/// limit on missed cycles is off ([`NO_MISSED_LIMIT`]'s reason), the bus's counters say the rest.
const LENIENT: &str = "\n[launch]\nmax_missed_pct = 100.0\n";

/// Appended to a manifest that ends with `LENIENT`'s `[launch]`: a real (here: externally
/// emulated) arm with the simulated sensor is a dry run the manifest must ask for.
const DRY_RUN: &str = "allow_mixed_sim = true\n";

fn n(v: &Value, key: &str) -> u64 {
    v[key].as_u64().unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Nothing went wrong on a clean bus: every read answered (in real time, on a loaded machine,
/// an answer may come after the timeout and be read again), every cycle read every servo.
fn assert_clean_bus(v: &Value, what: &str, realtime: bool) {
    let (b, e) = (device(v, "actuator_bridge"), device(v, "sim"));
    for k in ["corrupt", "refused", "alarms"] {
        assert_eq!(n(b, k), 0, "{what}: bridge {b}");
    }
    if realtime {
        assert!(n(b, "timeouts") <= n(b, "retries"), "{what}: every late answer read again: {b}");
    } else {
        assert_eq!((n(b, "timeouts"), n(b, "retries")), (0, 0), "{what}: bridge {b}");
    }
    for k in ["bad_packets", "wrong_baud", "watchdog_trips"] {
        assert_eq!(n(e, k), 0, "{what}: emulator {e}");
    }
    // One bus cycle per control step (give or take the start and the end).
    let (cycles, steps) = (n(b, "cycles") as f64, f(v, &["steps"]));
    assert!((cycles - steps).abs() <= 10.0, "{what}: {cycles} bus cycles for {steps} steps");
    // Every instruction the bridge sent reached the emulator.
    assert!(n(e, "packets") >= n(b, "transactions"), "{what}: {b} {e}");
}

/// The paper's prototype rows on an AX-12 bus (Protocol 1.0) and the 3 cm row on an X-series bus
/// (Protocol 2.0), in lockstep (twice: the same run): within the `sim` backend's acceptance
/// bounds, with the quantisation of the servos' units in the loop. (15 s of it in real time: the
/// next test.)
#[test]
fn the_prototype_rasters_over_an_emulated_bus_meet_the_table_i_bounds() {
    let _turn = busy_turn();
    for (row, protocol) in [("prototype_raster_1p5cm", 1), ("prototype_raster_3cm", 1), ("prototype_raster_3cm", 2)] {
        let m = dxl_manifest(row, &format!("dx-ls-{row}-{protocol}"), protocol, "");
        let o = cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--json", "--quiet"]);
        let v = json(&o);
        let what = format!("{row} (Protocol {protocol}.0, lockstep)");
        assert_table_i_bounds(&v, &what, -4.0);
        assert_clean_bus(&v, &what, false);
        assert_eq!(v["missed_cycles"], 0, "{what}");
        if protocol == 2 {
            let again = json(&cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--json", "--quiet"]));
            assert_eq!(v["tracking_error_mm"], again["tracking_error_mm"], "lockstep depends on the data only");
            assert_eq!(v["force_z_n"], again["force_z_n"]);
        }
    }
    // The shipped example: explicit servo table, servos mounted both ways, an offset.
    let v = json(&cabwipe(&["launch", "launch/examples/prototype_dynamixel.toml", "--lockstep", "--json", "--quiet"]));
    assert_table_i_bounds(&v, "launch/examples/prototype_dynamixel.toml", -4.0);
    assert_clean_bus(&v, "the example", false);
}

/// The 3 cm row on an X-series bus in real time, alone, 15 s of it (10 s of approach; the bounds
/// are the lockstep runs' of the test before): the bus stays clean, and the wiping is under way
/// at its force.
#[test]
fn the_prototype_raster_wipes_over_an_emulated_bus_in_real_time() {
    let _turn = realtime_turn();
    let realtime = dxl_manifest("prototype_raster_3cm", "dx-rt", 2, "");
    let v = json(&cabwipe(&["launch", realtime.to_str().unwrap(), "--duration", "15", "--json", "--quiet"]));
    assert_eq!(v["end"], "duration reached", "{v}");
    assert!(f(&v, &["contact_duration_s"]) > 2.0, "the wiping was under way: {v}");
    assert!((f(&v, &["force_z_n", "mean"]) + 4.0).abs() <= 0.5, "{v}");
    assert_clean_bus(&v, "real time", true);
}

/// SIGKILL of the bridge in the middle of a run: the X-series servos stop by themselves when
/// their Bus Watchdog (100 ms) runs out — all six, not before — and the restarted bridge
/// drives the run on to its end (10 s). The AX-12 has no watchdog: nothing stops it until the
/// restarted bridge does (its joint mode keeps it inside the angle limits meanwhile).
#[test]
fn a_killed_bridge_leaves_x_series_servos_stopped_by_their_watchdog() {
    let _turn = realtime_turn();
    // One protocol after the other: two real-time graphs and a restart at once on a two-core
    // machine missed half their cycles and the launcher rightly ended the run.
    for p in [2u8, 1] {
        let m = dxl_manifest("prototype_raster_3cm", &format!("dx-kill-{p}"), p, "bus_watchdog_ms = 100.0");
        let child = spawn_cabwipe(&["launch", m.to_str().unwrap(), "--duration", "10", "--json", "--quiet"]);
        std::thread::sleep(Duration::from_secs(4));
        kill9(wait_for_child(child.id(), "component actuator_bridge"));
        let v = json(&child.wait_with_output().unwrap());
        let what = format!("Protocol {p}.0, bridge killed");
        assert_eq!(v["end"], "duration reached", "{what}: {v}");
        // Restarted once for the kill; once more is allowed: on CI a stall of the whole machine
        // (260 ms at the bridge's input) made a restarted bridge's reads time out in a row, and
        // the bridge is restarted for that by design. The servos' own stop is the point here.
        let restarts = component(&v, "actuator_bridge")["restarts"].as_u64().unwrap();
        assert!((1..=2).contains(&restarts), "{what}: {}", component(&v, "actuator_bridge"));
        let e = device(&v, "sim");
        if p == 2 {
            assert_eq!(n(e, "watchdog_trips"), 6, "{what}: every servo stopped by its watchdog: {e}");
            assert!(n(e, "watchdog_stop_us") >= 100_000, "{what}: not before the watchdog's time: {e}");
        } else {
            assert_eq!(n(e, "watchdog_trips"), 0, "{what}: the AX-12 has none: {e}");
        }
    }
}

/// The bridge held up (SIGSTOP) for longer than the Bus Watchdog: the X-series servos stop by
/// themselves, and once the bridge runs again it finds them stopped, clears and re-arms their
/// watchdogs (said, and counted), and the run goes on to its end (8 s) — here without a restart;
/// on CI once with one, when a stall of the whole machine after the hold (260 ms at the bridge's
/// input) made its reads time out in a row (restarted by design; the restarted bridge found the
/// servos stopped and cleared them the same way), so one restart is allowed.
#[test]
fn a_bridge_held_up_finds_its_servos_stopped_and_clears_their_watchdogs() {
    let _turn = realtime_turn();
    let m = dxl_manifest("prototype_raster_3cm", "dx-stop", 2, "bus_watchdog_ms = 60.0");
    let child = spawn_cabwipe(&["launch", m.to_str().unwrap(), "--duration", "8", "--json", "--quiet"]);
    std::thread::sleep(Duration::from_secs(4));
    let bridge = wait_for_child(child.id(), "component actuator_bridge");
    let sig = |s: &str| std::process::Command::new("kill").args([s, &bridge.to_string()]).status().unwrap();
    assert!(sig("-STOP").success());
    std::thread::sleep(Duration::from_millis(200));
    assert!(sig("-CONT").success());
    let o = child.wait_with_output().unwrap();
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}");
    assert!(component(&v, "actuator_bridge")["restarts"].as_u64().unwrap() <= 1, "{v}");
    // Every one of the six servos stopped by its watchdog during the 200 ms hold-up, and the
    // bridge clearing them. On this VM a second stall past the 60 ms watchdog (a restart of the
    // bridge, which the line above allows, or the hypervisor taking the core) trips servos again
    // (7 and 12 were seen); a restarted bridge counts its clears from 0 — so at least six of each,
    // and never a clear without a trip.
    let (b, e) = (device(&v, "actuator_bridge"), device(&v, "sim"));
    let (trips, clears) = (n(e, "watchdog_trips"), n(b, "watchdog_clears"));
    assert!(trips >= 6, "every servo's watchdog trips during the hold-up: {e}");
    assert!((6..=trips).contains(&clears), "the bridge clears every stopped servo: {b} {e}");
    // Said, and kept as the bridge's last word in the summary.
    let said = component(&v, "actuator_bridge")["last_error"].as_str().unwrap().to_string();
    assert!(said.contains("was stopped by its Bus Watchdog"), "{said}");
}

/// Faults of the bus, each in its own run at once: a servo that stops answering and one that
/// overloads end the run with the servo named (after the stop); damaged status packets are read
/// again and counted exactly (in lockstep: in real time, with four graphs on two cores, a damaged
/// answer may come after the bridge's timeout and be dropped as late rather than seen as damaged);
/// servos at another baud rate refuse the start.
#[test]
fn faults_on_the_bus_are_named_or_survived() {
    let _turn = realtime_turn();
    let cases = [
        ("silent", "[actuator_bridge.dynamixel.faults]\nsilent_id = 3\nsilent_after_s = 2.0"),
        ("overload", "[actuator_bridge.dynamixel.faults]\noverload_id = 2\noverload_after_s = 2.0"),
        ("corrupt", "[actuator_bridge.dynamixel.faults]\ncorrupt_every = 50"),
        ("baud", "[actuator_bridge.dynamixel.faults]\nbaud = 57600"),
    ];
    let runs: Vec<_> = cases
        .iter()
        .map(|(name, extra)| {
            let m = dxl_manifest("prototype_raster_3cm", &format!("dx-fault-{name}"), 2, extra);
            let rec = m.with_file_name("run.mcap");
            let mut args = vec!["launch", m.to_str().unwrap(), "--json", "--quiet", "--record", rec.to_str().unwrap()];
            if *name == "corrupt" {
                args.push("--lockstep");
            }
            let child = spawn_cabwipe(&args);
            (*name, rec, child)
        })
        .collect();
    for (name, rec, child) in runs {
        let o = child.wait_with_output().unwrap();
        let v = json(&o);
        let (b, e) = (device(&v, "actuator_bridge"), device(&v, "sim"));
        let error = v["error"].as_str().unwrap_or("").to_string();
        match name {
            "silent" => {
                assert_eq!(v["completed"], false, "{v}");
                assert!(error.contains("servo id 3"), "{error}");
                assert!(n(b, "timeouts") >= 3, "{b}");
                assert!(n(e, "silenced") >= 3, "{e}");
                // The silent servo heard nothing more: its own watchdog stopped it.
                assert!(n(e, "watchdog_trips") >= 1, "{e}");
                assert_arm_still_at_the_end(&rec);
            }
            "overload" => {
                assert_eq!(v["completed"], false, "{v}");
                assert!(error.contains("servo id 2 reports overload"), "{error}");
                assert!(n(b, "alarms") >= 1, "{b}");
                assert_arm_still_at_the_end(&rec);
            }
            "corrupt" => {
                assert_table_i_bounds(&v, "every 50th status damaged", -4.0);
                assert!(n(e, "corrupted") > 100, "{e}");
                assert_eq!(n(b, "corrupt"), n(e, "corrupted"), "each damaged packet seen once: {b} {e}");
                // A failed read is tried once more (a retry that fails too is counted, not retried).
                assert!(n(b, "retries") > 0 && n(b, "retries") <= n(b, "corrupt") + n(b, "timeouts"), "{b}");
            }
            "baud" => {
                assert_eq!(v["completed"], false, "{v}");
                assert!(error.contains("does not answer a ping") && error.contains("1000000 baud"), "{error}");
                assert!(n(e, "wrong_baud") > 0, "{e}");
                assert_eq!(n(e, "replies"), 0, "{e}");
            }
            _ => unreachable!(),
        }
    }
}

/// The plant's joints (its truth, `/sim/joint_state`) stand still over the last 20 samples of
/// the recording: the arm was stopped.
fn assert_arm_still_at_the_end(rec: &std::path::Path) {
    let r = cabwipe_recording::Recording::open(rec).unwrap();
    let js = r.topic::<cabwipe_interfaces::JointState>("/sim/joint_state").unwrap();
    assert!(js.len() > 100, "{} samples", js.len());
    for s in &js[js.len() - 20..] {
        let fastest = s.msg.velocity[..6].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(fastest < 1e-3, "still moving at {fastest} rad/s at the end");
    }
}

/// A run on the bus is recorded and replayed: the stages after the bridge reproduce it bit for
/// bit; the bridge itself, which needs the bus, is refused at once with what to do instead.
#[test]
fn a_run_on_the_bus_replays_and_the_bridge_is_refused() {
    let _turn = realtime_turn();
    let dir = scratch("dx-replay");
    let rec = dir.join("run.mcap");
    let m = "launch/examples/prototype_dynamixel.toml";
    let o = cabwipe(&["launch", m, "--lockstep", "--record", rec.to_str().unwrap(), "--duration", "3", "--quiet"]);
    assert!(rec.is_file(), "{}", stderr(&o));
    let o = cabwipe(&["replay", rec.to_str().unwrap(), "--component", "ik_solver", "--fast", "--json"]);
    assert_eq!(json(&o)["bit_identical"], true, "{}", stdout(&o));
    let o = cabwipe(&["replay", rec.to_str().unwrap(), "--component", "actuator_bridge", "--fast"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`actuator_bridge` drove a Dynamixel bus in this run"), "{}", stderr(&o));
}

/// A real bus that is not there is refused before anything starts; bad tables are named with
/// their line.
#[test]
fn a_missing_port_and_bad_tables_are_refused_up_front() {
    let _turn = realtime_turn();
    let m = dxl_manifest("prototype_raster_3cm", "dx-noport", 2, "");
    // The arm on its (absent) bus, the sensor simulated: a dry run, said so.
    let text =
        std::fs::read_to_string(&m).unwrap().replace("emulate = true", "port = \"/dev/ttyUSB-not-here\"") + DRY_RUN;
    std::fs::write(&m, text).unwrap();
    let o = cabwipe(&["launch", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot open the serial port /dev/ttyUSB-not-here"), "{}", stderr(&o));

    let m = dxl_manifest(
        "prototype_raster_3cm",
        "dx-badtable",
        1,
        "[[actuator_bridge.dynamixel.servos]]\nid = 1\nmodel = \"ax12\"",
    );
    let o = cabwipe(&["validate", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("actuator_bridge.dynamixel.servos") && e.contains("1 servos for a chain of 6 joints"), "{e}");
    let m = dxl_manifest(
        "prototype_raster_3cm",
        "dx-badmodel",
        1,
        "[[actuator_bridge.dynamixel.servos]]\nid = 1\nmodel = \"xm430\"",
    );
    let e = stderr(&cabwipe(&["validate", m.to_str().unwrap()]));
    assert!(e.contains("a xm430 speaks Protocol 2.0, the bus is set to 1.0"), "{e}");

    // XL430s on the bus where the manifest says XM430: the model number tells them apart.
    let servos: String =
        (1..=6).map(|id| format!("[[actuator_bridge.dynamixel.servos]]\nid = {id}\nmodel = \"xl430\"\n")).collect();
    let xl = dxl_manifest("prototype_raster_3cm", "dx-xl430", 2, &servos);
    let link = xl.with_file_name("bus");
    let mut emu = emulated_bus(&xl, &link);
    let m = dxl_manifest("prototype_raster_3cm", "dx-wrongmodel", 2, "");
    let text = std::fs::read_to_string(&m)
        .unwrap()
        .replace("emulate = true", &format!("port = {:?}", link.display().to_string()))
        + DRY_RUN;
    std::fs::write(&m, text).unwrap();
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes"]);
    kill_int(emu.id());
    let _ = emu.wait();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("servo id 1 is model number 1060 (xl430), the manifest says xm430 (model number 1020)"),
        "{}",
        stderr(&o)
    );
}

/// A graph with no sim plant, on device-paced backends: the bridge on its own clock against
/// `cabwipe emulate dynamixel`, the sensor against `cabwipe emulate netft`. The arm is driven
/// (commands reach the servos) and read at the control rate.
#[test]
fn a_graph_without_the_plant_runs_on_the_devices_clocks() {
    let _turn = realtime_turn();
    let dir = scratch("dx-noplant");
    let link = dir.join("bus");
    let m = dxl_manifest("prototype_raster_3cm", "dx-noplant-m", 2, "");
    let (rdt, http) = (free_port(), free_port());
    let text = std::fs::read_to_string(&m)
        .unwrap()
        .replace("emulate = true", &format!("port = {:?}\npace = \"device\"", link.display().to_string()))
        .replacen("[sensor]\nbackend = \"sim\"", "[sensor]\nbackend = \"netft\"", 1)
        .replacen(
            "\n[frame_transform]",
            &format!(
                "\n[sensor.netft]\naddress = \"127.0.0.1:{rdt}\"\nhttp = \"127.0.0.1:{http}\"\ncalibration = \"fetch\"\n\
                 rate_hz = 1000.0\npace = \"device\"\n\n[frame_transform]"
            ),
            1,
        )
        + "\n[launch.components.sim]\nenabled = false\n";
    let m = write(&dir, "m.toml", &text);
    let bus = emulated_bus(&m, &link);
    let rdt_addr = format!("127.0.0.1:{rdt}");
    let http_addr = format!("127.0.0.1:{http}");
    let box_ = spawn_cabwipe(&["emulate", "netft", "--rdt", &rdt_addr, "--http", &http_addr, "--duration", "30"]);
    std::thread::sleep(Duration::from_millis(300));
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]);
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}");
    let b = device(&v, "actuator_bridge");
    // 100 Hz for 3 s, give or take the start.
    assert!(n(b, "cycles") >= 200, "{b}");
    // In real time on a loaded machine an answer may come late (12 in 277 cycles once under the
    // full suite): each is read again, as in the realistic run above, and they stay rare.
    assert!(n(b, "timeouts") <= n(b, "retries"), "every late answer read again: {b}");
    assert!(n(b, "timeouts") * 10 <= n(b, "cycles"), "late answers are the exception: {b}");
    assert!(n(b, "transactions") > n(b, "cycles"), "commands were written too: {b}");
    assert!(n(device(&v, "sensor"), "records") >= 2000, "{v}");
    for mut c in [bus, box_] {
        kill_int(c.id());
        let _ = c.wait();
    }
}

/// ROBOTIS' DynamixelSDK (Python, from PyPI, unchanged) against `cabwipe emulate dynamixel`, in
/// both protocols: it pings every servo (model numbers from the e-Manual: AX-12A 12, XM430-W350
/// 1020), gets its own "no status packet" for an absent id, reads and writes the control table;
/// on Protocol 2.0 its GroupSyncWrite / GroupSyncRead move and read all six servos.
#[test]
fn robotis_dynamixel_sdk_talks_to_the_emulator_unchanged() {
    let _turn = realtime_turn();
    // The wire, not the plant: the ideal one, whose servos follow their goals exactly.
    let (_dir, m) = paper_ideal_copy("dx-sdk", "launch/prototype_raster_3cm.toml");
    for protocol in ["1", "2"] {
        let mut emu = spawn_cabwipe(&[
            "emulate",
            "dynamixel",
            "--manifest",
            m.to_str().unwrap(),
            "--protocol",
            protocol,
            "--duration",
            "30",
        ]);
        let mut first = String::new();
        {
            use std::io::BufRead;
            let out = emu.stdout.as_mut().unwrap();
            std::io::BufReader::new(out).read_line(&mut first).unwrap();
        }
        let pty = first.trim().to_string();
        assert!(pty.starts_with("/dev/pts/"), "first line: {first:?}");
        let o = python()
            .arg(root().join("tests/reference/dynamixel_sdk_check.py"))
            .args([pty.as_str(), protocol, "1", "2", "3", "4", "5", "6"])
            .output()
            .unwrap();
        kill_int(emu.id());
        let _ = emu.wait();
        assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        let model = if protocol == "1" { 12 } else { 1020 };
        for id in 1..=6 {
            assert_eq!(v["ping"][id.to_string()], model, "{v}");
        }
        assert!(v["missing"].as_str().unwrap().contains("no status packet"), "{v}");
        if protocol == "1" {
            // Goal Position 600 at Moving Speed 200 (2.3 rad/s): there within the second.
            assert_eq!(v["present_before"], 512);
            assert!((v["present_after"].as_i64().unwrap() - 600).abs() <= 2, "{v}");
            assert_eq!(v["moving_speed"], 200);
            // Its GroupSyncWrite reached every servo, each with its own goal (512 + 10 id).
            for id in 1..=6i64 {
                let p = v["synced_present"][id.to_string()].as_i64().unwrap();
                assert!((p - (512 + 10 * id)).abs() <= 2, "servo {id}: {v}");
            }
        } else {
            assert!(v["eeprom_with_torque_on"].as_str().unwrap().contains("not available"), "{v}");
            for id in 1..=6 {
                // Goal Velocity 20·id units; the servo's lag settled within the half second.
                let pv = v["present_velocity"][id.to_string()].as_i64().unwrap();
                assert!((pv - 20 * id).abs() <= 1, "servo {id}: {v}");
                assert!(v["present_position"][id.to_string()].as_i64().unwrap() > 2048, "servo {id}: {v}");
            }
        }
    }
}
