//! `cabwipe replay FILE.mcap --component NAME`: one stage's real process, alone in its own
//! graph, fed the inputs it was fed during the recorded run; its outputs are recorded and
//! compared with the recorded ones.
//!
//! Feeding order. Every output names the inputs it was computed from (sequence numbers), and
//! descends from one sensor sample. The recorded outputs are taken in causal order (by sample,
//! then by the order the stage emits them within a sample); before each one, every input up to
//! those it names is published, in recorded order — so the stage sees each input after the same
//! inputs and outputs as it did in the run. With `--fast` the replayer then waits for the stage's
//! answer before going on (lockstep, as fast as the stage answers); with `--speed X` the inputs
//! are published at their samples' recorded times scaled by 1/X, without waiting.
//!
//! Comparison. Outputs are matched per channel by the sensor sample they descend from (in order
//! within a sample) and compared as CDR bytes: bit-identical or not. Lockstep (`--fast`) replay
//! with unchanged parameters is bit-identical; at recorded timing a stage may skip stale inputs
//! as in any run (the IK solves only the newest pair), which then shows as differences.
//! Fields that are clock readings are not compared (the sensor's acquisition time
//! `header.origin_wall_ns`, the bridge's `latency_ns`), nor the actuator bridge's deadline stops
//! (`COMMAND_DEADLINE_STOP`: sent because the wall clock ran, not because of the data).

// The libraries below, by the names this crate's modules use.
use cabwipe_config::{derived, manifest, nodes};
use cabwipe_graph::topology;

mod feeding;
mod ports;

use crate::manifest::Restart;
use crate::topology::Component;
use anyhow::{bail, Context, Result};
use cabwipe_launcher::process::{signal, spawn, Planned, SpawnOptions};
use cabwipe_recording::{topic_of, RecordingInfo, Writer};
use cabwipe_runtime::Graph;
use feeding::Counts;
use ports::{ports, ChannelReport, FieldDiff, REPLAYABLE};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// What a replay is asked to do (`cabwipe replay`'s options, `cmd/replay.rs`).
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// A recording made with `cabwipe launch --record`.
    pub file: PathBuf,
    /// The stage to re-run: sensor, frame_transform, admittance, path_tracker, ik_solver,
    /// actuator_bridge.
    pub component: String,
    /// Change a manifest parameter for the replay (repeatable), e.g. `admittance.kz=-0.05`.
    pub sets: Vec<String>,
    /// Publish the inputs at their recorded timing, this many times faster (default 1).
    pub speed: Option<f64>,
    /// Lockstep: each input as soon as the stage has answered the previous ones.
    pub fast: bool,
    /// Record the replayed stage's outputs to this MCAP file.
    pub out: Option<PathBuf>,
    /// Print the result as one JSON object.
    pub json: bool,
    /// No progress bar.
    pub quiet: bool,
}

