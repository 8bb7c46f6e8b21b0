#!/bin/bash
# `cabwipe tune` from the paper's gains (issue 32's acceptance): each Table I manifest on its
# realistic profile with the damped law but without its tuned [law.damped.*] settings, tuned on
# seeds 1-3 and checked on seeds 6-7 (budget 40), then the table of scripts/tune_table.py.
# Takes 3-9 minutes per experiment on 2 cores. Writes launch/.tune-<name>.* (a copy beside the
# manifest, so its relative paths hold) and target/tune/<name>.json.
set -eu
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/cabwipe}
mkdir -p target/tune
for m in ${EXPERIMENTS:-baxter_spiral baxter_raster_3cm baxter_raster_6cm prototype_raster_1p5cm prototype_raster_3cm}; do
  start="launch/.tune-$m.toml"
  # The manifest up to its damped law's settings: the paper's gains, the damped law's terms off.
  sed '/^# The damped law.s settings on the/,$d' "launch/$m.toml" > "$start"
  grep -q '^\[law' "$start" && { echo "$start: a law table is left" >&2; exit 1; }
  rm -f "launch/.tune-$m.tune-state.jsonl"
  s=$(date +%s)
  "$BIN" tune "$start" --seeds 1-3 --check-seeds 6-7 --budget "${BUDGET:-40}" --json --quiet > "target/tune/$m.json"
  echo "$m $(( $(date +%s) - s )) s" >> target/tune/times.txt
done
python3 scripts/tune_table.py target/tune
