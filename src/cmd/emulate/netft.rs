//! `cabwipe emulate netft`: a Net F/T box on this machine, to check a network set-up or a
//! client without a sensor — RDT on UDP and the calibration page on HTTP, serving a constant or
//! scripted wrench (see `cabwipe_netft::emulator` for what it follows of the manual and what it
//! simplifies). Runs until Ctrl-C or `--duration`.

use anyhow::{bail, Context, Result};
use cabwipe_netft::{Calibration, Emulator, Faults};
use std::net::TcpListener;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// `t,fx..tz` rows, sorted by time.
fn read_script(path: &PathBuf) -> Result<Vec<(f64, [f64; 6])>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty()
            || line.starts_with('#')
            || (i == 0 && line.chars().next().is_some_and(|c| c.is_alphabetic()))
        {
            continue;
        }
        let v = crate::cmd::kin::parse_list(line, &format!("{}:{}", path.display(), i + 1))?;
        let Ok(row): Result<[f64; 7], _> = v.try_into() else {
            bail!("{}:{}: a row needs 7 values: t_s,fx,fy,fz,tx,ty,tz", path.display(), i + 1);
        };
        if rows.last().is_some_and(|(t, _): &(f64, _)| row[0] < *t) {
            bail!("{}:{}: times must not go back", path.display(), i + 1);
        }
        rows.push((row[0], [row[1], row[2], row[3], row[4], row[5], row[6]]));
    }
    if rows.is_empty() {
        bail!("{}: no rows", path.display());
    }
    Ok(rows)
}

fn scripted(rows: &[(f64, [f64; 6])], t: f64) -> [f64; 6] {
    match rows.iter().position(|(ti, _)| *ti > t) {
        None => rows[rows.len() - 1].1,
        Some(0) => rows[0].1,
        Some(i) => {
            let ((t0, a), (t1, b)) = (rows[i - 1], rows[i]);
            let s = (t - t0) / (t1 - t0);
            std::array::from_fn(|k| a[k] + s * (b[k] - a[k]))
        }
    }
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
    let constant: [f64; 6] = crate::cmd::kin::parse_list(&a.wrench, "--wrench")?
        .try_into()
        .map_err(|_| anyhow::anyhow!("--wrench needs 6 values: fx,fy,fz,tx,ty,tz"))?;
    let script = a.script.as_ref().map(read_script).transpose()?;
    let cal = Calibration {
        counts_per_force: a.counts_per_force,
        counts_per_torque: a.counts_per_torque,
        force_unit: "N".into(),
        torque_unit: "Nm".into(),
    };
    let faults = Faults {
        loss_pct: a.loss,
        reorder_pct: a.reorder,
        duplicate_pct: a.duplicate,
        status,
        silence_at_s: a.silence_at,
        silence_ms: a.silence_ms,
        seed: a.seed,
    };
    let rdt = cabwipe_netft::resolve(&a.rdt, cabwipe_netft::RDT_PORT).map_err(anyhow::Error::msg)?;
    let mut emu = Emulator::bind(rdt, &cal, faults).with_context(|| format!("cannot bind {rdt} (UDP)"))?;
    let stop_http = Arc::new(AtomicBool::new(false));
    let http = if a.http == "off" {
        None
    } else {
        let l = TcpListener::bind(&a.http).with_context(|| format!("cannot serve HTTP on {}", a.http))?;
        let mut page = cal.clone();
        if let Some(c) = a.wrong_counts_per_force {
            page.counts_per_force = c;
        }
        let (page, s2) = (page.render(), stop_http.clone());
        Some(std::thread::spawn(move || cabwipe_netft::emulator::serve_calibration(l, page, s2)))
    };
    super::stop_on_signals();
    eprintln!(
        "emulate netft: RDT on {}, calibration page on {}, {} Hz; Ctrl-C to stop",
        emu.local_addr()?,
        if a.http == "off" { "nothing".to_string() } else { format!("http://{}/netftcalapi.xml", a.http) },
        a.rate
    );
    let mut rng = cabwipe_sensor::SimSensor::new(
        &cabwipe_sensor::SensorParams {
            noise_force_std: a.noise,
            noise_torque_std: a.noise / 100.0,
            ..toml::from_str("").expect("defaults")
        },
        a.seed,
        0,
        a.rate,
    );
    let period = Duration::from_secs_f64(1.0 / a.rate);
    let t0 = Instant::now();
    let mut k: u64 = 0;
    while !super::stopped() {
        let t = t0.elapsed().as_secs_f64();
        if a.duration.is_some_and(|d| t >= d) {
            break;
        }
        emu.poll();
        let truth = script.as_ref().map_or(constant, |s| scripted(s, t));
        emu.sample(&rng.measure(&truth), t);
        k += 1;
        let next = t0 + period.mul_f64(k as f64);
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    stop_http.store(true, Ordering::Relaxed);
    if let Some(h) = http {
        let _ = h.join();
    }
    let c = emu.counters;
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

#[cfg(test)]
mod tests {
    #[test]
    fn a_script_is_interpolated_and_held() {
        let rows = vec![(0.0, [0.0; 6]), (1.0, [10.0, 0.0, -2.0, 0.0, 0.0, 1.0])];
        assert_eq!(super::scripted(&rows, 0.5)[0], 5.0);
        assert_eq!(super::scripted(&rows, 0.5)[2], -1.0);
        assert_eq!(super::scripted(&rows, 3.0)[5], 1.0);
        assert_eq!(super::scripted(&rows, -1.0)[0], 0.0);
    }
}
