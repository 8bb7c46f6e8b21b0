//! `cabwipe bench --plot DIR`: the repeats of each variant, so a reader sees the spread the
//! medians and intervals summarize — p50, p99 and CPU per cycle, one dot per repeat, the median
//! marked.

use crate::{series, VARIANTS};
use anyhow::{Context, Result};
use cabwipe_plots::{strips, Strip};
use serde_json::Value;
use std::path::{Path, PathBuf};

const NAMES: [&str; 4] = ["in one process", "iceoryx2 wait sets", "iceoryx2 inboxes", "Unix sockets"];

/// One figure per measure (PNG and SVG) in `dir`, from the bench's JSON.
pub fn repeats(dir: &Path, v: &Value) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut files = Vec::new();
    for (name, key, title, label) in [
        ("p50", "p50_us", "sample → command p50, each repeat", "p50 (µs)"),
        ("p99", "p99_us", "sample → command p99, each repeat", "p99 (µs)"),
        ("cpu", "cpu_us_per_cycle", "CPU per control cycle, each repeat", "CPU per cycle (µs, all processes)"),
    ] {
        let values: Vec<Vec<f64>> = VARIANTS
            .iter()
            .map(|(k, _, _)| series(v[*k]["repeats"].as_array().map_or(&[], |a| a), key).unwrap_or_default())
            .collect();
        let marks: Vec<f64> =
            VARIANTS.iter().map(|(k, _, _)| v[*k]["median"][key].as_f64().unwrap_or(f64::NAN)).collect();
        let groups: Vec<Strip> = NAMES.iter().zip(&values).map(|(n, vs)| Strip { name: n, values: vs }).collect();
        let base = dir.join(format!("bench_repeats_{name}"));
        files.extend(strips(&base, title, label, &groups, &marks)?);
    }
    Ok(files)
}
