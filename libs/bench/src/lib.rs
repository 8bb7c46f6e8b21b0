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
//! All times are CLOCK_MONOTONIC. Beside them, the machine's own floors: a process that only
//! wakes on the timerfd schedule (the slots it overran — what no graph can beat), and one futex
//! wake-up between two processes placed as the graph's are (what a hop costs at the bottom).
//!
//! **The method.** One run on a shared machine is not a fact: a noisy window decides its p99.
//! So every repeat runs every variant (the floors, the four variants and each load of the growth
//! sweep) once, in an order rotated by one from the repeat before (ABCD, BCDA, …), so that no
//! variant always runs first or after the same one; each figure is then the median over repeats
//! with its spread, and each ratio a paired bootstrap interval over the repeats
//! ([`stats`]), called *resolved* when that interval excludes 1.

use anyhow::{bail, Result};
use cabwipe_config::manifest::Manifest;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

pub mod growth;
pub mod plot;
pub mod runs;
pub mod stats;
pub mod table;

use growth::Load;
use stats::{median, pick, ratio_of_medians, spread};

/// No observers, no stream: the base runs.
const NONE: Load = Load { observers: 0, payload_bytes: 0 };

/// One run of a repeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Run {
    TimerFloor,
    FutexFloor,
    InProcess,
    Graph { inbox: bool, sockets: bool, load: Load },
}

impl Run {
    pub const WAIT_SET: Run = Run::Graph { inbox: false, sockets: false, load: NONE };
    pub const INBOX: Run = Run::Graph { inbox: true, sockets: false, load: NONE };
    pub const SOCKETS: Run = Run::Graph { inbox: false, sockets: true, load: NONE };

    /// What the progress lines call it.
    fn label(&self) -> String {
        match *self {
            Run::TimerFloor => "the timer floor".into(),
            Run::FutexFloor => "the futex floor".into(),
            Run::InProcess => "in one process".into(),
            Run::Graph { inbox, sockets, load } => {
                let g = if sockets {
                    "the Unix-socket graph"
                } else if inbox {
                    "the iceoryx2 graph with futex inboxes"
                } else {
                    "the iceoryx2 graph"
                };
                if load == NONE {
                    g.into()
                } else {
                    format!("{g} with {} observers, {} B per cycle", load.observers, load.payload_bytes)
                }
            }
        }
    }
}

/// The four variants: their keys in the JSON and their short names in the ratios.
pub const VARIANTS: [(&str, &str, Run); 4] = [
    ("in_process", "in_process", Run::InProcess),
    ("iceoryx2_graph", "wait_set", Run::WAIT_SET),
    ("iceoryx2_inbox_graph", "inbox", Run::INBOX),
    ("unix_socket_graph", "sockets", Run::SOCKETS),
];

/// Every run of one repeat, before rotation: the floors, the variants, then both graphs (wait
/// sets, sockets) under each load.
pub fn schedule(loads: &[Load]) -> Vec<Run> {
    let mut s = vec![Run::TimerFloor, Run::FutexFloor];
    s.extend(VARIANTS.iter().map(|v| v.2));
    for &load in loads {
        s.push(Run::Graph { inbox: false, sockets: false, load });
        s.push(Run::Graph { inbox: false, sockets: true, load });
    }
    s
}

/// Repeat `r`'s order: the schedule rotated left by `r`.
pub fn rotated(schedule: &[Run], r: usize) -> Vec<Run> {
    let mut s = schedule.to_vec();
    if !s.is_empty() {
        let n = s.len();
        s.rotate_left(r % n);
    }
    s
}

/// What a bench runs.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// The manifest to run (its rate is replaced by `rate`).
    pub manifest: PathBuf,
    /// Control rate (Hz).
    pub rate: f64,
    /// Seconds of each variant in each repeat.
    pub seconds: f64,
    /// How many times every variant runs (interleaved).
    pub repeat: usize,
    /// Passive observers of every service, one sweep run per entry (at most 16).
    pub observers: Vec<usize>,
    /// Bytes per cycle from the sensor to one observer, one sweep run per entry.
    pub payload_bytes: Vec<usize>,
    /// Draw the repeats and the sweep into this directory.
    pub plot: Option<PathBuf>,
    /// No progress lines on stderr.
    pub quiet: bool,
}

