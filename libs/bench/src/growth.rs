//! How the loop's cost grows as a cell adds readers and large streams (`cabwipe bench
//! --observers N,… --payload-bytes B,…`): both process graphs (iceoryx2 on wait sets, Unix
//! sockets) again with N passive observers of every service, and with one observer reading a
//! stream of B bytes per cycle from the sensor, and — when both are given — with the most of
//! each at once. Each run is set against the run without either (N = 0, B = 0) of the same
//! invocation; `--plot DIR` draws p99 and CPU per cycle against N and against B.

use crate::stats::ratio_of_medians;
use crate::{series, summarize, Run, GRAPH_FIGURES};
use anyhow::{Context, Result};
use cabwipe_plots::{lines_and_dots, Series, BLUE_LINE, ORANGE_LINE};
use serde_json::{json, Value};
use std::path::Path;

/// One run of the sweep: how many observers, how many bytes per cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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

/// p99 and CPU of the loaded runs over the same graph's base runs, paired by repeat.
fn growth(with: &[Value], base: &[Value]) -> Value {
    let r = |k: &str| match (series(with, k), series(base, k)) {
        (Some(a), Some(b)) => ratio_of_medians(&a, &b).map_or(Value::Null, |r| json!(r)),
        _ => Value::Null,
    };
    json!({ "p99": r("p99_us"), "cpu": r("cpu_us_per_cycle") })
}

/// Every load's repeats in both process graphs (wait sets, sockets), summarized, with their
/// growth over the base runs; `repeats_of` gives a run's repeats.
pub fn sweep<'a>(loads: &[Load], repeats_of: impl Fn(Run) -> &'a [Value]) -> Vec<Value> {
    let (g0, s0) = (repeats_of(Run::WAIT_SET), repeats_of(Run::SOCKETS));
    loads
        .iter()
        .map(|&load| {
            let g = repeats_of(Run::Graph { inbox: false, sockets: false, load });
            let s = repeats_of(Run::Graph { inbox: false, sockets: true, load });
            json!({
                "observers": load.observers,
                "payload_bytes": load.payload_bytes,
                "growth_over_base": { "iceoryx2": growth(g, g0), "unix_sockets": growth(s, s0) },
                "iceoryx2_graph": summarize(g, &GRAPH_FIGURES),
                "unix_socket_graph": summarize(s, &GRAPH_FIGURES),
            })
        })
        .collect()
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
    /// The figure (see `crate::figure`).
    key: &'static str,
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
    Measure { name: "p99", title: "p99", label: "sample → command p99 (µs)", key: "p99_us" },
    Measure { name: "cpu", title: "CPU", label: "CPU per control cycle (µs)", key: "cpu_us_per_cycle" },
];

/// p99 and CPU per cycle against N (runs without a stream) and against B (runs with one
/// observer): each variant a line through the medians from the base run, and a dot per repeat;
/// PNG and SVG in `dir`. `base` = the two graphs' summaries without load.
pub fn plot(dir: &Path, base: (&Value, &Value), sweep: &[Value]) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    for axis in &AXES {
        let rows: Vec<&Value> = sweep.iter().filter(|r| (axis.keep)(r)).collect();
        if rows.is_empty() {
            continue;
        }
        for m in &MEASURES {
            // (x, summary) of the base run and of each row, by x.
            let at = |base: &Value, key: &str| -> Vec<(f64, Value)> {
                let mut v = vec![(0.0, base.clone())];
                v.extend(rows.iter().map(|r| ((axis.x)(r), r[key].clone())));
                v.sort_by(|a, b| a.0.total_cmp(&b.0));
                v
            };
            let medians = |pts: &[(f64, Value)]| -> Vec<(f64, f64)> {
                pts.iter().filter_map(|(x, s)| s["median"][m.key].as_f64().map(|y| (*x, y))).collect()
            };
            let dots = |pts: &[(f64, Value)]| -> Vec<(f64, f64)> {
                pts.iter()
                    .flat_map(|(x, s)| {
                        series(s["repeats"].as_array().map_or(&[], |v| v), m.key)
                            .unwrap_or_default()
                            .into_iter()
                            .map(move |y| (*x, y))
                    })
                    .collect()
            };
            let (g, s) = (at(base.0, "iceoryx2_graph"), at(base.1, "unix_socket_graph"));
            let (gm, sm, gd, sd) = (medians(&g), medians(&s), dots(&g), dots(&s));
            let series = [
                Series { name: "iceoryx2 (median)", points: &gm, color: BLUE_LINE },
                Series { name: "Unix sockets (median)", points: &sm, color: ORANGE_LINE },
            ];
            let dots = [
                Series { name: "iceoryx2 (one repeat)", points: &gd, color: BLUE_LINE },
                Series { name: "Unix sockets (one repeat)", points: &sd, color: ORANGE_LINE },
            ];
            let title = format!("The control loop's {} as the cell grows", m.title);
            let base_name = dir.join(format!("bench_{}_{}", axis.name, m.name));
            files.extend(lines_and_dots(&base_name, &title, axis.label, m.label, &series, &dots)?);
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
