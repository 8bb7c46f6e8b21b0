//! The text `cabwipe bench` prints from its JSON (`crate::bench`'s value).

use serde_json::Value;
use std::fmt::Write as _;

fn num(x: &Value, digits: usize) -> String {
    x.as_f64().map_or("–".to_string(), |x| format!("{x:.digits$}"))
}

/// "median [min–max]" of a summary's figure.
fn cell(s: &Value, key: &str, digits: usize) -> String {
    let sp = &s["spread"][key];
    format!("{} [{}–{}]", num(&s["median"][key], digits), num(&sp[0], digits), num(&sp[1], digits))
}

/// The bench's result as the text `cabwipe bench` prints: medians [min–max] per variant, the
/// floors, the ratios with their intervals, the growth sweep, the plots written.
pub fn text(v: &Value) -> String {
    let mut o = String::new();
    let o = &mut o;
    let _ = writeln!(
        o,
        "{} Hz, {} s per run, {} repeats in rotated order: medians over the repeats [min–max]",
        v["rate_hz"], v["seconds"], v["repeat"]
    );
    let t = &v["timer_floor"];
    let _ = writeln!(
        o,
        "the machine's timer floor: {} % of slots overrun; worst wake-up {} µs late",
        cell(t, "overrun_pct", 3),
        cell(t, "worst_late_us", 0)
    );
    let fx = &v["futex_floor"];
    let _ = writeln!(
        o,
        "one futex wake-up between two processes: p50 {} µs, p99 {} µs",
        cell(fx, "p50_us", 1),
        cell(fx, "p99_us", 1)
    );
    let _ = writeln!(
        o,
        "{:<27} {:>17} {:>17} {:>17} {:>19} {:>17}",
        "", "p50 µs", "p99 µs", "p99.9 µs", "missed %", "CPU µs/cycle"
    );
    for (name, k) in [
        ("in one process", "in_process"),
        ("iceoryx2, wait sets", "iceoryx2_graph"),
        ("iceoryx2, futex inboxes", "iceoryx2_inbox_graph"),
        ("Unix-socket process graph", "unix_socket_graph"),
    ] {
        let s = &v[k];
        let _ = writeln!(
            o,
            "{:<27} {:>17} {:>17} {:>17} {:>19} {:>17}",
            name,
            cell(s, "p50_us", 0),
            cell(s, "p99_us", 0),
            cell(s, "p999_us", 0),
            cell(s, "missed_cycles_pct", 2),
            cell(s, "cpu_us_per_cycle", 0)
        );
        for h in s["hops_median"].as_array().into_iter().flatten() {
            let _ = writeln!(
                o,
                "    {:<23} {:>17} {:>17}",
                h["hop"].as_str().unwrap_or(""),
                num(&h["p50_us"], 0),
                num(&h["p99_us"], 0)
            );
        }
    }
    let _ = writeln!(o, "best iceoryx2 variant (lower median p99): {}", v["best"].as_str().unwrap_or("–"));
    let _ = writeln!(o, "ratios: median, bootstrap 95 % interval over the repeats, resolved when it excludes 1");
    if let Some(r) = v["ratios"].as_object() {
        for (name, x) in r {
            let _ = writeln!(o, "  {name:<28} {}", ratio(x));
        }
    }
    sweep(o, v["sweep"].as_array().map_or(&[], |a| a.as_slice()));
    for p in v["plots"].as_array().into_iter().flatten() {
        let _ = writeln!(o, "plot: {}", p.as_str().unwrap_or(""));
    }
    std::mem::take(o)
}

fn ratio(x: &Value) -> String {
    if x.is_null() {
        return "– (undefined)".into();
    }
    format!(
        "×{} [{}–{}] {}",
        num(&x["median"], 2),
        num(&x["ci95"][0], 2),
        num(&x["ci95"][1], 2),
        if x["resolved"] == true { "resolved" } else { "not resolved" }
    )
}

/// The growth sweep's table (`--observers`, `--payload-bytes`).
fn sweep(o: &mut String, sweep: &[Value]) {
    if sweep.is_empty() {
        return;
    }
    let _ = writeln!(o, "growth over the runs without load (p99, CPU per cycle):");
    for r in sweep {
        let g = &r["growth_over_base"];
        let _ = writeln!(o, "  {} observers, {} B/cycle", r["observers"], r["payload_bytes"]);
        for (name, k, s) in
            [("iceoryx2", "iceoryx2", "iceoryx2_graph"), ("Unix sockets", "unix_sockets", "unix_socket_graph")]
        {
            let _ = writeln!(
                o,
                "    {name:<13} p99 {} µs {}; CPU {} µs {}",
                num(&r[s]["median"]["p99_us"], 0),
                ratio(&g[k]["p99"]),
                num(&r[s]["median"]["cpu_us_per_cycle"], 0),
                ratio(&g[k]["cpu"])
            );
        }
    }
}
