//! The sensor stage's `ur_rtde` backend: the e-Series wrist F/T sensor through RTDE
//! (`ft_raw_wrench`, with `timestamp`), its own connection beside the bridge's. Paced by the
//! graph's sample clock (`sim/wrench`): at each tick the sample of that time (lockstep: the plant
//! sent it before the tick) or the newest that arrived (real time), re-expressed from the flange
//! frame N in the sensor frame F (see `cabwipe_sensor::ur`), validated and low-passed like every
//! backend's samples. `pace = "device"`: every RTDE sample is published, on a timer at the
//! control rate. A controller without the field (a CB3, or software before 5.9) is refused at
//! start with the field named.

use crate::SensorConfig;
use anyhow::{anyhow, bail, Result};
use cabwipe_interfaces::services::{RAW_WRENCH, SIM_TRUE_WRENCH};
use cabwipe_interfaces::{RawWrench, DEVICE_COUNTERS};
use cabwipe_kinematics::tool::wrench_in;
use cabwipe_node::kit::{one_input, serve, Ctx, Outcome};
use cabwipe_node::transport::{In, Out};
use cabwipe_runtime::Wake;
use cabwipe_runtime::{monotonic_ns, periods, Graph};
use cabwipe_sensor::{SampleFilter, UrSensorParams};
use cabwipe_ur_rtde::client::{Client, ClientError};
use cabwipe_ur_rtde::codec::Value;
use cabwipe_ur_rtde::robot::Addresses;
use nalgebra::Isometry3;
use std::time::{Duration, Instant};

struct Wrist {
    client: Client,
    n_t_f: Isometry3<f64>,
    /// The newest sample: its time (controller s) and the wrench in F.
    last: Option<(f64, [f64; 6])>,
    fresh: bool,
    samples: u64,
    stale_ticks: u64,
}

impl Wrist {
    fn open(c: &SensorConfig, graph: &Graph, rate_hz: f64, p: &UrSensorParams) -> Result<Wrist> {
        let at = if c.ur_emulated {
            cabwipe_node::rendezvous::wait_for_text(
                graph,
                cabwipe_node::rendezvous::UR_CONTROLLER,
                "UR controller",
                Addresses::from_text,
            )?
        } else {
            let host =
                if p.address.is_empty() { c.ur_bridge_address.clone().unwrap_or_default() } else { p.address.clone() };
            Addresses::standard(&host)
        };
        let timeout = Duration::from_secs_f64(p.timeout_s);
        let err = |e: ClientError| anyhow!("{}: {e}", at.rtde);
        let mut client = Client::connect(&at.rtde, timeout).map_err(err)?;
        match client.setup_outputs(rate_hz, &["timestamp", "ft_raw_wrench"]) {
            Err(ClientError::Field { name, why }) if why == "NOT_FOUND" => bail!(
                "the controller at {} (software {}.{}) has no `{name}`: the wrist sensor is an e-Series one, read \
                 through RTDE from software 5.9",
                at.rtde,
                client.version[0],
                client.version[1]
            ),
            r => r.map_err(err)?,
        };
        client.start().map_err(err)?;
        Ok(Wrist { client, n_t_f: c.n_t_f, last: None, fresh: false, samples: 0, stale_ticks: 0 })
    }

    fn take(&mut self, v: &[Value]) -> Result<()> {
        match v {
            [Value::Double(t), Value::Vector6d(w)] => {
                // ft_raw_wrench is in N; F's pose in N turns it into F.
                self.last = Some((*t, wrench_in(&self.n_t_f, *w)));
                self.fresh = true;
                self.samples += 1;
                Ok(())
            }
            other => bail!("the controller's sample does not match the recipe: {other:?}"),
        }
    }

    fn drain(&mut self) -> Result<Vec<(f64, [f64; 6])>> {
        let mut all = Vec::new();
        for v in self.client.drain().map_err(|e| anyhow!("the RTDE connection was lost: {e}"))? {
            self.take(&v)?;
            all.extend(self.last);
        }
        Ok(all)
    }

    /// Lockstep: reads until the sample of time `t_s` (± half a period) is in, up to 1 s.
    fn wait_for(&mut self, t_s: f64, half_period: f64) -> Result<()> {
        let deadline = Instant::now() + Duration::from_secs(1);
        while self.last.is_none_or(|(t, _)| t < t_s - half_period) {
            match self.client.sample(deadline).map_err(|e| anyhow!("the RTDE connection was lost: {e}"))? {
                Some(v) => self.take(&v)?,
                None => break,
            }
        }
        Ok(())
    }

    fn counters(&self) -> [u64; DEVICE_COUNTERS] {
        let mut c = [0; DEVICE_COUNTERS];
        c[0] = self.samples;
        c[2] = self.stale_ticks;
        c
    }
}

pub fn run(k: &mut Ctx, c: &SensorConfig) -> Result<()> {
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let p = c.sensor.ur_rtde.clone().unwrap_or_default();
    let out = Out::<RawWrench>::open(ports, RAW_WRENCH)?;
    let mut filter = SampleFilter::new(c.sensor, k.generation, rate);
    let mut wrist = Wrist::open(c, graph, rate, &p)?;
    let counters = stats.device_counters();
    let result = if p.pace == "device" {
        skips.ready()?;
        let result = serve(graph, &[], Some(periods(rate, 1.0)), |w| {
            if w == Wake::Tick {
                for (t, w) in wrist.drain()? {
                    crate::publish(&out, filter.accept(w, (t * 1e9) as u64, None, monotonic_ns()))?;
                }
                counters.set(wrist.counters());
            }
            stats.tick(&[], filter.rejected())?;
            Ok(true)
        });
        stats.finish(&[], filter.rejected());
        result
    } else {
        let input = In::<RawWrench>::open(ports, SIM_TRUE_WRENCH)?;
        let lockstep = graph.lossless();
        one_input(graph, &input, rate, stats, skips, |tick| {
            let t_s = tick.header.source_stamp_ns as f64 * 1e-9;
            wrist.fresh = false;
            wrist.drain()?;
            if lockstep {
                wrist.wait_for(t_s, 0.5 / rate)?;
            }
            counters.set(wrist.counters());
            let Some((_, w)) = wrist.last.filter(|_| wrist.fresh) else {
                wrist.stale_ticks += 1;
                return Ok(Outcome::Nothing);
            };
            crate::publish(&out, filter.accept(w, tick.header.source_stamp_ns, Some(tick.header.seq), monotonic_ns()))
        })
    };
    let _ = wrist.client.pause();
    counters.set(wrist.counters());
    result
}
