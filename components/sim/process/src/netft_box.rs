//! `cabwipe emulate netft`'s box: a Net F/T box on this machine with no plant behind it — RDT on
//! UDP and the calibration page on HTTP (`cabwipe_netft::emulator`), serving a constant or a
//! scripted wrench with optional noise and faults, to check a network set-up or a client without
//! a sensor. (Inside a simulated graph the plant serves the box instead: `crate::netft`.)

use anyhow::{bail, Context, Result};
use cabwipe_netft::{Calibration, Counters, Emulator, Faults};
use std::net::{SocketAddr, TcpListener};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the box serves and how.
pub struct BoxOptions {
    /// Where RDT requests are answered (UDP).
    pub rdt: String,
    /// Where `/netftcalapi.xml` is served (TCP); `None`: no page.
    pub http: Option<String>,
    /// The wrench served (N, N·m), unless a script is given.
    pub wrench: [f64; 6],
    /// `(t_s, wrench)` rows, interpolated linearly in time and held after the last.
    pub script: Option<Vec<(f64, [f64; 6])>>,
    /// Device rate (Hz).
    pub rate: f64,
    /// Gaussian noise on each force axis (N); torques get 1/100 of it.
    pub noise: f64,
    pub calibration: Calibration,
    /// Counts per force the page claims (a wrong page), if not the true ones.
    pub page_counts_per_force: Option<f64>,
    pub faults: Faults,
    pub seed: u64,
    /// Stop after this long (s).
    pub duration: Option<f64>,
}

/// `t,fx..tz` rows of a script file (a header line and `#` comments skipped), sorted by time.
pub fn read_script(path: &Path) -> Result<Vec<(f64, [f64; 6])>> {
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
        let at = format!("{}:{}", path.display(), i + 1);
        let mut v = Vec::new();
        for (k, x) in line.split(',').enumerate() {
            let x: f64 =
                x.trim().parse().with_context(|| format!("{at}: value {} (`{}`) is not a number", k + 1, x.trim()))?;
            if !x.is_finite() {
                bail!("{at}: value {} is not finite", k + 1);
            }
            v.push(x);
        }
        let Ok(row): Result<[f64; 7], _> = v.try_into() else {
            bail!("{at}: a row needs 7 values: t_s,fx,fy,fz,tx,ty,tz");
        };
        if rows.last().is_some_and(|(t, _): &(f64, _)| row[0] < *t) {
            bail!("{at}: times must not go back");
        }
        rows.push((row[0], [row[1], row[2], row[3], row[4], row[5], row[6]]));
    }
    if rows.is_empty() {
        bail!("{}: no rows", path.display());
    }
    Ok(rows)
}

/// The scripted wrench at `t`: interpolated between rows, held before the first and after the last.
pub fn scripted(rows: &[(f64, [f64; 6])], t: f64) -> [f64; 6] {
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

/// Serves the box until `stopped()` or the duration; `ready` is told where RDT listens (and the
/// page's address) once both are bound. Returns what the box did.
pub fn serve(o: &BoxOptions, stopped: impl Fn() -> bool, ready: impl FnOnce(SocketAddr)) -> Result<Counters> {
    let rdt = cabwipe_netft::resolve(&o.rdt, cabwipe_netft::RDT_PORT).map_err(anyhow::Error::msg)?;
    let mut emu =
        Emulator::bind(rdt, &o.calibration, o.faults.clone()).with_context(|| format!("cannot bind {rdt} (UDP)"))?;
    let stop_http = Arc::new(AtomicBool::new(false));
    let http = match &o.http {
        None => None,
        Some(addr) => {
            let l = TcpListener::bind(addr).with_context(|| format!("cannot serve HTTP on {addr}"))?;
            let mut page = o.calibration.clone();
            if let Some(c) = o.page_counts_per_force {
                page.counts_per_force = c;
            }
            let (page, s2) = (page.render(), stop_http.clone());
            Some(std::thread::spawn(move || cabwipe_netft::emulator::serve_calibration(l, page, s2)))
        }
    };
    ready(emu.local_addr()?);
    let mut rng = cabwipe_sensor::SimSensor::new(
        &cabwipe_sensor::SensorParams {
            noise_force_std: o.noise,
            noise_torque_std: o.noise / 100.0,
            ..toml::from_str("").expect("defaults")
        },
        o.seed,
        0,
        o.rate,
    );
    let period = Duration::from_secs_f64(1.0 / o.rate);
    let t0 = Instant::now();
    let mut k: u64 = 0;
    while !stopped() {
        let t = t0.elapsed().as_secs_f64();
        if o.duration.is_some_and(|d| t >= d) {
            break;
        }
        emu.poll();
        let truth = o.script.as_ref().map_or(o.wrench, |s| scripted(s, t));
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
    Ok(emu.counters)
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
