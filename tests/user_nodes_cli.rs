//! User nodes (`[[launch.node]]`): the Rust and Python filter examples between the sensor and
//! frame_transform run the Baxter spiral within its Table I bounds (and filter: the force is
//! smoother than without them); the Python SDK's ctypes layouts round-trip every message type
//! with the Rust structs; bad wiring is named before anything starts; bad nodes are named faults.

use crate::common::*;
use serde_json::Value;
use std::process::Command;

/// `cabwipe` with the test's Python packages (iceoryx2) on the path its Python nodes inherit.
fn cabwipe_py(args: &[&str]) -> std::process::Output {
    let mut c = cabwipe_command();
    c.args(args).current_dir(root()).env("PYTHONPATH", pythonpath(&[]));
    c.output().expect("run cabwipe")
}

fn lockstep_json(manifest: &str) -> Value {
    let o = cabwipe_py(&["launch", manifest, "--lockstep", "--quiet", "--json"]);
    assert!(o.status.success(), "{manifest}: {}\n{}", stdout(&o), stderr(&o));
    json(&o)
}

#[test]
fn rust_and_python_filter_nodes_wipe_the_spiral_within_table_i() {
    let _turn = busy_turn();
    build_example_node();
    let plain = json(&cabwipe(&["sim", "launch/baxter_spiral.toml", "--json", "--no-compare"]));
    let rust = lockstep_json("launch/examples/baxter_spiral_lowpass.toml");
    let py = lockstep_json("launch/examples/baxter_spiral_lowpass_py.toml");
    for (v, what) in [(&rust, "Rust node"), (&py, "Python node")] {
        assert_table_i_bounds(v, what, -10.0);
        // The node is in the path: the force the controller saw through a 30 Hz low-pass is
        // smoother than the sensor's own (0.35 N noise).
        assert!(
            f(v, &["force_z_n", "std"]) < f(&plain, &["force_z_n", "std"]) - 0.02,
            "{what}: s_fz {} vs {} unfiltered",
            f(v, &["force_z_n", "std"]),
            f(&plain, &["force_z_n", "std"])
        );
        // It has an account like a built-in component.
        let c = component(v, "lowpass");
        assert!(c["cpu_s"].as_f64().unwrap() > 0.0 && c["restarts"] == 0, "{what}: {c}");
        assert!(c["input_latency"][0]["count"].as_u64().unwrap() > 1000, "{what}: {c}");
    }
    // The two nodes compute the same filter in the same f64 operations, and lockstep depends on
    // the data only: the two runs are the same run.
    for path in [["tracking_error_mm", "mean"], ["force_z_n", "mean"], ["force_z_n", "std"], ["coverage_pct", ""]] {
        let p: Vec<&str> = path.iter().copied().filter(|s| !s.is_empty()).collect();
        assert_eq!(f(&rust, &p).to_bits(), f(&py, &p).to_bits(), "{p:?}");
    }
}

