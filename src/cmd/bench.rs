//! `cabwipe bench`: what splitting the controller into processes costs. The same six stages and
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

use anyhow::Result;
use serde_json::Value;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// The manifest to run (its rate is replaced by --rate).
    #[arg(default_value = "launch/baxter_spiral.toml")]
    manifest: PathBuf,
    /// Control rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Seconds of each variant.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Also run both process graphs with N passive observers of every service, for each N of
    /// the list (at most 16): what extra readers (a viewer, a monitor, a logging node) cost the
    /// loop, e.g. `--observers 4,16`.
    #[arg(long, value_delimiter = ',', value_name = "N,…")]
    observers: Vec<usize>,
    /// Also run both process graphs with a stream of B bytes per cycle from the sensor process
    /// to one observer, for each B of the list (a camera or depth image beside the loop), e.g.
    /// `--payload-bytes 65536,1048576,4194304`. With `--observers` too, the largest of both
    /// are also run together.
    #[arg(long, value_delimiter = ',', value_name = "B,…")]
    payload_bytes: Vec<usize>,
    /// Draw p99 and CPU per cycle against N and against B (PNG and SVG) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

pub fn run(a: &BenchArgs) -> Result<ExitCode> {
    let o = cabwipe_bench::BenchOptions {
        manifest: a.manifest.clone(),
        rate: a.rate,
        seconds: a.seconds,
        observers: a.observers.clone(),
        payload_bytes: a.payload_bytes.clone(),
        plot: a.plot.clone(),
        quiet: a.json,
    };
    let v = cabwipe_bench::bench(&o)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&v);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(v: &Value) {
    let f = |x: &Value| x.as_f64().map_or("–".to_string(), |x| format!("{x:.0}"));
    println!("{} Hz for {} s", v["rate_hz"], v["seconds"]);
    let t = &v["timer_floor"];
    println!(
        "the machine's timer floor: {:.3} % of {} slots overrun, worst wake-up {} µs late",
        t["overrun_pct"].as_f64().unwrap_or(0.0),
        t["slots"],
        f(&t["worst_late_us"])
    );
    println!(
        "{:<28} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "", "p50 µs", "p99 µs", "p99.9 µs", "max µs", "missed %", "CPU µs/cycle"
    );
    for (name, k) in [
        ("in one process", "in_process"),
        ("iceoryx2 process graph", "iceoryx2_graph"),
        ("iceoryx2, futex inboxes", "iceoryx2_inbox_graph"),
        ("Unix-socket process graph", "unix_socket_graph"),
    ] {
        let w = &v[k];
        let l = &w["latency_sample_to_bridge"];
        println!(
            "{:<28} {:>10} {:>10} {:>10} {:>10} {:>10.3} {:>12}",
            name,
            f(&l["p50_us"]),
            f(&l["p99_us"]),
            f(&l["p999_us"]),
            f(&l["max_us"]),
            w["missed_cycles_pct"].as_f64().unwrap_or(0.0),
            f(&w["cpu_us_per_cycle"])
        );
        if let Some(hops) = w["hops"].as_array() {
            for h in hops {
                let l = &h["latency"];
                println!(
                    "    {:<24} {:>10} {:>10} {:>10} {:>10}",
                    h["hop"].as_str().unwrap_or(""),
                    f(&l["p50_us"]),
                    f(&l["p99_us"]),
                    f(&l["p999_us"]),
                    f(&l["max_us"])
                );
            }
        }
    }
    for (what, k) in [
        ("iceoryx2 / in one process", "ratio_iceoryx2_to_in_process"),
        ("Unix sockets / iceoryx2", "ratio_unix_sockets_to_iceoryx2"),
        ("inboxes / in one process", "inbox.ratio_to_in_process"),
        ("Unix sockets / inboxes", "inbox.ratio_unix_sockets_to_inbox"),
    ] {
        let r = k.split('.').fold(v, |v, k| &v[k]);
        println!("{what}: p50 ×{:.2}, p99 ×{:.2}", r["p50"].as_f64().unwrap_or(0.0), r["p99"].as_f64().unwrap_or(0.0));
    }
    print_sweep(v["sweep"].as_array().map_or(&[], |a| a.as_slice()));
    for p in v["plots"].as_array().into_iter().flatten() {
        println!("plot: {}", p.as_str().unwrap_or(""));
    }
    let x = |k: &str| v[k].as_f64().map_or("–".to_string(), |x| format!("×{x:.2}"));
    println!(
        "iceoryx2 CPU / in one process: {}; iceoryx2 missed / timer floor: {}",
        x("ratio_cpu_iceoryx2_to_in_process"),
        x("ratio_missed_iceoryx2_to_timer_floor")
    );
    let i = &v["inbox"];
    let y = |k: &str| i[k].as_f64().map_or("–".to_string(), |x| format!("×{x:.2}"));
    println!(
        "inboxes CPU / in one process: {}; inboxes missed / timer floor: {}",
        y("ratio_cpu_to_in_process"),
        y("ratio_missed_to_timer_floor")
    );
}

/// The growth sweep's table (`--observers`, `--payload-bytes`).
fn print_sweep(sweep: &[Value]) {
    if sweep.is_empty() {
        return;
    }
    println!("{:<30} {:>30} {:>30}", "load", "iceoryx2 p99 µs, CPU µs/cycle", "Unix sockets p99 µs, CPU µs/cycle");
    let cell = |w: &Value, g: &Value| {
        let n = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
        format!(
            "{:.0} (×{:.2}), {:.0} (×{:.2})",
            n(&w["latency_sample_to_bridge"]["p99_us"]),
            n(&g["p99"]),
            n(&w["cpu_us_per_cycle"]),
            n(&g["cpu"])
        )
    };
    for r in sweep {
        let load = format!("{} observers, {} B/cycle", r["observers"], r["payload_bytes"]);
        let g = &r["growth_over_base"];
        println!(
            "{load:<30} {:>30} {:>30}",
            cell(&r["iceoryx2_graph"], &g["iceoryx2"]),
            cell(&r["unix_socket_graph"], &g["unix_sockets"])
        );
    }
}
