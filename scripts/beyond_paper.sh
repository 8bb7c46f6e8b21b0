#!/bin/bash
# The five Table I experiments on the realistic plant (issue 18), seeds 1-5 (SEEDS="1 2 3 4 5"),
# with the paper's law (LAW=paper) or the tuned `damped` law (LAW=damped, the default), checked
# against the issue's targets: mu_e <= half of Table I, s_fz <= 0.7 N, |mu_fz - F| <= 0.1 N,
# alignment <= 2 deg, coverage >= 98 %. Prints one line per run, then exits 1 if any missed.
set -u
cd "$(dirname "$0")/.."
BIN=${BIN:-target/release/cabwipe}
# The damped law's settings per robot (README "Beyond the paper on the realistic plant"), one
# `--set` per line of scripts/damped/<profile>.sets (the golden tests read the same files).
sets() { local out=(); while IFS= read -r l; do [[ -z $l || $l == \#* ]] || out+=(--set "$l"); done < "scripts/damped/$1.sets"; printf '%s\0' "${out[@]}"; }
mapfile -d '' BAXTER < <(sets baxter)
mapfile -d '' PROTOTYPE < <(sets prototype)
miss=0
for m in baxter_spiral baxter_raster_3cm baxter_raster_6cm prototype_raster_1p5cm prototype_raster_3cm; do
  if [[ $m == prototype* ]]; then prof=prototype; tuned=("${PROTOTYPE[@]}"); else prof=baxter; tuned=("${BAXTER[@]}"); fi
  [[ ${LAW:-damped} == paper ]] && tuned=()
  for seed in ${SEEDS:-1 2 3 4 5}; do
    out=$("$BIN" sim "launch/$m.toml" --seed "$seed" --set "sim.profile=\"$prof\"" "${tuned[@]}" --json --quiet) || { echo "$m seed $seed: failed"; miss=1; continue; }
    echo "$out" | python3 scripts/targets.py "$m" "$seed" || miss=1
  done
done
exit $miss
