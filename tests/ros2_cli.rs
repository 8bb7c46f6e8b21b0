//! A ros2_control arm over DDS, end to end inside network namespaces of the tests' own (only a
//! loopback interface: no discovery packet can leave the machine, whatever a library's
//! defaults): Eclipse Cyclone DDS's Python binding (PyPI `cyclonedds`, no cabwipe code) as the
//! independent peer of both sides of the wire — a client that drives `cabwipe emulate ros2`,
//! a stand-in arm that cabwipe's bridge drives — and the shipped example over the emulated arm,
//! in lockstep (equal to `cabwipe sim` field by field, two graphs on two domains at once) and in
//! real time; the faults: a killed bridge, a missing controller, a command subscriber of another
//! type, a joint missing from /joint_states.

use crate::common::*;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

const UR5_JOINTS: [&str; 6] =
    ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"];
const UR5_Q0: [f64; 6] = [0.0, -1.4, 1.6, -1.77, -1.57, 0.0];

/// A network namespace with only its loopback interface (up, with multicast and a route for
/// it, as DDS discovery wants), removed when dropped.
struct Loopback(String);

impl Loopback {
    fn new() -> Loopback {
        static N: AtomicU32 = AtomicU32::new(0);
        let name = format!("cwr2{}x{}", std::process::id(), N.fetch_add(1, Ordering::SeqCst));
        let ip = |args: &[&str]| Command::new("ip").args(args).output().is_ok_and(|o| o.status.success());
        let _ = ip(&["netns", "del", &name]);
        assert!(
            ip(&["netns", "add", &name]),
            "cannot create a network namespace: this test needs root and iproute2 (`apt-get install iproute2`; \
             `.ci/run` installs it)"
        );
        let ns = Loopback(name);
        assert!(
            ip(&["-n", &ns.0, "link", "set", "lo", "up", "multicast", "on"])
                && ip(&["-n", &ns.0, "route", "add", "224.0.0.0/4", "dev", "lo"]),
            "the namespace's loopback did not come up with multicast"
        );
        ns
    }

    /// `program` run inside the namespace.
    fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.0]).arg(program).current_dir(root());
        c
    }

    fn cabwipe(&self, args: &[&str]) -> Command {
        let mut c = self.command(env!("CARGO_BIN_EXE_cabwipe"));
        c.args(args);
        c
    }

    /// The peer (`tests/reference/ros2_peer.py`) with `args`, started; returns once it said ready.
    fn peer(&self, args: &[&str]) -> Peer {
        let mut c = self.command("python3");
        c.env("PYTHONPATH", pythonpath(&[])).arg(root().join("tests/reference/ros2_peer.py")).args(args);
        let mut child = c.stdout(Stdio::piped()).spawn().expect("start the cyclonedds peer");
        let mut line = String::new();
        BufReader::new(child.stdout.as_mut().unwrap()).read_line(&mut line).unwrap();
        assert_eq!(line.trim(), "ready", "the cyclonedds peer did not start (is `cyclonedds` in target/pydeps?)");
        Peer(child)
    }
}

impl Drop for Loopback {
    fn drop(&mut self) {
        let _ = Command::new("ip").args(["netns", "del", &self.0]).output();
    }
}

struct Peer(Child);

