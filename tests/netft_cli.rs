//! The sensor's `netft` backend end to end, against the Net F/T emulator on loopback sockets
//! (RDT over UDP, the calibration page over HTTP): the paper's five experiments in real time
//! and in lockstep, faults on the wire, a silent box, a swap from the simulated sensor, a box
//! that is not there, an independent Python client against `cabwipe emulate netft`.

use crate::common::*;
use serde_json::Value;
use std::path::PathBuf;
use std::time::Duration;

/// `launch/<row>.toml` with the sensor on the emulated box (`backend`: "netft", or "sim" with
/// the box served beside it for a later swap), calibration fetched from its page, at 1 kHz.
fn netft_manifest(row: &str, name: &str, backend: &str, extra: &str) -> PathBuf {
    let dir = scratch(name);
    let text = std::fs::read_to_string(root().join(format!("launch/{row}.toml"))).unwrap();
    let robots = root().join("robots");
    let text = text.replace("\"../robots/", &format!("\"{}/", robots.display())).replacen(
        "[sensor]\nbackend = \"sim\"",
        &format!("[sensor]\nbackend = \"{backend}\""),
        1,
    );
    let (rdt, http) = (free_port(), free_port());
    let table = format!(
        "\n[sensor.netft]\naddress = \"127.0.0.1:{rdt}\"\nhttp = \"127.0.0.1:{http}\"\ncalibration = \"fetch\"\n\
         rate_hz = 1000.0\nemulate = true\n{extra}\n"
    );
    // The [sensor.netft] table right after the [sensor] table (before [frame_transform]).
    let text = text.replacen("\n[frame_transform]", &format!("{table}\n[frame_transform]"), 1);
    // What these tests check is the wire, not this machine's real-time performance: the
    // launcher's limit on missed cycles is off (`NO_MISSED_LIMIT`'s reason).
    let text = text + "\n[launch]\nmax_missed_pct = 100.0\n";
    write(&dir, "m.toml", &text)
}

/// `cabwipe emulate netft` on free loopback ports (RDT, HTTP) serving `wrench`, with `extra` flags.
fn standalone_box(wrench: &str, extra: &[&str]) -> (std::process::Child, u16, u16) {
    let (rdt, http) = (free_port(), free_port());
    let (rdt_at, http_at) = (format!("127.0.0.1:{rdt}"), format!("127.0.0.1:{http}"));
    let mut args = vec!["emulate", "netft", "--rdt", &rdt_at, "--http", &http_at, "--wrench", wrench];
    args.extend_from_slice(extra);
    (spawn_cabwipe(&args), rdt, http)
}

/// `launch/baxter_netft.toml` (the real box at 192.168.1.1: tests point it at loopback) with
/// its URDF path absolute.
fn baxter_netft_text() -> String {
    std::fs::read_to_string(root().join("launch/baxter_netft.toml"))
        .unwrap()
        .replace("\"../robots/", &format!("\"{}/", root().join("robots").display()))
}

const ROWS: [(&str, f64); 5] = [
    ("baxter_spiral", -10.0),
    ("baxter_raster_3cm", -10.0),
    ("baxter_raster_6cm", -10.0),
    ("prototype_raster_1p5cm", -4.0),
    ("prototype_raster_3cm", -4.0),
];

/// 10 s of the spiral with the sensor read over RDT at 1 kHz (ten records per control period,
/// averaged) in real time, alone: nothing lost on the wire, every record received. (The whole
/// rows in real time, three graphs at once, took four minutes and measured this machine's
/// scheduling more than the wire; the rows are the next test's, in lockstep.)
#[test]
fn the_spiral_over_the_emulated_box_in_real_time_loses_nothing() {
    let _turn = realtime_turn();
    let m = netft_manifest("baxter_spiral", "nf-rt", "netft", "");
    let v = json(&cabwipe(&["launch", m.to_str().unwrap(), "--duration", "10", "--json", "--quiet"]));
    assert_eq!(v["end"], "duration reached", "{v}");
    assert!(f(&v, &["contact_duration_s"]) > 2.0, "the wiping was under way: {v}");
    let (d, e) = (device(&v, "sensor"), device(&v, "sim"));
    assert_eq!(d["lost"], 0, "{d}");
    assert_eq!(d["bad_status"], 0, "{d}");
    // Ten device samples per control period, all of them received.
    let records = d["records"].as_u64().unwrap() as f64;
    assert!(records > 9.0 * f(&v, &["steps"]), "{d} for {} steps", v["steps"]);
    assert!(e["sent"].as_u64().unwrap() as f64 >= records, "{e} {d}");
}

