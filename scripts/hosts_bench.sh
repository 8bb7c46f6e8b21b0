#!/bin/bash
# The graph split over two hosts against the single-host graph (BENCHMARKS.md, "Across hosts"):
# the Baxter spiral at 100 Hz and at 1 kHz, DURATION s each (default 20), real time:
#   single  one launch, one iceoryx2 graph;
#   loop    two launches (--host arm: sim, sensor, bridge; --host pc: the four computing stages)
#           joined by their gateways over zenoh on loopback TCP;
#   netns   the same in two network namespaces joined by a veth pair, over UDP, with
#           `tc netem delay 1ms loss 1%` where the kernel has netem (needs root; skipped otherwise).
# Prints, per run, the arm host's sample → bridge latency (sensor sample to the command at the
# actuator bridge, in one clock: the gateways restamp across hosts), its missed cycles and the
# gateways' clock estimate. Usage: scripts/hosts_bench.sh [DURATION]

cd "$(dirname "$0")/.."
BIN=${BIN:-./target/release/cabwipe}
DURATION=${1:-20}
T=$(mktemp -d)
trap 'ip netns del cwbench_a 2>/dev/null; ip netns del cwbench_b 2>/dev/null; rm -rf "$T"' EXIT
URDF=$(pwd)/robots/baxter.urdf

# The manifest $1 with [hosts] for endpoints $2 (arm) and $3 (pc).
split() {
  sed -e "s|\"../robots/baxter.urdf\"|\"$URDF\"|; s|\"../../robots/baxter.urdf\"|\"$URDF\"|" "$1"
  cat <<EOF

[hosts.arm]
endpoints = ["$2"]
components = ["sim", "sensor", "actuator_bridge"]

[hosts.pc]
endpoints = ["$3"]
components = ["frame_transform", "admittance", "path_tracker", "ik_solver"]

[gateway]
graph = "bench$$"
EOF
}

report() { # $1 label, $2 arm summary
  python3 - "$1" "$2" <<'EOF'
import json, sys
label, path = sys.argv[1], sys.argv[2]
v = json.load(open(path))
l = v["latency_sample_to_bridge"]
g = next((c.get("gateway") for c in v["components"] if c["name"] == "gateway"), None)
clock = f"  clock offset {g['clock_offset_us']:+.0f} µs (rtt {g['clock_rtt_us']:.0f} µs), stale {g['dropped_stale']}" if g else ""
print(f"{label:16s} steps {v['steps']:6d}  missed {v['missed_cycles']:4d} ({v['missed_cycles_pct']:.2f} %)  "
      f"p50 {l['p50_us']:.0f}  p99 {l['p99_us']:.0f}  p99.9 {l['p999_us']:.0f}  max {l['max_us']:.0f} µs{clock}")
EOF
}

netns_up() {
  ip netns add cwbench_a 2>/dev/null || return 1
  ip netns add cwbench_b
  ip link add cwbva netns cwbench_a type veth peer name cwbvb netns cwbench_b
  ip -n cwbench_a addr add 10.99.0.1/24 dev cwbva
  ip -n cwbench_b addr add 10.99.0.2/24 dev cwbvb
  for n in a b; do ip -n cwbench_$n link set lo up; ip -n cwbench_$n link set cwbv$n up; done
  NETEM="plain veth (no netem in this kernel)"
  if ip netns exec cwbench_a tc qdisc add dev cwbva root netem delay 1ms loss 1% 2>/dev/null \
    && ip netns exec cwbench_b tc qdisc add dev cwbvb root netem delay 1ms loss 1% 2>/dev/null; then
    NETEM="netem delay 1 ms, loss 1 % each way"
  fi
}

for m in launch/baxter_spiral.toml launch/examples/baxter_spiral_1khz.toml; do
  rate=$(grep -m1 '^rate_hz' "$m" | sed 's/[^0-9.]*\([0-9.]*\).*/\1/')
  echo "== $m ($rate Hz, $DURATION s)"
  $BIN launch "$m" --duration "$DURATION" -q --json > "$T/single.json" 2>/dev/null
  report single "$T/single.json"

  split "$m" "tcp/127.0.0.1:17447" "tcp/127.0.0.1:17448" > "$T/loop.toml"
  $BIN launch "$T/loop.toml" --host pc --duration "$((DURATION + 5))" -q --json > "$T/pc.json" 2>/dev/null &
  PC=$!
  $BIN launch "$T/loop.toml" --host arm --duration "$DURATION" -q --json > "$T/arm.json" 2>/dev/null
  kill -INT $PC 2>/dev/null || true; wait $PC 2>/dev/null || true
  report "split loopback" "$T/arm.json"

  if [ -z "$NETEM" ] && ! netns_up; then NETEM=none; fi
  if [ "$NETEM" != none ]; then
    split "$m" "udp/10.99.0.1:17447" "udp/10.99.0.2:17448" > "$T/netns.toml"
    ip netns exec cwbench_b $BIN launch "$T/netns.toml" --host pc --duration "$((DURATION + 5))" -q --json > "$T/pc.json" 2>/dev/null &
    PC=$!
    ip netns exec cwbench_a $BIN launch "$T/netns.toml" --host arm --duration "$DURATION" -q --json > "$T/arm.json" 2>/dev/null
    kill -INT $PC 2>/dev/null || true; wait $PC 2>/dev/null || true
    report "split netns" "$T/arm.json"
    echo "   (netns link: $NETEM)"
  else
    echo "   (netns: cannot create network namespaces here)"
  fi
done
