#!/usr/bin/env bash
# The demo (`./sarl demo [OUT_DIR]`): what the project is for, in about three minutes.
#  1. the graph: a short PPO run on InvertedPendulum-v2 through train.launch (learner + actor +
#     certifier exchanging policies, rollouts and certificates);
#  2. two shipped Hopper-v3 agents (models/agents, trained by reproduce_table1.sh): vanilla PPO and
#     SA-PPO (SGLD), each evaluated clean, under MAD and under Robust Sarsa (the agent's shipped
#     critic, the strongest of its sweep's grid) at eps 0.075 through evaluate.launch, each with
#     its KL certificate;
#  3. the comparison table and box plots, bag reports, and a side-by-side video of one Robust
#     Sarsa-attacked episode of each agent (MuJoCo's renderer on the recorded states).
# Every number printed comes from this run; the commands are in OUT/commands.txt.
# Environment: DEMO_EPISODES (10), DEMO_ITERATIONS (30), DEMO_SEED (0), DEMO_TIMEOUT (600 s per
# step: a step that takes longer is stopped and the demo fails).
set -euo pipefail
# From a source checkout (./sarl demo) or an install space (rosrun sa_rl demo.sh): the scripts
# are beside this one, the shipped agents in the package's share directory.
SCRIPTS="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PKG="$(rospack find sa_rl 2>/dev/null)" || { echo "demo: rospack cannot find sa_rl (source a devel or install space)" >&2; exit 1; }
ROOT="$(cd "$SCRIPTS/.." && pwd)"
[ -x "$ROOT/sarl" ] || ROOT="$PWD"  # the default output folder: the checkout's out/, else here
ITERATIONS="${DEMO_ITERATIONS:-30}"
EPISODES="${DEMO_EPISODES:-10}"
SEED="${DEMO_SEED:-0}"
TIMEOUT="${DEMO_TIMEOUT:-600}"
EPS=0.075
AGENTS_DIR="$PKG/models/agents"
OUT="${1:-$ROOT/out/demo/$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
PY=/usr/bin/python3
# The renderer from whichever space is sourced (devel or install).
RENDER="$(catkin_find --first-only --libexec sa_rl render_episode 2>/dev/null | head -n 1)"
[ -x "$RENDER" ] || { echo "demo: render_episode not found (catkin_find sa_rl render_episode); build first" >&2; exit 1; }

# A master of our own on a free port, held for the whole demo: never talk to (or disturb) a
# roscore already running, and no other process can take the port between two steps.
PORT="$($PY -c 'import sys; sys.path.insert(0, sys.argv[1]); from sarl_common import free_port; print(free_port())' "$SCRIPTS")"
export ROS_MASTER_URI="http://localhost:$PORT"
# Private by default: the master and the nodes bind loopback unless the user chose an address.
if [ -z "${ROS_IP:-}" ] && [ -z "${ROS_HOSTNAME:-}" ]; then export ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost; fi
rosmaster --core -p "$PORT" >"$OUT/master.log" 2>&1 &
MASTER_PID=$!
# The demo's own status survives the cleanup: the master we stop exits 143, which is not ours.
stop_master() {
  local status=$?
  kill "$MASTER_PID" 2>/dev/null || true
  wait "$MASTER_PID" 2>/dev/null || true
  exit "$status"
}
trap stop_master EXIT
for _ in $(seq 100); do rosparam list >/dev/null 2>&1 && break; sleep 0.1; done
rosparam list >/dev/null 2>&1 || { echo "demo: the ROS master on port $PORT did not start (log: $OUT/master.log)" >&2; exit 1; }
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
  printf "   %-28s %4d s\n" "$name" "$((SECONDS - start))"
}
start_all=$SECONDS

