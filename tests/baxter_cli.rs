//! The Baxter over ROS 1, end to end on loopback: Debian's real `rosmaster`, rospy and rostopic
//! (unpacked into target/ros1 by scripts/ros1_deps.sh, which the README's test command runs)
//! as the independent peers of both sides of the wire — a baxter_interface-style client against
//! `cabwipe emulate baxter`, a rospy stand-in Baxter driven by cabwipe's bridge — and the three
//! Baxter Table I rows over the emulated Baxter (+ the emulated Net F/T box), in lockstep (equal
//! to `cabwipe sim` field by field) and in real time; the faults: a killed bridge, a master that
//! disappears, a command subscriber of another type.

use crate::common::*;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const JOINT_COMMAND_MD5: &str = "19bfec8434dd568ab3c633d187c36f2e";
const LEFT: [&str; 7] = ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"];
const Q0: &str = "[-0.2155, -1.3807, -0.2503, 1.8792, 0.053, 1.0793, 0.0]";

/// Debian's ROS 1 Python packages, unpacked by scripts/ros1_deps.sh: their dist-packages.
fn ros1() -> PathBuf {
    let p = root().join("target/ros1/usr/lib/python3/dist-packages");
    assert!(
        p.join("rospy").is_dir() && root().join("target/ros1/usr/bin/rosmaster").is_file(),
        "Debian's rosmaster and rospy are not in target/ros1: run scripts/ros1_deps.sh (the README's test command does)"
    );
    p
}

/// python3 with rospy and the test packages, talking to the master at `master` over loopback.
fn ros_python(master: &str, log: &Path) -> Command {
    let mut c = Command::new("python3");
    ros_env(&mut c, master, log);
    c
}

/// The environment of a ROS 1 client on `master` over loopback, its logs in `log`.
fn ros_env<'a>(c: &'a mut Command, master: &str, log: &Path) -> &'a mut Command {
    let reference = root().join("tests/reference");
    c.env("PYTHONPATH", pythonpath(&[&ros1(), &reference]))
        .env("ROS_MASTER_URI", master)
        .env("ROS_IP", "127.0.0.1")
        .env("ROS_HOME", log)
        .env("ROS_LOG_DIR", log)
}

/// Kills its child on drop (a failed assertion must not leave a master running).
struct Guard(Child);
impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Debian's `rosmaster --core` on a free loopback port: its URI, and the process.
fn rosmaster(dir: &Path) -> (String, Guard) {
    let port = free_port();
    let uri = format!("http://127.0.0.1:{port}/");
    let child = ros_python(&uri, dir)
        .arg(root().join("target/ros1/usr/bin/rosmaster"))
        .args(["--core", "-p", &port.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut g = Guard(child);
    wait_for_tcp(&mut g.0, "127.0.0.1", port);
    (uri, g)
}

/// Where these tests' emulated Net F/T box listens: a loopback address of its own, so that a
/// "free" port cannot be taken meanwhile by one of the many ephemeral ports the ROS nodes bind on
/// 127.0.0.1 (it was, once, under the full suite).
const BOX_HOST: &str = "127.0.0.11";

/// `launch/baxter_ros1.toml` with its robot's path made absolute, the emulated Net F/T box on
/// free ports of [`BOX_HOST`], and `extra` appended.
fn baxter_ros1(name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("launch/baxter_ros1.toml")).unwrap();
    let robots = root().join("robots");
    let (rdt, http) = (free_port(), free_port());
    let text = text
        .replace("\"../robots/", &format!("\"{}/", robots.display()))
        .replace("127.0.0.1:49152", &format!("{BOX_HOST}:{rdt}"))
        .replace("127.0.0.1:49153", &format!("{BOX_HOST}:{http}"));
    write(&scratch(name), "m.toml", &format!("{text}\n{extra}\n"))
}

/// What these tests check is the wire, not this machine's scheduling (`NO_MISSED_LIMIT`).
const NO_MISSED_LIMIT: &str = "[launch]\nmax_missed_pct = 100.0";

/// The simulated sensor instead of the emulated box (the plant's device account is then the
/// emulated Baxter's).
const SENSOR_SIM: [&str; 4] = ["--set", "sensor.backend=\"sim\"", "--set", "sensor.netft.emulate=false"];

fn n(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("no counter {k} in {v}"))
}

