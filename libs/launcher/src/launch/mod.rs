//! `cabwipe launch`, `cabwipe validate`, `cabwipe graph`: the process graph.
//!
//! The launcher validates the manifest and the wiring, starts every component as its own process
//! in an isolated iceoryx2 graph, supervises them (restart with exponential backoff, dead-node
//! clean-up, a live status table), watches the graph's messages for the run's metrics, and stops
//! the graph in order — actuator bridge first, so the robot is commanded to zero velocity before
//! anything else goes. Children die with the launcher (PR_SET_PDEATHSIG), even if it is killed.

#[cfg(test)]
mod manifest_tests;
mod monitor;
mod run;
mod spawn;
mod status;
mod summary;
mod supervisor;
mod swap;
use crate::logs::{verbose_env, RunLogs};
use crate::manifest::{Manifest, Restart};
use crate::metrics::{GraphMetrics, Metrics, Stats};
pub use crate::process::{signal, spawn, Node, Planned, SpawnOptions};
use crate::topology::Component;
pub use cabwipe_config::plan::plan;
use spawn::{start_all, stop_all};
use summary::*;
use supervisor::{kill_hung, supervise, Proc, State};
use swap::*;

use anyhow::{bail, Result};
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use cabwipe_runtime::{CallbackProgression, Graph, Input};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ExitCode};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What a launch is asked to do (`cabwipe launch`'s options, `cmd/launch.rs`).
#[derive(Debug, Clone, Default)]
pub struct LaunchOptions {
    /// The manifest (TOML).
    pub manifest: PathBuf,
    /// Stop after this many seconds (wall clock) even if the pattern is not finished.
    pub duration: Option<f64>,
    /// Print the summary as one JSON object.
    pub json: bool,
    /// Simulation only: the plant advances one control period per answered sample instead of in
    /// real time (as fast as the graph computes; reproduces `cabwipe sim`).
    pub lockstep: bool,
    /// Seed of the simulated sensor noise (default: the manifest's).
    pub seed: Option<u64>,
    /// No live status table.
    pub quiet: bool,
    /// Record every service of the graph to this MCAP file (a recorder component).
    pub record: Option<PathBuf>,
    /// Carry the data over Unix-domain sockets, serialized (CDR), instead of iceoryx2 shared
    /// memory — the usual alternative, for `cabwipe bench` to compare with.
    pub unix_sockets: bool,
    /// Passive observers of every service (`cabwipe observe`), for `cabwipe bench`.
    pub observers: usize,
    /// Bytes per cycle of the large stream from the sensor to observer 0 (`crate::payload`).
    pub payload_bytes: usize,
    /// Serve the run to Foxglove on this address (the live view; overrides `[launch] live`).
    pub live: Option<String>,
    /// Offer the standard ROS 2 views on this DDS domain (overrides `[launch] ros2`'s).
    pub ros2: Option<u16>,
    /// Start only this host's share of a `[hosts]` graph, with its gateway (`crate::hosts`).
    pub host: Option<String>,
    /// `--set key=value` overrides of the manifest for this run.
    pub sets: Vec<String>,
    /// Real hardware: start without asking.
    pub yes: bool,
    /// Halve the tangential and the approach speed (a first run on a real cell).
    pub first_contact: bool,
    /// Where the run's log folder goes (`crate::logs`; default `$CABWIPE_LOG_DIR`, else the
    /// XDG state folder).
    pub log_dir: Option<PathBuf>,
    /// Stream every process's output to this one's stderr as `[name] line`, besides its log.
    pub verbose: bool,
}

/// `cabwipe observe` × `n`, in the graph (not supervised: they are not in the data path).
fn spawn_observers(
    n: usize,
    payload_bytes: usize,
    graph: &Graph,
    uds_dir: Option<&std::path::Path>,
) -> Result<Vec<std::process::Child>> {
    (0..n)
        .map(|i| {
            let mut c = std::process::Command::new(std::env::current_exe()?);
            c.args(["observe", "--index", &i.to_string()]);
            if let Some(d) = uds_dir {
                c.arg("--uds-dir").arg(d);
            }
            crate::process::graph_env(&mut c, graph);
            crate::process::die_with_parent(&mut c);
            // Their counts at exit are the bench's figures: stderr stays the launcher's.
            c.env(crate::payload::PAYLOAD_ENV, payload_bytes.to_string())
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::null());
            c.spawn().map_err(|e| anyhow::anyhow!("cannot start observer {i}: {e}"))
        })
        .collect()
}