/// All five Table I experiments with the sensor read over RDT at 1 kHz, in lockstep: each within
/// the `sim` backend's acceptance bounds.
#[test]
fn the_five_table_i_rows_over_the_emulated_box() {
    let _turn = busy_turn();
    for (row, fz) in ROWS {
        let m = netft_manifest(row, &format!("nf-ls-{row}"), "netft", "");
        let o = cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--json", "--quiet"]);
        let v = json(&o);
        assert_table_i_bounds(&v, &format!("{row} (netft, lockstep)"), fz);
        assert_eq!(v["missed_cycles"], 0, "{row}");
        // Lockstep depends on the data only: a second run is the same run.
        if row == "prototype_raster_3cm" {
            let again = json(&cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--json", "--quiet"]));
            assert_eq!(v["tracking_error_mm"], again["tracking_error_mm"]);
            assert_eq!(v["force_z_n"], again["force_z_n"]);
        }
    }
}

/// 2 % of the datagrams lost and 2 % reordered (and 1 % duplicated), 15 s in real time: the
/// wiping goes on, and the sensor counts exactly what the emulator did.
#[test]
fn loss_reordering_and_duplicates_are_counted_exactly() {
    let _turn = realtime_turn();
    let faults = "[sensor.netft.faults]\nloss_pct = 2.0\nreorder_pct = 2.0\nduplicate_pct = 1.0\nseed = 3";
    let m = netft_manifest("prototype_raster_3cm", "nf-faults", "netft", faults);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--duration", "15", "--json", "--quiet"]);
    let v = json(&o);
    assert_wiping(&v, "prototype 3 cm with faults", -4.0);
    let (d, e) = (device(&v, "sensor"), device(&v, "sim"));
    // 2 % of ~15 000 records.
    assert!(e["dropped"].as_u64().unwrap() > 150, "{e}");
    assert_eq!(d["lost"], e["dropped"], "sensor {d} emulator {e}");
    assert_eq!(d["late"], e["reordered"], "sensor {d} emulator {e}");
    assert_eq!(d["duplicates"], e["duplicated"], "sensor {d} emulator {e}");
}

/// 300 ms of silence from the box mid-run: the sensor goes silent, the actuator bridge's
/// watchdog holds the arm, the start request is sent again, the stream resumes and the wiping
/// goes on (18 s of the run).
#[test]
fn a_silent_box_holds_the_arm_and_the_stream_resumes() {
    let _turn = realtime_turn();
    let extra = "timeout_s = 0.1\n[sensor.netft.faults]\nsilence_at_s = 12.0\nsilence_ms = 300.0";
    let m = netft_manifest("prototype_raster_3cm", "nf-silence", "netft", extra);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--duration", "18", "--json", "--quiet"]);
    let v = json(&o);
    assert_wiping(&v, "prototype 3 cm with 300 ms of silence", -4.0);
    let (d, e) = (device(&v, "sensor"), device(&v, "sim"));
    assert!(e["silenced"].as_u64().unwrap() >= 250, "{e}");
    assert!(d["start_requests"].as_u64().unwrap() >= 2, "the start request was sent again: {d}");
    // 300 ms at 100 Hz: ~30 cycles without a command, less the watchdog's 3.
    // Cycles the machine itself missed (commands late past the watchdog) may add to them.
    let held = v["watchdog_stop_cycles"].as_u64().unwrap();
    let missed = v["missed_cycles"].as_u64().unwrap();
    assert!(held >= 15 && held <= 40 + missed, "the watchdog held the arm for {held} cycles: {v}");
    assert!(stderr(&o).is_empty() || !stderr(&o).contains("panicked"), "{}", stderr(&o));
}

/// A running sim graph's sensor swapped from the simulated backend to the emulated box.
#[test]
fn the_sensor_is_swapped_from_sim_to_the_emulated_box() {
    let _turn = realtime_turn();
    let m = netft_manifest("prototype_raster_3cm", "nf-swap", "sim", "");
    let child = spawn_cabwipe(&["launch", m.to_str().unwrap(), "--duration", "14", "--json", "--quiet"]);
    let launcher = child.id();
    let graph = graph_of(launcher);
    std::thread::sleep(Duration::from_secs(3));
    let o = cabwipe(&["swap", "sensor", "--graph", &graph, "--backend", "netft", "--json"]);
    let s: Value = serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null);
    assert!(o.status.success() && s["ok"] == true, "{s} {}", stderr(&o));
    assert!(s["gap_cycles"].as_u64().unwrap() <= 1, "{s}");
    let v = json(&child.wait_with_output().unwrap());
    assert_wiping(&v, "prototype 3 cm, swapped to netft", -4.0);
    let d = device(&v, "sensor");
    // 1 kHz for the ~10 s after the swap.
    assert!(d["records"].as_u64().unwrap() > 5_000, "the box was read after the swap: {d}");
}

