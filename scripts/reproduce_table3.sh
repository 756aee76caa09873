#!/usr/bin/env bash
# Table 3's experiment on MinAtar in one command, in the order the issue asks:
#   1. DQN per (game, seed) through train.launch (resumed when interrupted, skipped when done);
#   2. each DQN agent's eps sweep (attack_sweep.py --eps EPS_GRID: PGD-10 at every eps), and the
#      game's eps = the smallest eps at which PGD-10 costs >= 80% of the natural reward, the
#      largest over the game's DQN seeds swept in OUT (scripts/choose_eps.py: OUT/eps/<game>.txt,
#      with the sweeps it came from);
#   3. the robust agents with that eps: SA-DQN (convex), SA-DQN (PGD) and the adversarial-training
#      baseline, their configs = the shipped DQN config plus the regularizer's keys (written to
#      OUT/configs/<agent>/, the reference's proportions: eps from 25% of training, ramped over
#      67%, kappa 0.005 unless --kappa; the baseline: adv_train_ratio 0.5);
#   4. every agent swept at its game's eps (natural, random, PGD-10, PGD-50, certified rate) and
#      one table with the issue's targets (results_table.py --table 3) in OUT/table3.md.
# Every command goes to OUT/commands.txt, wall times to OUT/runs/walltimes.txt; TRAIN_TIMEOUT
# (43200 s) bounds one training.
#
#   ./sarl run reproduce_table3.sh [--games "Breakout Freeway SpaceInvaders"] [--seeds "0 1"]
#       [--agents "dqn sa_dqn_convex sa_dqn_pgd adv_dqn"] [--scale F] [--eps-grid "0.01 0.02 ..."]
#       [--episodes 50] [--out out/table3] [--dqn-only] [--dqn-from models/agents] [--kappa K]
#       [--pgd-hinge batch_sum|per_sample] [--game-eps "GAME=EPS ..."]
#
# --scale F runs every agent on F times the shipped schedule (total steps and the eps schedule;
# the replay, learning start and epsilon decay stay); --dqn-only stops after step 2.
# --dqn-from DIR takes steps 1-2's DQN agents from DIR/dqn_<game>_seed<N> (as ship_agent.py
# writes them: the selected model and its eps sweep, e.g. models/agents) instead of training and
# sweeping them, so that the robust agents can be trained against the shipped DQN agents' eps;
# every DQN seed of the game in DIR is imported (the eps is the game's, whichever seeds train).
# --kappa K weighs the SA-DQN regularizer by K instead of the reference's 0.005 (tuned for eps
# 1/255; MinAtar's eps are larger); those agents are then named sa_dqn_<solver>_kappa<K> (runs,
# configs, sweeps, the table), so they never mix with the reference's.
# --pgd-hinge per_sample gives SA-DQN (PGD) the paper's per-sample hinge instead of the
# reference's batch-sum one (DqnConfig pgd_hinge); that agent is then sa_dqn_pgd_per_sample.
# --game-eps "Freeway=0.4" sets a game's eps instead of the rule's (for a game where no swept eps
# meets it); OUT/eps/<game>.txt then says so, with the rule's own choice (choose_eps.py --override).
set -euo pipefail
# The rest is one compound command, parsed whole before it runs: editing this file while a run is
# under way (hours of training) cannot change what that run does next.
{
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PROG=reproduce_table3
# shellcheck source=reproduce_common.sh
source "$ROOT/scripts/reproduce_common.sh"
GAMES="Breakout Freeway SpaceInvaders"
SEEDS="0 1"
AGENTS="dqn sa_dqn_convex sa_dqn_pgd adv_dqn"
SCALE=1
# Up to 0.4: MinAtar cells are 0/1, and at eps 0.5 the ball holds the all-0.5 image for every
# state (nothing is observable), a threat no agent can be robust to.
EPS_GRID="0.01 0.02 0.05 0.1 0.2 0.3 0.4"
EPISODES=50
OUT="$ROOT/out/table3"
DQN_ONLY=false
DQN_FROM=""
KAPPA=""
PGD_HINGE=batch_sum
GAME_EPS=""
while [ $# -gt 0 ]; do
  if [ "$1" = "--dqn-only" ]; then DQN_ONLY=true; shift; continue; fi
  [ $# -ge 2 ] || die "$1 needs a value"
  case "$1" in
    --games) GAMES="$2" ;;
    --seeds) SEEDS="$2" ;;
    --agents) AGENTS="$2" ;;
    --scale) SCALE="$2" ;;
    --eps-grid) EPS_GRID="$2" ;;
    --episodes) EPISODES="$2" ;;
    --out) OUT="$2" ;;
    --dqn-from) DQN_FROM="$2" ;;
    --kappa) KAPPA="$2" ;;
    --pgd-hinge) PGD_HINGE="$2" ;;
    --game-eps) GAME_EPS="$2" ;;
    *) die "unknown option $1 (options: --games, --seeds, --agents, --scale, --eps-grid, --episodes, --out, --dqn-only, --dqn-from, --kappa, --pgd-hinge, --game-eps)" ;;
  esac
  shift 2