/// The manifest a launch runs: the file, or with `--set` / `--first-contact` a copy with those
/// applied (in a scratch folder that lives as long as the returned guard).
fn manifest_as_run(a: &LaunchOptions) -> Result<(Manifest, Option<crate::tempdir::TempDir>)> {
    let (m, derived) = cabwipe_config::derived::load_with_sets(&a.manifest, &a.sets)?;
    if !a.first_contact {
        return Ok((m, derived));
    }
    // Halved from the values as set (defaults included), then the copy written once more.
    let t = &m.raw.path_tracker;
    let (cv, approach) = (t.cv / 2.0, t.approach_speed / 2.0);
    eprintln!(
        "first contact: path_tracker.cv {} → {cv} m/s, approach_speed {} → {approach} m/s",
        t.cv, t.approach_speed
    );
    let mut sets = a.sets.clone();
    sets.push(format!("path_tracker.cv={cv:?}"));
    sets.push(format!("path_tracker.approach_speed={approach:?}"));
    cabwipe_config::derived::load_with_sets(&a.manifest, &sets)
}

/// The components this launch starts: the whole graph, or with `--host` that host's share and
/// its gateway (restarted like a stage; never judged hung, as what it imports stops when another
/// host does).
fn local_share(m: &Manifest, planned: Vec<Planned>, a: &LaunchOptions) -> Result<Vec<Planned>> {
    let Some(host) = &a.host else { return Ok(planned) };
    if a.lockstep {
        bail!("--host with --lockstep: a graph across hosts runs in real time (the plant cannot wait for another machine's answer)");
    }
    if a.unix_sockets || a.observers > 0 {
        bail!("--host: the gateway joins iceoryx2 graphs (not with --unix-sockets or --observers)");
    }
    let share = crate::hosts::share(m, &planned, host)?;
    let l = &m.raw.launch;
    let mut local: Vec<Planned> =
        planned.into_iter().filter(|p| share.components.iter().any(|c| c == p.name())).collect();
    local.push(Planned {
        node: Node::Stage(Component::Gateway),
        command: None,
        restart: l.restart,
        max_restarts: l.max_restarts,
        backoff_ms: l.backoff_ms,
    });
    Ok(local)
}

/// Which of the components that drive devices run on this host.
#[derive(Debug, Clone, Copy)]
pub struct Here {
    pub sensor: bool,
    pub bridge: bool,
}

/// The check of every real device this host's share drives, before anything starts: handed in
/// by the CLI, which links the components (the launcher does not).
pub type Preflight = fn(&Manifest, Here) -> Result<()>;

