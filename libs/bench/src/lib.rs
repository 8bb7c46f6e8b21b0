//! `cabwipe bench`'s work: what splitting the controller into processes costs. The same six stages and
//! the sim plant, on the same manifest and seed, at the same rate, for the same time:
//!
//! 1. **in one process** (the floor): the step functions called in order on a timerfd schedule;
//! 2. **the launched iceoryx2 process graph** (`cabwipe launch`, real time);
//! 3. **the same iceoryx2 graph with futex inboxes** (`launch.wakeup = "inbox"`): each component
//!    sleeps on one shared word instead of a wait set over a Unix-datagram event per input;
//! 4. **the same process graph over Unix-domain sockets**, every message serialized as CDR
//!    (`cabwipe launch --unix-sockets`): what a team would otherwise build, ROS-2-like.
//!
//! For each: end-to-end latency from the sensor sample to the joint command at the actuator
//! bridge, and the latency at each hop (arrival at every stage, counted from the sample), as
//! p50 / p99 / p99.9 / max; missed control cycles; CPU time per control cycle (all processes).
//! All times are CLOCK_MONOTONIC. The variants run one after the other, on the same manifest and
//! seed (so on the same inputs: the same plant, pattern and sensor noise stream). First, the
//! machine's own timer floor at the rate: one process doing nothing but wake on the timerfd
//! schedule, the slots it overran — what no graph can beat on this machine.

use anyhow::{bail, Context, Result};
use cabwipe_config::manifest::Manifest;
use cabwipe_lockstep::Lockstep;
use cabwipe_node::stats::{cpu_ns, Latency};
use cabwipe_runtime::{monotonic_ns, PeriodicTimer};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

pub mod growth;

/// No observers, no stream: the base runs.
const NONE: growth::Load = growth::Load { observers: 0, payload_bytes: 0 };

/// The hops, as `Lockstep::hops` and the graph's components name them.
const HOPS: [&str; 6] = [
    "sensor→frame_transform",
    "→admittance",
    "→path_tracker",
    "→ik_solver (force twist)",
    "→ik_solver (motion twist)",
    "→actuator_bridge (command)",
];

fn us(l: &Latency) -> Value {
    json!(cabwipe_node::stats::LatencySummary::of(l))
}

/// The machine's floor: a timerfd at `rate` for `seconds`, nothing else; the share of slots
/// overrun (woken too late to serve) and the worst lateness.
fn timer_floor(rate: f64, seconds: f64) -> Result<Value> {
    let period = (1e9 / rate).round() as u64;
    let start = monotonic_ns() + 10 * period;
    let timer = PeriodicTimer::new(start, Duration::from_nanos(period))?;
    let slots_wanted = (seconds * rate).round() as u64;
    let (mut slots, mut overrun, mut worst) = (0u64, 0u64, 0u64);
    while slots < slots_wanted {
        let n = timer.wait();
        slots += n;
        overrun += n - 1;
        worst = worst.max(monotonic_ns().saturating_sub(start + (slots - 1) * period));
    }
    Ok(json!({
        "slots": slots,
        "overrun_pct": 100.0 * overrun as f64 / slots.max(1) as f64,
        "worst_late_us": worst as f64 / 1e3,
    }))
}

/// Variant 1: every step function in this process, one cycle per timer expiry.
fn in_process(m: &Manifest, rate: f64, seconds: f64) -> Result<Value> {
    let mut ls = Lockstep::new(m, m.raw.run.seed).map_err(anyhow::Error::msg)?;
    ls.timed = true;
    let period = Duration::from_secs_f64(1.0 / rate);
    let timer = PeriodicTimer::new(monotonic_ns() + period.as_nanos() as u64, period)?;
    let cycles = (seconds * rate).round() as u64;
    let mut e2e = Latency::default();
    let mut hops: Vec<Latency> = (0..HOPS.len()).map(|_| Latency::default()).collect();
    let mut missed = 0u64;
    let cpu0 = cpu_ns();
    let mut done = 0u64;
    while done < cycles && !ls.finished() {
        let expired = timer.wait();
        missed += expired - 1;
        done += expired;
        if ls.step().is_none() {
            continue;
        }
        let h = ls.hops;
        // Arrival at each stage = the previous stage done; the IK's two twists arrive when
        // admittance and path_tracker are done.
        let at = [h[1], h[2], h[3], h[3], h[4], h[5]];
        for (k, t) in at.iter().enumerate() {
            hops[k].record(t - h[0]);
        }
        e2e.record(h[6] - h[0]);
        if monotonic_ns() - h[0] > period.as_nanos() as u64 {
            missed += 1;
        }
    }
    let cpu = cpu_ns() - cpu0;
    Ok(json!({
        "cycles": done,
        "latency_sample_to_bridge": us(&e2e),
        "hops": HOPS.iter().zip(&hops).map(|(n, l)| json!({ "hop": n, "latency": us(l) })).collect::<Vec<_>>(),
        "missed_cycles": missed,
        "missed_cycles_pct": 100.0 * missed as f64 / done.max(1) as f64,
        "cpu_us_per_cycle": cpu as f64 / 1e3 / done.max(1) as f64,
    }))
}

