//! `cabwipe bench`: what splitting the controller into processes costs — the loop in one
//! process, as an iceoryx2 graph (wait sets, futex inboxes) and over Unix sockets, each repeated
//! in rotated order, with medians, spreads and bootstrap intervals of the ratios
//! (`cabwipe_bench`).

use anyhow::Result;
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
        print!("{}", cabwipe_bench::table::text(&v));
    }
    Ok(ExitCode::SUCCESS)
}
