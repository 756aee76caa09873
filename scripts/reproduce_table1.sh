#!/usr/bin/env bash
# Table 1's experiment in one command: for every (env, agent, seed), train through train.launch
# (skipped when OUT/runs/<run> already holds the final checkpoint), sweep every attack through
# attack_sweep.py (--resume: what is written is kept), then one table of all runs and the
# targets (scripts/results_table.py) in OUT/table1.md. Runs go JOBS at a time, each with a ROS
# master of its own; every command is appended to OUT/commands.txt, wall times to
# OUT/runs/walltimes.txt. An interrupted training resumes from its checkpoint (resume:=true);
# TRAIN_TIMEOUT (21600 s) bounds one training.
#
# Agents: ppo, sa_ppo_sgld, sa_ppo_convex, wocar_ppo (WocaR-PPO, config/wocar_ppo),
# pa_atla_ppo (PA-ATLA-PPO, config/pa_atla_ppo; 2441 rounds on Hopper and Walker2d), and
# adv_ppo_critic_r<RATIO>: the adversarially trained
# baseline (PPO under the critic attack at the env's eps on RATIO of the training steps, e.g.
# adv_ppo_critic_r0.5, adv_ppo_critic_r1), trained with in_process:=true: the learner, actor 0 and
# the adversary share a nodelet manager, so actor 0's perturb calls are direct calls.
#
#   ./sarl run reproduce_table1.sh [--envs "Hopper-v3 Walker2d-v3"] [--agents "ppo sa_ppo_sgld sa_ppo_convex"]
#       [--seeds "0"] [--jobs 2] [--iterations N] [--actors N] [--out out] [--sweep-args "..."]
#       [--train-only 1]
#
# --iterations overrides the reference's (976 for Hopper and Walker2d, 4882 for Humanoid);
# --actors: actor nodes per training (train.launch actors:=N, default 1; e.g. 2 for Humanoid-v3 so
# that stepping uses both cores); --sweep-args goes to attack_sweep.py (e.g. "--episodes 5 --sarsa-eps 0.05 --sarsa-lambda 1");
# --train-only 1: train (or resume) every run and sweep none (the sweeps of a later call then
# run back to back).
set -euo pipefail
# The rest is one compound command, parsed whole before it runs: editing this file while a run is
# under way (hours of training) cannot change what that run does next.
{
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PROG=reproduce_table1
# shellcheck source=reproduce_common.sh
source "$ROOT/scripts/reproduce_common.sh"
ENVS="Hopper-v3 Walker2d-v3"
AGENTS="ppo sa_ppo_sgld sa_ppo_convex"
SEEDS="0"
JOBS=2
ITERATIONS=""
ACTORS=1
OUT="$ROOT/out"
SWEEP_ARGS=""
TRAIN_ONLY=0
while [ $# -gt 0 ]; do
  [ $# -ge 2 ] || die "$1 needs a value"
  case "$1" in
    --envs) ENVS="$2" ;;
    --agents) AGENTS="$2" ;;
    --seeds) SEEDS="$2" ;;
    --jobs) JOBS="$2" ;;
    --iterations) ITERATIONS="$2" ;;
    --actors) ACTORS="$2" ;;
    --out) OUT="$2" ;;
    --sweep-args) SWEEP_ARGS="$2" ;;
    --train-only) TRAIN_ONLY="$2" ;;
    *) die "unknown option $1 (options: --envs, --agents, --seeds, --jobs, --iterations, --actors, --out, --sweep-args, --train-only)" ;;
  esac
  shift 2
done
# Everything checked before anything runs.
for env in $ENVS; do
  case "$env" in
    Hopper-v3 | Walker2d-v3 | Humanoid-v3 | InvertedPendulum-v2) ;;
    *) die "--envs: $env has no attack budget here (Hopper-v3, Walker2d-v3, Humanoid-v3, InvertedPendulum-v2)" ;;
  esac
  for agent in $AGENTS; do
    case "$agent" in
      ppo) config="$ROOT/config/ppo/$env.yaml" ;;
      sa_ppo_sgld | sa_ppo_convex | wocar_ppo | pa_atla_ppo) config="$ROOT/config/$agent/$env.yaml" ;;
      adv_ppo_critic_r*)
        # The adversarially trained baseline: PPO with the critic attack on this share of steps.
        ratio="${agent#adv_ppo_critic_r}"
        $PY -c 'import sys; r = float(sys.argv[1]); sys.exit(0 if 0 < r <= 1 else 1)' "$ratio" 2>/dev/null ||
          die "--agents $agent: the attack ratio $ratio is not a number in (0, 1]"
        config="$ROOT/config/ppo/$env.yaml" ;;
      *) die "--agents: $agent is not one of ppo, sa_ppo_sgld, sa_ppo_convex, wocar_ppo, pa_atla_ppo, adv_ppo_critic_r<RATIO>" ;;
    esac
    [ -f "$config" ] || die "--agents $agent on $env: no config ($config)"
  done