fn check(a: &BenchOptions) -> Result<()> {
    if !(a.rate > 0.0 && a.rate <= 10_000.0) {
        bail!("--rate {}: must be in (0, 10000] Hz", a.rate);
    }
    if !(a.seconds > 0.0 && a.seconds.is_finite()) {
        bail!("--seconds {}: must be positive", a.seconds);
    }
    if !(1..=100).contains(&a.repeat) {
        bail!("--repeat {}: must be in 1–100", a.repeat);
    }
    if let Some(n) = a.observers.iter().find(|n| **n > cabwipe_graph::names::MAX_OBSERVERS) {
        bail!("--observers {n}: at most {}", cabwipe_graph::names::MAX_OBSERVERS);
    }
    if let Some(b) = a.payload_bytes.iter().find(|b| **b > cabwipe_graph::names::MAX_PAYLOAD_BYTES) {
        bail!("--payload-bytes {b}: at most {}", cabwipe_graph::names::MAX_PAYLOAD_BYTES);
    }
    Ok(())
}

/// The manifests the runs use: the user's at the bench's rate on wait sets, and the same on
/// inboxes.
struct Setup {
    manifest: Manifest,
    wait_set: PathBuf,
    inbox: PathBuf,
}

fn setup(a: &BenchOptions, original: &Manifest, dir: &Path) -> Result<Setup> {
    let physics = original.raw.sim.physics_rate_hz.max(a.rate);
    let sets = [
        format!("run.rate_hz={}", a.rate),
        format!("sim.physics_rate_hz={physics}"),
        format!("run.max_duration_s={}", a.seconds * 10.0 + 60.0),
        // The iceoryx2 variant on wait sets whatever the manifest says; the inbox variant below.
        "launch.wakeup=\"wait-set\"".to_string(),
    ];
    let wait_set = cabwipe_config::derived::override_manifest(&original.path, &sets, None, "", dir)?;
    let inbox_dir = dir.join("inbox");
    std::fs::create_dir_all(&inbox_dir)?;
    let inbox = cabwipe_config::derived::override_manifest(
        &wait_set,
        &["launch.wakeup=\"inbox\"".to_string()],
        None,
        "",
        &inbox_dir,
    )?;
    Ok(Setup { manifest: Manifest::load(&wait_set)?, wait_set, inbox })
}

fn run_one(run: Run, a: &BenchOptions, s: &Setup) -> Result<Value> {
    match run {
        Run::TimerFloor => runs::timer_floor(a.rate, a.seconds),
        Run::FutexFloor => runs::futex_floor(&s.manifest.raw.launch.cpus),
        Run::InProcess => runs::in_process(&s.manifest, a.rate, a.seconds),
        Run::Graph { inbox, sockets, load } => {
            runs::process_graph(if inbox { &s.inbox } else { &s.wait_set }, a.seconds, sockets, load)
        }
    }
}

/// A figure of one run: the sample-to-bridge latency's (`p50_us`, …) or the run's own.
pub fn figure(run: &Value, key: &str) -> Option<f64> {
    run["latency_sample_to_bridge"][key].as_f64().or_else(|| run[key].as_f64())
}

/// The figure over all repeats; `None` when a repeat lacks it.
pub fn series(repeats: &[Value], key: &str) -> Option<Vec<f64>> {
    repeats.iter().map(|r| figure(r, key)).collect()
}

const GRAPH_FIGURES: [&str; 6] = ["p50_us", "p99_us", "p999_us", "max_us", "missed_cycles_pct", "cpu_us_per_cycle"];
const TIMER_FIGURES: [&str; 2] = ["overrun_pct", "worst_late_us"];
const FUTEX_FIGURES: [&str; 4] = ["p50_us", "p99_us", "p999_us", "cpu_us_per_wake"];

