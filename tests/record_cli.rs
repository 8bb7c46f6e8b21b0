//! `launch --record`, `replay` and `report` end to end.
use crate::common::*;
use cabwipe_interfaces::{ForceTwist, JointVelocityCommand, COMMAND_WATCHDOG_STOP};
use cabwipe_recording::Recording;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One recorded lockstep run of the spiral, shared by the tests (57 s simulated in ~3 s), with
/// the launcher's summary.
fn recording() -> &'static (PathBuf, Value) {
    static R: OnceLock<(PathBuf, Value)> = OnceLock::new();
    R.get_or_init(|| {
        let dir = scratch("recording");
        let file = dir.join("spiral.mcap");
        let o = cabwipe(&[
            "launch",
            "launch/baxter_spiral.toml",
            "--lockstep",
            "--record",
            file.to_str().unwrap(),
            "--json",
            "--quiet",
            // The paper's law (a gain change acts on it exactly: see below), on the ideal plant.
            "--set",
            PAPER_IDEAL[0],
            "--set",
            PAPER_IDEAL[1],
        ]);
        let v = json(&o);
        assert!(o.status.success(), "{v}\n{}", stderr(&o));
        (file, v)
    })
}

#[test]
fn every_message_is_recorded_and_the_launch_summary_says_so() {
    let _turn = busy_turn();
    let (file, v) = recording();
    let rec = &v["recording"];
    assert_eq!(rec["closed_cleanly"], true, "{rec}");
    let steps = v["steps"].as_u64().unwrap();
    let channels = rec["channels"].as_object().unwrap();
    // Not vacuous: the graph's channels are there by name, with their counts.
    for topic in ["/wrench/raw", "/joint/state", "/joint/command", "/sim/truth", "/sim/joint_command"] {
        assert!(channels.get(topic).is_some_and(|c| c["received"].is_u64()), "{topic} missing: {rec}");
    }
    for (topic, c) in channels {
        if c.get("received").is_none() {
            continue; // a view channel
        }
        let (rx, wr, inf, lost) = (&c["received"], &c["written"], &c["in_file"], &c["lost_before_recorder"]);
        assert_eq!(rx, wr, "{topic}: received vs written");
        assert_eq!(wr, inf, "{topic}: written vs in the file");
        assert_eq!(lost, 0, "{topic}: a gap in the publisher's numbering");
        assert!(rx.as_u64().unwrap() + 5 >= steps, "{topic}: {rx} messages for {steps} cycles");
    }
    let r = Recording::open(file).unwrap();
    assert!(r.clean);
    assert!(r.attachment_text("manifest.toml").unwrap().contains("[admittance]"));
    assert!(r.attachment_text("robot.urdf").unwrap().contains("<robot"));
}

