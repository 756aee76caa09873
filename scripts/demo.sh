#!/usr/bin/env bash
# The main job on its defaults (`./sarl demo [OUT_DIR]`): train PPO on InvertedPendulum-v2
# through train.launch, evaluate the final policy clean and under the random attack through
# evaluate.launch (each with its KL certificate and a bag of its rollouts), report the bags, and
# print a summary table; everything under one output folder, with the commands in commands.txt.
# Environment: DEMO_ENV, DEMO_ITERATIONS, DEMO_EPISODES, DEMO_EPS, DEMO_SEED override the defaults.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ENV="${DEMO_ENV:-InvertedPendulum-v2}"
ITERATIONS="${DEMO_ITERATIONS:-100}"
EPISODES="${DEMO_EPISODES:-50}"
EPS="${DEMO_EPS:-0.3}"
SEED="${DEMO_SEED:-0}"
OUT="${1:-$ROOT/out/demo/ppo_${ENV}_seed${SEED}_$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
PY=/usr/bin/python3

# A master of our own on a free port: never talk to (or disturb) a roscore already running.
PORT="$($PY -c 'import sys; sys.path.insert(0, sys.argv[1]); from sarl_common import free_port; print(free_port())' "$ROOT/scripts")"
export ROS_MASTER_URI="http://localhost:$PORT"
: >"$OUT/commands.txt"
run() {  # run NAME COMMAND...: log to NAME.log, record the command
  local name="$1"
  shift
  echo "$*" >>"$OUT/commands.txt"
  local start=$SECONDS
  if ! "$@" >"$OUT/$name.log" 2>&1; then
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