/// The repeats of one thing, their medians and spreads (and per hop, the median p50 and p99).
pub fn summarize(repeats: &[Value], figures: &[&str]) -> Value {
    let (mut med, mut spr) = (Map::new(), Map::new());
    for k in figures {
        if let Some(v) = series(repeats, k) {
            med.insert(k.to_string(), json!(median(&v)));
            spr.insert(k.to_string(), json!(spread(&v)));
        }
    }
    let mut out = json!({ "repeats": repeats, "median": med, "spread": spr });
    if repeats.iter().all(|r| r["hops"].is_array()) && !repeats.is_empty() {
        let hops: Vec<Value> = (0..runs::HOPS.len())
            .map(|h| {
                let m = |q: &str| {
                    let v: Option<Vec<f64>> = repeats.iter().map(|r| r["hops"][h]["latency"][q].as_f64()).collect();
                    v.map_or(Value::Null, |v| json!(median(&v)))
                };
                json!({ "hop": runs::HOPS[h], "p50_us": m("p50_us"), "p99_us": m("p99_us") })
            })
            .collect();
        out["hops_median"] = json!(hops);
    }
    out
}

/// Every repeat's runs, by what they are, in schedule order.
struct Results(Vec<(Run, Vec<Value>)>);

impl Results {
    fn of(&self, run: Run) -> &[Value] {
        self.0.iter().find(|(r, _)| *r == run).map_or(&[], |(_, v)| v.as_slice())
    }
}

/// Runs every repeat, each in its rotated order.
fn measure_all(a: &BenchOptions, s: &Setup, loads: &[Load]) -> Result<(Results, Vec<Vec<Run>>)> {
    let base = schedule(loads);
    let mut results = Results(base.iter().map(|r| (*r, Vec::new())).collect());
    let mut orders = Vec::new();
    if !a.quiet {
        let graphs = base.iter().filter(|r| matches!(r, Run::Graph { .. })).count() as f64;
        let secs = a.repeat as f64 * (graphs * (a.seconds + 2.5) + 2.0 * a.seconds + 2.0);
        eprintln!(
            "bench: {} at {} Hz, {} s per run, {} repeats of {} runs: about {:.0} min",
            s.manifest.raw.run.name,
            a.rate,
            a.seconds,
            a.repeat,
            base.len(),
            (secs / 60.0).ceil()
        );
    }
    for r in 0..a.repeat {
        let order = rotated(&base, r);
        for (k, run) in order.iter().enumerate() {
            if !a.quiet {
                eprintln!("bench: repeat {}/{}, run {}/{}: {} …", r + 1, a.repeat, k + 1, order.len(), run.label());
            }
            let v = run_one(*run, a, s)?;
            results.0.iter_mut().find(|(x, _)| x == run).expect("scheduled").1.push(v);
        }
        orders.push(order);
    }
    Ok((results, orders))
}

/// A ratio entry as JSON (null when undefined, e.g. a zero divisor).
fn ratio_json(r: Option<stats::Ratio>) -> Value {
    r.map_or(Value::Null, |r| json!(r))
}

/// The pairs of variants whose ratios are reported, by short name (`best`: the iceoryx2 variant
/// with the lower median p99).
const PAIRS: [(&str, &str); 7] = [
    ("sockets", "best"),
    ("best", "in_process"),
    ("sockets", "wait_set"),
    ("sockets", "inbox"),
    ("inbox", "wait_set"),
    ("wait_set", "in_process"),
    ("inbox", "in_process"),
];

/// Every pair's ratio at p50, p99 and CPU, and the cost of a hop against the futex floor.
fn ratios(results: &Results, best: Run) -> Value {
    let by_short = |name: &str| -> &[Value] {
        if name == "best" {
            return results.of(best);
        }
        VARIANTS.iter().find(|v| v.1 == name).map_or(&[], |v| results.of(v.2))
    };
    let mut out = Map::new();
    for (a, b) in PAIRS {
        for (suffix, key) in [("p50", "p50_us"), ("p99", "p99_us"), ("cpu", "cpu_us_per_cycle")] {
            let r = match (series(by_short(a), key), series(by_short(b), key)) {
                (Some(x), Some(y)) => ratio_of_medians(&x, &y),
                _ => None,
            };
            out.insert(format!("{a}_to_{b}_{suffix}"), ratio_json(r));
        }
    }
    out.insert("hop_to_futex_floor_p50".into(), ratio_json(hop_ratio(results, best)));
    json!(out)
}

