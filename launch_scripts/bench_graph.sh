#!/usr/bin/env bash
# Benchmark of the whole node graph over DDS on loopback, learning off (a frozen HSAC learner
# acting greedily): lockstep steps per second, and the latency from the learner publishing a
# command to its holding every message (scan, odom, battery, mission, advice) of the next step,
# median and p99 — in lockstep, and in realtime mode at --rate Hz (there the latency includes the
# wait for the simulator's next tick).
#
#   launch_scripts/bench_graph.sh [--episodes 30] [--rate 100] [--seed 0] [--modes "lockstep realtime"]
#                                 [-p KEY:=VALUE]... [--params-file FILE]...
#
# --modes lockstep measures lockstep alone (an A/B run of the step rate: realtime takes the steps
# at --rate Hz, minutes).
# -p sets a parameter on every node (e.g. `-p graph.ingress_filter:=false` to measure the filter);
# --params-file gives every node a parameter file, whose blocks reach only the nodes they name (e.g.
# `advisor:` … `graph: markers: false` to measure the advisor without its markers).
# SARCOACH_BIN_DIR=DIR measures the node binaries in DIR instead of building this tree's.
# SARCOACH_PARAMS_DIR=DIR gives them the parameter files in DIR (older binaries: their own params/).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
episodes=30 rate=100 seed=0 modes="lockstep realtime" extra=()
while [ $# -gt 0 ]; do
    case "$1" in
        --episodes) episodes="$2"; shift 2 ;;
        --rate) rate="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --modes) modes="$2"; shift 2 ;;
        -p) extra+=(-p "$2"); shift 2 ;;
        --params-file) extra+=(--params-file "$(realpath "$2")"); shift 2 ;;
        --isolated) isolated=1; shift ;;
        *) echo "bench_graph.sh: unknown argument '$1'" >&2; exit 2 ;;
    esac
done
if [ -z "${isolated:-}" ] && [ "$(id -u)" = 0 ]; then
    exec unshare -n -- bash -c 'ip link set lo up && exec "$0" "$@"' "${BASH_SOURCE[0]}" --episodes "$episodes" --rate "$rate" --seed "$seed" --modes "$modes" "${extra[@]}" --isolated
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}" ROS_DISTRO=jazzy
export RUST_LOG="${RUST_LOG:-warn,rustdds=off,ros2_client=off}" SARCOACH_PARAMS_DIR="${SARCOACH_PARAMS_DIR:-$root/params}"
# SARCOACH_BIN_DIR: the node binaries to measure (e.g. another commit's, for an A/B run).
bin="${SARCOACH_BIN_DIR:-$root/target/release}"
[ -z "${SARCOACH_BIN_DIR:-}" ] && (cd "$root" && cargo build --release --locked -q -p sarcoach-node-simulator -p sarcoach-node-advisor -p sarcoach-node-learner -p sarcoach-node-mission -p sarcoach-node-recorder)
out="$(mktemp -d)"
# A node that fails stops the run; none is left behind, whatever ends the script.
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
run() { # mode, then extra simulator arguments
    local mode="$1"; shift
    local ros=(--ros-args -p graph.episodes:="$episodes" -p graph.seed:="$seed" -p graph.mode:="$mode" "${extra[@]}")
    "$bin/sarcoach-advisor" "${ros[@]}" 2>"$out/adv-$mode.log" & local adv=$!
    "$bin/sarcoach-simulator" "${ros[@]}" "$@" 2>"$out/sim-$mode.log" & local sim=$!
    if ! "$bin/sarcoach-learner" --no-save --stats-out "$out/$mode.json" "${ros[@]}" -p graph.learning:=false -p graph.explore:=false \
        >"$out/lrn-$mode.out" 2>"$out/lrn-$mode.log" || ! wait "$sim"; then
        echo "bench_graph.sh: $mode: a node failed; its logs:" >&2
        tail -n 5 "$out"/*-"$mode".log >&2
        exit 1
    fi
    kill -INT "$adv"; wait "$adv" || true
}
for m in $modes; do
    case "$m" in
        lockstep) run lockstep ;;
        realtime) run realtime -p graph.rate_hz:="$rate" ;;
        *) echo "bench_graph.sh: unknown mode '$m' in --modes (lockstep, realtime)" >&2; exit 2 ;;
    esac
done
python3 - "$out" "$rate" $modes <<'PY'
import json, sys
out, rate, modes = sys.argv[1], sys.argv[2], sys.argv[3:]
print("| mode | steps | steps/s | command→next step p50 | p99 |")
print("|---|---|---|---|---|")
for mode, label in (("lockstep", "lockstep"), ("realtime", f"realtime {rate} Hz")):
    if mode not in modes:
        continue
    s = json.load(open(f"{out}/{mode}.json"))
    print(f"| {label} | {s['steps']} | {s['steps_per_second']:.0f} | {s['latency_us_p50']:.0f} µs | {s['latency_us_p99']:.0f} µs |")
PY
