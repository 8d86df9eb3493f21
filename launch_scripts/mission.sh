#!/usr/bin/env bash
# Starts the sarcoach node graph — simulator, advisor, learner-controller (and, with --bag, the
# bag recorder) — as separate processes talking over DDS, for one mission and method. Stops every
# child cleanly on Ctrl-C or as soon as one of them fails; exits non-zero on failure.
#
#   launch_scripts/mission.sh [--task moving-target|multi-goal] [--method sac] [--execution X] [--density 0.2]
#       [--target-speed 2] [--mode lockstep|realtime] [--episodes 3] [--seed 0] [--ns /uav1]
#       [--load CKPT | --fresh] [--learning online|frozen] [--save DIR] [--bag DIR] [--run-dir DIR] [--no-isolate]
#       [--secure [--keystore DIR]] [-- ROS-ARGS…]
#   launch_scripts/mission.sh --vehicle --goals X,Y[,X,Y…] --terminal X,Y [--task …] [--method …] …
#
# On its defaults it deploys the best coached policy found (results/coaching/README.md): SAC trained
# without the advisor for 1000 episodes (results/coaching/policies/sac-seed0-after1000, weights
# only), flown under the advisor's collision-only shield (--execution collision-shield: the
# learner's action unless the advisor's obstacle tests say it steers into an obstacle; not the
# paper's method), greedy and frozen (--learning frozen: online learning from an empty replay
# buffer degrades this policy, results/coaching/README.md). --learning online learns on, as the
# paper's deployment does (the default for every other method and for --fresh). --method hsac
# deploys the paper's method (results/policy/hsac-moving-target, eq. 10 arbitration, online).
# --task multi-goal deploys the study's multi-goal choice the same way: SAC trained alone for 2000
# episodes (results/coaching/policies/sac-mg-seed0-after2000), frozen, under the collision-only
# shield with the advisor's swept-disk margin at 0.2 m.
# --execution: own (the method's: eq. 10 for the H-methods, none for SAC/DQN) | arbitrated |
# learner | collision-shield | caps-in-shield; default collision-shield for sac/dqn, own for the
# others. --fresh starts from an untrained learner (the no-pretraining regime), --load from
# another checkpoint.
#
# --vehicle flies a vehicle that is not our simulator (docs/vehicle.md): the
# simulator is replaced by sarcoach-mission, which judges the mission of --goals/--terminal (map
# frame, m; multi-goal) or of the vehicle's `target` topic (moving-target) from the vehicle's own
# scan/odom/battery/tf; realtime, one mission, on the host network (no private namespace: the
# vehicle is outside it). The run ends when the learner's episode ends or the vehicle leaves.
#
# --secure runs every node enrolled under DDS Security (SROS2: authenticated, encrypted, only the
# learner may command the vehicle; docs/security.md): it makes the keystore DIR with
# launch_scripts/keystore.sh if it does not exist [default: keystore/ in the repository] or reuses
# it, and sets ROS_SECURITY_ENABLE=true, ROS_SECURITY_KEYSTORE=DIR, ROS_SECURITY_STRATEGY=Enforce.
#
# ROS-ARGS go to every node (-p must name a key all nodes have; otherwise use --params-file).
# Network: discovery stays on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set).
# Run as root, the graph also runs inside a private network namespace with only loopback, so
# nothing can leave the machine; --no-isolate joins the host network instead (to reach a real
# vehicle or a ros2 CLI in another shell — then set ROS_AUTOMATIC_DISCOVERY_RANGE yourself).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"

task=moving-target method=sac execution="" learning="" density=0.2 target_speed=2.0 mode=lockstep episodes=3 seed=0
ns="" load="" save="" bag="" run_dir="" isolate=auto extra=() secure=no keystore="$root/keystore"
vehicle=no goals="" terminal="" mode_given=no episodes_given=no fresh=no
usage() { sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
    case "$1" in
        --task) task="$2"; shift 2 ;;
        --method) method="$2"; shift 2 ;;
        --execution) execution="$2"; shift 2 ;;
        --learning) learning="$2"; shift 2 ;;
        --density) density="$2"; shift 2 ;;
        --target-speed) target_speed="$2"; shift 2 ;;
        --mode) mode="$2"; mode_given=yes; shift 2 ;;
        --episodes) episodes="$2"; episodes_given=yes; shift 2 ;;
        --vehicle) vehicle=yes; shift ;;
        --goals) goals="$2"; shift 2 ;;
        --terminal) terminal="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --ns) ns="$2"; shift 2 ;;
        --load) load="$2"; shift 2 ;;
        --fresh) fresh=yes; shift ;;
        --save) save="$2"; shift 2 ;;
        --bag) bag="$2"; shift 2 ;;
        --run-dir) run_dir="$2"; shift 2 ;;
        --no-isolate) isolate=no; shift ;;
        --secure) secure=yes; shift ;;
        --keystore) keystore="$2"; shift 2 ;;
        --isolated) isolate=inside; shift ;;
        -h|--help) usage; exit 0 ;;
        --) shift; extra=("$@"); break ;;
        *) echo "mission.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