#[test]
fn the_emulated_baxter_answers_rostopic_and_a_baxter_interface_style_client() {
    let _turn = realtime_turn();
    let dir = scratch("bx-client");
    let (master, _m) = rosmaster(&dir);
    let m = root().join("launch/baxter_spiral.toml");
    let emu = spawn_cabwipe(&[
        "emulate",
        "baxter",
        "--manifest",
        m.to_str().unwrap(),
        "--master",
        &master,
        "--side",
        "left",
        "--duration",
        "30",
        "--json",
    ]);
    let mut emu = Guard(emu);
    // Its first line is the master it registered with.
    let mut first = String::new();
    BufReader::new(emu.0.stdout.as_mut().unwrap()).read_line(&mut first).unwrap();
    assert_eq!(first.trim(), master);
    // rostopic hz: the joint states at Baxter's 100 Hz.
    let rate = rostopic_hz(&master, &dir, "/robot/joint_states", 5);
    assert!((rate - 100.0).abs() < 2.0, "rostopic hz: {rate} Hz");
    // The client: enable, velocity mode, the timeout's hold, the software stop.
    let o =
        ros_python(&master, &dir).arg(root().join("tests/reference/baxter_client.py")).arg("left").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = v["names"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    assert_eq!(names.len(), 17, "both arms, the head and the torso: {names:?}");
    assert!(LEFT.iter().all(|j| names.contains(j)) && names.contains(&"right_w2"), "{names:?}");
    assert_eq!(v["enabled"], true);
    // 0.3 rad/s for 1 s (the servo's lag at the start and the end).
    let moved = v["moved_rad"].as_f64().unwrap();
    assert!((0.25..=0.33).contains(&moved), "moved {moved} rad for 0.3 rad/s × 1 s");
    // It kept the last command until the 0.2 s timeout (not less), then slowed and held.
    let slowed = v["slowed_after_s"].as_f64().unwrap();
    assert!((0.15..=0.35).contains(&slowed), "slowed {slowed} s after the last command (timeout 0.2 s)");
    assert!(v["hold_motion_rad"].as_f64().unwrap() < 0.005, "{v}");
    assert!(v["moved_while_stopped_rad"].as_f64().unwrap().abs() < 0.002, "{v}");
    assert_eq!(v["enabled_while_stopped"], false, "a stopped robot enables only after a reset");
    assert_eq!(v["enabled_after_reset"], false, "a reset leaves it disabled");
    let _ = Command::new("kill").args(["-INT", &emu.0.id().to_string()]).status();
    let mut out = String::new();
    std::io::Read::read_to_string(emu.0.stdout.as_mut().unwrap(), &mut out).unwrap();
    let c: Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(n(&c, "commands") >= 95, "{c}");
    assert_eq!(n(&c, "timeouts"), 1, "{c}");
}

/// A stand-in Baxter in rospy (`baxter_standin.py`), `extra` its flags; prints "ready".
fn standin(master: &str, dir: &Path, seconds: u32, extra: &[&str]) -> (Guard, PathBuf) {
    let out = dir.join("standin.json");
    let mut c = ros_python(master, dir)
        .arg(root().join("tests/reference/baxter_standin.py"))
        .args(["left", Q0, &seconds.to_string(), out.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(c.stdout.as_mut().unwrap()).read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "ready");
    (Guard(c), out)
}

/// The spiral with the bridge on the Baxter at `master` (a dry run: the forces are the sim's).
fn on_standin(master: &str, args: &[&str]) -> std::process::Output {
    let m = root().join("launch/baxter_spiral.toml");
    let set = format!("actuator_bridge.baxter={{master_uri=\"{master}\", side=\"left\", pace=\"device\"}}");
    let mut all = vec![
        "launch",
        m.to_str().unwrap(),
        "--yes",
        "--quiet",
        "--json",
        "--set",
        "actuator_bridge.backend=\"baxter\"",
        "--set",
        &set,
        "--set",
        "launch.allow_mixed_sim=true",
        "--set",
        "launch.max_missed_pct=100.0",
    ];
    all.extend_from_slice(args);
    cabwipe(&all)
}

#[test]
fn the_bridge_drives_a_rospy_stand_in_baxter_as_the_sdk_documents() {
    let _turn = realtime_turn();
    let dir = scratch("bx-standin");
    let (master, _m) = rosmaster(&dir);
    let (mut s, out) = standin(&master, &dir, 30, &[]);
    let o = on_standin(&master, &["--duration", "3"]);
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}");
    let _ = Command::new("kill").args(["-TERM", &s.0.id().to_string()]).status();
    let _ = s.0.wait();
    let log: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    // rospy checked the type and MD5 against genpy's class from the SDK's .msg text.
    let h = &log["header"];
    assert_eq!(h["type"], "baxter_core_msgs/JointCommand", "{h}");
    assert_eq!(h["md5sum"], JOINT_COMMAND_MD5, "{h}");
    assert_eq!(h["callerid"], "/cabwipe_actuator_bridge", "{h}");
    assert_eq!(log["timeout"], 0.2, "the command timeout set at start");
    assert_eq!(log["rate"], 100, "the joint-state rate set at start");
    assert!(log["enables"].as_u64().unwrap() >= 1);
    let cmds = log["commands"].as_array().unwrap();
    assert!(cmds.len() > 200, "{} commands in 3 s", cmds.len());
    for c in cmds {
        let names: Vec<&str> = c["names"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
        assert_eq!(names, LEFT, "the chain's joint names, in order");
        assert_eq!(c["command"].as_array().unwrap().len(), 7);
    }
    // Velocity mode at the control rate, then zero velocity, then the position hold at exit.
    let (hold, rest) = cmds.split_last().unwrap();
    assert!(rest.iter().all(|c| c["mode"] == 2), "VELOCITY_MODE until the exit");
    let t: Vec<f64> = rest.iter().map(|c| c["t"].as_f64().unwrap()).collect();
    let hz = (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    assert!((90.0..=110.0).contains(&hz), "{hz} Hz of commands (run.rate_hz 100)");
    let zero = &rest[rest.len() - 1];
    assert!(zero["command"].as_array().unwrap().iter().all(|x| x.as_f64() == Some(0.0)), "{zero}");
    assert!(rest[..rest.len() - 1].iter().any(|c| c["command"][6].as_f64() != Some(0.0)), "it moved before");
    assert_eq!(hold["mode"], 1, "POSITION_MODE last: {hold}");
    for (c, q) in hold["command"].as_array().unwrap().iter().zip(hold["q"].as_array().unwrap()) {
        assert!((c.as_f64().unwrap() - q.as_f64().unwrap()).abs() < 1e-3, "held where it was: {hold}");
    }
}

#[test]
fn bad_set_ups_are_one_named_error_before_anything_moves() {
    let _turn = busy_turn();
    let dir = scratch("bx-bad");
    let (master, _m) = rosmaster(&dir);
    // A robot whose command subscriber is of another type.
    let (_s, _) = standin(&master, &dir, 30, &["--wrong-type"]);
    let o = on_standin(&master, &["--duration", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.lines().filter(|l| l.starts_with("error:")).count(), 1, "{e}");
    for part in ["actuator_bridge (baxter)", "of another type", "std_msgs/Float64MultiArray", JOINT_COMMAND_MD5] {
        assert!(e.contains(part), "`{part}` in: {e}");
    }
    // No master there.
    let closed = format!("http://127.0.0.1:{}/", free_port());
    let o = on_standin(&closed, &["--duration", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("actuator_bridge (baxter)") && e.contains("does not answer") && e.contains(&closed), "{e}");
    // A manifest side that is not a Baxter's limb, and a timeout shorter than two periods.
    for (set, key) in [
        ("actuator_bridge.baxter.side=\"middle\"", "baxter.side"),
        ("actuator_bridge.baxter.command_timeout_s=0.01", "baxter.command_timeout_s"),
    ] {
        let m = baxter_ros1("bx-bad-m", "");
        let o = cabwipe(&["validate", m.to_str().unwrap(), "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", stderr(&o));
        assert!(stderr(&o).contains(key), "{set}: {}", stderr(&o));
    }
}

const ROWS: [(&str, &str); 3] = [
    ("baxter_spiral", "{type=\"spiral\", pitch=0.03, outer_radius=0.1}"),
    ("baxter_raster_3cm", "{type=\"raster\", width=0.18, height=0.18, spacing=0.03}"),
    ("baxter_raster_6cm", "{type=\"raster\", width=0.18, height=0.18, spacing=0.06}"),
];

/// The summary's figures that `cabwipe sim` and a lockstep launch share (not the contact
/// duration, which the two sum in another order: 52.26 against 52.260000000000005 s).
const FIELDS: [&str; 9] = [
    "completed",
    "tracking_error_mm",
    "force_z_n",
    "alignment_error_deg",
    "true_normal_force_n",
    "coverage_pct",
    "steps",
    "joint_limit_hits",
    "max_joint_velocity_ratio",
];

/// The realistic plant of the paper's robot, as the rows below run.
const PROFILE: &str = "sim.profile=\"baxter\"";

/// μ_ε, s_ε and s_fz of a summary as multiples of the paper's Table I row.
fn paper_ratios(v: &Value) -> [f64; 3] {
    let p = &v["paper"];
    let r = |k: &[&str], paper: &str| f(v, k) / p[paper].as_f64().unwrap();
    [
        r(&["tracking_error_mm", "mean"], "tracking_error_mean_mm"),
        r(&["tracking_error_mm", "std"], "tracking_error_std_mm"),
        r(&["force_z_n", "std"], "force_z_std_n"),
    ]
}

/// The three Baxter rows over TCPROS in lockstep on the realistic `baxter` plant: with the
/// simulated sensor, equal to `cabwipe sim` of the row on the same profile field by field (the
/// ROS hop changes nothing), and so in the realistic profile's band (0.5–2× Table I, as
/// plant_cli checks of `cabwipe sim`); with the emulated Net F/T box as shipped, equal to the same
/// graph on the sim arm (the box's 1 kHz records make it differ from `cabwipe sim`), completed,
/// and no worse than 2× Table I.
/// One test per row, so that two rows run at once on the two cores (each lockstep run keeps
/// about one busy).
#[test]
fn the_baxter_spiral_over_tcpros_in_lockstep_equals_the_simulation() {
    let _turn = busy_turn();
    over_tcpros_in_lockstep_equals_the_simulation(ROWS[0]);
}

#[test]
fn the_baxter_raster_3cm_over_tcpros_in_lockstep_equals_the_simulation() {
    let _turn = busy_turn();
    over_tcpros_in_lockstep_equals_the_simulation(ROWS[1]);
}

#[test]
fn the_baxter_raster_6cm_over_tcpros_in_lockstep_equals_the_simulation() {
    let _turn = busy_turn();
    over_tcpros_in_lockstep_equals_the_simulation(ROWS[2]);
}

fn over_tcpros_in_lockstep_equals_the_simulation((row, pattern): (&str, &str)) {
    let set = format!("path_tracker.pattern={pattern}");
    let m = baxter_ros1(&format!("bx-ls-{row}"), NO_MISSED_LIMIT);
    let ms = m.to_str().unwrap();
    let manifest = root().join(format!("launch/{row}.toml"));
    // baxter_ros1.toml runs the paper's law (the paper's set-up); the rows, as shipped, the damped one.
    let paper = "admittance.law=\"paper\"";
    let sim = json(&cabwipe(&["sim", manifest.to_str().unwrap(), "--json", "--set", PROFILE, "--set", paper]));
    let base = ["launch", ms, "--lockstep", "--json", "--quiet", "--set", &set, "--set", PROFILE];
    let over = json(&cabwipe(&[&base[..], &SENSOR_SIM].concat()));
    for k in FIELDS {
        assert_eq!(over[k], sim[k], "{row}: {k} over the emulated Baxter vs cabwipe sim");
    }
    for (what, r) in ["μ_ε", "s_ε", "s_fz"].iter().zip(paper_ratios(&over)) {
        assert!((0.5..=2.0).contains(&r), "{row}: {what} is {r:.2}× the paper's: {over}");
    }
    assert!(n(device(&over, "actuator_bridge"), "commands") > 3000, "{row}: {over}");
    if row == "baxter_spiral" {
        // The sensor over a ROS wrench topic too (the plant's, stamped in its time, with the
        // simulated sensor's noise stream): still `cabwipe sim`.
        let topic = json(&cabwipe(
            &[
                &base[..],
                &["--set", "sensor.backend=\"ros1_wrench\"", "--set", "sensor.netft.emulate=false"],
                &["--set", "sensor.ros1_wrench.emulate=true"],
            ]
            .concat(),
        ));
        for k in FIELDS {
            assert_eq!(topic[k], sim[k], "{row}: {k}, Baxter and the wrench over ROS 1 vs cabwipe sim");
        }
        assert_eq!(n(device(&topic, "sensor"), "stale_ticks"), 0, "{topic}");
    }
    let shipped = json(&cabwipe(&base));
    assert_eq!(shipped["completed"], true, "{row}: {shipped}");
    assert!((f(&shipped, &["force_z_n", "mean"]) + 10.0).abs() <= 0.3, "{row}: {shipped}");
    for (what, r) in ["μ_ε", "s_ε", "s_fz"].iter().zip(paper_ratios(&shipped)) {
        assert!(r <= 2.0, "{row} (Baxter + Net F/T): {what} is {r:.2}× the paper's: {shipped}");
    }
    let sim_arm = json(&cabwipe(&[&base[..], &["--set", "actuator_bridge.backend=\"sim\""]].concat()));
    for k in FIELDS {
        assert_eq!(shipped[k], sim_arm[k], "{row}: {k}, Baxter vs the sim arm (both on the emulated box)");
    }
}

/// 10 s of the shipped set-up in real time: wiping, nearly every tick with its own joint state,
/// the emulated box's records all received. A tick is stale when its joint state is more than
/// half a period (5 ms) late; CI's virtual cores, which lose time to the hypervisor, gave 1.9 %
/// of such ticks and 893 commands in 10 s (while a lockstep test shared them: no longer), this
/// VM 0.2–0.8 % and 936–954 (also with one core kept busy by another program). The bounds leave room for that machine and fail a bridge that reads no state
/// of its own tick (every tick stale) or commands at a fraction of the rate.
#[test]
fn the_shipped_set_up_wipes_in_real_time() {
    let _turn = realtime_turn();
    let m = baxter_ros1("bx-rt", NO_MISSED_LIMIT);
    let v = json(&cabwipe(&["launch", m.to_str().unwrap(), "--duration", "10", "--json", "--quiet", "--set", PROFILE]));
    assert_wiping(&v, "Baxter + Net F/T, real time", -10.0);
    let b = device(&v, "actuator_bridge");
    assert!(n(b, "stale_ticks") * 20 <= n(b, "joint_states"), "at most 5 % stale: {b}");
    assert!(n(b, "commands") > 700, "at least 70 % of 100 Hz × 10 s: {b}");
    assert_eq!(device(&v, "sensor")["lost"], 0);
}

/// The three rows whole, in real time, as shipped (Baxter + Net F/T, both emulated) on the
/// realistic plant: each completes, no worse than 2× Table I. Four minutes of real time, so not
/// in the default suite: `cargo test --release --test e2e baxter_cli:: -- --ignored` (figures in
/// BENCHMARKS.md, "The Baxter path over TCPROS").
#[test]
#[ignore = "long: the three rows whole in real time (~4 min); run with -- --ignored"]
fn the_three_rows_whole_in_real_time() {
    let _turn = realtime_turn();
    for (row, pattern) in ROWS {
        let m = baxter_ros1(&format!("bx-rt-{row}"), NO_MISSED_LIMIT);
        let set = format!("path_tracker.pattern={pattern}");
        let v = json(&cabwipe(&["launch", m.to_str().unwrap(), "--json", "--quiet", "--set", &set, "--set", PROFILE]));
        assert_eq!(v["completed"], true, "{row}: {v}");
        let r = paper_ratios(&v);
        eprintln!(
            "{row}: μ_ε {:.2} mm ({:.2}×), s_ε {:.2}×, μ_fz {:.2} N, s_fz {:.2}×, missed {}, stale ticks {}",
            f(&v, &["tracking_error_mm", "mean"]),
            r[0],
            r[1],
            f(&v, &["force_z_n", "mean"]),
            r[2],
            v["missed_cycles"],
            device(&v, "actuator_bridge")["stale_ticks"]
        );
        assert!(r.iter().all(|r| *r <= 2.0), "{row}: {r:?}× the paper's: {v}");
        assert!((f(&v, &["force_z_n", "mean"]) + 10.0).abs() <= 0.3, "{row}: {v}");
    }
}

/// Killed mid-run, the bridge leaves the arm to the robot's own timeout: velocity mode left,
/// the arm held, nothing moving when the plant ends; a master that disappears ends the run with
/// the fault named and the arm held by the bridge's exit (position mode).
#[test]
fn a_killed_bridge_or_a_lost_master_leaves_the_arm_held() {
    let _turn = realtime_turn();
    let m = baxter_ros1("bx-kill", NO_MISSED_LIMIT);
    let child = spawn_cabwipe(&[&["launch", m.to_str().unwrap(), "--json", "--quiet"][..], &SENSOR_SIM].concat());
    std::thread::sleep(Duration::from_secs(5));
    kill9(wait_for_child(child.id(), "component actuator_bridge"));
    let v = json(&child.wait_with_output().unwrap());
    assert_eq!(v["completed"], false, "{v}");
    let e = device(&v, "sim");
    assert_eq!(n(e, "timeouts"), 1, "the robot's timeout fired once: {e}");
    assert_eq!(n(e, "position_commands"), 0, "a killed bridge sends nothing more: {e}");
    assert_eq!(n(e, "ended_moving"), 0, "{e}");

    let dir = scratch("bx-master");
    let (master, mut mg) = rosmaster(&dir);
    let set = format!("actuator_bridge.baxter.master_uri=\"{master}\"");
    let child = spawn_cabwipe(
        &[&["launch", m.to_str().unwrap(), "--json", "--quiet", "--set", &set][..], &SENSOR_SIM].concat(),
    );
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs(5));
    let _ = mg.0.kill();
    let _ = mg.0.wait();
    let v = json(&child.wait_with_output().unwrap());
    assert!(t0.elapsed() < Duration::from_secs(60), "the run did not end");
    let b = component(&v, "actuator_bridge");
    assert!(b["last_error"].as_str().unwrap().contains("stopped answering"), "{b}");
    let e = device(&v, "sim");
    assert_eq!(n(e, "position_commands"), 1, "the bridge's exit holds the arm: {e}");
    assert_eq!(n(e, "ended_moving"), 0, "{e}");
}

/// A lockstep recording over the Baxter replays stage by stage as any other; the bridge that
/// drove the Baxter is refused by name.
#[test]
fn a_recording_over_the_baxter_replays_its_stages() {
    let _turn = busy_turn();
    let dir = scratch("bx-rec");
    let m = baxter_ros1("bx-rec-m", NO_MISSED_LIMIT);
    let rec = dir.join("run.mcap");
    let args = ["launch", m.to_str().unwrap(), "--lockstep", "--quiet", "--json", "--record", rec.to_str().unwrap()];
    let o = cabwipe(&[&args[..], &SENSOR_SIM].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    for stage in ["frame_transform", "admittance", "path_tracker", "ik_solver"] {
        let o = cabwipe(&["replay", rec.to_str().unwrap(), "--component", stage, "--fast", "--json"]);
        let v = json(&o);
        assert_eq!(v["bit_identical"], true, "{stage}: {v}");
    }
    let o = cabwipe(&["replay", rec.to_str().unwrap(), "--component", "actuator_bridge", "--fast"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("drove a Baxter"), "{}", stderr(&o));
}

/// `rostopic` with its arguments, on the master at `master`.
fn rostopic(master: &str, dir: &Path, args: &[&str]) -> Command {
    let mut c = ros_python(master, dir);
    c.arg(root().join("target/ros1/usr/bin/rostopic")).args(args);
    c
}

/// The `ros1_wrench` sensor reads what Debian's `rostopic pub` publishes, exactly, and rejects
/// (and counts) a wrench of another frame; the plant's emulated topic reads in `rostopic` as
/// geometry_msgs/WrenchStamped at the control rate.
#[test]
fn a_wrench_topic_is_read_from_rostopic_pub_and_the_emulated_one_by_rostopic() {
    let _turn = realtime_turn();
    let dir = scratch("bx-wrench");
    let (master, _m) = rosmaster(&dir);
    let pubs: Vec<Guard> = [("ft_sensor", "-12.5"), ("elsewhere", "-99.0")]
        .iter()
        .map(|(frame, fz)| {
            let msg = format!(
                "{{header: {{stamp: now, frame_id: {frame}}}, wrench: {{force: {{x: 1.5, y: -2.0, z: {fz}}}, torque: {{x: 0.125, y: 0.0, z: -0.25}}}}}}"
            );
            let c = rostopic(&master, &dir, &["pub", "-s", "-r", "100", "/netft_data", "geometry_msgs/WrenchStamped", &msg])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            Guard(c)
        })
        .collect();
    let rec = dir.join("run.mcap");
    let set = format!("sensor.ros1_wrench={{master_uri=\"{master}\", frame_id=\"ft_sensor\", pace=\"device\"}}");
    let m = root().join("launch/baxter_spiral.toml");
    let o = cabwipe(&[
        "launch",
        m.to_str().unwrap(),
        "--duration",
        "3",
        "--json",
        "--quiet",
        "--record",
        rec.to_str().unwrap(),
        "--set",
        "sensor.backend=\"ros1_wrench\"",
        "--set",
        &set,
        "--set",
        "launch.max_missed_pct=100.0",
        // As published: without the damped law's 30 Hz low-pass (`[law.damped.sensor]`).
        "--set",
        "sensor.cutoff_hz=0.0",
    ]);
    let v = json(&o);
    drop(pubs);
    let d = device(&v, "sensor");
    assert!(n(d, "messages") > 300, "two publishers at 100 Hz for 3 s: {d}");
    assert!(n(d, "wrong_frame") > 100 && n(d, "wrong_frame") < n(d, "messages"), "{d}");
    assert_eq!(n(d, "undecodable"), 0, "{d}");
    let r = cabwipe_recording::Recording::open(&rec).unwrap();
    let raw = r.topic::<cabwipe_interfaces::RawWrench>("/wrench/raw").unwrap();
    assert!(raw.len() > 100, "{} samples", raw.len());
    for s in &raw {
        assert_eq!(s.msg.wrench, [1.5, -2.0, -12.5, 0.125, 0.0, -0.25], "read as published, in F");
    }
    // The other side: the plant's emulated topic on this master, read by rostopic.
    let m = baxter_ros1("bx-wrench-emu", NO_MISSED_LIMIT);
    let b = format!("actuator_bridge.baxter.master_uri=\"{master}\"");
    // Long enough for three rospy start-ups on a slow machine; stopped by SIGINT once measured.
    let child = spawn_cabwipe(&[
        "launch",
        m.to_str().unwrap(),
        "--duration",
        "60",
        "--json",
        "--quiet",
        "--set",
        "sensor.backend=\"ros1_wrench\"",
        "--set",
        "sensor.netft.emulate=false",
        "--set",
        "sensor.ros1_wrench={emulate=true, frame_id=\"ft_sensor\"}",
        "--set",
        &b,
    ]);
    std::thread::sleep(Duration::from_secs(3));
    let o = rostopic(&master, &dir, &["echo", "-n", "1", "/netft_data"]).output().unwrap();
    let echo = String::from_utf8_lossy(&o.stdout);
    assert!(echo.contains("frame_id: \"ft_sensor\"") && echo.contains("force:"), "{echo}");
    let o = rostopic(&master, &dir, &["type", "/netft_data"]).output().unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "geometry_msgs/WrenchStamped");
    let rate = rostopic_hz(&master, &dir, "/netft_data", 5);
    assert!((rate - 100.0).abs() < 5.0, "{rate} Hz");
    kill_int(child.id());
    let v = json(&child.wait_with_output().unwrap());
    assert_eq!(v["end"], "interrupted", "it ran on until stopped: {v}");
    assert_eq!(n(device(&v, "sensor"), "wrong_frame"), 0);
}

/// `rostopic hz` over `seconds` on `master`: the last average rate it printed.
fn rostopic_hz(master: &str, dir: &Path, topic: &str, seconds: u32) -> f64 {
    let mut c = Command::new("timeout");
    c.args(["-s", "INT", &seconds.to_string(), "python3"])
        .arg(root().join("target/ros1/usr/bin/rostopic"))
        .args(["hz", topic]);
    let o = ros_env(&mut c, master, dir).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .rev()
        .find_map(|l| l.trim().strip_prefix("average rate: "))
        .unwrap_or_else(|| panic!("rostopic hz printed no rate: {text}"))
        .parse()
        .unwrap()
}

/// With no master named, `cabwipe emulate baxter` starts one of its own on loopback: Debian's
/// rostopic lists the robot's topics on it, and their types, and measures the joint states.
#[test]
fn cabwipes_own_master_serves_rostopic() {
    let _turn = realtime_turn();
    let dir = scratch("bx-own-master");
    let m = root().join("launch/baxter_spiral.toml");
    let mut emu = Guard(
        cabwipe_command()
            .args(["emulate", "baxter", "--manifest", m.to_str().unwrap(), "--side", "left", "--duration", "30"])
            .env_remove("ROS_MASTER_URI")
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut uri = String::new();
    BufReader::new(emu.0.stdout.as_mut().unwrap()).read_line(&mut uri).unwrap();
    let master = uri.trim().to_string();
    assert!(master.starts_with("http://127.0.0.1:"), "{master}");
    let o = rostopic(&master, &dir, &["list", "-v"]).output().unwrap();
    let list = String::from_utf8_lossy(&o.stdout);
    for (topic, ty) in [
        ("/robot/joint_states", "sensor_msgs/JointState"),
        ("/robot/state", "baxter_core_msgs/AssemblyState"),
        ("/robot/limb/left/joint_command", "baxter_core_msgs/JointCommand"),
        ("/robot/set_super_enable", "std_msgs/Bool"),
    ] {
        assert!(list.contains(&format!("{topic} [{ty}]")), "{topic} [{ty}] in:\n{list}");
    }
    let rate = rostopic_hz(&master, &dir, "/robot/joint_states", 5);
    assert!((rate - 100.0).abs() < 2.0, "{rate} Hz");
}
