#!/usr/bin/env bash
# The main job on its defaults (`./sarl demo [OUT_DIR]`): train PPO on InvertedPendulum-v2
# through train.launch, evaluate the final policy clean and under the random attack through
# evaluate.launch (each with its KL certificate and a bag of its rollouts), report the bags, and
# print a summary table; everything under one output folder, with the commands in commands.txt.
# Environment: DEMO_ENV, DEMO_ITERATIONS, DEMO_EPISODES, DEMO_EPS, DEMO_SEED override the defaults;
# DEMO_TIMEOUT (900 s) bounds each step: a step that takes longer is stopped and the demo fails.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ENV="${DEMO_ENV:-InvertedPendulum-v2}"
ITERATIONS="${DEMO_ITERATIONS:-100}"
EPISODES="${DEMO_EPISODES:-50}"
EPS="${DEMO_EPS:-0.3}"
SEED="${DEMO_SEED:-0}"
TIMEOUT="${DEMO_TIMEOUT:-900}"
OUT="${1:-$ROOT/out/demo/ppo_${ENV}_seed${SEED}_$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
PY=/usr/bin/python3

# A master of our own on a free port: never talk to (or disturb) a roscore already running.
PORT="$($PY -c 'import sys; sys.path.insert(0, sys.argv[1]); from sarl_common import free_port; print(free_port())' "$ROOT/scripts")"
export ROS_MASTER_URI="http://localhost:$PORT"
# Private by default: the master and the nodes bind loopback unless the user chose an address.
if [ -z "${ROS_IP:-}" ] && [ -z "${ROS_HOSTNAME:-}" ]; then export ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost; fi
: >"$OUT/commands.txt"
run() {  # run NAME COMMAND...: log to NAME.log, record the command
  local name="$1"
  shift
  echo "$*" >>"$OUT/commands.txt"
  local start=$SECONDS rc=0
  # SIGINT first: roslaunch then stops its nodes.
  timeout -s INT -k 15 "$TIMEOUT" "$@" >"$OUT/$name.log" 2>&1 || rc=$?
  if [ "$rc" = 124 ]; then
    echo "demo: $name did not finish within $TIMEOUT s (DEMO_TIMEOUT); stopped (log: $OUT/$name.log)" >&2
    exit 1
  elif [ "$rc" != 0 ]; then
    tail -n 30 "$OUT/$name.log" >&2
    echo "demo: $name failed (log: $OUT/$name.log)" >&2
    exit 1
  fi
  echo "   $name: $((SECONDS - start)) s (log: $name.log)"
}

echo "== sa_rl demo: PPO on $ENV, seed $SEED; output in $OUT"
echo "1. training ($ITERATIONS iterations through train.launch)"
run train roslaunch -p "$PORT" sa_rl train.launch env:="$ENV" iterations:="$ITERATIONS" seed:="$SEED" \
  out_dir:="$OUT/checkpoint"
grep -a "learner: iteration" "$OUT/train.log" | grep -v "(0 episodes)" | tail -n 1 | sed 's/.*learner: /   last: /; s/\x1b\[[0-9;]*m//g'

echo "2. evaluation ($EPISODES episodes each, deterministic actions, through evaluate.launch)"
for attack in none random; do
  eps=0.0
  [ "$attack" = none ] || eps="$EPS"
  run "eval_$attack" roslaunch -p "$PORT" sa_rl evaluate.launch checkpoint:="$OUT/checkpoint" \
    env:="$ENV" attack:="$attack" eps:="$eps" episodes:="$EPISODES" seed:="$SEED" \
    out:="$OUT/eval_$attack" bag:="$OUT/eval_$attack.bag" certificate_eps:="$EPS"
  # roslaunch exits 0 even when its evaluator failed: the result files tell.
  if [ ! -f "$OUT/eval_$attack/summary.json" ]; then
    cat "$OUT/eval_$attack/failure.json" >&2 2>/dev/null || true
    echo "demo: eval_$attack wrote no summary.json (log: $OUT/eval_$attack.log)" >&2
    exit 1
  fi
done

echo "3. bag reports"
for attack in none random; do
  run "bag_report_$attack" $PY "$ROOT/scripts/bag_report.py" "$OUT/eval_$attack.bag"
done

echo "4. summary"
echo "$PY $ROOT/scripts/summary_table.py ... --out $OUT/summary" >>"$OUT/commands.txt"
$PY "$ROOT/scripts/summary_table.py" --title "PPO on $ENV (seed $SEED, $ITERATIONS iterations)" \
  --out "$OUT/summary" "$OUT/eval_none/summary.json" "$OUT/eval_random/summary.json"
echo
echo "Files: $OUT/{summary.md,summary.png} (table, box plots), eval_*/summary.json, eval_*.bag,"
echo "       eval_*_report/{report.md,report.png,episodes.csv}, checkpoint/, commands.txt, *.log"