pub fn launch(a: &LaunchOptions, preflight: Preflight) -> Result<ExitCode> {
    // The manifest as run (with --set and --first-contact: a derived file kept for the run).
    let (m, _derived) = manifest_as_run(a)?;
    let whole = plan(&m)?;
    let graph_has_sim = whole.iter().any(|p| p.is(Component::Sim));
    let planned = local_share(&m, whole, a)?;
    let here = |c: Component| planned.iter().any(|p| p.is(c));
    // A real device that does not answer is known before anything starts.
    let local_bridge = here(Component::ActuatorBridge);
    preflight(&m, Here { sensor: here(Component::Sensor), bridge: local_bridge })?;
    crate::sdk::check_python_nodes(&m, planned.iter().filter_map(|p| p.user()))?;
    crate::hardware::confirm(&m, a.lockstep, a.yes, local_bridge)?;
    check_options(a, &m)?;
    let graph = Graph::unique().with_lossless(a.lockstep).with_extra_readers(a.observers);
    // Declared before the node and the ports: on any way out — a component that cannot be
    // started, an error, a panic — they are dropped first and then the graph's files removed.
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    let node = graph.node("launcher")?;
    let uds = if a.unix_sockets { Some(crate::tempdir::TempDir::new("uds")?) } else { None };
    let transport = match &uds {
        Some(d) => crate::transport::Transport::UnixSockets(d.0.clone()),
        None => crate::transport::Transport::Iceoryx2,
    };
    let ports = crate::transport::Ports {
        node: &node,
        graph: &graph,
        transport: &transport,
        me: "launcher",
        inbox: None,
        remap: Vec::new(),
    };
    // The monitor: the launcher's own subscribers (it is not in the data path).
    let user_outputs: Vec<(String, String)> =
        m.nodes.iter().flat_map(|u| u.spec.outputs.iter().map(|o| (o.service.clone(), o.ty.clone()))).collect();
    let monitor = monitor::Monitor::open(&ports, &user_outputs)?;
    let stats_in = Input::<ComponentStats>::open_polled(&node, &graph, COMPONENT_STATS)?;
    let control = cabwipe_runtime::ControlServer::open(&node)?;
    let _announced = announce(&m, &graph)?;
    let mut procs: Vec<Proc> = Vec::new();
    let start = Instant::now();
    let logs = Arc::new(RunLogs::create(&m.raw.run.name, a.log_dir.as_deref(), a.verbose || verbose_env())?);
    let opts = spawn_options(a, &m, &planned, &graph, uds.as_ref(), &logs);
    let gm = GraphMetrics::new(&m, graph_has_sim)?;
    let mut live = start_live(a, &m, &graph, uds.is_some(), &logs)?;
    let mut ros2_views = start_ros2_views(a, &m, &graph, uds.is_some(), &logs)?;
    start_all(&planned, &opts, &graph, &node, a.lockstep, a.record.is_some(), &mut procs)?;
    let mut observers = spawn_observers(a.observers, a.payload_bytes, &graph, opts.uds_dir.as_deref())?;

    let ends = run::Ends { manifest: &m, args: a, opts: &opts, graph: &graph, start };
    let mut r = run::Run::new(&ends, gm, &procs);
    let ws = graph.waitset()?;
    let _tick = ws
        .attach_interval(Duration::from_millis(10))
        .map_err(|e| cabwipe_runtime::RuntimeError::wait_set("attach the launcher's interval", e))?;
    let result = cabwipe_runtime::run_waitset(&ws, |_| {
        if r.tick(&ends, &monitor, &stats_in, &control, &mut procs) {
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    if result.is_err() || !r.finished {
        r.end_reason = "interrupted";
    }
    r.swaps.finish();
    let stopped_cleanly = stop_all(&mut procs);
    stop_extras(live.as_mut(), &mut observers);
    stop_extras(ros2_views.as_mut(), &mut []);
    // The components' last accounts, sent as they stopped.
    let _ = stats_in.drain(|s| {
        r.accounts.insert(s);
    });
    drop(_tick);
    drop((ws, monitor, control, stats_in));
    drop(node);
    graph.release();
    let run::Run { gm, lat, actuator, accounts, swaps, fatal, recorder_error, end_reason, .. } = r;

    report(
        &m,
        a,
        &procs,
        run::Ended { gm, lat, actuator, accounts, swaps, fatal, recorder_error, end_reason },
        stopped_cleanly,
        start,
        &logs,
    )
}

/// How every component of this launch is started.
fn spawn_options<'a>(
    a: &LaunchOptions,
    m: &'a Manifest,
    planned: &[Planned],
    graph: &'a Graph,
    uds: Option<&crate::tempdir::TempDir>,
    logs: &Arc<RunLogs>,
) -> SpawnOptions<'a> {
    SpawnOptions {
        manifest: &m.path,
        graph,
        seed: a.seed,
        lockstep: a.lockstep,
        rt_priority: m.raw.launch.realtime_priority as i32,
        cpus: m.raw.launch.cpus.clone(),
        record: a.record.clone(),
        uds_dir: uds.map(|d| d.0.clone()),
        lockstep_peers: planned
            .iter()
            // User nodes say ready through their SDK; a replaced stage's program need not.
            .filter(|p| !p.is(Component::Sim) && (p.command.is_none() || p.user().is_some()))
            .map(|p| p.name().to_string())
            .chain(a.record.as_ref().map(|_| "recorder".to_string()))
            .collect(),
        observers: a.observers,
        payload_bytes: a.payload_bytes,
        host: a.host.clone(),
        logs: Some(logs.clone()),
    }
}

/// The live view (`--live`, or `[launch] live`), a child of its own beside the graph.
fn start_live(
    a: &LaunchOptions,
    m: &Manifest,
    graph: &Graph,
    unix_sockets: bool,
    logs: &RunLogs,
) -> Result<Option<Child>> {
    let live_addr = a.live.clone().or_else(|| m.raw.launch.live.clone());
    Ok(match &live_addr {
        Some(_) if unix_sockets => bail!("--live watches the graph over iceoryx2: not with --unix-sockets"),
        Some(addr) => {
            let (child, url) = spawn::start_live(addr, &m.path, graph, logs)?;
            eprintln!(
                "live view: {url} (Foxglove: Open connection → Foxglove WebSocket; layout docs/foxglove/cabwipe.json)"
            );
            Some(child)
        }
        None => None,
    })
}

/// The ROS 2 views on DDS (`--ros2 N`, or `[launch] ros2`), a child of its own beside the graph.
fn start_ros2_views(
    a: &LaunchOptions,
    m: &Manifest,
    graph: &Graph,
    unix_sockets: bool,
    logs: &RunLogs,
) -> Result<Option<Child>> {
    let table = m.raw.launch.ros2.clone();
    let domain = a.ros2.or(table.as_ref().map(|t| t.domain_id));
    let Some(domain) = domain else { return Ok(None) };
    if unix_sockets {
        bail!("--ros2 watches the graph over iceoryx2: not with --unix-sockets");
    }
    let discovery = table.map_or_else(|| "localhost".to_string(), |t| t.discovery);
    let args = ["ros2-views", "--domain", &domain.to_string(), "--discovery", &discovery];
    let (child, line) = spawn::start_extra(&args, &m.path, graph, ("ros2 views: ", "the ROS 2 views"), logs)?;
    eprintln!("ros2 views: {line}");
    Ok(Some(child))
}

/// This launch in the registry, for `cabwipe swap` and `cabwipe live` to find, while it runs.
fn announce(m: &Manifest, graph: &Graph) -> Result<crate::registry::Announcement> {
    crate::registry::Announcement::new(&crate::registry::Announced {
        graph: graph.prefix().to_string(),
        pid: std::process::id(),
        manifest: m.path.display().to_string(),
        name: m.raw.run.name.clone(),
        lossless: graph.lossless(),
        extra_readers: graph.extra_readers(),
    })
}

/// The options that cannot go together, or with this manifest, refused by name.
fn check_options(a: &LaunchOptions, m: &Manifest) -> Result<()> {
    if let Some(d) = a.duration {
        if !(d > 0.0 && d.is_finite()) {
            bail!("--duration {d}: must be a positive number of seconds");
        }
    }
    if let Some(path) = &a.record {
        check_record_path(path)?;
    }
    if a.unix_sockets && !m.nodes.is_empty() {
        bail!("--unix-sockets: user nodes ([[launch.node]]) speak iceoryx2 only");
    }
    if a.observers > cabwipe_graph::names::MAX_OBSERVERS {
        bail!("--observers {}: a graph takes at most {}", a.observers, cabwipe_graph::names::MAX_OBSERVERS);
    }
    if a.payload_bytes > crate::payload::MAX_PAYLOAD_BYTES {
        bail!("--payload-bytes {}: at most {}", a.payload_bytes, crate::payload::MAX_PAYLOAD_BYTES);
    }
    if a.payload_bytes > 0 && a.observers == 0 {
        bail!("--payload-bytes needs --observers 1 or more: observer 0 is the stream's reader");
    }
    if a.observers > 0 && a.lockstep {
        bail!("--observers is for real-time runs (cabwipe bench): a lockstep graph waits for every reader");
    }
    Ok(())
}

/// The live view (or the ROS 2 views) and the observers, after the graph: they are not in the
/// data path.
fn stop_extras(live: Option<&mut Child>, observers: &mut [Child]) {
    if let Some(c) = live {
        if let Ok(Some(status)) = c.try_wait() {
            eprintln!("warning: a view of the run stopped during it ({status}); the run went on without it");
        } else {
            crate::process::signal(c.id(), libc::SIGTERM);
            let _ = c.wait();
        }
    }
    for o in observers {
        crate::process::signal(o.id(), libc::SIGTERM);
        let _ = o.wait();
    }
}

/// The run's summary (text, or JSON with `--json`) and the launch's exit status.
fn report(
    m: &Manifest,
    a: &LaunchOptions,
    procs: &[Proc],
    ended: run::Ended,
    stopped_cleanly: bool,
    start: Instant,
    logs: &RunLogs,
) -> Result<ExitCode> {
    let run::Ended { gm, mut lat, actuator, accounts, swaps, fatal, recorder_error, end_reason } = ended;
    let period = 1.0 / m.raw.run.rate_hz;
    let rejected_all = accounts.rejected();
    let metrics = gm.metrics(period, rejected_all.max(actuator.rejected), fatal.is_some());
    let completed = metrics.completed;
    let truth = gm.last_truth.unwrap_or_default();
    let comps: Vec<ComponentSummary> = procs.iter().map(|p| accounts.summary(p, m)).collect();
    let steps = metrics.steps.max(1);
    let cpu_total: f64 = comps.iter().map(|c| c.cpu_s).sum();
    let v = serde_json::to_value(LaunchSummary {
        metrics: &metrics,
        name: &m.raw.run.name,
        end: end_reason,
        mode: if a.lockstep { "lockstep" } else { "realtime" },
        transport: if a.unix_sockets { "unix-sockets" } else { "iceoryx2" },
        wall_time_s: start.elapsed().as_secs_f64(),
        components: &comps,
        missed_cycles: truth.missed_cycles,
        missed_cycles_pct: 100.0 * truth.missed_cycles as f64 / steps as f64,
        latency_sample_to_bridge: lat.summary(),
        clamped_joint_commands: actuator.clamped,
        watchdog_stop_cycles: actuator.watchdog_cycles,
        cpu_us_per_cycle: cpu_total * 1e6 / steps as f64,
        stopped_cleanly,
        paper: m.raw.run.reference.as_ref(),
        error: fatal.as_deref(),
        recording: a.record.as_ref().map(|path| recording_summary(path, recorder_error.as_deref())),
        swaps: &swaps.summaries,
        log_dir: logs.dir(),
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_summary(&v, &metrics);
        println!("logs: {}", logs.dir().display());
    }
    if let Some(f) = fatal {
        eprintln!("error: {f}");
    }
    if !recording_complete(&v) {
        eprintln!("error: the recording {} is incomplete", a.record.as_deref().unwrap_or(Path::new("")).display());
        // The run may have completed; its record did not: a status of its own (README).
        return Ok(ExitCode::from(if completed { 3 } else { 1 }));
    }
    Ok(if completed { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// Why the run ends now, if it does: the pattern done or abandoned, `--duration` of wall time,
/// `max_duration_s` of simulated time, or a fatal fault (`fatal_end` names it; else a component
/// failed for good).
fn end_of_run(
    gm: &GraphMetrics,
    duration: Option<f64>,
    elapsed_s: f64,
    max_duration_s: f64,
    fatal: bool,
    fatal_end: Option<&'static str>,
) -> Option<&'static str> {
    let mut why = None;
    if let Some(s) = gm.last_status {
        if s.phase == PHASE_DONE || s.phase == PHASE_ABORTED {
            why = Some(if s.phase == PHASE_DONE { "pattern done" } else { "run abandoned" });
        }
    }
    if duration.is_some_and(|d| elapsed_s >= d) {
        why = Some("duration reached");
    }
    if gm.last_truth.is_some_and(|t| t.header.source_stamp_ns as f64 * 1e-9 >= max_duration_s) {
        why = Some("max_duration_s of simulated time reached");
    }
    if fatal {
        why = Some(fatal_end.unwrap_or("a component failed for good"));
    }
    why
}

/// Before anything starts: the recording's file can be created where asked.
fn check_record_path(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(anyhow::anyhow!("--record {}: is a directory", path.display()));
    }
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(path)
        .map(|_| ())
        .map_err(|e| anyhow::anyhow!("--record {}: cannot create the file: {e}", path.display()))
}

/// What a restarted or swapped-in component resumes from: the tracker's phase, θ̂ and fault;
/// frame_transform's tare; the replay sensor's position in its recording.
fn resume_state(stage: Component, gm: &GraphMetrics, counts: &BTreeMap<&'static str, u64>) -> Option<String> {
    crate::resume::Resume::of(stage, gm.last_status.as_ref(), gm.last_contact.as_ref(), counts.get("wrench").copied())
        .map(|r| r.encode())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_run_ends_for_the_first_reason_that_holds_fatal_first() {
        let m =
            Manifest::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../launch/baxter_spiral.toml")).unwrap();
        let mut gm = GraphMetrics::new(&m, true).unwrap();
        assert_eq!(end_of_run(&gm, None, 5.0, 200.0, false, None), None);
        assert_eq!(end_of_run(&gm, Some(5.0), 5.0, 200.0, false, None), Some("duration reached"));
        gm.last_status = Some(TrackingStatus { phase: PHASE_DONE, ..Default::default() });
        assert_eq!(end_of_run(&gm, None, 1.0, 200.0, false, None), Some("pattern done"));
        gm.last_status = Some(TrackingStatus { phase: PHASE_ABORTED, ..Default::default() });
        assert_eq!(end_of_run(&gm, None, 1.0, 200.0, false, None), Some("run abandoned"));
        let mut t = SimTruth::default();
        t.header.source_stamp_ns = 200_000_000_000;
        gm.last_truth = Some(t);
        assert_eq!(end_of_run(&gm, None, 1.0, 200.0, false, None), Some("max_duration_s of simulated time reached"));
        assert_eq!(end_of_run(&gm, None, 1.0, 200.0, true, Some("graph stalled")), Some("graph stalled"));
        assert_eq!(end_of_run(&gm, None, 1.0, 200.0, true, None), Some("a component failed for good"));
    }
}
