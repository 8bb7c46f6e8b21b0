//! `cabwipe bench`: what splitting the controller into processes costs — the loop in one
//! process, as an iceoryx2 graph (wait sets, futex inboxes) and over Unix sockets, each repeated
//! in rotated order, with medians, spreads and bootstrap intervals of the ratios
//! (`cabwipe_bench`).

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
    /// Seconds of each variant in each repeat.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// How many times every variant runs, in rotated order (ABCD, BCDA, …); figures are medians
    /// over the repeats, ratios come with a bootstrap 95 % interval (resolved from 3 repeats on).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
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
    /// Draw each variant's repeats (p50, p99, CPU) and the sweep's growth against N and B (PNG
    /// and SVG) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
    /// No progress lines on stderr (they are printed with --json too: a bench takes minutes).
    #[arg(long)]
    quiet: bool,
}

pub fn run(a: &BenchArgs) -> Result<ExitCode> {
    let o = cabwipe_bench::BenchOptions {
        manifest: a.manifest.clone(),
        rate: a.rate,
        seconds: a.seconds,
        repeat: a.repeat,
        observers: a.observers.clone(),
        payload_bytes: a.payload_bytes.clone(),
        plot: a.plot.clone(),
        quiet: a.quiet,
    };
    let v = cabwipe_bench::bench(&o)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&v);
    }
    Ok(ExitCode::SUCCESS)
}

fn num(x: &Value, digits: usize) -> String {
    x.as_f64().map_or("–".to_string(), |x| format!("{x:.digits$}"))
}

/// "median [min–max]" of a summary's figure.
fn cell(s: &Value, key: &str, digits: usize) -> String {
    let sp = &s["spread"][key];
    format!("{} [{}–{}]", num(&s["median"][key], digits), num(&sp[0], digits), num(&sp[1], digits))
}

fn print_table(v: &Value) {
    println!(
        "{} Hz, {} s per run, {} repeats in rotated order: medians over the repeats [min–max]",
        v["rate_hz"], v["seconds"], v["repeat"]
    );
    let t = &v["timer_floor"];
    println!(
        "the machine's timer floor: {} % of slots overrun; worst wake-up {} µs late",
        cell(t, "overrun_pct", 3),
        cell(t, "worst_late_us", 0)
    );
    let fx = &v["futex_floor"];
    println!(
        "one futex wake-up between two processes: p50 {} µs, p99 {} µs",
        cell(fx, "p50_us", 1),
        cell(fx, "p99_us", 1)
    );
    println!(
        "{:<27} {:>17} {:>17} {:>17} {:>19} {:>17}",
        "", "p50 µs", "p99 µs", "p99.9 µs", "missed %", "CPU µs/cycle"
    );
    for (name, k) in [
        ("in one process", "in_process"),
        ("iceoryx2, wait sets", "iceoryx2_graph"),
        ("iceoryx2, futex inboxes", "iceoryx2_inbox_graph"),
        ("Unix-socket process graph", "unix_socket_graph"),
    ] {
        let s = &v[k];
        println!(
            "{:<27} {:>17} {:>17} {:>17} {:>19} {:>17}",
            name,
            cell(s, "p50_us", 0),
            cell(s, "p99_us", 0),
            cell(s, "p999_us", 0),
            cell(s, "missed_cycles_pct", 2),
            cell(s, "cpu_us_per_cycle", 0)
        );
        for h in s["hops_median"].as_array().into_iter().flatten() {
            println!(
                "    {:<23} {:>17} {:>17}",
                h["hop"].as_str().unwrap_or(""),
                num(&h["p50_us"], 0),
                num(&h["p99_us"], 0)
            );
        }
    }
    println!("best iceoryx2 variant (lower median p99): {}", v["best"].as_str().unwrap_or("–"));
    println!("ratios: median, bootstrap 95 % interval over the repeats, resolved when it excludes 1");
    if let Some(r) = v["ratios"].as_object() {
        for (name, x) in r {
            println!("  {name:<28} {}", ratio(x));
        }
    }
    print_sweep(v["sweep"].as_array().map_or(&[], |a| a.as_slice()));
    for p in v["plots"].as_array().into_iter().flatten() {
        println!("plot: {}", p.as_str().unwrap_or(""));
    }
}

fn ratio(x: &Value) -> String {
    if x.is_null() {
        return "– (undefined)".into();
    }
    format!(
        "×{} [{}–{}] {}",
        num(&x["median"], 2),
        num(&x["ci95"][0], 2),
        num(&x["ci95"][1], 2),
        if x["resolved"] == true { "resolved" } else { "not resolved" }
    )
}

/// The growth sweep's table (`--observers`, `--payload-bytes`).
fn print_sweep(sweep: &[Value]) {
    if sweep.is_empty() {
        return;
    }
    println!("growth over the runs without load (p99, CPU per cycle):");
    for r in sweep {
        let g = &r["growth_over_base"];
        println!("  {} observers, {} B/cycle", r["observers"], r["payload_bytes"]);
        for (name, k, s) in
            [("iceoryx2", "iceoryx2", "iceoryx2_graph"), ("Unix sockets", "unix_sockets", "unix_socket_graph")]
        {
            println!(
                "    {name:<13} p99 {} µs {}; CPU {} µs {}",
                num(&r[s]["median"]["p99_us"], 0),
                ratio(&g[k]["p99"]),
                num(&r[s]["median"]["cpu_us_per_cycle"], 0),
                ratio(&g[k]["cpu"])
            );
        }
    }
}
