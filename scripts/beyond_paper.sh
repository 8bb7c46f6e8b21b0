#!/bin/bash
# The five Table I experiments on the realistic plant (issue 18), seeds 1-5 (SEEDS="1 2 3 4 5"),
# with the paper's law (LAW=paper) or the tuned `damped` law (LAW=damped, the default), checked
# against the issue's targets: mu_e <= half of Table I, s_fz <= 0.7 N, |mu_fz - F| <= 0.1 N,
# alignment <= 2 deg, coverage >= 98 %. Prints one line per run, then exits 1 if any missed.
set -u
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/cabwipe}
# Each manifest runs its robot's realistic profile and the damped law with its settings from the
# manifest's [law.damped.*] tables (README "Beyond the paper on the realistic plant"); LAW=paper
# runs the paper's law and gains on the same plant.
law=()
[[ ${LAW:-damped} == paper ]] && law=(--set 'admittance.law="paper"')
miss=0
for m in baxter_spiral baxter_raster_3cm baxter_raster_6cm prototype_raster_1p5cm prototype_raster_3cm; do
  for seed in ${SEEDS:-1 2 3 4 5}; do
    out=$("$BIN" sim "launch/$m.toml" --seed "$seed" "${law[@]}" --no-compare --json --quiet) || { echo "$m seed $seed: failed"; miss=1; continue; }
    echo "$out" | python3 scripts/targets.py "$m" "$seed" || miss=1
  done
done
exit $miss
