#!/usr/bin/env bash
# Table 2's experiment in one command: for every (env, agent, seed), train DDPG / SA-DDPG through
# train.launch (skipped when OUT/runs/<run> already holds the final checkpoint; an interrupted
# run resumes from its checkpoint), sweep every attack through attack_sweep.py (--resume), then
# one table of all runs and the targets (scripts/results_table.py --table 2) in OUT/table2.md.
# Runs go JOBS at a time, each with a ROS master of its own; every command is appended to
# OUT/commands.txt, wall times to OUT/runs/walltimes.txt. TRAIN_TIMEOUT (43200 s) bounds one
# training.
#
#   ./sarl run reproduce_table2.sh [--envs "InvertedPendulum-v2 Reacher-v2 Hopper-v3"]
#       [--agents "ddpg sa_ddpg_sgld sa_ddpg_convex"] [--seeds "0 1"] [--jobs 1]
#       [--scale "InvertedPendulum-v2=0.05 Reacher-v2=0.1"] [--out out/table2] [--sweep-args "..."]
#       [--train-only]
#
# --scale ENV=F runs ENV on a schedule F times the reference's (total steps, the regularizer's
# start and ramp; the 10,000-step warm-up stays), written to OUT/configs/<agent>/<ENV>.yaml.
set -euo pipefail
# The rest is one compound command, parsed whole before it runs: editing this file while a run is
# under way (hours of training) cannot change what that run does next.
{
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PROG=reproduce_table2
# shellcheck source=reproduce_common.sh
source "$ROOT/scripts/reproduce_common.sh"
ENVS="InvertedPendulum-v2 Reacher-v2 Hopper-v3"
AGENTS="ddpg sa_ddpg_sgld sa_ddpg_convex"
SEEDS="0 1"
JOBS=1
SCALES="InvertedPendulum-v2=0.05 Reacher-v2=0.1"
OUT="$ROOT/out/table2"
SWEEP_ARGS=""
TRAIN_ONLY=false
while [ $# -gt 0 ]; do
  if [ "$1" = "--train-only" ]; then TRAIN_ONLY=true; shift; continue; fi
  [ $# -ge 2 ] || die "$1 needs a value"
  case "$1" in
    --envs) ENVS="$2" ;;
    --agents) AGENTS="$2" ;;
    --seeds) SEEDS="$2" ;;
    --jobs) JOBS="$2" ;;
    --scale) SCALES="$2" ;;
    --out) OUT="$2" ;;
    --sweep-args) SWEEP_ARGS="$2" ;;
    *) die "unknown option $1 (options: --envs, --agents, --seeds, --jobs, --scale, --out, --sweep-args, --train-only)" ;;
  esac
  shift 2
done
eps_of() {
  case "$1" in
    Ant-v3) echo 0.2 ;; Hopper-v3) echo 0.075 ;; InvertedPendulum-v2) echo 0.3 ;;
    Reacher-v2) echo 1.5 ;; Walker2d-v3) echo 0.05 ;; *) return 1 ;;
  esac
}
scale_of() {
  local kv
  for kv in $SCALES; do [ "${kv%%=*}" = "$1" ] && { echo "${kv#*=}"; return; }; done
  echo 1
}
# Everything checked before anything runs.
for kv in $SCALES; do
  is_fraction "${kv#*=}" || die "--scale: $kv: expected ENV=F with 0 < F <= 1"
done
for env in $ENVS; do
  eps_of "$env" >/dev/null || die "--envs: $env has no DDPG config (Ant-v3, Hopper-v3, InvertedPendulum-v2, Reacher-v2, Walker2d-v3)"
  for agent in $AGENTS; do
    case "$agent" in ddpg | sa_ddpg_sgld | sa_ddpg_convex) ;; *) die "--agents: $agent is not one of ddpg, sa_ddpg_sgld, sa_ddpg_convex" ;; esac
    [ -f "$ROOT/config/$agent/$env.yaml" ] || die "--agents $agent on $env: no config ($ROOT/config/$agent/$env.yaml)"
  done
done
check_seeds "$SEEDS"
check_count --jobs "$JOBS"
prepare_out "$OUT/configs"
TRAIN_TIMEOUT="${TRAIN_TIMEOUT:-43200}"

