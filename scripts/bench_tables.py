#!/usr/bin/env python3
"""BENCHMARKS.md's tables from `cabwipe bench --json` output (the method of issue 34: medians over
the repeats, [min–max], and each ratio with its bootstrap 95 % interval).

    cabwipe bench launch/examples/baxter_spiral_1khz.toml --json > pinned.json
    python3 scripts/bench_tables.py pinned.json

Prints markdown: the floors, one row per variant, the per-hop medians, the ratios, the sweep.
Reads only the JSON; nothing is measured here.
"""
import json
import sys

VARIANTS = [
    ("in one process", "in_process"),
    ("iceoryx2, wait sets", "iceoryx2_graph"),
    ("iceoryx2, futex inboxes", "iceoryx2_inbox_graph"),
    ("Unix sockets", "unix_socket_graph"),
]


def cell(s, key, digits=0):
    m, sp = s["median"].get(key), s["spread"].get(key)
    if m is None:
        return "–"
    return f"{m:.{digits}f} [{sp[0]:.{digits}f}–{sp[1]:.{digits}f}]"


def ratio(r):
    if r is None:
        return "– | – | –"
    return f"×{r['median']:.2f} | {r['ci95'][0]:.2f}–{r['ci95'][1]:.2f} | {'**yes**' if r['resolved'] else 'no'}"


def main(path):
    v = json.load(open(path))
    m = v['manifest']
    print(f"`{m[m.find('launch/'):]}`, {v['rate_hz']:.0f} Hz, {v['seconds']} s per run, "
          f"{v['repeat']} repeats in rotated order; median [min–max] over the repeats.\n")
    t, fx = v["timer_floor"], v["futex_floor"]
    print(f"Timer floor: {cell(t, 'overrun_pct', 2)} % of slots overrun. "
          f"One futex wake-up (placed as the graph): p50 {cell(fx, 'p50_us', 1)} µs, "
          f"p99 {cell(fx, 'p99_us', 1)} µs.\n")
    print("| variant | p50 µs | p99 µs | p99.9 µs | missed % | CPU µs/cycle |")
    print("|---|---|---|---|---|---|")
    for name, k in VARIANTS:
        s = v[k]
        print(f"| {name} | {cell(s, 'p50_us')} | {cell(s, 'p99_us')} | {cell(s, 'p999_us')} | "
              f"{cell(s, 'missed_cycles_pct', 2)} | {cell(s, 'cpu_us_per_cycle')} |")
    print("\nArrival at each stage after the sample, median of the repeats' p50 / p99 (µs):\n")
    hops = [h["hop"] for h in v["in_process"]["hops_median"]]
    print("| variant | " + " | ".join(hops) + " |")
    print("|---|" + "---|" * len(hops))
    for name, k in VARIANTS:
        row = [f"{h['p50_us']:.0f} / {h['p99_us']:.0f}" for h in v[k]["hops_median"]]
        print(f"| {name} | " + " | ".join(row) + " |")
    print(f"\nBest iceoryx2 variant (lower median p99): `{v['best']}`.\n")
    print("| ratio | median | 95 % interval | resolved |")
    print("|---|---|---|---|")
    for name, r in v["ratios"].items():
        print(f"| `{name}` | {ratio(r)} |")
    if v.get("sweep"):
        print("\n| load | graph | p99 µs | CPU µs/cycle | p99 growth (interval, resolved) | CPU growth (interval, resolved) |")
        print("|---|---|---|---|---|---|")
        for s in v["sweep"]:
            load = f"{s['observers']} observers, {s['payload_bytes']} B/cycle"
            for name, k, g in [("iceoryx2", "iceoryx2_graph", "iceoryx2"), ("Unix sockets", "unix_socket_graph", "unix_sockets")]:
                gr = s["growth_over_base"][g]
                print(f"| {load} | {name} | {cell(s[k], 'p99_us')} | {cell(s[k], 'cpu_us_per_cycle')} | "
                      f"{ratio(gr['p99']).replace(' | ', ', ')} | {ratio(gr['cpu']).replace(' | ', ', ')} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: bench_tables.py BENCH.json")
    main(sys.argv[1])
