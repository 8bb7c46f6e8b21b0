#!/bin/sh
# s_fz of the Baxter spiral (cabwipe sim, seed 1) at three sensor noise levels, with the sensor's
# low-pass off and at 5, 10 and 20 Hz. Prints a Markdown table (docs/hardware.md, "Signal conditioning").
# Usage: scripts/lowpass_table.sh [path/to/cabwipe]
set -e
B=${1:-target/release/cabwipe}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
ROOT=$(cd "$(dirname "$0")/.." && pwd)
echo "| noise σ (N) | cutoff | s_fz (N) | true normal force s (N) | μ_ε (mm) | alignment (°) |"
echo "|---|---|---|---|---|---|"
for n in 0.35 1.0 1.5; do
  for c in 0 5 10 20; do
    sed -e "s|\"../robots/|\"$ROOT/robots/|" \
        -e "s|^noise_force_std = .*|noise_force_std = $n\ncutoff_hz = $c|" \
        "$ROOT/launch/baxter_spiral.toml" > "$DIR/m.toml"
    "$B" sim "$DIR/m.toml" --json --quiet | python3 -c "
import json, sys
d = json.load(sys.stdin)
c = '$c'
print('| $n | %s | %.2f | %.2f | %.3f | %.2f |' % ('off' if c == '0' else c + ' Hz', d['force_z_n']['std'],
      d['true_normal_force_n']['std'], d['tracking_error_mm']['mean'], d['alignment_error_deg']['mean']))"
  done
done
