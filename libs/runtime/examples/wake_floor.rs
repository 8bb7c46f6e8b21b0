//! The machine's floor for one cross-process wake-up (`cabwipe_runtime::wake`): a futex in
//! shared memory, a Unix datagram socket pair and — across cores only — a busy-wait, each both
//! on one core and on two.
//! `cargo run --release -p cabwipe-runtime --example wake_floor [ROUND_TRIPS]`
//!
//! Prints one-way latency (half a round trip) p50 / p99 / p99.9 in µs, and the CPU time both
//! processes spent per wake-up.

use cabwipe_runtime::wake::{measure, Way};

fn main() -> std::io::Result<()> {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(50_000);
    println!("| wake-up | placement | p50 µs | p99 µs | p99.9 µs | CPU µs/wake |");
    println!("|---|---|---|---|---|---|");
    // (way, the parent's and the child's CPUs, name, placement)
    type Case<'a> = (Way, (&'a [usize], &'a [usize]), &'a str, &'a str);
    let cases: [Case; 5] = [
        (Way::Futex, (&[0], &[0]), "futex (shared memory)", "one core"),
        (Way::Futex, (&[0], &[1]), "futex (shared memory)", "two cores"),
        (Way::Datagram, (&[0], &[0]), "Unix datagram", "one core"),
        (Way::Datagram, (&[0], &[1]), "Unix datagram", "two cores"),
        (Way::Spin, (&[0], &[1]), "busy-wait (no sleep)", "two cores"),
    ];
    for (way, cpus, name, place) in cases {
        let w = measure(way, cpus, n)?;
        println!(
            "| {name} | {place} | {:.1} | {:.1} | {:.1} | {:.2} |",
            w.quantile_us(0.5),
            w.quantile_us(0.99),
            w.quantile_us(0.999),
            w.cpu_s_per_wake * 1e6
        );
    }
    Ok(())
}
