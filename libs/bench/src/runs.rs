//! One run of each thing `cabwipe bench` measures, as JSON: the machine's timer floor and futex
//! floor, the loop in one process, and `cabwipe launch` of a process graph in real time.

use crate::growth::Load;
use anyhow::{Context, Result};
use cabwipe_config::manifest::Manifest;
use cabwipe_lockstep::Lockstep;
use cabwipe_node::stats::{cpu_ns, Latency};
use cabwipe_runtime::wake::{measure, Way};
use cabwipe_runtime::{monotonic_ns, PeriodicTimer};
use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// The hops, as `Lockstep::hops` and the graph's components name them.
pub const HOPS: [&str; 6] = [
    "sensor→frame_transform",
    "→admittance",
    "→path_tracker",
    "→ik_solver (force twist)",
    "→ik_solver (motion twist)",
    "→actuator_bridge (command)",
];

/// Wake-ups on the critical path of a cycle: sensor → frame_transform → admittance (and the
/// path tracker beside it) → ik_solver → actuator_bridge.
pub const CRITICAL_HOPS: f64 = 4.0;

/// Round trips of the futex floor per repeat (two wake-ups each).
const FUTEX_ROUND_TRIPS: usize = 20_000;

fn us(l: &Latency) -> Value {
    json!(cabwipe_node::stats::LatencySummary::of(l))
}

/// The machine's floor: a timerfd at `rate` for `seconds`, nothing else; the share of slots
/// overrun (woken too late to serve) and the worst lateness.
pub fn timer_floor(rate: f64, seconds: f64) -> Result<Value> {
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

/// One futex wake-up between two processes, placed as the graph's components are (`cpus`: the
/// manifest's `[launch] cpus`, empty = where the scheduler puts them).
pub fn futex_floor(cpus: &[usize]) -> Result<Value> {
    let w = measure(Way::Futex, (cpus, cpus), FUTEX_ROUND_TRIPS).context("cannot measure the futex floor")?;
    Ok(json!({
        "wakeups": 2 * FUTEX_ROUND_TRIPS,
        "cpus": cpus,
        "p50_us": w.quantile_us(0.5),
        "p99_us": w.quantile_us(0.99),
        "p999_us": w.quantile_us(0.999),
        "cpu_us_per_wake": w.cpu_s_per_wake * 1e6,
    }))
}

/// Every step function in this process, one cycle per timer expiry.
pub fn in_process(m: &Manifest, rate: f64, seconds: f64) -> Result<Value> {
    let mut ls = Lockstep::new(m, m.raw.run.seed).map_err(anyhow::Error::msg)?;
    ls.probe = Some(monotonic_ns);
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

/// `cabwipe launch` of `manifest` in real time, over iceoryx2 or Unix sockets, with a load.
pub fn process_graph(manifest: &Path, seconds: f64, unix_sockets: bool, load: Load) -> Result<Value> {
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