done
# Everything checked before anything runs.
for game in $GAMES; do
  [ -f "$ROOT/config/dqn/MinAtar_$game-v1.yaml" ] || die "--games: $game has no DQN config (Asterix, Breakout, Freeway, Seaquest, SpaceInvaders)"
done
for agent in $AGENTS; do
  case "$agent" in dqn | sa_dqn_convex | sa_dqn_pgd | adv_dqn) ;; *) die "--agents: $agent is not one of dqn, sa_dqn_convex, sa_dqn_pgd, adv_dqn" ;; esac
done
check_seeds "$SEEDS"
is_fraction "$SCALE" || die "--scale: $SCALE: expected 0 < F <= 1"
for e in $EPS_GRID; do is_fraction "$e" || die "--eps-grid: $e: expected numbers in (0, 1]"; done
check_count --episodes "$EPISODES"
if [ -n "$KAPPA" ]; then
  if ! [[ "$KAPPA" =~ ^([0-9]+(\.[0-9]*)?|\.[0-9]+)$ ]] || ! awk -v k="$KAPPA" 'BEGIN { exit !(k > 0) }'; then
    die "--kappa: $KAPPA: expected a decimal number > 0 (e.g. 0.05)"
  fi
fi
case "$PGD_HINGE" in batch_sum | per_sample) ;; *) die "--pgd-hinge: $PGD_HINGE: expected batch_sum or per_sample" ;; esac
# At eps 0.5 the ball around every 0/1 image holds the all-0.5 image: nothing is observable.
for pair in $GAME_EPS; do
  game="${pair%%=*}" e="${pair#*=}"
  if [ "$game" = "$pair" ] || ! [[ " $GAMES " == *" $game "* ]] || ! is_fraction "$e" ||
    ! awk -v e="$e" 'BEGIN { exit !(e < 0.5) }'; then
    die "--game-eps: $pair: expected GAME=EPS with GAME one of --games ($GAMES) and 0 < EPS < 0.5"
  fi
done
# eps_override GAME: the eps --game-eps sets for GAME, or nothing.
eps_override() {
  local pair
  for pair in $GAME_EPS; do [ "${pair%%=*}" != "$1" ] || echo "${pair#*=}"; done | tail -n 1
}
# An agent's name in runs, configs and sweeps: the SA-DQN agents carry a --kappa of their own,
# SA-DQN (PGD) a per-sample hinge.
label() {
  local name="$1"
  [ "$name" = sa_dqn_pgd ] && [ "$PGD_HINGE" = per_sample ] && name=sa_dqn_pgd_per_sample
  case "$1" in
    sa_dqn_*) [ -z "$KAPPA" ] || name="${name}_kappa$KAPPA" ;;
  esac
  echo "$name"
}

# run_name AGENT GAME SEED: the run's (and its sweep's) name, e.g. dqn_breakout_seed0.
run_name() { echo "$(label "$1")_$(echo "$2" | tr '[:upper:]' '[:lower:]')_seed$3"; }

# dqn_seeds_from GAME: the seeds of GAME's DQN agents in DQN_FROM (--seeds' ones first): every
# one is imported, since the game's eps is over all of the game's DQN seeds, not over the seeds
# that this call trains.
dqn_seeds_from() {
  local seeds="$SEEDS" d seed
  for d in "$DQN_FROM/$(run_name dqn "$1" "")"*; do
    [ -d "$d" ] || continue
    seed="${d##*_seed}"
    [[ "$seed" =~ ^[0-9]+$ ]] && ! [[ " $seeds " == *" $seed "* ]] && seeds="$seeds $seed"
  done
  echo "$seeds"
}
if [ -n "$DQN_FROM" ]; then
  [ -d "$DQN_FROM" ] || die "--dqn-from: $DQN_FROM is not a directory"
  DQN_FROM="$(cd "$DQN_FROM" && pwd)"
  for game in $GAMES; do
    for seed in $(dqn_seeds_from "$game"); do
      agent_dir="$DQN_FROM/$(run_name dqn "$game" "$seed")"
      for f in policy.json state.json sweep.json; do
        [ -f "$agent_dir/$f" ] || die "--dqn-from: $agent_dir/$f is missing (a shipped DQN agent has policy.json, state.json and sweep.json)"
      done
    done
  done