/// Variants 2–4 (and the growth sweep's runs): `cabwipe launch` of the same manifest in real time.
fn process_graph(manifest: &std::path::Path, seconds: f64, unix_sockets: bool, load: growth::Load) -> Result<Value> {
    let mut cmd = Command::new(std::env::current_exe()?);
    cmd.args(["launch"]).arg(manifest).args(["--duration", &format!("{}", seconds + 1.0), "--json", "--quiet"]);
    if unix_sockets {
        cmd.arg("--unix-sockets");
    }
    if load.observers > 0 {
        cmd.args(["--observers", &load.observers.to_string()]);
    }
    if load.payload_bytes > 0 {
        cmd.args(["--payload-bytes", &load.payload_bytes.to_string()]);
    }
    let out = cmd.output().context("cannot run cabwipe launch")?;
    let v: Value = serde_json::from_slice(&out.stdout)
        .with_context(|| format!("cabwipe launch gave no summary: {}", String::from_utf8_lossy(&out.stderr)))?;
    let comp = |name: &str, input: usize| -> Value {
        v["components"]
            .as_array()
            .and_then(|cs| cs.iter().find(|c| c["name"] == name))
            .map(|c| c["input_latency"][input].clone())
            .unwrap_or(Value::Null)
    };
    // The components' inputs in their order: frame_transform (wrench, joint state), admittance,
    // path_tracker (contact), ik_solver (force, motion, joint state), actuator_bridge (command).
    let at = [
        comp("frame_transform", 0),
        comp("admittance", 0),
        comp("path_tracker", 0),
        comp("ik_solver", 0),
        comp("ik_solver", 1),
        comp("actuator_bridge", 0),
    ];
    Ok(json!({
        "cycles": v["steps"],
        "latency_sample_to_bridge": v["latency_sample_to_bridge"],
        "hops": HOPS.iter().zip(at).map(|(n, l)| json!({ "hop": n, "latency": l })).collect::<Vec<_>>(),
        "missed_cycles": v["missed_cycles"],
        "missed_cycles_pct": v["missed_cycles_pct"],
        "cpu_us_per_cycle": v["cpu_us_per_cycle"],
        "completed_cleanly": v["stopped_cleanly"],
    }))
}

fn ratio(a: &Value, b: &Value, k: &str) -> Value {
    per(&a["latency_sample_to_bridge"][k], &b["latency_sample_to_bridge"][k])
}

/// `a / b` as JSON (null when `b` is 0 or either is missing).
fn per(a: &Value, b: &Value) -> Value {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) if y > 0.0 => json!(x / y),
        _ => Value::Null,
    }
}

/// What a bench runs.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// The manifest to run (its rate is replaced by `rate`).
    pub manifest: PathBuf,
    /// Control rate (Hz).
    pub rate: f64,
    /// Seconds of each variant.
    pub seconds: f64,
    /// Passive observers of every service, one sweep run per entry (at most 16).
    pub observers: Vec<usize>,
    /// Bytes per cycle from the sensor to one observer, one sweep run per entry.
    pub payload_bytes: Vec<usize>,
    /// Draw the sweep into this directory.
    pub plot: Option<PathBuf>,
    /// No progress lines on stderr.
    pub quiet: bool,
}

