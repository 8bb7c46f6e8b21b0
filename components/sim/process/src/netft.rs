//! The Net F/T emulator beside the sim plant (`[sensor.netft] emulate = true`): the plant's true wrench at F, plus the `[sensor]` bias and
//! noise, served over RDT/UDP at the box's rate, and the calibration page over HTTP — so that the
//! sensor stage's netft backend runs against the wire protocol with the simulated contact behind
//! it. In real time a thread samples at the device rate on its own absolute schedule (holding the
//! plant's latest wrench between plant samples); in lockstep the plant sends one period's records
//! right before each sample it publishes, so the run depends on the data only.

use anyhow::{Context, Result};
use cabwipe_netft::{Calibration, Counters, Emulator};
use cabwipe_sensor::{NetFtParams, SensorParams, SimSensor};
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub enum NetFtHost {
    Lockstep {
        emu: Box<Emulator>,
        sensor: Box<SimSensor>,
        per_period: u32,
        rate_hz: f64,
        _http: Option<Http>,
    },
    Thread {
        latest: Arc<Mutex<[f64; 6]>>,
        stop: Arc<AtomicBool>,
        thread: Option<JoinHandle<Counters>>,
        _http: Option<Http>,
    },
}

pub struct Http {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<std::io::Result<()>>>,
}

impl Drop for Http {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn http(p: &NetFtParams, cal: &Calibration) -> Result<Option<Http>> {
    if p.calibration != "fetch" && p.http.is_none() {
        return Ok(None);
    }
    let addr = p.http_address();
    let l = TcpListener::bind(&addr)
        .with_context(|| format!("netft emulator: cannot serve the calibration page on {addr}"))?;
    let mut served = cal.clone();
    if p.faults.wrong_counts_per_force > 0.0 {
        served.counts_per_force = p.faults.wrong_counts_per_force;
    }
    let page = served.render();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let thread = std::thread::Builder::new()
        .name("netft-http".into())
        .spawn(move || cabwipe_netft::emulator::serve_calibration(l, page, s2))?;
    Ok(Some(Http { stop, thread: Some(thread) }))
}

impl NetFtHost {
    /// `None` unless the manifest asks for an emulated box (`[sensor.netft] emulate = true`,
    /// whatever the sensor's backend: a graph that starts on the `sim` backend can be swapped
    /// to `netft` later).
    pub fn start(sensor: &SensorParams, control_rate_hz: f64, seed: u64, lockstep: bool) -> Result<Option<NetFtHost>> {
        let Some(p) = sensor.netft.as_ref().filter(|p| p.emulate) else { return Ok(None) };
        let addr = cabwipe_netft::resolve(&p.address, cabwipe_netft::RDT_PORT).map_err(anyhow::Error::msg)?;
        let cal = Calibration {
            counts_per_force: p.counts_per_force,
            counts_per_torque: p.counts_per_torque,
            force_unit: "N".into(),
            torque_unit: "Nm".into(),
        };
        let mut emu = Emulator::bind(addr, &cal, p.emulator_faults())
            .with_context(|| format!("netft emulator: cannot bind {addr} (UDP)"))?;
        let http = http(p, &cal)?;
        // The emulated box's own noise stream (a seed apart from the sim backend's).
        let mut noisy = SimSensor::new(sensor, seed ^ 0x4e46_5400, 0, control_rate_hz);
        if lockstep {
            let per_period = p.per_period(control_rate_hz);
            return Ok(Some(NetFtHost::Lockstep {
                emu: Box::new(emu),
                sensor: Box::new(noisy),
                per_period,
                rate_hz: p.rate_hz,
                _http: http,
            }));
        }
        let latest = Arc::new(Mutex::new([0.0; 6]));
        let stop = Arc::new(AtomicBool::new(false));
        let (l2, s2, rate) = (latest.clone(), stop.clone(), p.rate_hz);
        let thread = std::thread::Builder::new().name("netft-rdt".into()).spawn(move || {
            let period = Duration::from_secs_f64(1.0 / rate);
            let t0 = Instant::now();
            let mut k: u32 = 0;
            while !s2.load(Ordering::Relaxed) {
                emu.poll();
                let truth = *l2.lock().unwrap_or_else(|e| e.into_inner());
                let w = noisy.measure(&truth);
                emu.sample(&w, t0.elapsed().as_secs_f64());
                k += 1;
                // An absolute schedule: a late wake-up is caught up, not accumulated.
                let next = t0 + period * k;
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                } else if now - next > period * 100 {
                    k = (now.duration_since(t0).as_secs_f64() * rate) as u32;
                }
            }
            emu.counters
        })?;
        Ok(Some(NetFtHost::Thread { latest, stop, thread: Some(thread), _http: http }))
    }

    /// The plant's sample of `truth` at `t_s`, about to be published.
    pub fn on_sample(&mut self, truth: &[f64; 6], t_s: f64) {
        match self {
            NetFtHost::Lockstep { emu, sensor, per_period, rate_hz, .. } => {
                emu.poll();
                for i in 0..*per_period {
                    let w = sensor.measure(truth);
                    emu.sample(&w, t_s + i as f64 / *rate_hz);
                }
            }
            NetFtHost::Thread { latest, .. } => *latest.lock().unwrap_or_else(|e| e.into_inner()) = *truth,
        }
    }

    /// Stops serving; what the emulator did.
    pub fn finish(self) -> Counters {
        match self {
            NetFtHost::Lockstep { emu, .. } => emu.counters,
            NetFtHost::Thread { stop, mut thread, .. } => {
                stop.store(true, Ordering::Relaxed);
                thread.take().and_then(|t| t.join().ok()).unwrap_or_default()
            }
        }
    }
}

/// The counters as the plant's [`cabwipe_interfaces::ComponentStats::device`]
/// ([`cabwipe_interfaces::NETFT_EMULATOR_COUNTERS`]).
pub fn counters(c: &Counters) -> [u64; cabwipe_interfaces::DEVICE_COUNTERS] {
    [c.sent, c.dropped, c.reordered, c.duplicated, c.silenced, c.requests, 0, 0]
}
