//! The summaries of each component's account (`cabwipe_runtime::account`, re-exported here):
//! latency percentiles in µs as every report prints them.

pub use cabwipe_runtime::account::{cpu_ns, InputTally, Latency, StatsOut};

/// Latency percentiles as every summary reports them (µs); only `count` when nothing was seen.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LatencySummary {
    pub count: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p50_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p999_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_us: Option<f64>,
    /// How many were over 1 ms (the launch summary's sample → bridge latency only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub over_1ms: Option<u64>,
}

impl LatencySummary {
    /// From p50, p99, p99.9 and the maximum in ns.
    pub fn from_ns(count: u64, p: [u64; 4]) -> LatencySummary {
        let us = |ns: u64| Some(ns as f64 / 1e3);
        LatencySummary {
            count,
            p50_us: us(p[0]),
            p99_us: us(p[1]),
            p999_us: us(p[2]),
            max_us: us(p[3]),
            over_1ms: None,
        }
    }

    pub fn empty() -> LatencySummary {
        LatencySummary { count: 0, p50_us: None, p99_us: None, p999_us: None, max_us: None, over_1ms: None }
    }

    /// Of a histogram.
    pub fn of(l: &Latency) -> LatencySummary {
        LatencySummary::from_ns(l.count(), l.percentiles())
    }
}