echo "== sa_rl demo: does an observation adversary break a vanilla agent, and does SA-PPO hold?"
echo "   output in $OUT"
echo "1. the graph: PPO on InvertedPendulum-v2, $ITERATIONS iterations through train.launch"
run train roslaunch sa_rl train.launch env:=InvertedPendulum-v2 iterations:="$ITERATIONS" \
  seed:="$SEED" out_dir:="$OUT/pendulum_checkpoint"
grep -a "learner: iteration" "$OUT/train.log" | grep -v "(0 episodes)" | tail -n 1 |
  sed 's/.*learner: /   last: /; s/\x1b\[[0-9;]*m//g'

echo "2. shipped Hopper-v3 agents, $EPISODES episodes per evaluation, eps $EPS (through evaluate.launch)"
declare -A NAME=([ppo_hopper_seed2]="PPO" [sa_ppo_sgld_hopper_seed2]="SA-PPO (SGLD)")
rows=()
for agent in ppo_hopper_seed2 sa_ppo_sgld_hopper_seed2; do
  dir="$AGENTS_DIR/$agent"
  [ -f "$dir/rs_critic.json" ] || { echo "demo: $dir has no rs_critic.json" >&2; exit 1; }
  for attack in none mad rs; do
    eps="$EPS"
    [ "$attack" = none ] && eps=0.0
    extra=()
    [ "$attack" = rs ] && extra=(rs_critic:="$dir/rs_critic.json" bag:="$OUT/${agent}_rs.bag")
    out="$OUT/$agent/$attack"
    run "${agent}_$attack" roslaunch sa_rl evaluate.launch checkpoint:="$dir" \
      env:=Hopper-v3 attack:="$attack" eps:="$eps" episodes:="$EPISODES" seed:="$SEED" \
      out:="$out" certificate_eps:="$EPS" "${extra[@]}"
    # roslaunch exits 0 even when its evaluator failed: the result files tell.
    if [ ! -f "$out/summary.json" ]; then
      cat "$out/failure.json" >&2 2>/dev/null || true
      echo "demo: ${agent}_$attack wrote no summary.json (log: $OUT/${agent}_$attack.log)" >&2
      exit 1
    fi
    rows+=("${NAME[$agent]}=$out/summary.json")
  done
done

echo "3. pictures"
run bag_report_ppo $PY "$SCRIPTS/bag_report.py" "$OUT/ppo_hopper_seed2_rs.bag"
run bag_report_sa_ppo $PY "$SCRIPTS/bag_report.py" "$OUT/sa_ppo_sgld_hopper_seed2_rs.bag"
run video "$RENDER" --env Hopper-v3 --bag "$OUT/ppo_hopper_seed2_rs.bag" --title "PPO under RS (eps $EPS)" \
  --second-bag "$OUT/sa_ppo_sgld_hopper_seed2_rs.bag" --second-title "SA-PPO (SGLD) under RS (eps $EPS)" \
  --every 4 --mp4 "$OUT/rs_side_by_side.mp4" --gif "$OUT/rs_side_by_side.gif" --png "$OUT/rs_side_by_side.png"

echo "4. results (mean +- std of $EPISODES episodes; the certificate bounds the policy's KL change at eps $EPS, lower is more robust)"
echo "$PY $SCRIPTS/summary_table.py ${rows[*]} --out $OUT/summary" >>"$OUT/commands.txt"
echo
$PY "$SCRIPTS/summary_table.py" --title "Hopper-v3 under attack (eps $EPS, $EPISODES episodes, seed $SEED)" \
  --out "$OUT/summary" "${rows[@]}"
echo
echo "Whole demo: $((SECONDS - start_all)) s. Files in $OUT:"
echo "  summary.md, summary.png       the table above, box plots per attack and agent"
echo "  rs_side_by_side.{mp4,gif,png} one RS-attacked episode of each agent, side by side"
echo "  *_rs_report/                  per-episode returns and per-dimension perturbations of the RS bags"
echo "  */{none,mad,rs}/summary.json  each evaluation (returns, lengths, certificate, command)"
echo "  pendulum_checkpoint/          the short training run; commands.txt, *.log"