done
case "$TRAIN_ONLY" in
  0 | 1) ;;
  *) die "--train-only: $TRAIN_ONLY is not 0 or 1" ;;
esac
check_seeds "$SEEDS"
check_count --jobs "$JOBS"
check_count --actors "$ACTORS"
[ -z "$ITERATIONS" ] || check_count --iterations "$ITERATIONS"
prepare_out
TRAIN_TIMEOUT="${TRAIN_TIMEOUT:-21600}"

# one_run ENV AGENT SEED: train unless done, then sweep.
one_run() {
  local env="$1" agent="$2" seed="$3"
  local short eps iterations algo solver
  short="$(echo "${env%%-*}" | tr '[:upper:]' '[:lower:]')"
  short="${short/walker2d/walker}"
  case "$env" in
    Walker2d-v3) eps=0.05 iterations=976 ;;
    Humanoid-v3) eps=0.075 iterations=4882 ;;
    InvertedPendulum-v2) eps=0.3 iterations=100 ;;
    *) eps=0.075 iterations=976 ;;
  esac
  iterations="${ITERATIONS:-$iterations}"
  algo=ppo solver=sgld
  local attack_args=()
  case "$agent" in
    sa_ppo_*) algo=sa_ppo solver="${agent#sa_ppo_}" ;;
    wocar_ppo) algo=wocar_ppo ;;
    pa_atla_ppo)
      algo=pa_atla_ppo
      # Rounds of one agent and one director iteration (the reference's 2441 for Hopper and
      # Walker2d).
      [ "$env" = InvertedPendulum-v2 ] || iterations=2441
      iterations="${ITERATIONS:-$iterations}" ;;
    adv_ppo_critic_r*) attack_args=(attack:=critic eps:="$eps" attack_ratio:="${agent#adv_ppo_critic_r}" in_process:=true) ;;
  esac
  # The checkpoint's iteration when the run is done: ATLA's counts both policies' iterations
  # (one agent and one director iteration per round).
  local done_at="$iterations"
  [ "$algo" = pa_atla_ppo ] && done_at=$((2 * iterations))
  local name="${agent}_${short}_seed${seed}"
  local run="$OUT/runs/$name" port
  port="$(free_port)"
  if [ "$(state_field "$run" iteration)" != "$done_at" ]; then
    local resume=false
    [ -f "$run/state.json" ] && resume=true  # an interrupted run continues from its checkpoint
    train_logged "$name" roslaunch -p "$port" sa_rl train.launch env:="$env" algo:="$algo" solver:="$solver" \
      steps_per_iteration:=2048 iterations:="$iterations" seed:="$seed" actors:="$ACTORS" exit_when_done:=true \
      out_dir:="$run" resume:="$resume" "${attack_args[@]}" || return 1
    [ "$(state_field "$run" iteration)" = "$done_at" ] ||
      { echo "$PROG: training $name ended before iteration $done_at (log: $OUT/runs/$name.log)" >&2; return 1; }
    record_trained "$name"
  fi
  [ "$TRAIN_ONLY" = 0 ] || return 0
  # shellcheck disable=SC2086
  sweep_logged "$name" $PY "$ROOT/scripts/attack_sweep.py" --checkpoint "$run" --env "$env" --eps "$eps" \
    --seed 0 --out "$OUT/sweeps/$name" --resume $SWEEP_ARGS
}

failed=0
run_pool one_run || failed=1
if [ "$TRAIN_ONLY" = 1 ]; then
  [ "$failed" = 0 ] || { echo "$PROG: some runs failed (see above)" >&2; exit 1; }
  exit 0
fi
sweeps=("$OUT"/sweeps/*/sweep.json)
write_table "$OUT/table1.md" "${sweeps[@]}" --walltimes "$OUT/runs/walltimes.txt"
[ "$failed" = 0 ] || { echo "$PROG: some runs failed (see above)" >&2; exit 1; }
exit
}
