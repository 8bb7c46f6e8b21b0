//! The live view (`cabwipe launch --live`) seen by a Foxglove WebSocket client written from the
//! protocol's specification (`tests/reference/live_client.py`, on the `websockets` package, not
//! the server crate's own client), decoding with Foxglove's ROS 2 decoder from the advertised
//! schemas.

use crate::common::*;
use serde_json::Value;

fn client(args: &[&str]) -> std::process::Output {
    python().arg(root().join("tests/reference/live_client.py")).args(args).output().expect("python3")
}

fn client_json(args: &[&str]) -> Value {
    let o = client(args);
    assert!(o.status.success(), "live_client {args:?}: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stdout(&o)))
}

#[test]
fn a_live_client_sees_the_recorded_messages_of_a_lockstep_run() {
    let _turn = busy_turn();
    let dir = scratch("live_lockstep");
    let (rec, seen) = (dir.join("run.mcap"), dir.join("seen.json"));
    let url = format!("127.0.0.1:{}", free_port());
    let launch = spawn_cabwipe(&[
        "launch",
        "launch/baxter_spiral.toml",
        "--lockstep",
        "--quiet",
        "--json",
        "--record",
        rec.to_str().unwrap(),
        "--live",
        &url,
    ]);
    // Until the server closes (the launch ended).
    let o =
        client(&["watch", &format!("ws://{url}"), seen.to_str().unwrap(), "/tf,/viz/wrench_s,/tracking/status", "300"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = launch.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["completed"], true, "{v}");
    let c = client_json(&["compare", seen.to_str().unwrap(), rec.to_str().unwrap()]);
    for topic in ["/tf", "/viz/wrench_s", "/tracking/status"] {
        let t = &c[topic];
        // The whole wiping phase is seconds of lockstep; the client sees a good share of it.
        assert!(t["live"].as_u64().unwrap() > 100, "{topic}: {c}");
        assert_eq!(t["matched"], t["live"], "{topic}: every live message is in the recording, equal: {c}");
        assert_eq!(t["bytes_identical"], t["live"], "{topic}: the bytes are Foxglove's encoder's: {c}");
    }
    let advertised: Vec<&str> = c["_advertised"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
    for t in ["/robot_description", "/joint_states", "/viz/wrench_f", "/contact/state", "/tracking/status"] {
        assert!(advertised.contains(&t), "{t} not advertised: {advertised:?}");
    }
}

#[test]
fn setting_a_parameter_swaps_its_stage_and_a_bad_value_is_refused_by_name() {
    let _rt = realtime_turn();
    let url = format!("127.0.0.1:{}", free_port());
    let launch = spawn_cabwipe(&[
        "launch",
        "launch/baxter_spiral.toml",
        "--duration",
        "12",
        "--quiet",
        "--json",
        "--live",
        &url,
        NO_MISSED_LIMIT[0],
        NO_MISSED_LIMIT[1],
    ]);
    let ws = format!("ws://{url}");
    let good = client_json(&["set", &ws, "admittance.kz", "-0.02"]);
    assert_eq!(good["before"]["admittance.kz"], -0.03, "{good}");
    assert_eq!(good["after"]["admittance.kz"], -0.02, "{good}");
    let status = good["status"].to_string();
    assert!(status.contains("generation 1 replaced 0"), "{good}");
    let bad = client_json(&["set", &ws, "admittance.kz", "\"abc\""]);
    assert_eq!(bad["after"]["admittance.kz"], -0.02, "the value stays: {bad}");
    let s = &bad["status"][0];
    assert_eq!(s["level"], 2, "{bad}");
    assert!(s["message"].as_str().unwrap().contains("kz"), "{bad}");
    let unknown = client_json(&["set", &ws, "nosuch.kz", "1.0"]);
    assert!(unknown["status"].to_string().contains("no swappable component `nosuch`"), "{unknown}");
    // A run stopped by --duration has not finished its pattern: its exit says so (not 0).
    let out = launch.wait_with_output().unwrap();
    let v: Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(v["end"], "duration reached", "{v}");
    // The launcher's own account: the good request swapped, the bad one failed.
    let swaps = v["swaps"].as_array().unwrap();
    let done: Vec<&Value> = swaps.iter().filter(|s| s["ok"] == true).collect();
    assert_eq!(done.len(), 1, "one swap made, the good one: {}", v["swaps"]);
    assert_eq!(done[0]["component"], "admittance", "{}", v["swaps"]);
}

fn missed(v: &Value) -> u64 {
    v["missed_cycles"].as_u64().unwrap_or_else(|| panic!("{v}"))
}

#[test]
fn a_client_that_stops_reading_does_not_slow_the_loop() {
    let _rt = realtime_turn();
    let run = |stalled: bool| -> Value {
        let url = format!("127.0.0.1:{}", free_port());
        let launch = spawn_cabwipe(&[
            "launch",
            "launch/baxter_spiral.toml",
            "--duration",
            "10",
            "--quiet",
            "--json",
            "--live",
            &url,
            NO_MISSED_LIMIT[0],
            NO_MISSED_LIMIT[1],
        ]);
        let staller = stalled.then(|| {
            python()
                .arg(root().join("tests/reference/live_client.py"))
                .args(["stall", &format!("ws://{url}"), "15"])
                .stdout(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        });
        let out = launch.wait_with_output().unwrap();
        if let Some(mut s) = staller {
            let _ = s.kill();
            let o = s.wait_with_output().unwrap();
            assert!(String::from_utf8_lossy(&o.stdout).contains("subscribed"), "the client never subscribed");
        }
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)))
    };
    let alone = run(false);
    let stalled = run(true);
    assert_eq!(stalled["end"], "duration reached", "{stalled}");
    let steps = stalled["steps"].as_u64().unwrap();
    // A loop that waited on the client would miss nearly every cycle once its buffers filled;
    // two runs on CI's shared cores differ by up to a fifth of their cycles (NO_MISSED_LIMIT).
    assert!(
        missed(&stalled) <= 2 * missed(&alone) + steps / 5 + 2,
        "missed {} with a stalled client, {} without, of {steps}",
        missed(&stalled),
        missed(&alone)
    );
}

#[test]
fn a_bad_live_address_is_named() {
    let _turn = busy_turn();
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--live", "127.0.0.1:99999", "--duration", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("127.0.0.1:99999"), "{}", stderr(&o));
    // Taken: a second server on the same port.
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    let o = cabwipe(&["launch", "launch/baxter_spiral.toml", "--live", &addr, "--duration", "1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("live view") && stderr(&o).contains(&addr), "{}", stderr(&o));
    // The manifest's key is checked at load, with its line.
    let text = std::fs::read_to_string(root().join("launch/baxter_spiral.toml")).unwrap();
    let text = match text.find("[launch]") {
        Some(i) => format!("{}[launch]\nlive = \"robot.local:8765\"{}", &text[..i], &text[i + "[launch]".len()..]),
        None => format!("{text}\n[launch]\nlive = \"robot.local:8765\"\n"),
    };
    let dir = scratch("live_manifest");
    let urdf = format!("urdf = {:?}", root().join("robots/baxter.urdf").display().to_string());
    let m = write(&dir, "m.toml", &text.replace("urdf = \"../robots/baxter.urdf\"", &urdf));
    let o = cabwipe(&["validate", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("live") && stderr(&o).contains("robot.local"), "{}", stderr(&o));
    let o = cabwipe(&["live", "--graph", "nosuchgraph_"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("nosuchgraph_"), "{}", stderr(&o));
}

#[test]
fn cabwipe_live_attaches_to_a_running_launch() {
    let _rt = realtime_turn();
    let dir = scratch("live_attach");
    let seen = dir.join("seen.json");
    let (spiral, limit) = ("launch/baxter_spiral.toml", NO_MISSED_LIMIT);
    let launch = spawn_cabwipe(&["launch", spiral, "--duration", "8", "--quiet", "--json", limit[0], limit[1]]);
    let graph = graph_of(launch.id());
    let addr = format!("127.0.0.1:{}", free_port());
    let mut live = spawn_cabwipe(&["live", "--graph", &graph, "--addr", &addr]);
    let o = client(&["watch", &format!("ws://{addr}"), seen.to_str().unwrap(), "/joint_states,/contact/state", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    kill_int(live.id());
    let lo = live.wait().unwrap();
    let _ = launch.wait_with_output().unwrap();
    let got: Value = serde_json::from_str(&std::fs::read_to_string(&seen).unwrap()).unwrap();
    let msgs = got["messages"].as_array().unwrap();
    for t in ["/joint_states", "/contact/state"] {
        // 100 Hz for 3 s, from a view that attached while the robot worked.
        let n = msgs.iter().filter(|m| m["topic"] == t).count();
        assert!(n > 100, "{t}: {n} messages");
    }
    assert!(lo.success(), "cabwipe live ends cleanly on SIGINT: {lo}");
}