/// Bad set-ups are known before start: one `error:` line naming the box, exit 2.
#[test]
fn a_box_that_is_not_there_or_a_bad_table_is_a_clear_error() {
    let _turn = busy_turn();
    let dir = scratch("nf-bad");
    let text = baxter_netft_text();
    let port = free_port();
    let local = text.replace("address = \"192.168.1.1\"", &format!("address = \"127.0.0.1:{port}\""));
    let local = local.replace("calibration = \"fetch\"", "calibration = \"manifest\"");
    let m = write(&dir, "absent.toml", &local);
    let o = cabwipe(&["launch", m.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.starts_with("error: sensor (netft): ") && e.contains(&format!("127.0.0.1:{port}")), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    // The calibration page cannot be read: the URL is named.
    let m = write(
        &dir,
        "nopage.toml",
        &local.replace("calibration = \"manifest\"", &format!("calibration = \"fetch\"\nhttp = \"127.0.0.1:{port}\"")),
    );
    let e = stderr(&cabwipe(&["launch", m.to_str().unwrap(), "--quiet"]));
    assert!(e.contains(&format!("http://127.0.0.1:{port}/netftcalapi.xml")), "{e}");
    // Table errors name file, line and field.
    for (bad, field) in [
        ("address = \"192.168.1.1\"", "address = \"no-such-box.invalid\""),
        ("rate_hz = 1000.0", "rate_hz = 10.0"),
        ("calibration = \"fetch\"", "calibration = \"ask\""),
    ] {
        let m = write(&dir, "bad.toml", &text.replacen(bad, field, 1));
        let o = cabwipe(&["validate", m.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{field}: {}", stderr(&o));
        assert!(stderr(&o).contains("bad.toml:") && stderr(&o).contains("netft"), "{field}: {}", stderr(&o));
    }
}

/// Both real set-ups of the paper validate.
#[test]
fn the_real_set_up_manifests_validate() {
    let _turn = busy_turn();
    for m in ["launch/baxter_netft.toml", "launch/prototype_onrobot.toml"] {
        let o = cabwipe(&["validate", m]);
        assert!(o.status.success(), "{m}: {}", stderr(&o));
    }
}

/// A Net F/T client written independently in Python from the manual's layouts (struct formats
/// `>HHI` and `>IIIiiiiii`, the calibration page with ElementTree), and then the open-source
/// `NetFT` package from PyPI, unchanged, read `cabwipe emulate netft`.
#[test]
fn an_independent_python_client_reads_the_standalone_emulator() {
    let _turn = busy_turn();
    let (emu, rdt, http) = standalone_box(
        "1.5,-2,10,0.1,-0.05,0.002",
        &["--counts-per-force", "1000000", "--counts-per-torque", "1000", "--duration", "8", "--json"],
    );
    std::thread::sleep(Duration::from_millis(300));
    let o = python()
        .arg(root().join("tests/reference/netft_client.py"))
        .args(["127.0.0.1", &rdt.to_string(), &http.to_string(), "500"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}\n{}", stdout(&o), stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["records"], 500, "{v}");
    assert_eq!((f(&v, &["counts_per_force"]), f(&v, &["counts_per_torque"])), (1e6, 1e3));
    let w: Vec<f64> = v["mean"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (a, b) in w.iter().zip([1.5, -2.0, 10.0, 0.1, -0.05, 0.002]) {
        assert!((a - b).abs() < 1e-3, "{w:?}");
    }
    assert!(v["sequences_increase"] == true, "{v}");
    // The `NetFT` package's one measurement: the wrench in counts (1e6 per N, 1e3 per N·m).
    let counts: Vec<i64> = v["netft_library_counts"].as_array().unwrap().iter().map(|x| x.as_i64().unwrap()).collect();
    assert_eq!(counts, [1_500_000, -2_000_000, 10_000_000, 100, -50, 2], "{v}");
    // Its streaming API: 500 records, each the same wrench, numbered one by one.
    let st = &v["netft_library_stream"];
    assert_eq!(st["records"], 500, "{st}");
    assert_eq!(st["all_equal_to_the_first"], true, "{st}");
    let first: Vec<i64> = st["first"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as i64).collect();
    assert_eq!(first, [1_500_000, -2_000_000, 10_000_000, 100, -50, 2], "{st}");
    assert_eq!(st["sequences_increase"], true, "{st}");
    let e = json(&emu.wait_with_output().unwrap());
    // 500 + 1 + 500 records; start (500), start (1), start streaming, stop, stop.
    assert!(e["sent"].as_u64().unwrap() >= 1001 && e["requests"].as_u64().unwrap() >= 4, "{e}");
}

/// A calibration page that claims twice the true counts per newton: the stage believes it, reads
/// half the force, and presses twice as hard — the page is what the forces are scaled by.
#[test]
fn the_fetched_calibration_scales_the_forces() {
    let _turn = busy_turn();
    let faults = "[sensor.netft.faults]\nwrong_counts_per_force = 2000000.0";
    let m = netft_manifest("prototype_raster_3cm", "nf-wrong-cal", "netft", faults);
    let v = json(&cabwipe(&["launch", m.to_str().unwrap(), "--lockstep", "--json", "--quiet"]));
    // The controller holds its set-point in what it measures...
    assert!((f(&v, &["force_z_n", "mean"]) + 4.0).abs() < 0.3, "{v}");
    // ...which is half the truth.
    let truth = f(&v, &["true_normal_force_n", "mean"]);
    assert!((truth - 8.0).abs() < 0.8, "true normal force {truth}: {v}");
}

/// Paced by the box's own stream (`pace = "device"`, as in a graph whose arm is real and has no
/// plant clock): one sample per ten records; the wiping goes on (15 s of the run).
#[test]
fn the_box_can_pace_the_sensor_itself() {
    let _turn = realtime_turn();
    let m = netft_manifest("prototype_raster_3cm", "nf-device", "netft", "pace = \"device\"");
    let v = json(&cabwipe(&["launch", m.to_str().unwrap(), "--duration", "15", "--json", "--quiet"]));
    assert_wiping(&v, "prototype 3 cm, device-paced", -4.0);
    let d = device(&v, "sensor");
    assert_eq!(d["lost"], 0, "{d}");
    // About ten records per published sample, and (the graph's clock aside) about one per cycle.
    let published = component(&v, "frame_transform")["input_latency"][0]["count"].as_f64().unwrap();
    let records = d["records"].as_f64().unwrap();
    assert!((records / published - 10.0).abs() < 0.5, "{records} records for {published} samples");
}

/// The start-up sign check on a real box: `launch/baxter_netft.toml` (the arm simulated, the
/// sensor read over RDT) against a standalone `cabwipe emulate netft` serving a constant wrench.
/// The 0.3 kg tool hangs below the sensor, the tool pointing down: its weight reads +2.94 N along
/// z_F (gravity, seen in F, points along the tool). Served that way the stage tares and the run
/// goes on; served turned over (−2.94 N, a sensor mounted upside down) frame_transform stops
/// with the check's words, the arm is never driven on it, and `weight_check = false` overrides.
#[test]
fn a_sensor_that_reads_the_tools_weight_against_gravity_is_refused_at_start() {
    let _rt = realtime_turn();
    let dir = scratch("nf-sign");
    let text = baxter_netft_text();
    let run = |fz: f64, extra: &str| {
        let (mut emu, rdt, http) = standalone_box(&format!("0,0,{fz},0,0,0"), &["--duration", "30"]);
        std::thread::sleep(Duration::from_millis(300));
        let local = text
            .replace(
                "address = \"192.168.1.1\"",
                &format!("address = \"127.0.0.1:{rdt}\"\nhttp = \"127.0.0.1:{http}\""),
            )
            .replace("[frame_transform]", &format!("[frame_transform]\n{extra}"));
        let m = write(&dir, &format!("m{fz}.toml"), &local);
        let o = cabwipe(&[
            "launch",
            m.to_str().unwrap(),
            "--duration",
            "4",
            "--quiet",
            "--json",
            "--set",
            "launch.max_restarts=1",
            NO_MISSED_LIMIT[0],
            NO_MISSED_LIMIT[1],
        ]);
        let v: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{}", stderr(&o)));
        let _ = emu.kill();
        let _ = emu.wait();
        (v, o)
    };
    let state = |v: &Value| component(v, "frame_transform")["state"].as_str().unwrap().to_string();
    let (v, _) = run(2.94, "");
    assert_ne!(state(&v), "failed", "the weight along gravity passes: {v}");
    assert!(v["error"].is_null(), "{v}");
    let (v, o) = run(-2.94, "");
    assert_eq!(state(&v), "failed", "{v}");
    let e = v["error"].as_str().unwrap_or("");
    assert!(e.contains("frame_transform") && e.contains("reads against gravity") && e.contains("-2.94 N along"), "{e}");
    assert_eq!(o.status.code(), Some(1), "{v}");
    // The arm was never driven on an untared wrench: no command reached the bridge beyond zero.
    assert_eq!(v["stopped_cleanly"], true, "{v}");
    let (v, _) = run(-2.94, "weight_check = false");
    assert_ne!(state(&v), "failed", "the override: {v}");
}