/// Every variant, one after the other, and their ratios, as one JSON object.
pub fn bench(a: &BenchOptions) -> Result<Value> {
    if !(a.rate > 0.0 && a.rate <= 10_000.0) {
        bail!("--rate {}: must be in (0, 10000] Hz", a.rate);
    }
    if !(a.seconds > 0.0 && a.seconds.is_finite()) {
        bail!("--seconds {}: must be positive", a.seconds);
    }
    if let Some(n) = a.observers.iter().find(|n| **n > cabwipe_graph::names::MAX_OBSERVERS) {
        bail!("--observers {n}: at most {}", cabwipe_graph::names::MAX_OBSERVERS);
    }
    if let Some(b) = a.payload_bytes.iter().find(|b| **b > cabwipe_graph::names::MAX_PAYLOAD_BYTES) {
        bail!("--payload-bytes {b}: at most {}", cabwipe_graph::names::MAX_PAYLOAD_BYTES);
    }
    let original = Manifest::load(&a.manifest)?;
    let dir = cabwipe_config::tempdir::TempDir::new("bench")?;
    let physics = original.raw.sim.physics_rate_hz.max(a.rate);
    let sets = [
        format!("run.rate_hz={}", a.rate),
        format!("sim.physics_rate_hz={physics}"),
        format!("run.max_duration_s={}", a.seconds * 10.0 + 60.0),
        // The iceoryx2 variant on wait sets whatever the manifest says; the inbox variant below.
        "launch.wakeup=\"wait-set\"".to_string(),
    ];
    let path = cabwipe_config::derived::override_manifest(&original.path, &sets, None, "", &dir.0)?;
    let m = Manifest::load(&path)?;
    if !a.quiet {
        eprintln!("bench: {} at {} Hz, {} s per variant: in one process …", m.raw.run.name, a.rate, a.seconds);
    }
    let floor = timer_floor(a.rate, a.seconds)?;
    let one = in_process(&m, a.rate, a.seconds)?;
    if !a.quiet {
        eprintln!("bench: … the iceoryx2 process graph …");
    }
    let graph = process_graph(&path, a.seconds, false, NONE)?;
    if !a.quiet {
        eprintln!("bench: … the iceoryx2 graph with futex inboxes …");
    }
    let inbox_dir = dir.0.join("inbox");
    std::fs::create_dir_all(&inbox_dir)?;
    let inbox_path = cabwipe_config::derived::override_manifest(
        &path,
        &["launch.wakeup=\"inbox\"".to_string()],
        None,
        "",
        &inbox_dir,
    )?;
    let inbox = process_graph(&inbox_path, a.seconds, false, NONE)?;
    if !a.quiet {
        eprintln!("bench: … the same graph over Unix sockets …");
    }
    let sockets = process_graph(&path, a.seconds, true, NONE)?;
    let loads = growth::loads(&a.observers, &a.payload_bytes);
    let sweep = growth::sweep(&path, a.seconds, &loads, (&graph, &sockets), a.quiet)?;
    let plots = match &a.plot {
        Some(dir) => growth::plot(dir, (&graph, &sockets), &sweep)?,
        None => Vec::new(),
    };
    let v = json!({
        "manifest": original.path.display().to_string(),
        "rate_hz": a.rate,
        "seconds": a.seconds,
        "machine": { "cpus": unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) } },
        "timer_floor": floor,
        "in_process": one,
        "iceoryx2_graph": graph,
        "iceoryx2_inbox_graph": inbox,
        "unix_socket_graph": sockets,
        "ratio_iceoryx2_to_in_process": { "p50": ratio(&graph, &one, "p50_us"), "p99": ratio(&graph, &one, "p99_us") },
        "ratio_unix_sockets_to_iceoryx2": { "p50": ratio(&sockets, &graph, "p50_us"), "p99": ratio(&sockets, &graph, "p99_us") },
        "ratio_cpu_iceoryx2_to_in_process": per(&graph["cpu_us_per_cycle"], &one["cpu_us_per_cycle"]),
        "ratio_missed_iceoryx2_to_timer_floor": per(&graph["missed_cycles_pct"], &floor["overrun_pct"]),
        "inbox": {
            "ratio_to_in_process": { "p50": ratio(&inbox, &one, "p50_us"), "p99": ratio(&inbox, &one, "p99_us") },
            "ratio_unix_sockets_to_inbox": {
                "p50": ratio(&sockets, &inbox, "p50_us"),
                "p99": ratio(&sockets, &inbox, "p99_us"),
            },
            "ratio_cpu_to_in_process": per(&inbox["cpu_us_per_cycle"], &one["cpu_us_per_cycle"]),
            "ratio_missed_to_timer_floor": per(&inbox["missed_cycles_pct"], &floor["overrun_pct"]),
        },
        "sweep": sweep,
        "plots": plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    Ok(v)
}