fi
prepare_out "$OUT/configs" "$OUT/eps"
TRAIN_TIMEOUT="${TRAIN_TIMEOUT:-43200}"

# The config an agent trains with: the shipped DQN config, scaled, plus the agent's keys.
config_for() {
  local game="$1" agent="$2" eps="${3:-}"
  local dir
  dir="$OUT/configs/$(label "$agent")"
  mkdir -p "$dir"
  local dst="$dir/MinAtar_$game-v1.yaml" source="measured by the DQN eps sweep"
  [ -z "$(eps_override "$game")" ] || source="set by --game-eps"
  $PY - "$ROOT/config/dqn/MinAtar_$game-v1.yaml" "$SCALE" "$agent" "$eps" "$dst" "${KAPPA:-0.005}" "$PGD_HINGE" "$source" <<'PYEOF'
import os, re, sys
src, scale, agent, eps, dst, kappa, hinge, source = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6], sys.argv[7], sys.argv[8]
text = open(src).read()
m = re.search(r'^total_steps:\s*([0-9.e+]+)', text, re.M)
total = round(int(float(m.group(1))) * scale)
body = re.sub(r'^total_steps:.*\n', '', text, flags=re.M)
per_sample = agent == 'sa_dqn_pgd' and hinge == 'per_sample'
out = '# %s for %s (reproduce_table3.sh: schedule x %g%s%s)\n' % (
    src.split('/config/')[-1], agent, scale, ', eps %s %s' % (eps, source) if eps else '',
    (', kappa %s' % kappa if agent.startswith('sa_dqn_') else '') +
    (', the per-sample hinge' if per_sample else ''))
out += body.rstrip() + '\ntotal_steps: %d\n' % total
if agent != 'dqn':
    # The reference's proportions (6M steps): eps from 1.5M, ramped over 4M.
    out += 'robust_eps: %s\neps_start_steps: %d\neps_ramp_steps: %d\n' % (eps, round(0.25 * total), round(0.667 * total))
if agent in ('sa_dqn_convex', 'sa_dqn_pgd'):
    out += 'regularizer: %s\nkappa: %s\n' % ('convex' if agent == 'sa_dqn_convex' else 'pgd', kappa)
if per_sample:
    out += 'pgd_hinge: per_sample\n'
if agent == 'adv_dqn':
    out += 'adv_train_ratio: 0.5\n'
open(dst + '.tmp', 'w').write(out)
os.replace(dst + '.tmp', dst)
PYEOF
  echo "$dst"
}

total_of() { $PY -c 'import re,sys; print(int(float(re.search(r"^total_steps:\s*([0-9.e+]+)", open(sys.argv[1]).read(), re.M).group(1))))' "$1"; }

train() {
  local game="$1" agent="$2" seed="$3" config="$4"
  local name
  name="$(run_name "$agent" "$game" "$seed")"
  local run="$OUT/runs/$name" total algo=dqn solver=convex
  total="$(total_of "$config")"
  case "$agent" in sa_dqn_*) algo=sa_dqn solver="${agent#sa_dqn_}" ;; esac
  if [ "$(state_field "$run" env_steps)" -lt "$total" ]; then
    local resume=false
    [ -f "$run/state.json" ] && resume=true
    train_logged "$name" roslaunch -p "$(free_port)" sa_rl train.launch env:="MinAtar/$game-v1" algo:="$algo" \
      solver:="$solver" config:="$config" seed:="$seed" exit_when_done:=true out_dir:="$run" resume:="$resume" ||
      return 1
    [ "$(state_field "$run" env_steps)" -ge "$total" ] ||
      { echo "$PROG: training $name ended before $total steps (log: $OUT/runs/$name.log)" >&2; return 1; }
    record_trained "$name"
  fi
  [ -f "$run/best/state.json" ] || { echo "$PROG: $name has no selected model ($run/best)" >&2; return 1; }
  echo "$run/best"
}