/// The recording decoded by Foxglove's Python MCAP reader and ROS 2 CDR decoder from the schemas
/// in the file (no cabwipe code): same channels and counts, standard types where they fit, the
/// same values, and the TF tree putting S where the contact state says it is.
#[test]
fn the_ros2_tooling_decodes_every_channel_without_cabwipe() {
    let _turn = busy_turn();
    let (file, _) = recording();
    let o = python().arg(root().join("tests/reference/decode_mcap.py")).arg(file).output().expect("python3");
    assert!(
        o.status.success(),
        "the decoder failed (needs the packages of tests/reference/requirements.txt in target/pydeps, as the README's test command installs them): {}",
        stderr(&o)
    );
    let py: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let r = Recording::open(file).unwrap();
    assert_eq!(py["_profile"], "ros2");
    for (topic, n) in r.counts() {
        assert_eq!(py[&topic]["count"].as_u64(), Some(n), "{topic}");
        assert_eq!(py[&topic]["encoding"], "cdr");
        // Foxglove's encoder, given the decoded values, writes cabwipe's bytes exactly.
        assert_eq!(py[&topic]["reencoded_identical"].as_u64(), Some(n), "{topic}: {}", py[&topic]);
    }
    for (topic, schema) in [
        ("/joint_states", "sensor_msgs/msg/JointState"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/viz/wrench_f", "geometry_msgs/msg/WrenchStamped"),
        ("/viz/twist_motion", "geometry_msgs/msg/TwistStamped"),
        ("/robot_description", "std_msgs/msg/String"),
        ("/tracking/status", "cabwipe_msgs/msg/TrackingStatus"),
    ] {
        assert_eq!(py[topic]["schema"], schema);
    }
    let w = r.topic::<cabwipe_interfaces::RawWrench>("/wrench/raw").unwrap();
    let last = &py["/wrench/raw"]["last"];
    let lw = w.last().unwrap().msg;
    for i in 0..6 {
        assert_eq!(last["wrench"][i].as_f64().unwrap(), lw.wrench[i]);
    }
    assert_eq!(last["header"]["seq"].as_u64().unwrap(), lw.header.seq);
    assert_eq!(last["header"]["origin_wall_ns"].as_u64().unwrap(), lw.header.origin_wall_ns);
    let names: Vec<&str> =
        py["/joint_states"]["first"]["name"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    assert_eq!(names, ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"]);
    let tf = &py["_tf_check"];
    for i in 0..3 {
        let (a, b) = (tf["s_origin_from_tf"][i].as_f64().unwrap(), tf["contact_position_g"][i].as_f64().unwrap());
        assert!((a - b).abs() < 1e-9, "S from TF {a} vs contact state {b}");
    }
    the_coverage_grids_cover_the_spiral(&py);
}

/// The live coverage maps, as the ROS 2 decoder reads the last of each: grids on P (the
/// spiral's plane, z = 0.2 m in G), which cover the spiral's planned disk (radius 10 cm about
/// (0.555, 0.45)) — computed here from the grid's own origin and resolution — with the mean
/// force at the set-point (50 = |f_z| at the set-point).
fn the_coverage_grids_cover_the_spiral(py: &Value) {
    let share_and_mean = |topic: &str| {
        let g = &py[topic]["last"];
        assert_eq!(py[topic]["schema"], "nav_msgs/msg/OccupancyGrid", "{topic}");
        let info = &g["info"];
        let (res, w) = (info["resolution"].as_f64().unwrap(), info["width"].as_u64().unwrap() as usize);
        let o = &info["origin"]["position"];
        let (ox, oy) = (o["x"].as_f64().unwrap(), o["y"].as_f64().unwrap());
        assert!((o["z"].as_f64().unwrap() - 0.2).abs() < 1e-9, "{topic}: on P");
        let data: Vec<i64> = g["data"].as_array().unwrap().iter().map(|v| v.as_i64().unwrap()).collect();
        let (mut inside, mut covered, mut sum) = (0, 0, 0);
        for (i, v) in data.iter().enumerate() {
            let (x, y) = (ox + ((i % w) as f64 + 0.5) * res, oy + ((i / w) as f64 + 0.5) * res);
            if (x - 0.555).hypot(y - 0.45) <= 0.098 {
                inside += 1;
                if *v >= 0 {
                    covered += 1;
                    sum += v;
                }
            }
        }
        assert!(inside > 5000, "{topic}: {inside} cells in the disk");
        (covered as f64 / inside as f64, sum as f64 / covered.max(1) as f64)
    };
    let (share, passes) = share_and_mean("/viz/coverage/passes");
    assert!(share > 0.99, "the planned disk covered: {share}");
    assert!(passes >= 1.0, "{passes}");
    let (_, force) = share_and_mean("/viz/coverage/force");
    assert!((force - 50.0).abs() < 5.0, "mean force {force} (50: at the set-point)");
    // One a second of the wiping phase, and one at the end.
    let n = py["/viz/coverage/passes"]["count"].as_u64().unwrap();
    assert!((40..=60).contains(&n), "{n} grids");
}

fn replay(args: &[&str]) -> (Value, std::process::Output) {
    let (file, _) = recording();
    let mut all = vec!["replay", file.to_str().unwrap()];
    all.extend_from_slice(args);
    all.push("--json");
    let o = cabwipe(&all);
    (json(&o), o)
}

#[test]
fn each_stage_replayed_alone_reproduces_its_recorded_outputs_bit_for_bit() {
    let _turn = busy_turn();
    for stage in ["sensor", "frame_transform", "admittance", "path_tracker", "ik_solver", "actuator_bridge"] {
        let (v, o) = replay(&["--component", stage, "--fast"]);
        assert!(o.status.success(), "{stage}: {v}");
        assert_eq!(v["bit_identical"], true, "{stage}: {v}");
        for (topic, c) in v["channels"].as_object().unwrap() {
            assert!(c["compared"].as_u64().unwrap() > 5000, "{stage} {topic}: {c}");
            assert_eq!(c["identical"], c["compared"], "{stage} {topic}");
        }
    }
}

/// Halving K_z on recorded data (the manifest's −0.03 → −0.015): the admittance law
/// v_z = K_z (f_d − f_z) (eq. 3) predicts every replayed v_z is exactly half the recorded one
/// where neither was saturated; the other axes are untouched.
#[test]
fn a_gain_change_on_recorded_data_changes_exactly_what_the_law_says() {
    let _turn = busy_turn();
    let dir = scratch("gain");
    let out = dir.join("kz.mcap");
    let (v, o) = replay(&[
        "--component",
        "admittance",
        "--fast",
        "--set",
        "admittance.kz=-0.015",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{v}");
    let c = &v["channels"]["/twist/force"];
    assert!(c["differing"].as_u64().unwrap() > 1000, "{c}");
    assert!(c["fields"]["twist[2]"]["max_abs"].as_f64().unwrap() > 0.0);
    assert!(c["fields"].get("twist[0]").is_none() && c["fields"].get("header.seq").is_none(), "{c}");
    let (file, _) = recording();
    let recorded = Recording::open(file).unwrap().topic::<ForceTwist>("/twist/force").unwrap();
    let replayed = Recording::open(&out).unwrap().topic::<ForceTwist>("/twist/force").unwrap();
    assert_eq!(recorded.len(), replayed.len());
    let max_linear = 0.05; // admittance.max_linear (default): |v| is saturated there
    let mut checked = 0;
    for (a, b) in recorded.iter().zip(&replayed) {
        let (va, vb) = (a.msg.twist[2], b.msg.twist[2]);
        if va.abs() < max_linear * 0.99 {
            assert_eq!(vb, 0.5 * va, "halving is exact in binary floating point (message {})", a.index);
            checked += 1;
        }
        for i in [0, 1, 3, 4, 5] {
            assert_eq!(a.msg.twist[i], b.msg.twist[i], "axis {i}");
        }
    }
    assert!(checked > 1000);
}

#[test]
fn a_report_gives_the_table_row_and_the_figures_from_the_recording_alone() {
    let _turn = busy_turn();
    let (file, launched) = recording();
    // Only the recording: copy it where no manifest or URDF is.
    let dir = scratch("report");
    let copy = dir.join("run.mcap");
    std::fs::copy(file, &copy).unwrap();
    let out = dir.join("figs");
    let o = cabwipe(&["report", copy.to_str().unwrap(), "--out", out.to_str().unwrap(), "--json"]);
    let v = json(&o);
    assert!(o.status.success(), "{v}\n{}", stderr(&o));
    for k in ["tracking_error_mm", "force_z_n", "alignment_error_deg", "true_normal_force_n"] {
        assert_eq!(v[k], launched[k], "{k}: the recording holds what the launcher saw live");
    }
    assert_eq!(v["completed"], true);
    for name in ["path_plane", "path_3d", "force_z", "tracking_error", "alignment"] {
        let png = std::fs::read(out.join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{name}");
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{name}");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("![") && md.contains("path_plane.png") && md.contains("| paper |"), "{md}");
}

fn expect_error(args: &[&str], needles: &[&str]) {
    let o = cabwipe(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "{args:?}: `{n}` not in: {e}");
    }
}

#[test]
fn bad_recordings_and_arguments_are_clear_errors() {
    let _turn = busy_turn();
    let (file, _) = recording();
    let f = file.to_str().unwrap();
    let dir = scratch("bad-recordings");
    let garbage = write(&dir, "garbage.mcap", "not an mcap file at all, just text");
    expect_error(&["report", garbage.to_str().unwrap()], &["garbage.mcap", "not an MCAP file"]);
    // A valid MCAP that is not a cabwipe recording.
    let other = dir.join("other.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&other).unwrap())).unwrap();
    w.finish().unwrap();
    drop(w);
    expect_error(
        &["replay", other.to_str().unwrap(), "--component", "admittance"],
        &["other.mcap", "not a cabwipe recording"],
    );
    // Cut to its first 200 B (the magic, the header and the start of the first record).
    let bytes = std::fs::read(file).unwrap();
    let cut = write_bytes(&dir, "cut.mcap", &bytes[..200]);
    expect_error(&["report", cut.to_str().unwrap()], &["cut.mcap"]);
    expect_error(&["replay", f, "--component", "sim"], &["`sim`", "not a stage"]);
    // A replay's own recording holds one stage's outputs only.
    let only = dir.join("only_admittance.mcap");
    let o = cabwipe(&["replay", f, "--component", "admittance", "--fast", "--quiet", "--out", only.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    expect_error(
        &["replay", only.to_str().unwrap(), "--component", "ik_solver"],
        &["only_admittance.mcap", "`ik_solver` is not in the recording"],
    );
    expect_error(&["replay", f, "--component", "nope"], &["`nope`", "not a stage"]);
    expect_error(&["replay", f, "--component", "admittance", "--set", "admittance.kzz=1"], &["admittance.kzz", "kzz"]);
    expect_error(&["replay", f, "--component", "admittance", "--set", "nosuch.x=1"], &["nosuch"]);
    expect_error(&["replay", f, "--component", "admittance", "--set", "kz"], &["key=value"]);
    expect_error(
        &["replay", f, "--component", "admittance", "--set", "admittance.kz=abc"],
        &["admittance.kz", "invalid type"],
    );
    expect_error(&["replay", "/nonexistent/x.mcap", "--component", "admittance"], &["/nonexistent/x.mcap"]);
}

fn write_bytes(dir: &Path, name: &str, b: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, b).unwrap();
    p
}

/// SIGKILL of the recorder mid-run: the run goes on (the recording is not the robot's work),
/// the file keeps every message up to its last complete chunk, and cabwipe reads it, saying so.
#[test]
fn a_killed_recorder_leaves_a_readable_file_and_the_run_goes_on() {
    let _turn = busy_turn();
    let dir = scratch("killed-recorder");
    let file = dir.join("cut.mcap");
    let child = spawn_cabwipe(&[
        "launch",
        "launch/baxter_spiral.toml",
        "--duration",
        "4",
        "--json",
        "--quiet",
        "--record",
        file.to_str().unwrap(),
        NO_MISSED_LIMIT[0],
        NO_MISSED_LIMIT[1],
    ]);
    std::thread::sleep(std::time::Duration::from_millis(2500));
    let pids = children(child.id(), &format!("--out {}", file.display()));
    assert_eq!(pids.len(), 1, "the recorder process");
    kill9(pids[0]);
    let o = child.wait_with_output().unwrap();
    let v = json(&o);
    assert_eq!(v["end"], "duration reached", "{v}");
    assert_eq!(v["recording"]["closed_cleanly"], false, "{v}");
    assert!(v["recording"]["recorder_error"].is_string(), "{v}");
    let r = Recording::open(&file).unwrap();
    assert!(!r.clean && r.problem.is_some());
    let cmds = r.topic::<JointVelocityCommand>("/joint/command").unwrap();
    // Chunks close every 250 ms: at least ~1.5 s of 100 Hz commands survive, in order.
    assert!(cmds.len() > 100, "{} commands", cmds.len());
    assert!(cmds.windows(2).all(|w| w[1].msg.header.seq == w[0].msg.header.seq + 1));
    assert!(cmds.iter().all(|c| c.msg.limited & COMMAND_WATCHDOG_STOP == 0));
    let o = cabwipe(&["report", file.to_str().unwrap(), "--out", dir.join("rep").to_str().unwrap(), "--json"]);
    assert!(stderr(&o).contains("not closed cleanly"), "{}", stderr(&o));
    assert!(dir.join("rep/force_z.png").is_file(), "{}", stderr(&o));
}
