//! How the loop's cost grows as a cell adds readers and large streams (`cabwipe bench
//! --observers N,… --payload-bytes B,…`): both process graphs (iceoryx2 on wait sets, Unix
//! sockets) again with N passive observers of every service, and with one observer reading a
//! stream of B bytes per cycle from the sensor, and — when both are given — with the most of
//! each at once. Each run is set against the run without either (N = 0, B = 0) of the same
//! invocation; `--plot DIR` draws p99 and CPU per cycle against N and against B.

use crate::{per, process_graph, ratio};
use anyhow::{Context, Result};
use cabwipe_plots::{lines, Series, BLUE_LINE, ORANGE_LINE};
use serde_json::{json, Value};
use std::path::Path;

/// One run of the sweep: how many observers, how many bytes per cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    pub observers: usize,
    pub payload_bytes: usize,
}

/// The runs `--observers` and `--payload-bytes` ask for (zeros are the base run, already made):
/// each N alone, each B with its one reader, and the largest of both together.
pub fn loads(observers: &[usize], payloads: &[usize]) -> Vec<Load> {
    let mut out: Vec<Load> =
        observers.iter().filter(|n| **n > 0).map(|&n| Load { observers: n, payload_bytes: 0 }).collect();
    out.extend(payloads.iter().filter(|b| **b > 0).map(|&b| Load { observers: 1, payload_bytes: b }));
    let (n, b) = (observers.iter().copied().max().unwrap_or(0), payloads.iter().copied().max().unwrap_or(0));
    let both = Load { observers: n.max(1), payload_bytes: b };
    if n > 0 && b > 0 && !out.contains(&both) {
        out.push(both);
    }
    out
}

fn growth(with: &Value, base: &Value) -> Value {
    json!({ "p99": ratio(with, base, "p99_us"), "cpu": per(&with["cpu_us_per_cycle"], &base["cpu_us_per_cycle"]) })
}

/// Runs every load in both process graphs; `base` = the two graphs' runs without load.
pub fn sweep(path: &Path, seconds: f64, loads: &[Load], base: (&Value, &Value), quiet: bool) -> Result<Vec<Value>> {
    let mut out = Vec::new();
    for l in loads {
        if !quiet {
            eprintln!(
                "bench: … both graphs with {} observers and {} bytes per cycle to observer 0 …",
                l.observers, l.payload_bytes
            );
        }
        let g = process_graph(path, seconds, false, *l)?;
        let s = process_graph(path, seconds, true, *l)?;
        out.push(json!({
            "observers": l.observers,
            "payload_bytes": l.payload_bytes,
            "growth_over_base": { "iceoryx2": growth(&g, base.0), "unix_sockets": growth(&s, base.1) },
            "iceoryx2_graph": g,
            "unix_socket_graph": s,
        }));
    }
    Ok(out)
}

/// One x axis of the plots: which runs of the sweep it shows, and where each sits on it.
struct Axis {
    name: &'static str,
    label: &'static str,
    keep: fn(&Value) -> bool,
    x: fn(&Value) -> f64,
}

/// One y axis: a figure of a run.
struct Measure {
    name: &'static str,
    title: &'static str,
    label: &'static str,
    y: fn(&Value) -> Option<f64>,
}

const AXES: [Axis; 2] = [
    Axis {
        name: "observers",
        label: "observers of every service (N)",
        keep: |r| r["payload_bytes"] == 0,
        x: |r| r["observers"].as_f64().unwrap_or(0.0),
    },
    Axis {
        name: "payload",
        label: "stream to one observer (MiB per cycle)",
        keep: |r| r["observers"] == 1 && r["payload_bytes"] != 0,
        x: |r| r["payload_bytes"].as_f64().unwrap_or(0.0) / 1048576.0,
    },
];

const MEASURES: [Measure; 2] = [
    Measure {
        name: "p99",
        title: "p99",
        label: "sample → command p99 (µs)",
        y: |v| v["latency_sample_to_bridge"]["p99_us"].as_f64(),
    },
    Measure { name: "cpu", title: "CPU", label: "CPU per control cycle (µs)", y: |v| v["cpu_us_per_cycle"].as_f64() },
];

/// p99 and CPU per cycle against N (runs without a stream) and against B (runs with one
/// observer), each variant a line from the base run; PNG and SVG in `dir`.
pub fn plot(dir: &Path, base: (&Value, &Value), sweep: &[Value]) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    for axis in &AXES {
        let rows: Vec<&Value> = sweep.iter().filter(|r| (axis.keep)(r)).collect();
        if rows.is_empty() {
            continue;
        }
        for m in &MEASURES {
            let line = |base: &Value, key: &str| -> Vec<(f64, f64)> {
                let mut pts: Vec<(f64, f64)> = (m.y)(base).map(|v| (0.0, v)).into_iter().collect();
                pts.extend(rows.iter().filter_map(|r| (m.y)(&r[key]).map(|v| ((axis.x)(r), v))));
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                pts
            };
            let (g, s) = (line(base.0, "iceoryx2_graph"), line(base.1, "unix_socket_graph"));
            let series = [
                Series { name: "iceoryx2", points: &g, color: BLUE_LINE },
                Series { name: "Unix sockets", points: &s, color: ORANGE_LINE },
            ];
            let title = format!("The control loop's {} as the cell grows", m.title);
            let base_name = dir.join(format!("bench_{}_{}", axis.name, m.name));
            files.extend(lines(&base_name, &title, axis.label, m.label, &series, false)?);
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_is_each_load_alone_and_the_largest_together() {
        let l = |observers, payload_bytes| Load { observers, payload_bytes };
        assert_eq!(
            loads(&[0, 4, 16], &[0, 65536, 1 << 20]),
            [l(4, 0), l(16, 0), l(1, 65536), l(1, 1 << 20), l(16, 1 << 20)]
        );
        assert_eq!(loads(&[4], &[]), [l(4, 0)]);
        assert_eq!(loads(&[], &[1024]), [l(1, 1024)]);
        // One observer and one stream: that run is already the "together" one.
        assert_eq!(loads(&[1], &[1024]), [l(1, 0), l(1, 1024)]);
        assert!(loads(&[0], &[0]).is_empty());
    }
}