pub fn run(a: &ReplayOptions) -> Result<ExitCode> {
    let (stage, rec) = open(a)?;
    let dir = cabwipe_launcher::tempdir::TempDir::new("replay")?;
    // The replayed component sleeps on wait sets: the feeds publish without ringing inboxes.
    let mut sets = vec!["launch.wakeup=\"wait-set\"".to_string()];
    sets.extend(a.sets.iter().cloned());
    let m = crate::derived::manifest(&rec, &sets, &dir.0)?;
    if let Some(stage) = stage {
        refuse_devices(stage, &m, &a.file)?;
    }
    let user = match stage {
        Some(_) => None,
        None => Some(user_node(a, &m, &rec)?),
    };
    let seed: u64 =
        rec.metadata[cabwipe_recording::META_RUN].get("seed").and_then(|s| s.parse().ok()).unwrap_or(m.raw.run.seed);

    let graph = Graph::unique();
    // Declared before the node and the ports: dropped after them, on every way out.
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    let node = graph.node("replay")?;
    let (feeds, mut sinks) = match (stage, &user) {
        (Some(stage), _) => ports(stage, &m, &node, &graph, &rec)?,
        (None, Some(u)) => ports::user_ports(u, &node, &graph, &rec)?,
        (None, None) => unreachable!("a stage or a user node"),
    };
    let mut expected = Vec::new();
    for (i, s) in sinks.iter().enumerate() {
        s.expected(i, &mut expected);
    }
    expected.sort_by_key(|e| (e.sample, e.rank, e.index));
    let total_inputs: usize = feeds.iter().map(|f| f.len()).sum();

    let mut proc_ = start_component(stage, user.as_ref(), &m, &graph, seed, &feeds)?;
    let (pid, name) = (proc_.child.id(), proc_.name.clone());
    let bar = progress_bar(a, expected.len(), &name);
    let mut counts = Counts::default();
    let start = Instant::now();
    let result = if a.fast {
        feeding::fast(&feeds, &mut sinks, &expected, &mut proc_, &bar, &mut counts)
    } else {
        feeding::timed(&feeds, &mut sinks, a.speed.unwrap_or(1.0), &bar, start)
    }
    .and_then(|_| feeding::last_answers(&mut sinks));
    let wall = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    signal(pid, libc::SIGTERM);
    let _ = proc_.child.wait();
    drop(feeds);
    graph.release();
    result?;

    let mut channels = BTreeMap::new();
    let mut all_identical = true;
    for s in &sinks {
        let r = s.compare();
        // Extra outputs (answers to inputs whose answers the recording does not have, e.g. at
        // its end) are reported, not held against the replay.
        all_identical &= r.differing == 0 && r.missing == 0;
        channels.insert(topic_of(s.service()), r);
    }
    if let Some(out) = &a.out {
        write_out(out, a, &rec, &m, &name, &sinks)?;
    }
    let recorded_s = {
        let t: Vec<u64> = expected.iter().map(|e| e.sample).collect();
        let period = 1.0 / m.raw.run.rate_hz;
        (t.iter().max().copied().unwrap_or(0) - t.iter().min().copied().unwrap_or(0)) as f64 * period
    };
    let v = serde_json::json!({
        "file": a.file.display().to_string(),
        "recording_closed_cleanly": rec.clean,
        "component": name,
        "mode": if a.fast { "fast".to_string() } else { format!("speed {}", a.speed.unwrap_or(1.0)) },
        "sets": a.sets,
        "inputs_published": total_inputs,
        "unresolved_inputs": counts.unresolved,
        "unreplayable_outputs": counts.unreplayable,
        "inputs_not_published": counts.unpublished,
        "bit_identical": all_identical,
        "channels": channels,
        "wall_time_s": wall,
        "recorded_time_s": recorded_s,
        "speedup": recorded_s / wall.max(1e-9),
        "out": a.out.as_ref().map(|p| p.display().to_string()),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_result(&v, &channels);
    }
    // Bit identity is what lockstep replay guarantees; at recorded timing the stage may, as in any
    // run, skip stale inputs, and the report says what that changed.
    Ok(if a.sets.is_empty() && a.fast && !all_identical { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// The replayed stage's (or user node's) own process, alone in `graph`, once its subscribers
/// are connected to every feed.
fn start_component(
    stage: Option<Component>,
    user: Option<&crate::nodes::UserNode>,
    m: &crate::manifest::Manifest,
    graph: &Graph,
    seed: u64,
    feeds: &[Box<dyn ports::Feed>],
) -> Result<feeding::Replayed> {
    let planned = Planned {
        node: match (stage, user) {
            (Some(stage), _) => cabwipe_launcher::process::Node::Stage(stage),
            (None, u) => cabwipe_launcher::process::Node::User(std::sync::Arc::new(u.cloned().expect("a user node"))),
        },
        command: user.map(|u| u.command.clone()),
        restart: Restart::Never,
        max_restarts: 0,
        backoff_ms: 0,
    };
    let opts = SpawnOptions::alone(&m.path, graph, seed);
    let (child, last_error) = spawn(&planned, &opts, 0, None)?;
    let pid = child.id();
    let name = planned.name().to_string();
    let mut proc_ = feeding::Replayed { name: name.clone(), child, last_error };
    // Ready when its subscribers are connected to every feed.
    let t0 = Instant::now();
    while feeds.iter().any(|f| f.subscribers() == 0) {
        if let Some(e) = proc_.died() {
            bail!(e);
        }
        if t0.elapsed() > Duration::from_secs(10) {
            signal(pid, libc::SIGKILL);
            bail!("component `{name}` did not subscribe to its inputs within 10 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(20));

    Ok(proc_)
}

/// The replay's progress, by outputs compared (hidden with --quiet or --json).
fn progress_bar(a: &ReplayOptions, outputs: usize, name: &str) -> indicatif::ProgressBar {
    if a.quiet || a.json {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(outputs as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("replay {prefix} [{bar:40}] {pos}/{len} outputs {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b.set_prefix(name.to_string());
        b
    }
}

/// The recorded manifest's user node named by `--component`, with its services in the recording.
fn user_node(
    a: &ReplayOptions,
    m: &crate::manifest::Manifest,
    rec: &cabwipe_recording::Recording,
) -> Result<crate::nodes::UserNode> {
    let names: Vec<&str> = REPLAYABLE.iter().map(|s| s.name()).chain(m.nodes.iter().map(|u| u.name())).collect();
    let u = m.nodes.iter().find(|u| u.name() == a.component).with_context(|| {
        format!(
            "--component `{}`: not a stage nor a node of the recorded graph (components: {})",
            a.component,
            names.join(", ")
        )
    })?;
    let counts = rec.counts();
    for p in u.spec.inputs.iter().chain(&u.spec.outputs) {
        if counts.get(&topic_of(&p.service)).copied().unwrap_or(0) == 0 {
            bail!(
                "{}: node `{}` is not in the recording (no messages on {})",
                a.file.display(),
                u.name(),
                topic_of(&p.service)
            );
        }
    }
    Ok(u.clone())
}

/// The component named and the arguments checked; the recording opened, with the stage in it
/// (`None`: not a built-in stage; a user node of the recorded manifest, looked up once it is loaded).
fn open(a: &ReplayOptions) -> Result<(Option<Component>, cabwipe_recording::Recording)> {
    let stage = Component::from_name(&a.component).filter(|s| REPLAYABLE.contains(s));
    if stage.is_none() && Component::from_name(&a.component).is_some() {
        let names: Vec<&str> = REPLAYABLE.iter().map(|s| s.name()).collect();
        bail!(
            "--component `{}`: not a stage that can be replayed (stages: {}, or a user node)",
            a.component,
            names.join(", ")
        );
    }
    if let Some(s) = a.speed {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--speed {s}: must be a positive number");
        }
    }
    if let Some(out) = &a.out {
        if same_file(out, &a.file) {
            bail!("--out {}: that is the recording being replayed; write the replay elsewhere", out.display());
        }
    }
    let rec = crate::derived::open(&a.file)?;
    let counts = rec.counts();
    for (service, _) in stage.iter().flat_map(|s| s.inputs().into_iter().chain(s.outputs())) {
        if counts.get(&topic_of(service)).copied().unwrap_or(0) == 0 {
            bail!(
                "{}: component `{}` is not in the recording (no messages on {})",
                a.file.display(),
                a.component,
                topic_of(service)
            );
        }
    }
    Ok((stage, rec))
}

/// The replayed stage's outputs as a recording of their own, with the manifest they ran with.
fn write_out(
    out: &std::path::Path,
    a: &ReplayOptions,
    rec: &cabwipe_recording::Recording,
    m: &crate::manifest::Manifest,
    name: &str,
    sinks: &[Box<dyn ports::Sink>],
) -> Result<()> {
    let mut run = rec.metadata[cabwipe_recording::META_RUN].clone();
    run.insert("replay_of".into(), a.file.display().to_string());
    run.insert("component".into(), name.into());
    run.insert("sets".into(), a.sets.join(" "));
    let info = RecordingInfo {
        manifest_text: std::fs::read_to_string(&m.path)?,
        urdf_text: rec.attachment_text(cabwipe_recording::ATTACH_URDF)?,
        run,
    };
    let mut w = Writer::create(out, &info)?;
    for s in sinks {
        s.write(&mut w)?;
    }
    w.finish(BTreeMap::new())?;
    Ok(())
}

/// A stage that talked to a device in the run (a Net F/T box, a Dynamixel bus, a UR arm, a
/// Baxter) cannot be re-run
/// without it: said at once, with what can be replayed instead.
fn refuse_devices(stage: Component, m: &crate::manifest::Manifest, file: &std::path::Path) -> Result<()> {
    let r = &m.raw;
    let device = match stage {
        Component::Sensor if r.sensor.backend == "netft" => Some("read a Net F/T box"),
        Component::ActuatorBridge if r.actuator_bridge.backend == "dynamixel" => Some("drove a Dynamixel bus"),
        Component::Sensor if r.sensor.backend == "ur_rtde" => Some("read a UR wrist sensor"),
        Component::ActuatorBridge if r.actuator_bridge.backend == "ur_rtde" => Some("drove a UR arm"),
        Component::ActuatorBridge if r.actuator_bridge.backend == "baxter" => Some("drove a Baxter"),
        Component::ActuatorBridge if r.actuator_bridge.backend == "ros2" => Some("drove a ROS 2 arm"),
        Component::Sensor if r.sensor.backend == "ros1_wrench" => Some("read a ROS wrench topic"),
        Component::Sensor if r.sensor.backend == "ros2_wrench" => Some("read a ROS 2 wrench topic"),
        _ => None,
    };
    if let Some(what) = device {
        bail!(
            "{}: `{}` {what} in this run, and a replay cannot reach the device; replay the stages after it \
             (their recorded inputs stand in for it), or re-run with `--set {}.backend=\"sim\"` to compare \
             against the simulated one",
            file.display(),
            stage.name(),
            stage.name()
        );
    }
    Ok(())
}

/// Whether two paths name the same file (also through links): an `--out` must not overwrite the
/// recording it is made from.
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

fn print_result(v: &serde_json::Value, channels: &BTreeMap<String, ChannelReport>) {
    println!(
        "replay of {} from {} ({}): {:.1} s of recording in {:.2} s ({:.0}x)",
        v["component"].as_str().unwrap_or(""),
        v["file"].as_str().unwrap_or(""),
        v["mode"].as_str().unwrap_or(""),
        v["recorded_time_s"].as_f64().unwrap_or(0.0),
        v["wall_time_s"].as_f64().unwrap_or(0.0),
        v["speedup"].as_f64().unwrap_or(0.0)
    );
    for (topic, r) in channels {
        println!(
            "  {topic:<20} compared {:>6}  identical {:>6}  differing {:>6}  missing {:>4}  extra {:>4}{}",
            r.compared,
            r.identical,
            r.differing,
            r.missing,
            r.extra,
            if r.unreplayable > 0 {
                format!("  not replayable (inputs cut off) {}", r.unreplayable)
            } else {
                String::new()
            }
        );
        let mut f: Vec<(&String, &FieldDiff)> = r.fields.iter().collect();
        f.sort_by(|a, b| b.1.max_abs.total_cmp(&a.1.max_abs));
        for (name, d) in f.iter().take(8) {
            println!("      {name:<28} max {:.3e}  rms {:.3e}  ({} messages)", d.max_abs, d.rms, d.differing);
        }
    }
    if v["bit_identical"].as_bool() == Some(true) {
        println!("  every compared output is bit-identical to the recording");
    }
}
