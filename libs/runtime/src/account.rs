//! Each component's own account ([`ComponentStats`]): rejected and dropped inputs, CPU time, and
//! per input the latency from the sensor sample to the message's arrival — what `launch` sums
//! into its summary and `bench` reports per hop. Built-in components and user nodes (the SDK)
//! publish it alike.

use crate::{monotonic_ns, Output, RuntimeError};
use cabwipe_interfaces::{text_field, ComponentStats, Freshness, Header, DEVICE_COUNTERS, STATS_INPUTS};
use std::cell::Cell;
use std::rc::Rc;

/// A latency histogram: 1 µs buckets up to 20 ms, beyond that one overflow bucket (whose
/// percentile reads as the maximum seen). Fixed memory, no allocation per sample.
#[derive(Debug, Clone)]
pub struct Latency {
    buckets: Vec<u32>,
    count: u64,
    max_ns: u64,
}

const BUCKETS: usize = 20_000;

impl Default for Latency {
    fn default() -> Self {
        Latency { buckets: vec![0; BUCKETS + 1], count: 0, max_ns: 0 }
    }
}

impl Latency {
    pub fn record(&mut self, ns: u64) {
        let b = ((ns / 1000) as usize).min(BUCKETS);
        self.buckets[b] += 1;
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// p50, p99, p99.9 (upper edge of the bucket holding the nearest-rank sample, at most the
    /// maximum) and the maximum (ns); zeros when empty.
    pub fn percentiles(&self) -> [u64; 4] {
        if self.count == 0 {
            return [0; 4];
        }
        let q = |p: f64| {
            let rank = ((p * self.count as f64).ceil() as u64).clamp(1, self.count);
            let mut seen = 0u64;
            for (i, n) in self.buckets.iter().enumerate() {
                seen += *n as u64;
                if seen >= rank {
                    return if i == BUCKETS { self.max_ns } else { ((i as u64 + 1) * 1000).min(self.max_ns) };
                }
            }
            self.max_ns
        };
        [q(0.5), q(0.99), q(0.999), self.max_ns]
    }
}

/// One input of a component: what it dropped as stale, and the latency of what it took.
#[derive(Debug, Clone, Default)]
pub struct InputTally {
    pub fresh: Freshness,
    pub latency: Latency,
}

impl InputTally {
    /// Whether to take this message (see [`Freshness`]); records its latency if so.
    pub fn accept(&mut self, h: &Header) -> bool {
        if !self.fresh.accept(h) {
            return false;
        }
        if h.origin_wall_ns > 0 {
            self.latency.record(monotonic_ns().saturating_sub(h.origin_wall_ns));
        }
        true
    }
}

/// User + system CPU time of this process so far (ns).
pub fn cpu_ns() -> u64 {
    rusage_ns(libc::RUSAGE_SELF)
}

/// User + system CPU time (ns) of `who` (`RUSAGE_SELF`, `RUSAGE_CHILDREN`: the reaped ones).
pub(crate) fn rusage_ns(who: libc::c_int) -> u64 {
    // SAFETY: getrusage writes into the struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(who, &mut u) };
    let t = |tv: libc::timeval| tv.tv_sec as u64 * 1_000_000_000 + tv.tv_usec as u64 * 1000;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Publishes a component's [`ComponentStats`] about once a second.
pub struct StatsOut {
    out: Output<ComponentStats>,
    name: [u8; 32],
    generation: u32,
    seq: u64,
    last: u64,
    device: Rc<Cell<[u64; DEVICE_COUNTERS]>>,
}

impl StatsOut {
    pub fn open(
        node: &crate::GraphNode,
        graph: &crate::Graph,
        name: &str,
        generation: u32,
    ) -> Result<Self, RuntimeError> {
        Ok(StatsOut {
            out: Output::open(node, graph, cabwipe_interfaces::services::COMPONENT_STATS)?,
            name: text_field(name),
            generation,
            seq: 0,
            last: monotonic_ns(),
            device: Rc::new(Cell::new([0; DEVICE_COUNTERS])),
        })
    }

    /// Where a device backend keeps its counters: what it sets there goes out with every
    /// account from then on.
    pub fn device_counters(&self) -> Rc<Cell<[u64; DEVICE_COUNTERS]>> {
        self.device.clone()
    }

    fn send(&mut self, inputs: &[&InputTally], rejected: u64, last: bool) -> Result<(), RuntimeError> {
        let mut s = ComponentStats {
            header: Header { seq: self.seq, generation: self.generation, ..Default::default() },
            component: self.name,
            rejected,
            cpu_ns: cpu_ns(),
            last: last as u32,
            device: self.device.get(),
            allocations: crate::allocations::total() as u32,
            ..Default::default()
        };
        for (i, t) in inputs.iter().take(STATS_INPUTS).enumerate() {
            s.dropped += t.fresh.dropped;
            s.input_count[i] = t.latency.count();
            s.input_latency_ns[i] = t.latency.percentiles();
        }
        self.seq += 1;
        self.out.send(s)?;
        Ok(())
    }

    /// Publishes if a second has passed since the last time.
    pub fn tick(&mut self, inputs: &[&InputTally], rejected: u64) -> Result<(), RuntimeError> {
        if monotonic_ns() - self.last >= 1_000_000_000 {
            self.last = monotonic_ns();
            self.send(inputs, rejected, false)?;
        }
        Ok(())
    }

    /// Publishes now (something the launcher must hear of at once changed).
    pub fn send_now(&mut self, inputs: &[&InputTally], rejected: u64) -> Result<(), RuntimeError> {
        self.last = monotonic_ns();
        self.send(inputs, rejected, false)
    }

    /// The last account, as the component stops.
    pub fn finish(&mut self, inputs: &[&InputTally], rejected: u64) {
        let _ = self.send(inputs, rejected, true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_match_sorting_to_the_bucket_width() {
        let mut l = Latency::default();
        // A deterministic spread: 10 000 values from 20 µs to ~3 ms, and one 50 ms outlier.
        let mut v: Vec<u64> = (0..10_000u64).map(|i| 20_000 + (i * 7919 % 10_000) * 300).collect();
        v.push(50_000_000);
        for x in &v {
            l.record(*x);
        }
        v.sort_unstable();
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        let p = l.percentiles();
        for (k, q) in [0.5, 0.99, 0.999].into_iter().enumerate() {
            let exact = rank(q);
            assert!(p[k] >= exact && p[k] <= exact + 1000, "p{q}: {} vs {exact}", p[k]);
        }
        assert_eq!(p[3], 50_000_000);
        assert_eq!(Latency::default().percentiles(), [0; 4]);
    }
}
