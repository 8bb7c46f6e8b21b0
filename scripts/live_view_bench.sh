#!/bin/bash
cd "$(dirname "$0")/.."
PP=target/pydeps
for mode in none live watch stall; do
  args=""; [[ $mode != none ]] && args="--live 127.0.0.1:18790"
  ./target/release/cabwipe launch launch/baxter_spiral.toml --duration 20 -q --json $args > /tmp/lb_$mode.json 2>/dev/null &
  L=$!
  case $mode in
    watch) sleep 1; PYTHONPATH=$PP python3 tests/reference/live_client.py watch ws://127.0.0.1:18790 /tmp/lb_w.json /tf,/viz/wrench_s,/joint_states,/tracking/status,/contact/state 25 ;;
    stall) sleep 1; PYTHONPATH=$PP timeout 25 python3 tests/reference/live_client.py stall ws://127.0.0.1:18790 25 >/dev/null ;;
  esac
  wait $L
  python3 -c "
import json; v=json.load(open('/tmp/lb_$mode.json')); l=v['latency_sample_to_bridge']
print('$mode', 'steps',v['steps'],'missed',v['missed_cycles'],'p50',l.get('p50_us'),'p99',l.get('p99_us'),'cpu/cycle',v.get('cpu_us_per_cycle'))"
done
[ -f /tmp/lb_w.json ] && python3 -c "import json; v=json.load(open('/tmp/lb_w.json')); print('client got', len(v['messages']))"