# The config a run trains with: the shipped one, or its scaled schedule.
config_for() {
  local env="$1" agent="$2" scale
  scale="$(scale_of "$env")"
  if [ "$scale" = 1 ]; then echo "$ROOT/config/$agent/$env.yaml"; return; fi
  mkdir -p "$OUT/configs/$agent"
  $PY - "$ROOT/config/$agent/$env.yaml" "$scale" "$OUT/configs/$agent/$env.yaml" <<'PYEOF'
import re, sys
src, scale, dst = sys.argv[1], float(sys.argv[2]), sys.argv[3]
keys = {'total_steps': 2000000, 'eps_start_steps': 1000000, 'eps_ramp_steps': 500000}
text = open(src).read()
found = {k: int(float(m.group(1))) for k in keys for m in [re.search(r'^%s:\s*([0-9.e+]+)' % k, text, re.M)] if m}
# The scaled keys override the shipped ones: drop those first.
body = re.sub(r'^(total_steps|eps_start_steps|eps_ramp_steps):.*\n', '', text, flags=re.M)
out = '# %s with its schedule scaled by %g (reproduce_table2.sh --scale)\n' % (src.split('/config/')[-1], scale) + body.rstrip() + '\n'
for k, default in keys.items():
    out += '%s: %d\n' % (k, round(found.get(k, default) * scale))
open(dst + '.tmp', 'w').write(out)
import os
os.replace(dst + '.tmp', dst)
PYEOF
  echo "$OUT/configs/$agent/$env.yaml"
}

total_of() { $PY -c 'import re,sys; m=re.search(r"^total_steps:\s*([0-9.e+]+)", open(sys.argv[1]).read(), re.M); print(int(float(m.group(1))) if m else 2000000)' "$1"; }

one_run() {
  local env="$1" agent="$2" seed="$3"
  local short config total algo=ddpg solver=sgld eps
  short="$(echo "${env%%-*}" | tr '[:upper:]' '[:lower:]')"
  short="${short/invertedpendulum/pendulum}"
  short="${short/walker2d/walker}"
  eps="$(eps_of "$env")"
  case "$agent" in sa_ddpg_*) algo=sa_ddpg solver="${agent#sa_ddpg_}" ;; esac
  config="$(config_for "$env" "$agent")"
  total="$(total_of "$config")"
  local name="${agent}_${short}_seed${seed}"
  local run="$OUT/runs/$name" port
  port="$(free_port)"
  if [ "$(state_field "$run" env_steps)" -lt "$total" ]; then
    local resume=false
    [ -f "$run/state.json" ] && resume=true
    train_logged "$name" roslaunch -p "$port" sa_rl train.launch env:="$env" algo:="$algo" solver:="$solver" \
      config:="$config" seed:="$seed" exit_when_done:=true out_dir:="$run" resume:="$resume" || return 1
    [ "$(state_field "$run" env_steps)" -ge "$total" ] ||
      { echo "$PROG: training $name ended before $total steps (log: $OUT/runs/$name.log)" >&2; return 1; }
    record_trained "$name"
  fi
  [ "$TRAIN_ONLY" = false ] || return 0
  # The model the reference evaluates: the best of the periodic evaluations (model_best).
  local model="$run/best" lr=1e-3
  [ -f "$model/state.json" ] || { echo "$PROG: $name has no selected model ($model)" >&2; return 1; }
  case "$env" in Hopper-v3 | Ant-v3) lr=1e-4 ;; esac
  [ -f "$ROOT/config/state_stats/$env.yaml" ] || { echo "$PROG: no state std for $env (config/state_stats/$env.yaml: run state_stats on a trained DDPG agent)" >&2; return 1; }
  # shellcheck disable=SC2086
  sweep_logged "$name" $PY "$ROOT/scripts/attack_sweep.py" --checkpoint "$model" --env "$env" --eps "$eps" \
    --seed 0 --out "$OUT/sweeps/$name" --resume --state-stats "$ROOT/config/state_stats/$env.yaml" \
    --rs-lr "$lr" $SWEEP_ARGS
}

failed=0
run_pool one_run || failed=1
[ "$TRAIN_ONLY" = false ] || { [ "$failed" = 0 ] || exit 1; exit 0; }
sweeps=("$OUT"/sweeps/*/sweep.json)
write_table "$OUT/table2.md" --table 2 "${sweeps[@]}" --walltimes "$OUT/runs/walltimes.txt"
[ "$failed" = 0 ] || { echo "$PROG: some runs failed (see above)" >&2; exit 1; }
exit
}
