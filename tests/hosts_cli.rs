//! One graph over two hosts joined by zenoh (`[hosts]`, `launch --host`, the gateway), the
//! hosts simulated on this machine: two launches, each its own iceoryx2 graph, joined only over
//! zenoh on loopback — and, where the test may create them, in two network namespaces joined by a
//! veth pair.
use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::Duration;

/// The two-host example manifest with its own ports and graph name (tests run at once must not
/// join each other's cells), written to `dir`.
fn split_manifest(dir: &Path, graph: &str, arm: &str, pc: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("launch/examples/baxter_spiral_two_hosts.toml")).unwrap();
    let urdf = root().join("robots/baxter.urdf");
    let text = text
        .replace("\"../../robots/baxter.urdf\"", &format!("{:?}", urdf.display().to_string()))
        .replace("tcp/127.0.0.1:7447", arm)
        .replace("tcp/127.0.0.1:7448", pc)
        .replace("[gateway]", &format!("[gateway]\ngraph = \"{graph}\""));
    write(dir, "two_hosts.toml", &text)
}

/// A cell named `graph` on loopback, each host on a free TCP port: its scratch directory, the
/// arm host's endpoint and the manifest.
fn loopback_cell(graph: &str) -> (PathBuf, String, PathBuf) {
    let dir = scratch(&format!("hosts-{graph}"));
    let (arm, pc) = (format!("tcp/127.0.0.1:{}", free_port()), format!("tcp/127.0.0.1:{}", free_port()));
    let m = split_manifest(&dir, graph, &arm, &pc);
    (dir, arm, m)
}

fn launch_host(manifest: &Path, host: &str, extra: &[&str]) -> Child {
    launch_host_in(&[], manifest, host, extra)
}

