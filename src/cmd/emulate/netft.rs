//! `cabwipe emulate netft`: a Net F/T box on this machine, to check a network set-up or a
//! client without a sensor — RDT on UDP and the calibration page on HTTP, serving a constant or
//! scripted wrench (see `cabwipe_netft::emulator` for what it follows of the manual and what it
//! simplifies). Runs until Ctrl-C or `--duration`.

use anyhow::{bail, Context, Result};
use cabwipe_netft::{Calibration, Faults};
use cabwipe_sim_process::netft_box::{read_script, serve, BoxOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct NetFtArgs {
    /// Where RDT requests are answered (UDP).
    #[arg(long, default_value = "127.0.0.1:49152")]
    rdt: String,
    /// Where `/netftcalapi.xml` is served (TCP); `off` for none.
    #[arg(long, default_value = "127.0.0.1:8080")]
    http: String,
    /// The wrench served, `fx,fy,fz,tx,ty,tz` (N, N·m).
    #[arg(long, default_value = "0,0,0,0,0,0", allow_hyphen_values = true)]
    wrench: String,
    /// A scripted wrench instead: CSV rows `t_s,fx,fy,fz,tx,ty,tz`, interpolated linearly in time
    /// and held after the last row (a header line is skipped).
    #[arg(long)]
    script: Option<PathBuf>,
    /// Device rate (Hz).
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Gaussian noise added to each force axis (N); torques get 1/100 of it (N·m).
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    #[arg(long, default_value_t = 1_000_000.0)]
    counts_per_force: f64,
    #[arg(long, default_value_t = 1_000_000.0)]
    counts_per_torque: f64,
    /// Faults: datagrams lost, reordered, duplicated (%).
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    #[arg(long, default_value_t = 0.0)]
    reorder: f64,
    #[arg(long, default_value_t = 0.0)]
    duplicate: f64,
    /// Status word of every record (e.g. 0x80000000).
    #[arg(long, default_value = "0")]
    status: String,
    /// Silence from this time (s after start) for `--silence-ms`.
    #[arg(long, default_value_t = 0.0)]
    silence_at: f64,
    #[arg(long, default_value_t = 0.0)]
    silence_ms: f64,
    /// Counts per force the calibration page claims (a wrong page).
    #[arg(long)]
    wrong_counts_per_force: Option<f64>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// The counters at exit as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &NetFtArgs) -> Result<ExitCode> {
    if !(a.rate > 0.0 && a.rate <= 10_000.0) {
        bail!("--rate {}: must be in (0, 10000] Hz", a.rate);
    }
    for (k, v) in [("--loss", a.loss), ("--reorder", a.reorder), ("--duplicate", a.duplicate)] {
        if !(0.0..=100.0).contains(&v) {
            bail!("{k} {v}: must be a percentage");
        }
    }
    let status = match a.status.strip_prefix("0x") {
        Some(h) => u32::from_str_radix(h, 16),
        None => a.status.parse(),
    }
    .with_context(|| format!("--status {}: not a number", a.status))?;
    let wrench: [f64; 6] = crate::cmd::kin::parse_list(&a.wrench, "--wrench")?
        .try_into()
        .map_err(|_| anyhow::anyhow!("--wrench needs 6 values: fx,fy,fz,tx,ty,tz"))?;
    let o = BoxOptions {
        rdt: a.rdt.clone(),
        http: (a.http != "off").then(|| a.http.clone()),
        wrench,
        script: a.script.as_deref().map(read_script).transpose()?,
        rate: a.rate,
        noise: a.noise,
        calibration: Calibration {
            counts_per_force: a.counts_per_force,
            counts_per_torque: a.counts_per_torque,
            force_unit: "N".into(),
            torque_unit: "Nm".into(),
        },
        page_counts_per_force: a.wrong_counts_per_force,
        faults: Faults {
            loss_pct: a.loss,
            reorder_pct: a.reorder,
            duplicate_pct: a.duplicate,
            status,
            silence_at_s: a.silence_at,
            silence_ms: a.silence_ms,
            seed: a.seed,
        },
        seed: a.seed,
        duration: a.duration,
    };
    super::stop_on_signals();
    let page = if a.http == "off" { "nothing".to_string() } else { format!("http://{}/netftcalapi.xml", a.http) };
    let c = serve(&o, super::stopped, |rdt| {
        eprintln!("emulate netft: RDT on {rdt}, calibration page on {page}, {} Hz; Ctrl-C to stop", a.rate)
    })?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "sent": c.sent, "dropped": c.dropped, "reordered": c.reordered, "duplicated": c.duplicated, "silenced": c.silenced, "requests": c.requests })
        );
    } else {
        eprintln!(
            "emulate netft: sent {}, dropped {}, reordered {}, duplicated {}, silenced {}, {} requests",
            c.sent, c.dropped, c.reordered, c.duplicated, c.silenced, c.requests
        );
    }
    Ok(ExitCode::SUCCESS)
}