keystore="$(realpath -m -- "$keystore")"
case "$task" in moving-target) task_param=moving_target ;; multi-goal) task_param=multi_goal ;;
    *) echo "mission.sh: --task must be moving-target or multi-goal, not '$task'" >&2; exit 2 ;; esac
case "$mode" in lockstep|realtime) ;; *) echo "mission.sh: --mode must be lockstep or realtime, not '$mode'" >&2; exit 2 ;; esac
if [ -n "$ns" ] && [[ ! "$ns" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)+$ ]]; then
    echo "mission.sh: --ns must look like /uav1, not '$ns'" >&2; exit 2
fi

case "$method" in
    sac|dqn) execution="${execution:-collision-shield}" ;;
    *) execution="${execution:-own}" ;;
esac
case "$execution" in own|arbitrated|learner|collision-shield|caps-in-shield) ;;
    *) echo "mission.sh: --execution must be own, arbitrated, learner, collision-shield or caps-in-shield, not '$execution'" >&2; exit 2 ;; esac
if [ $fresh = yes ] && [ -n "$load" ]; then
    echo "mission.sh: --fresh and --load exclude each other" >&2; exit 2
fi
margin=""
if [ -z "$load" ] && [ $fresh = no ] && [ "$task" = moving-target ]; then
    case "$method" in
        sac) load="$root/results/coaching/policies/sac-seed0-after1000"; learning="${learning:-frozen}" ;;
        hsac) load="$root/results/policy/hsac-moving-target" ;;
    esac
fi
# The coaching study's multi-goal choice: SAC trained alone, under the collision-only shield with
# the swept-disk margin the validation maps chose for it (0.2 m, results/coaching/validation2000/).
mg_policy="$root/results/coaching/policies/sac-mg-seed0-after2000"
if [ -z "$load" ] && [ $fresh = no ] && [ "$task" = multi-goal ] && [ "$method" = sac ]; then
    load="$mg_policy"; learning="${learning:-frozen}"
fi
if [ "$load" = "$mg_policy" ] && [ "$execution" = collision-shield ]; then
    margin=0.2
fi
learning="${learning:-online}"
case "$learning" in online) explore=true learn=true ;; frozen) explore=false learn=false ;;
    *) echo "mission.sh: --learning must be online or frozen, not '$learning'" >&2; exit 2 ;; esac
if [ $fresh = yes ] && [ $learning = frozen ]; then
    echo "mission.sh: --fresh with --learning frozen would fly an untrained policy that never learns" >&2; exit 2
fi
num_list='^-?[0-9]+(\.[0-9]+)?(,-?[0-9]+(\.[0-9]+)?)*$'
if [ $vehicle = yes ]; then
    [ $mode_given = no ] && mode=realtime
    if [ $episodes_given = yes ] && [ "$episodes" != 1 ]; then
        echo "mission.sh: --vehicle flies one mission per run, not --episodes $episodes" >&2; exit 2
    fi
    episodes=1
    [ "$isolate" = auto ] && isolate=no
    if [ "$task" = multi-goal ]; then
        [[ "$goals" =~ $num_list ]] && [ $(( $(tr -cd , <<<"$goals" | wc -c) % 2 )) = 1 ] \
            || { echo "mission.sh: --vehicle --task multi-goal needs --goals X,Y[,X,Y…] (map frame, m), not '$goals'" >&2; exit 2; }
        [[ "$terminal" =~ $num_list ]] && [ "$(tr -cd , <<<"$terminal" | wc -c)" = 1 ] \
            || { echo "mission.sh: --vehicle --task multi-goal needs --terminal X,Y (map frame, m), not '$terminal'" >&2; exit 2; }
    fi
elif [ -n "$goals$terminal" ]; then
    echo "mission.sh: --goals and --terminal are for --vehicle (the simulator draws its own)" >&2; exit 2
fi

# A private network namespace with only loopback, when we can make one.
if [ "$isolate" = auto ] && [ "$(id -u)" = 0 ] && command -v unshare >/dev/null && command -v ip >/dev/null; then
    args=(--task "$task" --method "$method" --execution "$execution" --learning "$learning" --density "$density" --target-speed "$target_speed" --mode "$mode"
          --episodes "$episodes" --seed "$seed" --isolated)
    [ -n "$ns" ] && args+=(--ns "$ns"); [ -n "$load" ] && args+=(--load "$load"); [ $fresh = yes ] && args+=(--fresh); [ -n "$save" ] && args+=(--save "$save")
    [ -n "$bag" ] && args+=(--bag "$bag"); [ -n "$run_dir" ] && args+=(--run-dir "$run_dir")
    [ $secure = yes ] && args+=(--secure --keystore "$keystore")
    exec unshare -n -- bash -c 'ip link set lo up && exec "$0" "$@"' "${BASH_SOURCE[0]}" "${args[@]}" -- "${extra[@]}"