sweep() {
  local game="$1" name="$2" model="$3"
  shift 3
  sweep_logged "$name" $PY "$ROOT/scripts/attack_sweep.py" --checkpoint "$model" --env "MinAtar/$game-v1" \
    --eps "$@" --episodes "$EPISODES" --seed 0 --out "$OUT/sweeps/$name" --resume
}

# A shipped DQN agent in OUT as if trained and swept here: its model as the run's selected one,
# its eps sweep beside the others (copied whole, then renamed: never half a file).
import_dqn() {
  local name="$1" src="$DQN_FROM/$1"
  local dst="$OUT/runs/$name/best" sweep_dir="$OUT/sweeps/$name"
  mkdir -p "$dst" "$sweep_dir"
  local f
  for f in policy.json state.json; do cp "$src/$f" "$dst/$f.tmp" && mv "$dst/$f.tmp" "$dst/$f"; done
  cp "$src/sweep.json" "$sweep_dir/sweep.json.tmp" && mv "$sweep_dir/sweep.json.tmp" "$sweep_dir/sweep.json"
  echo "# $name: the DQN agent of $src (its model and eps sweep), not trained here" >>"$OUT/commands.txt"
  # Its training's wall time, from the manifest that ship_agent.py keeps beside the agents.
  local shipped
  shipped="$($PY - "$DQN_FROM/manifest.json" "$name" <<'PYEOF'
import json, sys
try:
    a = json.load(open(sys.argv[1]))[sys.argv[2]]
    print("%d s rc=0 (the shipped agent's, trained at %s)" % (round(a["train_seconds"]), a.get("commit", "?")))
except (OSError, ValueError, KeyError, TypeError):
    pass
PYEOF
)"
  if [ -n "$shipped" ] && ! grep -qs "^$name " "$OUT/runs/walltimes.txt"; then
    echo "$name $shipped" >>"$OUT/runs/walltimes.txt"
  fi
  echo "imported $name from $src" >&2
}

# 1-2: DQN and each game's eps, from every DQN sweep of the game in OUT (seeds swept by earlier
# invocations count too: the eps must make every seed lose 80%).
for game in $GAMES; do
  config="$(config_for "$game" dqn)"
  if [ -n "$DQN_FROM" ]; then
    for seed in $(dqn_seeds_from "$game"); do import_dqn "$(run_name dqn "$game" "$seed")"; done
  else
    for seed in $SEEDS; do
      model="$(train "$game" dqn "$seed" "$config")"
      # shellcheck disable=SC2086
      sweep "$game" "$(run_name dqn "$game" "$seed")" "$model" $EPS_GRID
    done
  fi
  choose=($PY "$ROOT/scripts/choose_eps.py" "$OUT"/sweeps/"$(run_name dqn "$game" "")"*/sweep.json --out "$OUT/eps/$game.txt")
  override="$(eps_override "$game")"
  [ -z "$override" ] || choose+=(--override "$override")
  echo "${choose[*]}" >>"$OUT/commands.txt"
  "${choose[@]}"
done
[ "$DQN_ONLY" = false ] || exit 0

# 3-4: the robust agents at their game's eps, every agent swept there.
for game in $GAMES; do
  eps="$(head -n 1 "$OUT/eps/$game.txt")"
  [ "$eps" != none ] || { echo "$PROG: $game: no eps of the grid made PGD-10 cost 80% for every DQN seed; widen --eps-grid or set it (--game-eps $game=EPS)" >&2; exit 1; }
  for agent in $AGENTS; do
    # An imported DQN agent has its model and sweep already.
    [ "$agent" = dqn ] && [ -n "$DQN_FROM" ] && continue
    config="$(config_for "$game" "$agent" "$eps")"
    for seed in $SEEDS; do
      model="$(train "$game" "$agent" "$seed" "$config")"
      name="$(run_name "$agent" "$game" "$seed")"
      # DQN's eps sweep holds the game's eps already (the table keeps that one).
      [ "$agent" = dqn ] || sweep "$game" "$name" "$model" "$eps"
    done
  done
done
game_eps=()
for game in $GAMES; do game_eps+=("MinAtar/$game-v1=$(head -n 1 "$OUT/eps/$game.txt")"); done
write_table "$OUT/table3.md" --table 3 "$OUT"/sweeps/*_seed*/sweep.json --game-eps "${game_eps[@]}" \
  --walltimes "$OUT/runs/walltimes.txt"
exit
}