/// One hop's cost at the median — (best graph p50 − in-process p50) / [`runs::CRITICAL_HOPS`] —
/// over one futex wake-up's p50, each repeat's three figures taken together.
fn hop_ratio(results: &Results, best: Run) -> Option<stats::Ratio> {
    let g = series(results.of(best), "p50_us")?;
    let one = series(results.of(Run::InProcess), "p50_us")?;
    let fx = series(results.of(Run::FutexFloor), "p50_us")?;
    if g.len() != one.len() || g.len() != fx.len() || g.is_empty() {
        return None;
    }
    let stat = |idx: &[usize]| {
        let f = median(&pick(&fx, idx));
        (f > 0.0).then(|| (median(&pick(&g, idx)) - median(&pick(&one, idx))) / runs::CRITICAL_HOPS / f)
    };
    stats::bootstrap(g.len(), None, &stat)
}

/// The iceoryx2 variant with the lower median p99.
fn best_of(results: &Results) -> Run {
    let p99 = |r: Run| series(results.of(r), "p99_us").map_or(f64::INFINITY, |v| median(&v));
    if p99(Run::INBOX) < p99(Run::WAIT_SET) {
        Run::INBOX
    } else {
        Run::WAIT_SET
    }
}

/// Every repeat of every variant, their medians and the ratios, as one JSON object.
pub fn bench(a: &BenchOptions) -> Result<Value> {
    check(a)?;
    let original = Manifest::load(&a.manifest)?;
    let dir = cabwipe_config::tempdir::TempDir::new("bench")?;
    let s = setup(a, &original, &dir.0)?;
    let loads = growth::loads(&a.observers, &a.payload_bytes);
    let (results, orders) = measure_all(a, &s, &loads)?;
    let best = best_of(&results);
    let best_key = VARIANTS.iter().find(|v| v.2 == best).map_or("", |v| v.0);
    let mut v = json!({
        "manifest": original.path.display().to_string(),
        "rate_hz": a.rate,
        "seconds": a.seconds,
        "repeat": a.repeat,
        "machine": { "cpus": unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) } },
        "orders": orders.iter().map(|o| o.iter().map(Run::label).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "timer_floor": summarize(results.of(Run::TimerFloor), &TIMER_FIGURES),
        "futex_floor": summarize(results.of(Run::FutexFloor), &FUTEX_FIGURES),
        "best": best_key,
        "ratios": ratios(&results, best),
    });
    for (key, _, run) in VARIANTS {
        v[key] = summarize(results.of(run), &GRAPH_FIGURES);
    }
    let sweep = growth::sweep(&loads, |run| results.of(run));
    let mut plots = Vec::new();
    if let Some(dir) = &a.plot {
        plots.extend(plot::repeats(dir, &v)?);
        plots.extend(growth::plot(dir, (&v["iceoryx2_graph"], &v["unix_socket_graph"]), &sweep)?);
    }
    v["sweep"] = json!(sweep);
    v["plots"] = json!(plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>());
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_repeat_runs_everything_once_in_a_rotated_order() {
        let base = schedule(&[Load { observers: 2, payload_bytes: 0 }]);
        assert_eq!(base.len(), 2 + 4 + 2);
        let n = base.len();
        for r in 0..2 * n {
            let o = rotated(&base, r);
            // The same runs, each once…
            for run in &base {
                assert_eq!(o.iter().filter(|x| *x == run).count(), 1);
            }
            // …and each one place earlier than in the repeat before.
            let prev = rotated(&base, r + n - 1);
            for (k, run) in o.iter().enumerate() {
                assert_eq!(prev[(k + 1) % n], *run, "repeat {r}");
            }
        }
        // Over n repeats every run has been first once.
        let firsts: Vec<Run> = (0..n).map(|r| rotated(&base, r)[0]).collect();
        assert!(base.iter().all(|b| firsts.contains(b)));
    }
}
