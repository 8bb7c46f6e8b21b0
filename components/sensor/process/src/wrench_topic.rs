//! The loop of a sensor backend that reads `WrenchStamped` messages from a topic graph — ROS 1
//! ([`crate::ros1_wrench`]) or ROS 2 over DDS ([`crate::ros2_wrench`]) — in the sensor frame F.
//! Paced by the graph's sample clock (`sim/wrench`): at each tick the newest message (from an
//! emulator, stamped with the plant's time: the one of the tick), validated and low-passed like
//! every backend's samples; a tick with no new message publishes nothing (the graph holds the
//! arm as for a dead sensor). `pace = "device"`: every message is a sample, published as it
//! arrives. A message of another `frame_id` than the manifest's is rejected and counted.

use crate::SensorConfig;
use anyhow::Result;
use cabwipe_interfaces::services::{RAW_WRENCH, SIM_TRUE_WRENCH};
use cabwipe_interfaces::{RawWrench, DEVICE_COUNTERS};
use cabwipe_node::kit::{one_input, serve as serve_inputs, Ctx, Outcome};
use cabwipe_node::transport::{In, Out};
use cabwipe_runtime::{monotonic_ns, periods, FdWake, Wake};
use cabwipe_sensor::SampleFilter;
use std::time::{Duration, Instant};

/// One message as the loop needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub frame_id: String,
    pub stamp_ns: u64,
    pub wrench: [f64; 6],
}

/// A subscription of WrenchStamped messages on some middleware.
pub trait Source {
    /// The messages that arrived (an `Err` for one that did not decode).
    fn drain(&mut self) -> Vec<Result<Sample, String>>;
    /// Waits up to `wait` for messages; those that arrived.
    fn wait(&mut self, wait: Duration) -> Vec<Result<Sample, String>>;
    /// A descriptor readable when messages have arrived (for the wait set, `pace = "device"`).
    fn wake(&self) -> Result<FdWake>;
}

/// The loop's settings, from the backend's table.
pub struct Settings<'a> {
    pub frame_id: &'a str,
    pub device_paced: bool,
    pub emulate: bool,
}

/// The newest accepted message, and the counts of
/// [`cabwipe_interfaces::ROS1_WRENCH_CLIENT_COUNTERS`] (messages, stale ticks, wrong frame,
/// undecodable).
struct Checked<'a> {
    frame_id: &'a str,
    last: Option<(f64, [f64; 6])>,
    fresh: bool,
    counts: [u64; 4],
}

impl Checked<'_> {
    fn take(&mut self, m: Result<Sample, String>) -> Option<(f64, [f64; 6])> {
        self.counts[0] += 1;
        match m {
            Ok(m) if !self.frame_id.is_empty() && m.frame_id != self.frame_id => {
                if self.counts[2] == 0 {
                    eprintln!(
                        "sensor: a wrench in frame `{}` on the topic, not `{}`: rejected (and every other such)",
                        m.frame_id, self.frame_id
                    );
                }
                self.counts[2] += 1;
                None
            }
            Ok(m) => {
                let s = (m.stamp_ns as f64 * 1e-9, m.wrench);
                self.last = Some(s);
                self.fresh = true;
                Some(s)
            }
            Err(_) => {
                self.counts[3] += 1;
                None
            }
        }
    }

    fn all(&mut self, ms: Vec<Result<Sample, String>>) -> Vec<(f64, [f64; 6])> {
        ms.into_iter().filter_map(|m| self.take(m)).collect()
    }

    /// Emulated (stamped in plant time): reads until the message of the tick at `t_s` is in.
    fn wait_for(&mut self, src: &mut dyn Source, t_s: f64, half_period: f64, wait: Duration) {
        let deadline = Instant::now() + wait;
        while self.last.is_none_or(|(t, _)| t < t_s - half_period) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            let got = src.wait(left);
            self.all(got);
        }
    }

    fn counters(&self) -> [u64; DEVICE_COUNTERS] {
        let mut c = [0; DEVICE_COUNTERS];
        c[..4].copy_from_slice(&self.counts);
        c
    }
}

/// The stage over `src`; `first` is the message the backend read at start, if it did.
pub fn serve(k: &mut Ctx, c: &SensorConfig, src: &mut dyn Source, s: Settings, first: Option<Sample>) -> Result<()> {
    let rate = k.rate;
    let Ctx { ports, stats, skips, .. } = k;
    let graph = ports.graph;
    let out = Out::<RawWrench>::open(ports, RAW_WRENCH)?;
    let mut filter = SampleFilter::new(c.sensor, k.generation, rate);
    let mut topic = Checked { frame_id: s.frame_id, last: None, fresh: false, counts: [0; 4] };
    if let Some(m) = first {
        topic.take(Ok(m));
    }
    let counters = stats.device_counters();
    let result = if s.device_paced {
        skips.ready()?;
        let wake = src.wake()?;
        let result = serve_inputs(graph, &[(cabwipe_runtime::Wakeup::Fd(&wake), None)], None, |w| {
            if w == Wake::Data(0) {
                let got = src.drain();
                for (t, w) in topic.all(got) {
                    crate::publish(&out, filter.accept(w, (t * 1e9) as u64, None, monotonic_ns()))?;
                }
                counters.set(topic.counters());
            }
            stats.tick(&[], filter.rejected())?;
            Ok(true)
        });
        stats.finish(&[], filter.rejected());
        result
    } else {
        let input = In::<RawWrench>::open(ports, SIM_TRUE_WRENCH)?;
        // The emulator stamps in plant time: wait for the tick's own message (in lockstep up to
        // 1 s; in real time half a period — it left the plant just before the tick).
        let wait = match (s.emulate, graph.lossless()) {
            (_, true) => Some(Duration::from_secs(1)),
            (true, false) => Some(periods(rate, 0.5)),
            (false, false) => None,
        };
        one_input(graph, &input, rate, stats, skips, |tick| {
            let t_s = tick.header.source_stamp_ns as f64 * 1e-9;
            topic.fresh = false;
            let got = src.drain();
            topic.all(got);
            if let Some(wait) = wait {
                topic.wait_for(src, t_s, 0.5 / rate, wait);
            }
            counters.set(topic.counters());
            let Some((_, w)) = topic.last.filter(|_| topic.fresh) else {
                topic.counts[1] += 1;
                return Ok(Outcome::Nothing);
            };
            crate::publish(&out, filter.accept(w, tick.header.source_stamp_ns, Some(tick.header.seq), monotonic_ns()))
        })
    };
    counters.set(topic.counters());
    result
}