fi

if [ $secure = yes ]; then
    if [ -e "$keystore" ]; then
        [ -f "$keystore/enclaves/governance.p7s" ] && [ -d "$keystore/enclaves/sarcoach" ] \
            || { echo "mission.sh: --keystore $keystore exists but is not a keystore of launch_scripts/keystore.sh" >&2; exit 2; }
        echo "mission.sh: DDS Security with the keystore $keystore" >&2
    else
        echo "mission.sh: making the keystore $keystore (launch_scripts/keystore.sh)" >&2
        "$here/keystore.sh" "$keystore" >/dev/null || { echo "mission.sh: making the keystore $keystore failed" >&2; exit 1; }
    fi
    export ROS_SECURITY_ENABLE=true ROS_SECURITY_KEYSTORE="$keystore" ROS_SECURITY_STRATEGY=Enforce
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DISTRO="${ROS_DISTRO:-jazzy}"
export RUST_LOG="${RUST_LOG:-info,rustdds=off,ros2_client=off}"
# One graph identity for every node started here (start time, this script's pid): of two graphs
# that meet on one domain without --ns, the one started first flies and the later one refuses.
export SARCOACH_GRAPH="${SARCOACH_GRAPH:-$(date +%s%N)_$$}"
export SARCOACH_PARAMS_DIR="${SARCOACH_PARAMS_DIR:-$root/params}"

bin="${SARCOACH_BIN_DIR:-$root/target/release}"
if [ -z "${SARCOACH_BIN_DIR:-}" ]; then
    (cd "$root" && cargo build --release --locked -q -p sarcoach-node-simulator -p sarcoach-node-advisor -p sarcoach-node-learner -p sarcoach-node-mission -p sarcoach-node-recorder) || { echo "mission.sh: build failed" >&2; exit 1; }
fi