/// `launch --host` run by `wrapper` (e.g. `ip netns exec NS`, `unshare --time …`), or directly
/// when it is empty.
fn launch_host_in(wrapper: &[&str], manifest: &Path, host: &str, extra: &[&str]) -> Child {
    let bin = env!("CARGO_BIN_EXE_cabwipe");
    let mut c = match wrapper.split_first() {
        Some((program, rest)) => {
            let mut c = Command::new(program);
            c.args(rest).arg(bin);
            c
        }
        None => Command::new(bin),
    };
    c.env("CABWIPE_LOG_DIR", test_logs())
        .arg("launch")
        .arg(manifest)
        .args(["--host", host, "--json", "--quiet"])
        .args(NO_MISSED_LIMIT)
        .args(extra)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

fn summary(child: Child, what: &str) -> Value {
    let out = child.wait_with_output().unwrap();
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{what}: {e}: {}", String::from_utf8_lossy(&out.stderr)))
}

/// The gateway's clock offset to the other host: both hosts are this machine, so the true offset
/// is 0 and the estimate must be within its own bound, half the round trip.
fn assert_clock_within_its_bound(v: &Value, what: &str) {
    let g = &component(v, "gateway")["gateway"];
    let (offset, rtt) = (f(g, &["clock_offset_us"]), f(g, &["clock_rtt_us"]));
    assert!(rtt > 0.0, "{what}: no clock exchange: {g}");
    assert!(offset.abs() <= rtt / 2.0 + 0.001, "{what}: offset {offset} µs beyond ± rtt/2 = {} µs", rtt / 2.0);
}

#[test]
fn manifest_errors_name_the_host_and_the_component() {
    let _turn = busy_turn();
    let dir = scratch("hosts-errors");
    let good = std::fs::read_to_string(split_manifest(&dir, "errs", "tcp/127.0.0.1:1", "tcp/127.0.0.1:2")).unwrap();
    let cases: [(&str, &str, &[&str]); 5] = [
        (
            r#"components = ["frame_transform", "admittance", "path_tracker", "ik_solver"]"#,
            r#"components = ["frame_transform", "admittance", "path_tracker", "ik_solver", "sensor"]"#,
            &["hosts.pc.components", "`sensor` is on host `arm` too"],
        ),
        (
            r#"components = ["frame_transform", "admittance", "path_tracker", "ik_solver"]"#,
            r#"components = ["frame_transform", "admittance", "path_tracker"]"#,
            &["`ik_solver` is on no host", "hosts: arm, pc"],
        ),
        (
            r#"components = ["sim", "sensor", "actuator_bridge"]"#,
            r#"components = ["sim", "sensor", "actuator_bridge", "notch"]"#,
            &["hosts.arm.components", "`notch` is not a component"],
        ),
        ("tcp/127.0.0.1:2", "quic/127.0.0.1:2", &["hosts.pc.endpoints", "not `quic`"]),
        ("max_age_ms = 50.0", "max_age_ms = -1.0", &["gateway.max_age_ms"]),
    ];
    for (from, to, want) in cases {
        let m = write(&dir, "bad.toml", &good.replacen(from, to, 1));
        let o = cabwipe(&["launch", m.to_str().unwrap(), "--host", "arm"]);
        assert_ne!(o.status.code(), Some(0), "{to}");
        let e = stderr(&o);
        assert!(!e.contains("panicked"), "{e}");
        for w in want {
            assert!(e.contains(w), "{to}: expected `{w}` in: {e}");
        }
    }
    let m = write(&dir, "good.toml", &good);
    let ms = m.to_str().unwrap();
    for (args, want) in [
        (vec!["launch", ms, "--host", "laptop"], "--host laptop: no such host"),
        (vec!["launch", ms, "--host", "arm", "--lockstep"], "--host with --lockstep"),
        (vec!["launch", "launch/baxter_spiral.toml", "--host", "arm"], "has no [hosts] table"),
    ] {
        let o = cabwipe(&args);
        assert!(matches!(o.status.code(), Some(1 | 2)), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
}

/// The Baxter spiral split as (sim, sensor, actuator bridge) on `arm` and the four computing
/// stages on `pc`, 15 s of it: the arm wipes at its force; the gateways' clock
/// estimates are within their bounds; and an independent zenoh client (the official Python
/// package) joined to the cell receives the exported keys, whose CDR payloads decode with
/// Foxglove's ROS 2 decoder to the messages the arm host recorded.
#[test]
fn the_spiral_split_over_two_hosts_meets_table_i_and_a_python_zenoh_client_reads_it() {
    let _turn = realtime_turn();
    let (dir, arm, m) = loopback_cell("split");
    // And the ROS 2 views on rmw_zenoh's keys, served by the arm host (it has the bridge).
    let text = std::fs::read_to_string(&m).unwrap().replace("[gateway]", "[gateway]\nkeys = \"rmw_zenoh\"");
    std::fs::write(&m, text).unwrap();
    let rec = dir.join("arm.mcap");
    // 15 s of the spiral in real time (its Table I bounds: sim_cli, which lockstep equals); the
    // controller's host outlasts the arm's, so the arm's run ends at its duration, driven to the end.
    let pc_run = launch_host(&m, "pc", &["--duration", "20"]);
    let arm_run = launch_host(&m, "arm", &["--record", rec.to_str().unwrap(), "--duration", "15"]);
    let (captured, ros2_captured) = (dir.join("captured.json"), dir.join("ros2.json"));
    let client = |args: &[&str], out: &Path| {
        python().current_dir(root().join("tests/reference")).arg("zenoh_client.py").args(args).arg(out).spawn().unwrap()
    };
    let ros2_client = client(&["ros2", &arm, "8"], &ros2_captured);
    let listen_client = client(&["listen", &arm, "cabwipe/split/**", "8"], &captured);
    for c in [ros2_client, listen_client] {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "a zenoh client failed");
    }
    let (a, p) = (summary(arm_run, "arm"), summary(pc_run, "pc"));
    assert_wiping(&a, "arm", -10.0);
    for (v, what) in [(&a, "arm"), (&p, "pc")] {
        assert_clock_within_its_bound(v, what);
        for c in v["components"].as_array().unwrap() {
            assert_eq!(c["restarts"], 0, "{what}: {c}");
        }
        let g = &component(v, "gateway")["gateway"];
        assert!(f(g, &["imported"]) > 1000.0 && f(g, &["exported"]) > 1000.0, "{what}: {g}");
    }
    // Where the controller's commands stopped for longer than the watchdog (on loopback: only
    // where this machine ran the pc's stages late), the bridge stopped the arm.
    eprintln!("split: {} gaps in the commands", stops_within_watchdog(&rec, "the split spiral"));
    let o = python()
        .current_dir(root().join("tests/reference"))
        .args(["zenoh_client.py", "compare"])
        .arg(&captured)
        .arg(&rec)
        .arg("cabwipe/split")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let c: Value = serde_json::from_str(&stdout(&o)).unwrap();
    // Exported by the arm (recorded as sent), and imported from the pc (recorded restamped) —
    // but for what the arm's gateway dropped on import (before the pc's clock was measured, or
    // too old), and what zenoh dropped on the way to the arm (the pc's gateway puts express and
    // never blocks: a sample meeting a full queue to one peer is dropped for that peer only —
    // seen under two busy loops, 12 of ~760 commands), which the client, subscribed to the pc
    // directly, still saw. The arm's recording numbers the second as lost before the recorder
    // (gaps in the ik_solver's numbering), so every sample the client saw is accounted for.
    let g = &component(&a, "gateway")["gateway"];
    let dropped = f(g, &["dropped_unsynced"]) + f(g, &["dropped_stale"]) + f(g, &["dropped_overrun"]);
    let channels = &a["recording"]["channels"];
    for (topic, own) in
        [("/wrench/raw", true), ("/joint/state", true), ("/contact/state", false), ("/joint/command", false)]
    {
        let t = &c[topic];
        let n = f(t, &["captured"]);
        assert!(n > 300.0, "{topic}: {c}");
        assert_eq!(f(t, &["undecodable"]) + f(t, &["different"]), 0.0, "{topic}: {t}");
        let on_the_way = f(&channels[topic], &["lost_before_recorder"]);
        eprintln!("split: {topic}: client {t}; lost before the arm's recorder {on_the_way}");
        let (same, excused) = if own {
            (f(t, &["matched"]), 0.0)
        } else {
            (f(t, &["matched"]) + f(t, &["restamped"]), dropped + on_the_way)
        };
        // What matched the recording in value matched the independent encoder's bytes too.
        if f(t, &["matched"]) > 0.0 {
            assert_eq!(f(t, &["bytes_identical"]), f(t, &["matched"]), "{topic}: {t}");
        }
        // The client may see samples the recorder had not started or had stopped for (before its
        // first or after its last of that generation); one missing in between was lost — but
        // most of what the client saw must have been compared.
        let outside = t["missing_outside_recording"].as_f64().unwrap_or(0.0);
        assert!(same > n / 2.0, "{topic}: {t}");
        assert!(
            same >= n - outside - 2.0 - excused,
            "{topic}: {t}; the arm's gateway dropped {dropped}, its recording numbers {on_the_way} as lost before it"
        );
    }
    // What `ros2 topic echo` over rmw_zenoh would subscribe to: the keys with the type names and
    // REP 2011 hashes computed by the client, a publisher token per topic, payloads that decode
    // with the standard definitions, attachments numbered one by one.
    let o = python()
        .current_dir(root().join("tests/reference"))
        .args(["zenoh_client.py", "ros2check"])
        .arg(&ros2_captured)
        .arg(&rec)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let r: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(f(&r, &["node_tokens"]) >= 1.0, "{r}");
    for topic in ["/joint_states", "/tf", "/viz/wrench_s"] {
        let t = &r[topic];
        let n = f(t, &["samples"]);
        assert!(n > 100.0, "{topic}: {r}");
        assert_eq!(t["token"], true, "{topic}: {r}");
        assert_eq!((f(t, &["decoded"]), f(t, &["attachment_ok"])), (n, n), "{topic}: {t}");
        assert!(f(t, &["consecutive"]) >= n - 1.0, "{topic}: {t}");
    }
}

/// The pc's share in a Linux time namespace whose monotonic clock runs 3 s ahead of the arm's
/// (`unshare --time --monotonic 3`, as root): each gateway measures the other's clock 3 s off,
/// with opposite signs, within its own bound (± rtt/2); and the commands the pc stamps on its clock
/// are taken on the arm's, so the arm wipes at its force and the watchdog stops it only where
/// commands were late. (The loopback test's hosts share one clock, where any estimate near 0
/// passes.)
#[test]
fn a_host_whose_clock_is_seconds_ahead_is_measured_and_restamped() {
    let _turn = realtime_turn();
    let probe = Command::new("unshare").args(["--time", "--monotonic", "3", "--fork", "true"]).output();
    assert!(
        probe.as_ref().is_ok_and(|o| o.status.success()),
        "this test needs `unshare --time` (util-linux, Linux ≥ 5.6, as root): {probe:?}"
    );
    let (dir, _, m) = loopback_cell("clock");
    let rec = dir.join("arm.mcap");
    let pc_run = launch_host_in(&["unshare", "--time", "--monotonic", "3", "--fork"], &m, "pc", &["--duration", "16"]);
    let arm_run = launch_host(&m, "arm", &["--record", rec.to_str().unwrap(), "--duration", "12"]);
    let (a, p) = (summary(arm_run, "arm"), summary(pc_run, "pc"));
    assert_wiping(&a, "arm, the pc 3 s ahead", -10.0);
    let clock = |v: &Value| {
        let g = &component(v, "gateway")["gateway"];
        (f(g, &["clock_offset_us"]), f(g, &["clock_rtt_us"]))
    };
    let ((arm_off, arm_rtt), (pc_off, pc_rtt)) = (clock(&a), clock(&p));
    eprintln!("clock: arm sees {arm_off} µs (rtt {arm_rtt}), pc sees {pc_off} µs (rtt {pc_rtt})");
    // Remote minus local: the pc's clock seen from the arm is 3 s ahead, the arm's from the pc behind.
    assert!((arm_off - 3e6).abs() <= arm_rtt / 2.0 + 1.0, "arm: offset {arm_off} µs, rtt {arm_rtt} µs");
    assert!((pc_off + 3e6).abs() <= pc_rtt / 2.0 + 1.0, "pc: offset {pc_off} µs, rtt {pc_rtt} µs");
    // Latencies stay honest: the commands are not taken as 3 s old (nor from the future).
    let g = &component(&a, "gateway")["gateway"];
    assert!(f(g, &["imported"]) > 500.0, "the arm took the pc's commands: {g}");
    assert!(f(g, &["dropped_stale"]) < 0.05 * f(g, &["imported"]), "{g}");
    let lat = f(&a, &["latency_sample_to_bridge", "p50_us"]);
    assert!(lat > 0.0 && lat < 1e6, "sample → bridge p50 {lat} µs across the shifted clock: {a}");
    stops_within_watchdog(&rec, "the pc 3 s ahead");
}

/// Host `pc`'s gateway killed during the run: the arm is stopped within the watchdog, the pc
/// launcher restarts its gateway, the hosts join again and commands resume; then the whole pc
/// share is killed: the arm is stopped within the watchdog and stays stopped, and nothing on
/// the arm host is restarted.
#[test]
fn a_lost_host_stops_the_arm_and_a_returning_gateway_is_joined_again() {
    let _turn = realtime_turn();
    let (dir, _, m) = loopback_cell("faults");
    let rec = dir.join("arm.mcap");
    let pc_run = launch_host(&m, "pc", &[]);
    let arm_run = launch_host(&m, "arm", &["--record", rec.to_str().unwrap(), "--duration", "9"]);
    let gateway = wait_for_child(pc_run.id(), "component gateway");
    std::thread::sleep(Duration::from_millis(3000));
    kill9(gateway);
    std::thread::sleep(Duration::from_millis(3000));
    kill9(pc_run.id());
    let _ = pc_run.wait_with_output();
    let a = summary(arm_run, "arm");
    for c in a["components"].as_array().unwrap() {
        assert_eq!(c["restarts"], 0, "arm: {c}");
    }
    let g = &component(&a, "gateway")["gateway"];
    assert!(f(g, &["peers_lost"]) >= 2.0, "the pc left twice: {g}");
    eprintln!("arm: {} after {} s; {}", a["end"], a["wall_time_s"], g);
    assert!(stops_within_watchdog(&rec, "pc's gateway") >= 1, "no gap between commands: no gateway restart?");
    // After the pc's last command the bridge stops the arm within the watchdog (3 samples; or as
    // soon as this machine ran it after them) and holds it for the rest of the run.
    let cmds = cabwipe_recording::Recording::open(&rec)
        .unwrap()
        .topic::<cabwipe_interfaces::JointVelocityCommand>("/sim/joint_command")
        .unwrap();
    let last = cmds.iter().rposition(|c| !watchdog_stop(&c.msg)).unwrap();
    let seq = cmds[last].msg.header.source_seq;
    let after = &cmds[last + 1..];
    assert!(after.len() > 100, "the arm was held for the rest of the run ({} stops after)", after.len());
    let due = bridge_ran_from(&rec, seq + 4);
    assert!(
        after[0].msg.header.source_seq <= due,
        "first stop at sample {} after the last command at {seq} (due by {due})",
        after[0].msg.header.source_seq
    );
}

/// Two network namespaces joined by a veth pair (and `tc netem` delay 1 ms, loss 1 % where the
/// kernel has it), over UDP: 15 s of the split spiral (the whole run is the loopback test's) stay
/// within the Table I bounds and the clocks are estimated within
/// their bound. Fails, saying what to install, where namespaces cannot be made (not root, no `ip`).
#[test]
fn two_network_namespaces_joined_by_a_veth_pair() {
    let _turn = realtime_turn();
    let net = Netns::new();
    let dir = scratch("hosts-netns");
    let m = split_manifest(&dir, "netns", &format!("udp/{}:7447", net.addr_a), &format!("udp/{}:7448", net.addr_b));
    let exec = |ns: &str, host: &str, duration: &str| {
        launch_host_in(&["ip", "netns", "exec", ns], &m, host, &["--duration", duration])
    };
    // The controller's host outlasts the arm's: the arm's run ends at its duration, driven to the end.
    let pc_run = exec(&net.b, "pc", "18");
    let arm_run = exec(&net.a, "arm", "15");
    let (a, p) = (summary(arm_run, "arm"), summary(pc_run, "pc"));
    eprintln!("netem: {}", if net.netem { "delay 1 ms, loss 1 %" } else { "not in this kernel: a plain veth" });
    assert_eq!(a["end"], "duration reached", "{a}");
    assert!(f(&a, &["contact_duration_s"]) > 5.0, "the wiping was under way: {a}");
    assert!(f(&a, &["tracking_error_mm", "mean"]) <= f(&a, &["paper", "tracking_error_mean_mm"]), "{a}");
    assert!(f(&a, &["tracking_error_mm", "std"]) <= f(&a, &["paper", "tracking_error_std_mm"]), "{a}");
    assert!((f(&a, &["force_z_n", "mean"]) + 10.0).abs() <= 0.3 && f(&a, &["force_z_n", "std"]) <= 1.35, "{a}");
    // How many cycles the arm missed is this machine's real time, not the veth's: printed for
    // BENCHMARKS.md, not judged (NO_MISSED_LIMIT).
    eprintln!("netns: the arm missed {} % of its cycles", a["missed_cycles_pct"]);
    for (v, what) in [(&a, "arm"), (&p, "pc")] {
        assert_clock_within_its_bound(v, what);
    }
}

/// Two namespaces `a`, `b` with a veth pair between them; removed on drop.
struct Netns {
    a: String,
    b: String,
    addr_a: String,
    addr_b: String,
    netem: bool,
}

impl Netns {
    /// Two namespaces and a veth pair between them, or a panic that says what is missing and how
    /// to install it (a test never passes by skipping). The names are the process id's: unique
    /// among live processes (a dead one's leftovers are removed first), and the test removes them
    /// (`Drop`) before it exits.
    fn new() -> Netns {
        let id = std::process::id();
        let (a, b) = (format!("cwa{id}"), format!("cwb{id}"));
        let ip = |args: &[&str]| Command::new("ip").args(args).output().is_ok_and(|o| o.status.success());
        let _ = ip(&["netns", "del", &a]);
        let _ = ip(&["netns", "del", &b]);
        assert!(
            ip(&["netns", "add", &a]),
            "cannot create a network namespace: this test needs root and iproute2 \
             (`apt-get install iproute2`; `.ci/run` installs it)"
        );
        let mut n = Netns {
            a: a.clone(),
            b: b.clone(),
            // Inside the two namespaces only: no other test's addresses can meet them.
            addr_a: "10.201.132.1".into(),
            addr_b: "10.201.132.2".into(),
            netem: false,
        };
        let (va, vb) = (format!("cwva{id}"), format!("cwvb{id}"));
        let ok = ip(&["netns", "add", &b])
            && ip(&["link", "add", &va, "netns", &a, "type", "veth", "peer", "name", &vb, "netns", &b])
            && ip(&["-n", &a, "addr", "add", &format!("{}/24", n.addr_a), "dev", &va])
            && ip(&["-n", &b, "addr", "add", &format!("{}/24", n.addr_b), "dev", &vb])
            && ip(&["-n", &a, "link", "set", &va, "up"])
            && ip(&["-n", &b, "link", "set", &vb, "up"])
            && ip(&["-n", &a, "link", "set", "lo", "up"])
            && ip(&["-n", &b, "link", "set", "lo", "up"]);
        // Dropping `n` (on the panic) removes the namespaces made so far.
        assert!(ok, "the namespaces were made but not a veth pair between them: the kernel needs the veth module");
        let netem = |ns: &str, dev: &str| {
            Command::new("ip")
                .args([
                    "netns", "exec", ns, "tc", "qdisc", "add", "dev", dev, "root", "netem", "delay", "1ms", "loss",
                    "1%",
                ])
                .output()
                .is_ok_and(|o| o.status.success())
        };
        n.netem = netem(&a, &va) && netem(&b, &vb);
        n
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        for ns in [&self.a, &self.b] {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}