#[test]
fn cabwipe_graph_draws_the_user_node_in_the_chain() {
    let _turn = busy_turn();
    let o = cabwipe(&["graph", "--dot", "launch/examples/baxter_spiral_lowpass_py.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dot = stdout(&o);
    assert!(dot.contains("\"sensor\" -> \"lowpass\"") && dot.contains("\"lowpass\" -> \"frame_transform\""), "{dot}");
    assert!(!dot.contains("\"sensor\" -> \"frame_transform\""), "the sensor no longer feeds frame_transform: {dot}");
    let v = json(&cabwipe(&["graph", "--json", "launch/examples/baxter_spiral_lowpass_py.toml"]));
    let ft = v["components"].as_array().unwrap().iter().find(|c| c["name"] == "frame_transform").unwrap();
    assert!(
        ft["inputs"].as_array().unwrap().iter().any(|i| i["service"] == "node/lowpass/wrench" && i["port"] == "wrench"),
        "{ft}"
    );
    // The text names the ports a manifest wires by: the node's output as `lowpass.wrench`, and the
    // stage's remapped input `wrench` reading it.
    let o = cabwipe(&["graph", "launch/examples/baxter_spiral_lowpass_py.toml"]);
    let text = stdout(&o);
    let line = |start: &str, has: &str| text.lines().any(|l| l.trim_start().starts_with(start) && l.contains(has));
    assert!(line("out lowpass.wrench", "node/lowpass/wrench") && line("in  wrench", "node/lowpass/wrench"), "{text}");
}

/// The manifest with `extra` appended (a node's table and the remap).
fn with(extra: &str) -> String {
    format!("{}\n{extra}\n", example_manifest_text())
}

const FILTER: &str = "[[launch.node]]\nname = \"notch\"\ncommand = [\"sh\", \"-c\", \"sleep 1\"]\ninputs = { wrench = \"sensor.wrench\" }\noutputs = { wrench = \"RawWrench\" }\n";

#[test]
fn bad_wiring_is_named_with_file_line_and_field_before_anything_starts() {
    let _turn = busy_turn();
    let dir = scratch("bad-wiring");
    let remap = "[launch.components.frame_transform]\ninputs = { wrench = \"notch.wrench\" }\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (
            with(&FILTER.replace("sensor.wrench", "sensor.wrnch")),
            "launch.node[0].inputs",
            "`sensor` has no output `wrnch`",
        ),
        (
            with(&FILTER.replace("sensor.wrench", "camera.wrench")),
            "launch.node[0].inputs",
            "neither a built-in component nor a node",
        ),
        (with(&FILTER.replace("\"RawWrench\"", "\"Wrench\"")), "launch.node[0].outputs", "unknown type `Wrench`"),
        (with(&FILTER.replace("name = \"notch\"", "name = \"admittance\"")), "launch.node[0].name", "built-in"),
        (with(&format!("{FILTER}{}", FILTER)), "launch.node[1].name", "a second node named `notch`"),
        (
            with(&FILTER.replace("command = [\"sh\", \"-c\", \"sleep 1\"]", "command = [\"no-such-program-here\"]")),
            "launch.node[0].command",
            "not a program on PATH",
        ),
        (
            with(&FILTER.replace("inputs =", "python = \"x.py\"\ninputs =")),
            "launch.node[0]",
            "exactly one of `command` and `python`",
        ),
        // frame_transform's wrench from a ContactState output: the wrong type.
        (
            with(&format!(
                "{FILTER}[launch.components.frame_transform]\ninputs = {{ wrench = \"frame_transform.contact\" }}\n"
            )),
            "launch.components.frame_transform.inputs",
            "takes RawWrench but `frame_transform.contact` is ContactState",
        ),
        (
            with(&format!("{FILTER}[launch.components.frame_transform]\ninputs = {{ torque = \"notch.wrench\" }}\n")),
            "launch.components.frame_transform.inputs",
            "no input `torque`",
        ),
        // The filter reads the plant's true wrench, bypassing the sensor: the chain is broken.
        (
            with(&format!("{}{remap}", FILTER.replace("sensor.wrench", "sim.wrench"))),
            "launch.components.frame_transform.inputs.wrench",
            "no longer descends from `sensor.wrench`",
        ),
        // Two nodes feeding each other.
        (
            with(&format!(
                "{}{}",
                FILTER.replace("sensor.wrench", "other.wrench"),
                FILTER.replace("notch", "other").replace("sensor.wrench", "notch.wrench")
            )),
            "launch.node",
            "cycle without a delay",
        ),
    ];
    for (i, (text, field, why)) in cases.iter().enumerate() {
        let m = write(&dir, &format!("m{i}.toml"), text);
        let o = cabwipe(&["validate", m.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {i}: {e}");
        assert!(e.contains(&format!("field `{field}")) && e.contains(why), "case {i}: want `{field}` / {why}: {e}");
        assert!(e.contains(&format!("m{i}.toml:")), "case {i}: names the file and line: {e}");
        assert!(!e.contains("panicked"), "case {i}: {e}");
        let line: usize = e
            .split(&format!("m{i}.toml:"))
            .nth(1)
            .and_then(|r| r.split(':').next())
            .and_then(|l| l.parse().ok())
            .unwrap_or(0);
        assert!(line > 0 && line <= text.lines().count(), "case {i}: line {line}: {e}");
    }
    // A good one validates.
    let m = write(&dir, "good.toml", &with(&format!("{FILTER}{remap}")));
    let o = cabwipe(&["validate", m.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Every word of the message a distinct finite f64 (so a field read at the wrong offset, or with
/// the wrong width, shows), the joint counts valid.
fn pattern<T: Copy>(base: f64) -> T {
    assert_eq!(std::mem::size_of::<T>() % 8, 0);
    // SAFETY: the interface types are plain data (`#[repr(C)]`, integers and floats): any bit
    // pattern is a value, and the words written are within the struct.
    unsafe {
        let mut m: T = std::mem::zeroed();
        let p = &mut m as *mut T as *mut u64;
        for k in 0..std::mem::size_of::<T>() / 8 {
            *p.add(k) = (base + k as f64 * 0.25).to_bits();
        }
        m
    }
}

fn bytes_of<T: Copy>(m: &T) -> &[u8] {
    // SAFETY: reading a plain-data struct's bytes.
    unsafe { std::slice::from_raw_parts(m as *const T as *const u8, std::mem::size_of::<T>()) }
}

#[test]
fn the_python_sdk_layouts_round_trip_every_message_type_with_the_rust_structs() {
    let _turn = busy_turn();
    use cabwipe::nodes::{NodePort, NodeSpec};
    use cabwipe_interfaces::*;
    use cabwipe_recording::Message;
    use cabwipe_runtime::{Graph, Input, Output};
    use std::io::BufRead;

    let graph = Graph::unique();
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    let node = graph.node("roundtrip_test").unwrap();
    let types = cabwipe::nodes::MESSAGE_TYPES;
    let port = |t: &str, dir: &str| NodePort { name: t.into(), service: format!("rt/{t}/{dir}"), ty: t.into() };
    let spec = cabwipe::process::spec_in_graph(
        &NodeSpec {
            name: "roundtrip".into(),
            rate_hz: 100.0,
            inputs: types.iter().map(|t| port(t, "to_py")).collect(),
            outputs: types.iter().map(|t| port(t, "from_py")).collect(),
            params: serde_json::json!({}),
            qos: Default::default(),
        },
        &graph,
    );
    let sdk = cabwipe::sdk::python_dir().unwrap();
    let mut child = KillOnDrop(
        python()
            .arg(root().join("tests/reference/roundtrip_node.py"))
            .env("PYTHONPATH", pythonpath(&[&sdk]))
            .env(cabwipe_runtime::GRAPH_ENV, graph.prefix())
            .env("CABWIPE_NODE", serde_json::to_string(&spec).unwrap())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut lines = std::io::BufReader::new(child.0.stdout.take().unwrap()).lines();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);

    macro_rules! round_trip {
        ($($t:ident),*) => {$({
            let name = stringify!($t);
            let out = Output::<$t>::open(&node, &graph, &format!("rt/{name}/to_py")).unwrap();
            let back = Input::<$t>::open_polled(&node, &graph, &format!("rt/{name}/from_py")).unwrap();
            // Python opens all its ports before it serves: one subscriber here means all are open.
            while out.subscribers() == 0 {
                assert!(std::time::Instant::now() < deadline, "{name}: the Python node did not open its ports");
                assert!(child.0.try_wait().unwrap().is_none(), "the Python node exited");
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            let mut sent: $t = pattern(1000.0 + 100_000.0 * types.iter().position(|t| *t == name).unwrap() as f64);
            fix_counts(&mut sent);
            out.send(sent).unwrap();
            let mut echoed = Vec::new();
            while echoed.is_empty() {
                assert!(std::time::Instant::now() < deadline, "{name}: no echo");
                back.drain(|m| echoed.push(m)).unwrap();
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            assert_eq!(bytes_of(&echoed[0]), bytes_of(&sent), "{name}: the bytes came back changed");
            let line: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
            assert_eq!(line["type"], name);
            assert_eq!(line["size"].as_u64().unwrap() as usize, std::mem::size_of::<$t>(), "{name}: size");
            let mut checked = 0;
            sent.fields(&mut |field, index, value| {
                let got = &line["fields"][field];
                let got = match index { Some(i) => &got[i], None => got };
                let got = got.as_f64().unwrap_or_else(|| panic!("{name}.{field}[{index:?}]: missing in Python: {}", line["fields"]));
                assert_eq!(got, value, "{name}.{field}[{index:?}] as Python reads it");
                checked += 1;
            });
            assert!(checked >= 6, "{name}: {checked} fields");
        })*};
    }
    round_trip!(
        RawWrench,
        JointState,
        JointVelocityCommand,
        ContactState,
        ForceTwist,
        MotionTwist,
        TrackingStatus,
        SimTruth,
        ActuatorStatus
    );
    assert!(child.0.wait().unwrap().success(), "the Python node ends once every type came back");
}

/// A child process killed when the test ends (also when it fails).
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Joint arrays' and contact points' counts within their capacity.
trait FixCounts {
    fn fix(&mut self) {}
}
fn fix_counts<T: FixCounts>(m: &mut T) {
    m.fix()
}
impl FixCounts for cabwipe_interfaces::JointState {
    fn fix(&mut self) {
        self.count = 7;
    }
}
impl FixCounts for cabwipe_interfaces::JointVelocityCommand {
    fn fix(&mut self) {
        self.count = 7;
    }
}
impl FixCounts for cabwipe_interfaces::SimTruth {
    fn fix(&mut self) {
        self.contact_count = 40;
    }
}
impl FixCounts for cabwipe_interfaces::RawWrench {}
impl FixCounts for cabwipe_interfaces::ContactState {}
impl FixCounts for cabwipe_interfaces::ForceTwist {}
impl FixCounts for cabwipe_interfaces::MotionTwist {}
impl FixCounts for cabwipe_interfaces::TrackingStatus {}
impl FixCounts for cabwipe_interfaces::ActuatorStatus {}

/// A Python node `notch` between the sensor and frame_transform, its body `step` (a function
/// of the wrench returning what to publish), and a manifest around it with `launch` settings.
fn python_filter(dir: &std::path::Path, name: &str, body: &str, launch: &str) -> std::path::PathBuf {
    let script = format!("import math\nimport cabwipe_node as cw\nnode = cw.Node.from_env()\n{body}\n");
    write(dir, &format!("{name}.py"), &script);
    let text = with(&format!(
        "[launch]\n{launch}\n[[launch.node]]\nname = \"notch\"\npython = \"{name}.py\"\ninputs = {{ wrench = \"sensor.wrench\" }}\noutputs = {{ wrench = \"RawWrench\" }}\n[launch.components.frame_transform]\ninputs = {{ wrench = \"notch.wrench\" }}\n"
    ));
    write(dir, &format!("{name}.toml"), &text)
}

fn run_json(args: &[&str]) -> (Value, std::process::Output) {
    let o = cabwipe_py(args);
    let v = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| panic!("{}\n{}", stdout(&o), stderr(&o)));
    (v, o)
}

#[test]
fn a_node_that_exits_or_opens_the_wrong_type_fails_for_good_with_its_own_words() {
    let _turn = busy_turn();
    let dir = scratch("bad-nodes");
    let cases = [
        (
            "exits",
            "import sys\nprint('notch: loading the coefficients')\nsys.exit('notch: cannot load the filter coefficients')",
            "cannot load the filter coefficients",
        ),
        (
            "wrongtype",
            "inp = node.input('wrench', cw.RawWrench)\nout = node.output('wrench', cw.ContactState)\nnode.run(inp, lambda w: w, out)",
            "is RawWrench in the manifest, but the node opens it as ContactState",
        ),
    ];
    for (name, body, words) in cases {
        let m = python_filter(&dir, name, body, "max_restarts = 2\nbackoff_ms = 10");
        let logs = dir.join(format!("logs_{name}"));
        let (v, o) = run_json(&[
            "launch",
            m.to_str().unwrap(),
            "--lockstep",
            "--quiet",
            "--json",
            "--log-dir",
            logs.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{name}: {v}");
        // Its output is kept: the run's log folder under --log-dir, the node's file named in the
        // error, every generation's stdout and stderr in it.
        let folder = std::path::PathBuf::from(v["log_dir"].as_str().unwrap());
        assert_eq!(folder.parent(), Some(logs.as_path()), "{name}: {v}");
        let log = std::fs::read_to_string(folder.join("notch.log")).unwrap();
        assert!(v["error"].as_str().unwrap().contains(&folder.join("notch.log").display().to_string()), "{v}");
        for g in 0..3 {
            assert!(log.contains(&format!("--- generation {g}, pid ")), "{name}: {log}");
        }
        assert!(log.contains(words), "{name}: {log}");
        if name == "exits" {
            assert_eq!(log.matches("notch: loading the coefficients").count(), 3, "{log}");
        }
        assert!(folder.join("sensor.log").is_file() && folder.join("sim.log").is_file(), "{name}");
        let c = component(&v, "notch");
        assert_eq!(c["state"], "failed", "{name}: {c}");
        assert_eq!(c["restarts"], 2, "{name}: {c}");
        assert!(
            v["error"].as_str().unwrap().contains("notch") && v["error"].as_str().unwrap().contains(words),
            "{name}: {v}"
        );
        assert_eq!(v["stopped_cleanly"], true, "{name}: {v}");
        // The rest of the graph was not harmed: nobody else restarted or failed.
        for c in v["components"].as_array().unwrap().iter().filter(|c| c["name"] != "notch") {
            assert!(c["restarts"] == 0 && c["state"] == "stopped", "{name}: {c}");
        }
    }
}

#[test]
fn a_node_that_never_publishes_or_publishes_nan_is_found_hung_and_the_arm_stopped() {
    let _turn = realtime_turn();
    let dir = scratch("silent-nodes");
    let cases = [
        // Passes 2 s of samples on (the arm moves towards the surface), then keeps reading but
        // publishes nothing; or publishes NaN.
        ("silent", "def step(w):\n    global n\n    n += 1\n    return w if n <= 200 else 'stop'", None),
        (
            "nan",
            "def step(w):\n    global n\n    n += 1\n    if n > 200:\n        w.wrench[2] = math.nan\n    return w",
            Some("`wrench[2]` is not finite"),
        ),
    ];
    for (name, body, words) in cases {
        let body = format!(
            "n = 0\n{body}\ninp = node.input('wrench', cw.RawWrench)\nout = node.output('wrench', cw.RawWrench)\n\
             def on(_):\n    for w in inp.drain():\n        r = step(w)\n        if r != 'stop':\n            out.send(r, w.header)\n\
             node.serve([inp], on)"
        );
        let m = python_filter(&dir, name, &body, "max_restarts = 1\nbackoff_ms = 10\nstall_timeout_s = 1.0");
        let (m, limit) = (m.to_str().unwrap(), NO_MISSED_LIMIT);
        let (v, o) = run_json(&["launch", m, "--duration", "10", "--quiet", "--json", limit[0], limit[1]]);
        assert_eq!(o.status.code(), Some(1), "{name}: {v}");
        let c = component(&v, "notch");
        assert!(c["hangs"].as_u64().unwrap() >= 1, "{name}: found hung: {c}");
        assert_eq!(c["state"], "failed", "{name}: {c}");
        let err = v["error"].as_str().unwrap_or_default();
        assert!(err.contains("`notch` failed for good") && err.contains("hung"), "{name}: {err}");
        if let Some(w) = words {
            assert!(err.contains(w), "{name}: the node's own words are kept: {err}");
            assert!(c["rejected_inputs"].as_u64().unwrap() > 0, "{name}: counted: {c}");
        }
        // Nothing reached the arm: the bridge's watchdog held it; the built-in stages are fine.
        assert!(v["watchdog_stop_cycles"].as_u64().unwrap() > 0, "{name}: {v}");
        assert_eq!(v["stopped_cleanly"], true, "{name}: {v}");
        for c in v["components"].as_array().unwrap().iter().filter(|c| c["name"] != "notch") {
            assert!(c["restarts"] == 0 && c["hangs"] == 0 && c["state"] == "stopped", "{name}: {c}");
        }
    }
}

#[test]
fn a_user_nodes_output_is_recorded_with_its_schema_and_replays_bit_identical() {
    let _turn = busy_turn();
    let dir = scratch("user-record");
    let rec = dir.join("run.mcap");
    let o = cabwipe_py(&[
        "launch",
        "launch/examples/baxter_spiral_lowpass_py.toml",
        "--lockstep",
        "--quiet",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The independent ROS 2 decoder reads the node's channel from the schema in the file.
    let o = python().arg(root().join("tests/reference/decode_mcap.py")).arg(&rec).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let py: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(py["/node/lowpass/wrench"]["schema"], "cabwipe_msgs/msg/RawWrench");
    assert_eq!(py["/node/lowpass/wrench"]["encoding"], "cdr");
    // Every recorded output is the first-order low-pass of the sensor's samples, computed here.
    let r = cabwipe_recording::Recording::open(&rec).unwrap();
    let raw = r.topic::<cabwipe_interfaces::RawWrench>("/wrench/raw").unwrap();
    let filtered = r.topic::<cabwipe_interfaces::RawWrench>("/node/lowpass/wrench").unwrap();
    assert_eq!(raw.len(), filtered.len());
    let alpha = 1.0 - (-2.0 * std::f64::consts::PI * 30.0 / 100.0f64).exp();
    let mut y = raw[0].msg.wrench;
    for (x, out) in raw.iter().zip(&filtered) {
        for i in 0..6 {
            y[i] += alpha * (x.msg.wrench[i] - y[i]);
        }
        assert_eq!(out.msg.header.source_seq, x.msg.header.source_seq, "lineage kept");
        assert_eq!(out.msg.header.origin_wall_ns, x.msg.header.origin_wall_ns, "lineage kept");
        for i in 0..6 {
            assert!(
                (out.msg.wrench[i] - y[i]).abs() < 1e-12,
                "sample {}: {:?} vs {y:?}",
                x.msg.header.source_seq,
                out.msg.wrench
            );
        }
    }
    assert_eq!(filtered.last().unwrap().msg.header.seq as usize, filtered.len() - 1, "its own numbering");
    // The node re-run alone on its recorded inputs, and the stage after it on the node's outputs.
    for component in ["lowpass", "frame_transform"] {
        let o = cabwipe_py(&["replay", rec.to_str().unwrap(), "--component", component, "--fast", "--json"]);
        assert!(o.status.success(), "{component}: {}\n{}", stdout(&o), stderr(&o));
        let v = json(&o);
        assert_eq!(v["bit_identical"], true, "{component}: {v}");
        let compared: u64 = v["channels"].as_object().unwrap().values().map(|c| c["compared"].as_u64().unwrap()).sum();
        assert!(compared as usize >= raw.len() - 2, "{component}: {v}");
    }
    // A name that is neither a stage nor a node of the recorded graph.
    let o = cabwipe_py(&["replay", rec.to_str().unwrap(), "--component", "notch", "--fast"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("components: sensor") && stderr(&o).contains("lowpass"), "{}", stderr(&o));
}

/// A running graph's Python node swapped, make-before-break, to another cutoff: no cycle lost
/// downstream, and the new generation's outputs follow the new filter.
#[test]
fn a_user_node_is_swapped_with_new_parameters_while_the_graph_runs() {
    let _turn = realtime_turn();
    let dir = scratch("user-swap");
    let rec = dir.join("run.mcap");
    let mut c = cabwipe_command();
    c.args(["launch", "launch/examples/baxter_spiral_lowpass_py.toml", "--duration", "8", "--quiet", "--json"])
        .arg("--record")
        .arg(&rec)
        .args(NO_MISSED_LIMIT)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .env("PYTHONPATH", pythonpath(&[]));
    let child = c.spawn().unwrap();
    let launcher = child.id();
    let graph = graph_of(launcher);
    std::thread::sleep(std::time::Duration::from_secs(3));
    // Only its parameters can be set; anything else is refused and the node keeps running.
    let o = cabwipe(&["swap", "lowpass", "--graph", &graph, "--set", "admittance.kz=-0.01"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("params.<key>=<value>"), "{}", stderr(&o));
    let o = cabwipe(&["swap", "lowpass", "--graph", &graph, "--set", "params.cutoff_hz=10.0", "--json"]);
    let s: Value = serde_json::from_str(&stdout(&o)).unwrap_or(Value::Null);
    assert!(o.status.success() && s["ok"] == true, "{s} {}", stderr(&o));
    assert_eq!(s["new_generation"], 1, "{s}");
    assert!(s["gap_cycles"].as_u64().unwrap() <= 1, "{s}");
    let v = json(&child.wait_with_output().unwrap());
    assert_eq!(v["stopped_cleanly"], true, "{v}");
    // The new generation's filter gain, read off its consecutive outputs: y_k − y_{k−1} =
    // α (x_k − y_{k−1}), α = 1 − exp(−2π·10/100).
    let r = cabwipe_recording::Recording::open(&rec).unwrap();
    let raw = r.topic::<cabwipe_interfaces::RawWrench>("/wrench/raw").unwrap();
    let x: std::collections::HashMap<u64, [f64; 6]> =
        raw.iter().map(|m| (m.msg.header.source_seq, m.msg.wrench)).collect();
    let out = r.topic::<cabwipe_interfaces::RawWrench>("/node/lowpass/wrench").unwrap();
    let new: Vec<_> = out.iter().filter(|m| m.msg.header.generation == 1).map(|m| m.msg).collect();
    assert!(new.len() > 200, "the new generation published {}", new.len());
    let want = 1.0 - (-2.0 * std::f64::consts::PI * 10.0 / 100.0f64).exp();
    let mut checked = 0;
    for w in new.windows(2).filter(|w| w[1].header.source_seq == w[0].header.source_seq + 1) {
        let xk = x[&w[1].header.source_seq][2];
        if (xk - w[0].wrench[2]).abs() > 1e-3 {
            let alpha = (w[1].wrench[2] - w[0].wrench[2]) / (xk - w[0].wrench[2]);
            assert!((alpha - want).abs() < 1e-9, "α = {alpha}, want {want}");
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked}");
}

/// A Python node whose interpreter cannot import `iceoryx2` is refused by `validate` and by
/// `launch` before anything starts, naming the node and the install line; the same interpreter
/// with the package on its path passes. (The interpreter is a stand-in `python3` first on PATH
/// that runs the real one without site-packages, so the package is surely absent.)
#[test]
fn a_python_node_without_iceoryx2_is_refused_before_anything_starts() {
    let _turn = busy_turn();
    let dir = scratch("no_iceoryx2");
    let real = Command::new("python3").args(["-c", "import sys; print(sys.executable)"]).output().unwrap();
    let real = String::from_utf8(real.stdout).unwrap();
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let stand_in = bin.join("python3");
    std::fs::write(&stand_in, format!("#!/bin/sh\nexec {} -S \"$@\"\n", real.trim())).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&stand_in, std::fs::Permissions::from_mode(0o755)).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let run = |args: &[&str], pythonpath: Option<std::ffi::OsString>| {
        let mut c = cabwipe_command();
        c.args(args).current_dir(root()).env("PATH", &path).env_remove("PYTHONPATH");
        if let Some(p) = pythonpath {
            c.env("PYTHONPATH", p);
        }
        c.output().unwrap()
    };
    let m = "launch/examples/baxter_spiral_lowpass_py.toml";
    let ok = run(&["validate", m], Some(pythonpath(&[])));
    assert!(ok.status.success(), "{}", stderr(&ok));
    for args in [&["validate", m][..], &["launch", m, "--lockstep", "--quiet"][..]] {
        let o = run(args, None);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains("`lowpass` is a Python node") && e.contains("No module named 'iceoryx2'"), "{e}");
        assert!(e.contains("pip install iceoryx2==0.10.0"), "{e}");
        assert!(!e.contains("restart") && !e.contains("panicked"), "{e}");
    }
    // `interpreter` names another Python (a virtual environment's, relative to the manifest),
    // which has the package where PATH's python3 does not: validate passes and uses it.
    let venv = dir.join("venv/bin");
    std::fs::create_dir_all(&venv).unwrap();
    let deps = root().join("target/pydeps");
    let py = venv.join("python");
    let script = format!("#!/bin/sh\nPYTHONPATH=\"$PYTHONPATH:{}\" exec {} \"$@\"\n", deps.display(), real.trim());
    std::fs::write(&py, script).unwrap();
    std::fs::set_permissions(&py, std::fs::Permissions::from_mode(0o755)).unwrap();
    let text = std::fs::read_to_string(root().join(m)).unwrap();
    let abs = |rel: &str| format!("{:?}", root().join(rel).display().to_string());
    let text = text.replace("\"../../robots/baxter.urdf\"", &abs("robots/baxter.urdf")).replace(
        "python = \"../../sdk/examples/python/lowpass.py\"",
        &format!("python = {}\ninterpreter = \"venv/bin/python\"", abs("sdk/examples/python/lowpass.py")),
    );
    assert!(text.contains("interpreter = "), "the example's python line moved");
    let with_venv = write(&dir, "venv.toml", &text);
    let o = run(&["validate", with_venv.to_str().unwrap()], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let missing = write(&dir, "no_venv.toml", &text.replace("venv/bin/python", "nosuch/bin/python"));
    let o = run(&["validate", missing.to_str().unwrap()], None);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("interpreter") && stderr(&o).contains("nosuch/bin/python"), "{}", stderr(&o));
}