run_dir="${run_dir:-$root/runs/mission-$(date +%Y%m%d-%H%M%S)-$$}"
mkdir -p "$run_dir"
overrides="$run_dir/overrides.yaml"
# Lockstep with a recorder: step 0 waits until the advisor, the learner and the recorder all read
# `mission`, so the bag starts at step 0 however slowly discovery goes.
mission_readers=0; [ -n "$bag" ] && mission_readers=3
cat > "$overrides" <<YAML
# Written by launch_scripts/mission.sh; every node reads it after the shipped params/*.yaml.
/**:
  ros__parameters:
    graph:
      seed: $seed
      episodes: $episodes
      mode: $mode
simulator:
  ros__parameters:
    graph:
      min_mission_readers: $mission_readers
    scenario:
      task: $task_param
      target_speed_mps: $target_speed
    world:
      obstacle_density: $density
learner:
  ros__parameters:
    graph:
      method: $method
      execution: $execution
      explore: $explore
      learning: $learn
YAML
if [ -n "$margin" ]; then
    printf 'advisor:\n  ros__parameters:\n    clearance:\n      contact_margin_m: %s\n' "$margin" >> "$overrides"
fi
if [ $vehicle = yes ]; then
    {
        echo "mission:"
        echo "  ros__parameters:"
        echo "    graph:"
        echo "      task: $task_param"
        [ -n "$goals" ] && echo "      goals_m: [$goals]"
        [ -n "$terminal" ] && echo "      terminal_m: [$terminal]"
    } >> "$overrides"
fi
ros=(--ros-args --params-file "$overrides")
[ -n "$ns" ] && ros+=(-r "__ns:=$ns")
ros+=("${extra[@]}")

pids=() names=()
start() { # name, then the command
    local name="$1"; shift
    # SARCOACH_STOP_WITH: the node stops when this script dies, even by SIGKILL (its parent-death
    # signal), so no node flies on without its launcher.
    SARCOACH_STOP_WITH=$$ "$@" 2>"$run_dir/$name.log" &
    pids+=($!); names+=("$name")
}
stop_all() {
    for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
    local deadline=$((SECONDS + 10))
    for p in "${pids[@]}"; do
        while kill -0 "$p" 2>/dev/null && [ $SECONDS -lt $deadline ]; do sleep 0.1; done
        kill -KILL "$p" 2>/dev/null || true
    done
    wait 2>/dev/null || true
}
# 128 + the signal's number, as a shell reports it: 130 on SIGINT, 143 on SIGTERM. A mission.sh
# started in the background by a non-interactive shell has SIGINT ignored (bash cannot trap it
# then): stop it with SIGTERM.
trap 'echo "mission.sh: stopping (SIGINT)" >&2; stop_all; exit 130' INT
trap 'echo "mission.sh: stopping (SIGTERM)" >&2; stop_all; exit 143' TERM

learner_args=(--episodes-out "$run_dir/episodes.jsonl" --save "${save:-$run_dir/checkpoint}")
[ -n "$load" ] && learner_args+=(--load "$load")
if [ -n "$bag" ]; then
    start recorder "$bin/sarcoach-recorder" --output "$bag" "${ros[@]}" --ros-args -e /sarcoach/recorder
    # Wait until it has subscribed (after its graph.unique_check_s), then let it match before the
    # first messages; a recorder that failed is reported below.
    for _ in $(seq 600); do
        grep -q "recording " "$run_dir/recorder.log" 2>/dev/null && break
        kill -0 "${pids[0]}" 2>/dev/null || break
        sleep 0.05
    done
    sleep 0.5
fi
# Each node in its SROS2 enclave (used when ROS_SECURITY_ENABLE=true; launch_scripts/keystore.sh).
start advisor "$bin/sarcoach-advisor" "${ros[@]}" --ros-args -e /sarcoach/advisor
if [ $vehicle = yes ]; then
    start mission "$bin/sarcoach-mission" "${ros[@]}" --ros-args -e /sarcoach/mission
else
    start simulator "$bin/sarcoach-simulator" "${ros[@]}" --ros-args -e /sarcoach/simulator
fi
start learner "$bin/sarcoach-learner" "${learner_args[@]}" "${ros[@]}" --ros-args -e /sarcoach/learner
learner_from=""; [ -n "$load" ] && learner_from=", from $load"; [ $fresh = yes ] && learner_from=", fresh"
[ "$execution" != own ] && learner_from="$learner_from, execution $execution"
[ -n "$margin" ] && learner_from="$learner_from (swept-disk margin $margin m)"
learner_from="$learner_from, $learning"
secure=""; [ "${ROS_SECURITY_ENABLE:-}" = true ] && secure=", DDS Security (keystore ${ROS_SECURITY_KEYSTORE:-unset})"
if [ $vehicle = yes ]; then
    echo "mission.sh: $method$learner_from on $task with a vehicle (${goals:+goals $goals, terminal $terminal, }$mode${ns:+, namespace $ns}$secure); logs in $run_dir" >&2
else
    echo "mission.sh: $method$learner_from on $task (ρ=$density, $mode, $episodes episodes, seed $seed${ns:+, namespace $ns}$secure); logs in $run_dir" >&2
fi

status=0 finished=0 recorder_died=""
while [ $finished -lt 2 ]; do
    done_pid=""
    set +e; wait -n -p done_pid; rc=$?; set -e
    [ -z "$done_pid" ] && break
    for i in "${!pids[@]}"; do [ "${pids[$i]}" = "$done_pid" ] && name="${names[$i]}"; done
    case "$name" in
        simulator|learner|mission)
            if [ $rc -ne 0 ]; then status=$rc; echo "mission.sh: $name failed (exit $rc):" >&2; tail -n 5 "$run_dir/$name.log" >&2; break; fi
            finished=$((finished + 1))
            # A vehicle's run ends with the learner's episode or when the vehicle leaves.
            [ $vehicle = yes ] && break ;;
        recorder)
            # The graph flies on without its recorder: stopped on its own (its own SIGINT) it has
            # closed the bag cleanly; killed after it began recording, the bag holds what it
            # flushed (sarcoach-recorder --reindex makes it readable). A recorder that never
            # began recording fails the mission (the bag asked for cannot be made).
            if [ $rc -eq 0 ]; then echo "mission.sh: the recorder stopped; the bag ends here, the mission goes on" >&2; continue; fi
            if grep -q "recording " "$run_dir/recorder.log" 2>/dev/null; then
                recorder_died=$rc
                echo "mission.sh: the recorder died (exit $rc); the bag ends at its last flush (readable after sarcoach-recorder --reindex $bag); the mission goes on" >&2
                continue
            fi
            status=$rc; echo "mission.sh: recorder failed (exit $rc):" >&2; tail -n 5 "$run_dir/recorder.log" >&2; break ;;
        *) status=${rc:-1}; [ "$status" = 0 ] && status=1
           echo "mission.sh: $name stopped early (exit $rc):" >&2; tail -n 5 "$run_dir/$name.log" >&2; break ;;
    esac
done
stop_all
if [ -n "$bag" ] && [ $status -eq 0 ]; then
    if [ -n "$recorder_died" ]; then
        echo "mission.sh: bag in $bag, cut short: the recorder died (exit $recorder_died); run sarcoach-recorder --reindex $bag" >&2
    else
        echo "mission.sh: bag in $bag" >&2
    fi
fi
exit $status
