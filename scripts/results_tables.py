#!/usr/bin/env python3
"""README's results table (the ideal plant, seed 1) from the reviewed snapshots in tests/golden/.

  python3 scripts/results_tables.py           print the table
  python3 scripts/results_tables.py --check   exit 1 if README.md's table differs (a test runs this)
  python3 scripts/results_tables.py --write   put the table into README.md

The snapshots are written by `CABWIPE_BLESS=1 cargo test --release --test e2e golden_cli::`.
"""
import json
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROWS = ["baxter_spiral", "baxter_raster_3cm", "baxter_raster_6cm", "prototype_raster_1p5cm", "prototype_raster_3cm"]
HEADER = ("| experiment | μ_ε mm | s_ε mm | μ_fz N | s_fz N | paper μ_ε / s_ε mm | alignment mean ° "
          "| coverage % | duration s |")


def num(x, digits):
    """A figure as README writes it: fixed digits, a real minus sign."""
    return f"{x:.{digits}f}".replace("-", "\u2212")


def table():
    lines = [HEADER, "|---|---|---|---|---|---|---|---|---|"]
    for row in ROWS:
        path = ROOT / "tests" / "golden" / f"{row}.ideal.json"
        try:
            v = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            sys.exit(f"error: {path}: {e}")
        e, fz, p = v["tracking_error_mm"], v["force_z_n"], v["paper"]
        cells = [row, num(e["mean"], 2), num(e["std"], 2), num(fz["mean"], 2), num(fz["std"], 2),
                 f"{num(p['tracking_error_mean_mm'], 2)} / {num(p['tracking_error_std_mm'], 2)}",
                 num(v["alignment_error_deg"]["mean"], 2), num(v["coverage_pct"], 1), num(v["duration_s"], 1)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def readme_block(text):
    """(start, end) line indices of README's table: the header line through the last table row."""
    lines = text.split("\n")
    try:
        start = lines.index(HEADER)
    except ValueError:
        sys.exit(f"error: README.md: no line `{HEADER}`")
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    return lines, start, end


def main():
    want = table()
    if len(sys.argv) == 1:
        print("\n".join(want))
        return
    readme = ROOT / "README.md"
    lines, start, end = readme_block(readme.read_text())
    if sys.argv[1:] == ["--check"]:
        have = lines[start:end]
        if have != want:
            print("README.md's results table is not the snapshots' (python3 scripts/results_tables.py --write):")
            for h, w in zip(have + [""] * len(want), want + [""] * len(have)):
                if h != w:
                    print(f"  README: {h}\n  golden: {w}")
            sys.exit(1)
    elif sys.argv[1:] == ["--write"]:
        readme.write_text("\n".join(lines[:start] + want + lines[end:]))
    else:
        sys.exit(f"usage: {sys.argv[0]} [--check | --write]")


if __name__ == "__main__":
    main()