impl Peer {
    /// Waits for the peer's end (SIGTERM first if `stop`) and reads its log.
    fn log(mut self, stop: bool, out: &Path) -> Value {
        if stop {
            let _ = Command::new("kill").args(["-TERM", &self.0.id().to_string()]).status();
        }
        let _ = self.0.wait();
        serde_json::from_str(&std::fs::read_to_string(out).expect("the peer's log")).unwrap()
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn output(mut c: Command) -> Output {
    c.output().expect("run cabwipe")
}

fn example() -> String {
    root().join("launch/examples/ur5_ros2.toml").display().to_string()
}

fn n(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("no counter `{k}` in {v}"))
}

/// The summary's figures that `cabwipe sim` and a lockstep launch share.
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

/// The UR5 and the Panda examples, two graphs on two domains of one namespace at once (the
/// same topic names), each through its emulated arm and broadcaster over DDS: each equals
/// `cabwipe sim` field by field, and each emulator took only its own bridge's commands (one
/// that saw the other graph's would have refused their size, or taken more than its bridge sent).
#[test]
fn two_graphs_on_two_domains_over_dds_in_lockstep_each_equal_the_simulation() {
    let examples = [(example(), 11), (root().join("launch/examples/panda_ros2.toml").display().to_string(), 12)];
    let sims: Vec<Value> =
        examples.iter().map(|(m, _)| json(&cabwipe(&["sim", m, "--json", "--no-compare"]))).collect();
    let ns = Loopback::new();
    let _turn = busy_turn();
    let runs: Vec<Child> = examples
        .iter()
        .map(|(m, d)| {
            let (arm, ft) =
                (format!("actuator_bridge.ros2.domain_id={d}"), format!("sensor.ros2_wrench.domain_id={d}"));
            let mut c = ns.cabwipe(&["launch", m, "--lockstep", "--json", "--quiet", "--set", &arm, "--set", &ft]);
            c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap()
        })
        .collect();
    for ((r, sim), (m, _)) in runs.into_iter().zip(&sims).zip(&examples) {
        assert_eq!(sim["completed"], true, "{m}: {sim}");
        let v = json(&r.wait_with_output().unwrap());
        for k in FIELDS {
            assert_eq!(v[k], sim[k], "{m}: {k}: lockstep over DDS {} against sim {}", v[k], sim[k]);
        }
        let (e, b) = (device(&v, "sim"), device(&v, "actuator_bridge"));
        let steps = sim["steps"].as_u64().unwrap();
        // The plant waited for each command it was told of; the bridge's last zero (sent as the
        // graph stops) may come after the plant has gone.
        assert!(n(e, "commands") >= steps && n(e, "commands") <= n(b, "commands"), "{m}: emulator {e}, bridge {b}");
        assert_eq!(n(e, "refused"), 0, "{m}: {e}");
        assert_eq!(n(e, "ended_moving"), 0, "{m}: {e}");
        assert_eq!(n(b, "stale_ticks"), 0, "{m}: {b}");
        let s = device(&v, "sensor");
        assert!(n(s, "messages") >= steps && n(s, "wrong_frame") == 0 && n(s, "stale_ticks") == 0, "{m}: {s}");
    }
}

/// The emulated arm as a ROS 2 tool meets it: /joint_states names every joint (in UR's order,
/// not the controller's), and a Cyclone DDS client's velocity on one joint moves that joint,
/// by the time it was commanded, and no other; a command of the wrong size is refused.
#[test]
fn a_cyclonedds_client_drives_the_emulated_arm() {
    // A real-time graph: not beside the real-time tests that measure (alignment, rates).
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-client");
    let out = dir.join("client.json");
    let mut emu =
        ns.cabwipe(&["emulate", "ros2", "--manifest", &example(), "--domain", "21", "--duration", "12", "--json"]);
    let emu = emu.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let joints = serde_json::to_string(&UR5_JOINTS).unwrap();
    let peer = ns.peer(&["client", "21", &joints, "10", out.to_str().unwrap(), "wrist_3_joint", "0.2"]);
    let log = peer.log(false, &out);
    let c = json(&emu.wait_with_output().unwrap());
    assert!(log.get("error").is_none(), "{log}");
    let mut sorted = UR5_JOINTS.map(String::from).to_vec();
    sorted.sort();
    let names: Vec<String> = serde_json::from_value(log["names"].clone()).unwrap();
    assert_eq!(names, sorted, "every joint, by name, sorted as UR's driver lists them");
    let (t_on, t_off) = (log["t_on"].as_f64().unwrap(), log["t_off"].as_f64().unwrap());
    let want = 0.2 * (t_off - t_on);
    for j in UR5_JOINTS {
        let moved = log["after"][j].as_f64().unwrap() - log["before"][j].as_f64().unwrap();
        if j == "wrist_3_joint" {
            assert!((moved - want).abs() < 0.25 * want, "{j} moved {moved} rad; 0.2 rad/s for {} s", t_off - t_on);
        } else {
            assert!(moved.abs() < 1e-3, "{j} moved {moved} rad with no command");
        }
    }
    assert_eq!(n(&c, "refused"), 1, "the one command of the wrong size: {c}");
    assert!(n(&c, "commands") >= 40, "{c}");
    assert_eq!(n(&c, "ended_moving"), 0, "the client's zero: {c}");
}

/// A run of the example with the bridge on a stand-in arm (the peer) in namespace `ns`.
fn on_peer(ns: &Loopback, extra: &[&str]) -> Output {
    let m = example();
    let mut args = vec![
        "launch",
        &m,
        "--yes",
        "--quiet",
        "--json",
        "--set",
        "actuator_bridge.ros2.emulate=false",
        "--set",
        "actuator_bridge.ros2.domain_id=31",
        "--set",
        "actuator_bridge.ros2.pace=\"device\"",
        "--set",
        "actuator_bridge.ros2.timeout_s=3.0",
        "--set",
        "sensor.ros2_wrench.domain_id=31",
        "--set",
        "launch.allow_mixed_sim=true",
        "--set",
        "launch.max_missed_pct=100.0",
    ];
    args.extend_from_slice(extra);
    output(ns.cabwipe(&args))
}

fn stand_in(ns: &Loopback, controller: &[&str], out: &Path, flags: &[&str]) -> Peer {
    let q0: serde_json::Map<String, Value> =
        UR5_JOINTS.iter().zip(UR5_Q0).map(|(j, q)| (j.to_string(), q.into())).collect();
    let joints = serde_json::to_string(controller).unwrap();
    let q0 = Value::Object(q0).to_string();
    let args = [&["arm", "31", &joints, &q0, "40", out.to_str().unwrap()][..], flags].concat();
    ns.peer(&args)
}

/// The bridge drives a stand-in arm whose controller takes the joints in another order than
/// the chain's: every command the peer decoded carries the velocities the bridge recorded, in
/// the controller's order, at the control rate; the last is zero, and some before it were not.
#[test]
fn the_bridge_drives_a_cyclonedds_stand_in_arm_in_the_controllers_joint_order() {
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-standin");
    let out = dir.join("arm.json");
    let order =
        ["wrist_3_joint", "elbow_joint", "shoulder_pan_joint", "wrist_1_joint", "shoulder_lift_joint", "wrist_2_joint"];
    let peer = stand_in(&ns, &order, &out, &[]);
    let rec = dir.join("run.mcap");
    let set = format!("actuator_bridge.ros2.joint_order={}", serde_json::to_string(&order).unwrap());
    let o = on_peer(&ns, &["--set", &set, "--duration", "3", "--record", rec.to_str().unwrap()]);
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let log = peer.log(true, &out);
    let cmds = log["commands"].as_array().unwrap();
    assert!(cmds.len() > 200, "{} commands in 3 s", cmds.len());
    let t: Vec<f64> = cmds.iter().map(|c| c["t"].as_f64().unwrap()).collect();
    let hz = (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    assert!((80.0..=120.0).contains(&hz), "{hz} Hz of commands (run.rate_hz 100)");
    let last = cmds.last().unwrap()["data"].as_array().unwrap();
    assert!(last.iter().all(|x| x.as_f64() == Some(0.0)), "zero last: {last:?}");
    // The bridge's notices (chain order) as recorded, against what the peer decoded.
    let r = cabwipe_recording::Recording::open(&rec).unwrap();
    let notices = r.topic::<cabwipe_interfaces::JointVelocityCommand>("/sim/joint_command").unwrap();
    let in_controller_order = |c: &cabwipe_interfaces::JointVelocityCommand| -> Vec<f64> {
        order.iter().map(|j| c.velocity[UR5_JOINTS.iter().position(|x| x == j).unwrap()]).collect()
    };
    let sent: Vec<Vec<f64>> = notices.iter().map(|c| in_controller_order(&c.msg)).collect();
    let moving: Vec<Vec<f64>> = cmds
        .iter()
        .map(|c| c["data"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<f64>>())
        .filter(|d| d.len() == 6 && d.iter().any(|x| *x != 0.0))
        .collect();
    assert!(moving.len() > 100, "{} moving commands", moving.len());
    let matched = moving.iter().filter(|d| sent.contains(d)).count();
    assert_eq!(matched, moving.len(), "commands the peer decoded that the bridge never sent in the controller's order");
}

/// A missing controller, a controller of another type and a joint missing from /joint_states
/// are each one named error at start, with exit 2.
#[test]
fn bad_set_ups_are_one_named_error_at_start() {
    // A real-time graph: not beside the real-time tests that measure (alignment, rates).
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-bad");
    for (flags, parts) in [
        (&["--no-controller"][..], &["actuator_bridge (ros2)", "nothing subscribes", "switch_controllers"][..]),
        (
            &["--wrong-type"][..],
            &["actuator_bridge (ros2)", "Float32MultiArray", "not std_msgs/msg/Float64MultiArray"][..],
        ),
        (&["--drop", "wrist_2_joint"][..], &["actuator_bridge (ros2)", "no joint wrist_2_joint"][..]),
    ] {
        let out = dir.join("arm.json");
        let _peer = stand_in(&ns, &UR5_JOINTS, &out, flags);
        let o = on_peer(&ns, &["--duration", "3"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {e}");
        assert_eq!(e.lines().filter(|l| l.starts_with("error:")).count(), 1, "{flags:?}: {e}");
        for p in parts {
            assert!(e.contains(p), "{flags:?}: `{p}` in: {e}");
        }
    }
    // Nothing on the domain at all.
    let o = on_peer(&ns, &["--duration", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no joint states on /joint_states (DDS domain 31"), "{}", stderr(&o));
}

/// The sensor reads a Cyclone DDS broadcaster (the arm emulated): every message a sample of the
/// manifest's frame; a broadcaster of another frame is refused at start, by name.
#[test]
fn the_sensor_reads_a_cyclonedds_broadcaster_and_refuses_another_frame() {
    // A real-time graph: not beside the real-time tests that measure (alignment, rates).
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-ft");
    let out = dir.join("ft.json");
    let run = |frame: &str| {
        let _peer =
            ns.peer(&["wrench", "0", "/force_torque_sensor_broadcaster/wrench", frame, "30", out.to_str().unwrap()]);
        output(ns.cabwipe(&[
            "launch",
            &example(),
            "--json",
            "--quiet",
            "--duration",
            "2",
            "--set",
            "sensor.ros2_wrench.emulate=false",
            "--set",
            "launch.max_missed_pct=100.0",
        ]))
    };
    let o = run("ft_sensor");
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let s = device(&v, "sensor");
    assert!(n(s, "messages") > 100 && n(s, "wrong_frame") == 0 && n(s, "undecodable") == 0, "{s}");
    let o = run("tool0");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for p in ["sensor (ros2_wrench)", "frame `tool0`, not `ft_sensor`"] {
        assert!(e.contains(p), "`{p}` in: {e}");
    }
}

/// `--ros2 N`: the run's standard views on DDS, as a ROS 2 tool reads them — every joint state
/// Cyclone DDS decoded is one the bridge published (as recorded, to the bit), and the contact
/// wrench comes in the contact frame S.
#[test]
fn the_views_on_dds_are_the_recordings_messages() {
    // A real-time graph: not beside the real-time tests that measure (alignment, rates).
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-views");
    let (js_out, w_out, rec) = (dir.join("js.json"), dir.join("w.json"), dir.join("run.mcap"));
    let js = ns.peer(&["echo", "61", "/joint_states", "60", js_out.to_str().unwrap()]);
    let w = ns.peer(&["echo", "61", "/viz/wrench_s", "60", w_out.to_str().unwrap()]);
    let o = output(ns.cabwipe(&[
        "launch",
        &example(),
        "--json",
        "--quiet",
        "--duration",
        "4",
        "--ros2",
        "61",
        "--record",
        rec.to_str().unwrap(),
        "--set",
        "launch.max_missed_pct=100.0",
    ]));
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let (js, w) = (js.log(true, &js_out), w.log(true, &w_out));
    let r = cabwipe_recording::Recording::open(&rec).unwrap();
    let recorded: Vec<Vec<f64>> = r
        .topic::<cabwipe_interfaces::JointState>("/joint/state")
        .unwrap()
        .iter()
        .map(|s| s.msg.position[..6].to_vec())
        .collect();
    let msgs = js["messages"].as_array().unwrap();
    assert!(msgs.len() > 100, "{} joint states over DDS in 4 s", msgs.len());
    for m in msgs {
        let names: Vec<&str> = m["name"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
        assert_eq!(names, UR5_JOINTS, "the chain's joints, in order");
        let q: Vec<f64> = m["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert!(recorded.contains(&q), "a joint state over DDS that the bridge never published: {q:?}");
    }
    let wrenches = w["messages"].as_array().unwrap();
    assert!(wrenches.len() > 100, "{} contact wrenches over DDS", wrenches.len());
    assert!(wrenches.iter().all(|m| m["frame_id"] == "S"), "{}", wrenches[0]);
}

/// The shipped all-hardware ROS 2 cell (`launch/hardware/ur5_ros2.toml`), never launched as
/// shipped: a copy with discovery on this machine and a domain of the test's own runs against
/// `cabwipe emulate ros2` (the arm and its broadcaster, as ur_robot_driver serves both) with no
/// sim plant in the graph, on the devices' own clocks.
#[test]
fn the_ros2_hardware_cell_runs_against_the_emulated_driver() {
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-hw");
    let text = std::fs::read_to_string(root().join("launch/hardware/ur5_ros2.toml")).unwrap();
    let mut t: toml::Table = toml::from_str(&text).unwrap();
    let urdf = root().join("launch/hardware").join(t["robot"]["urdf"].as_str().unwrap());
    t["robot"]["urdf"] = toml::Value::String(urdf.display().to_string());
    t["launch"].as_table_mut().unwrap().insert("max_missed_pct".into(), 100.0.into());
    for (section, backend) in [("actuator_bridge", "ros2"), ("sensor", "ros2_wrench")] {
        let table = t[section][backend].as_table_mut().unwrap();
        for (k, v) in [("discovery", toml::Value::String("localhost".into())), ("domain_id", 71.into())] {
            assert!(table.contains_key(k), "`{k}` is not in the shipped manifest");
            table.insert(k.into(), v);
        }
    }
    let m = write(&dir, "m.toml", &toml::to_string(&t).unwrap());
    let mut emu = ns.cabwipe(&["emulate", "ros2", "--manifest", m.to_str().unwrap(), "--duration", "20", "--json"]);
    let emu = emu.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let o = output(ns.cabwipe(&["launch", m.to_str().unwrap(), "--yes", "--duration", "3", "--json", "--quiet"]));
    kill_int(emu.id());
    let c = json(&emu.wait_with_output().unwrap());
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}\n{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("about to drive REAL hardware") && e.contains("the ros2_control arm on DDS domain 71"), "{e}");
    assert!(v["components"].as_array().unwrap().iter().all(|c| c["name"] != "sim"), "no sim plant in the graph");
    let b = device(&v, "actuator_bridge");
    assert!(n(b, "commands") >= 250 && n(b, "joint_states") >= 250, "{b}");
    assert!(n(device(&v, "sensor"), "messages") >= 250, "{v}");
    assert!(n(&c, "commands") >= 250 && n(&c, "refused") == 0 && n(&c, "ended_moving") == 0, "{c}");
}

/// Killed mid-run, the bridge leaves the arm commanded to zero by its guard: the emulated
/// controller (which, as ros2_controllers' does, holds its last command for ever) ends holding
/// zero.
#[test]
fn a_killed_bridge_leaves_the_arm_commanded_to_zero() {
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let mut c = ns.cabwipe(&["launch", &example(), "--json", "--quiet"]);
    let child = c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    std::thread::sleep(Duration::from_secs(4));
    kill9(wait_for_child(child.id(), "component actuator_bridge"));
    let o = child.wait_with_output().unwrap();
    let v = json(&o);
    assert_eq!(v["completed"], false, "{v}");
    let e = device(&v, "sim");
    assert!(n(e, "commands") > 100, "it was driven before: {e}");
    assert_eq!(n(e, "ended_moving"), 0, "the guard's zero: {e}\n{}", stderr(&o));
}

/// The UR5 and Panda examples as shipped, in real time over DDS: each wipes near its lockstep
/// figures (`cabwipe sim`), and nothing is left moving; the emulated broadcaster reads
/// in the sensor's frame from Cyclone DDS.
#[test]
fn the_examples_wipe_in_real_time_over_dds() {
    let _turn = realtime_turn();
    let ns = Loopback::new();
    let dir = scratch("r2-rt");
    let out = dir.join("echo.json");
    for m in [example(), root().join("launch/examples/panda_ros2.toml").display().to_string()] {
        let echo = ns.peer(&["echo", "0", "/force_torque_sensor_broadcaster/wrench", "90", out.to_str().unwrap()]);
        let o = output(ns.cabwipe(&["launch", &m, "--json", "--quiet"]));
        let v = json(&o);
        // The emulated broadcaster, as a ROS 2 tool reads it: in the sensor's frame, pressing.
        let log = echo.log(true, &out);
        let msgs = log["messages"].as_array().unwrap();
        assert!(msgs.len() as u64 >= n(device(&v, "sensor"), "messages") / 2, "{m}: {} wrenches read", msgs.len());
        assert!(msgs.iter().all(|w| w["frame_id"] == "ft_sensor"), "{m}: {}", msgs[0]);
        assert!(msgs.iter().any(|w| w["force"][2].as_f64().unwrap() < -8.0), "{m}: no pressing force read");
        let sim = json(&cabwipe(&["sim", &m, "--json", "--no-compare"]));
        assert_eq!(v["completed"], true, "{m}: {v}");
        // Real time over DDS moves both figures: the commands act from their arrival over DDS,
        // not at the sample as in lockstep (measured here: μ_ε +1–28 %, alignment +11–30 % above
        // lockstep, also with one core kept busy; the sim backends in real time: within 1 %). A
        // law or a bridge twice as bad still fails.
        for (k, within) in [("tracking_error_mm", 0.5), ("alignment_error_deg", 0.5)] {
            let (rt, s) = (f(&v, &[k, "mean"]), f(&sim, &[k, "mean"]));
            eprintln!("{m}: {k} real time {rt:.4}, lockstep {s:.4}");
            assert!((rt - s).abs() <= within * s, "{m}: {k}: real time {rt} against sim {s}");
        }
        assert!((f(&v, &["force_z_n", "mean"]) - f(&sim, &["force_z_n", "mean"])).abs() < 0.2, "{m}: {v}");
        assert_eq!(n(device(&v, "sim"), "ended_moving"), 0, "{m}: {v}");
    }
}
