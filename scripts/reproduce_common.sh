# What reproduce_table{1,2,3}.sh share; sourced (not run) after they set PROG (their name for
# messages) and ROOT (the package). Every run goes through the same steps: arguments checked
# before any work (die: exit 2 naming the option), a private ROS master per run, a training under
# TRAIN_TIMEOUT whose command and code version go to OUT/commands.txt and whose wall time goes to
# OUT/runs/walltimes.txt, sweeps logged to OUT/sweeps/<run>.log, and a pool of JOBS runs at once.
# Progress lines ("trained ...", "swept ...") go to stderr: stdout carries function results.

PY=/usr/bin/python3

die() {
  echo "$PROG: $*" >&2
  exit 2
}

# Argument checks (each names the option).
check_seeds() {
  local seed
  for seed in $1; do [[ "$seed" =~ ^[0-9]+$ ]] || die "--seeds: $seed is not an integer >= 0"; done
}
check_count() { [[ "$2" =~ ^[1-9][0-9]*$ ]] || die "$1: $2 is not an integer >= 1"; }
is_fraction() { [[ "$1" =~ ^(0?\.[0-9]*[1-9][0-9]*|1(\.0*)?)$ ]]; } # 0 < F <= 1

# Everything the runs need once the arguments are good: OUT's folders (OUT made absolute), the
# training bound and the nodes' addresses (loopback unless the user chose one: multi-host use).
prepare_out() {
  mkdir -p "$OUT/runs" "$OUT/sweeps" "$@"
  OUT="$(cd "$OUT" && pwd)"
  if [ -z "${ROS_IP:-}" ] && [ -z "${ROS_HOSTNAME:-}" ]; then
    export ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost
  fi
  trap on_interrupt INT TERM
}

# timeout puts each training in a process group of its own, which Ctrl-C (sent to the script's
# group) does not reach: the script passes the interrupt on, so no training is left running.
# Each one under way is listed in OUT/runs/.running.<run> (its timeout's pid = its group, and
# when it began: the segment's seconds are kept for record_trained).
on_interrupt() {
  trap - INT TERM
  echo "$PROG: interrupted: stopping the trainings under way and their sweeps (the same command resumes them)" >&2
  local f pid began
  # Sweeps first: attack_sweep.py and its evaluations and rs_train processes are one group.
  # SIGTERM: started from a background job of this non-interactive shell, they ignore SIGINT.
  for f in "$OUT"/sweeps/.running.*; do
    [ -e "$f" ] || continue
    read -r pid <"$f" || continue
    rm -f "$f"
    kill -TERM -- "-$pid" 2>/dev/null || true
  done
  for f in "$OUT"/runs/.running.*; do
    [ -e "$f" ] || continue
    read -r pid began <"$f" || continue
    rm -f "$f"
    kill -INT -- "-$pid" 2>/dev/null || true
    echo "$(($(date +%s) - began))" >>"$OUT/runs/.seconds.${f##*/.running.}"
  done
  wait
  exit 130
}

free_port() {
  $PY -c 'import sys; sys.path.insert(0, sys.argv[1]); from sarl_common import free_port; print(free_port())' \
    "$ROOT/scripts"
}

# state_field RUN KEY: KEY of RUN/state.json (the training checkpoint), or 0 when there is none.
state_field() {
  $PY -c 'import json, sys; print(json.load(open(sys.argv[1])).get(sys.argv[2], 0))' \
    "$1/state.json" "$2" 2>/dev/null || echo 0
}

# The code a run trains with (ship_agent.py's --commit).
code_version() {
  local tree=""
  [ -z "$(git -C "$ROOT" status --porcelain --untracked-files=no 2>/dev/null)" ] ||
    tree=" with uncommitted changes"
  echo "commit $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)$tree"
}

# train_logged NAME CMD...: one training under TRAIN_TIMEOUT (SIGINT, then SIGKILL 30 s later),
# its output appended to OUT/runs/NAME.log; fails saying why. TRAIN_SECONDS: its wall time, also
# appended to OUT/runs/.seconds.NAME, so that a training resumed over several invocations is
# timed whole (record_trained), a segment whose invocation died with it included.
train_logged() {
  local name="$1"
  shift
  local log="$OUT/runs/$name.log" start rc=0 pid began
  # A listing left by an invocation that could not clear it (the machine restarted, or the script
  # was killed by SIGKILL): its segment is timed to the last line its training wrote.
  if read -r pid began 2>/dev/null <"$OUT/runs/.running.$name"; then
    # A zombie (killed, not yet reaped by whoever inherited it) is not under way.
    if [ "$(ps -o stat=,comm= -p "$pid" 2>/dev/null | awk '$1 !~ /^Z/ { print $2 }')" = timeout ]; then
      echo "$PROG: training $name is under way in another invocation (timeout pid $pid)" >&2
      return 1
    fi
    local last cut
    last="$(stat -c %Y "$log" 2>/dev/null || echo "$began")"
    [ "$last" -ge "$began" ] || last="$began"
    cut=$((last - began))
    echo "$cut" >>"$OUT/runs/.seconds.$name"
    echo "$cut" >>"$OUT/runs/.cut.$name"
    rm -f "$OUT/runs/.running.$name"
    echo "$PROG: training $name's last segment was cut without its script (machine restart or" \
      "SIGKILL): $cut s, timed to its log's last write" >&2
  fi
  start="$(date +%s)"
  echo "$*" >>"$OUT/commands.txt"
  echo "# $name: $(code_version)" >>"$OUT/commands.txt"
  timeout -s INT -k 30 "$TRAIN_TIMEOUT" "$@" >>"$log" 2>&1 &
  pid=$!
  echo "$pid $start" >"$OUT/runs/.running.$name"
  wait "$pid" || rc=$?
  TRAIN_SECONDS=$(($(date +%s) - start))
  # Unless the interrupt handler took the listing (and timed the segment itself).
  if [ -e "$OUT/runs/.running.$name" ]; then
    rm -f "$OUT/runs/.running.$name"
    echo "$TRAIN_SECONDS" >>"$OUT/runs/.seconds.$name"
  fi
  if [ "$rc" = 130 ]; then
    echo "$PROG: training $name stopped by an interrupt; the same command resumes it (log: $log)" >&2
    return 1
  fi
  if [ "$rc" = 124 ]; then
    echo "$PROG: training $name did not finish within $TRAIN_TIMEOUT s (TRAIN_TIMEOUT); stopped," \
      "run the same command again to resume (log: $log)" >&2
    return 1
  fi
  [ "$rc" = 0 ] || { echo "$PROG: training $name failed (exit $rc; log: $log)" >&2; return 1; }
}

# record_trained NAME: the training just run is complete; its wall time, the sum over the
# invocations that ran it, is kept.
record_trained() {
  local segments="$OUT/runs/.seconds.$1" total count cut=""
  total="$(awk '{ s += $1 } END { print s + 0 }' "$segments")"
  count="$(wc -l <"$segments")"
  [ -s "$OUT/runs/.cut.$1" ] &&
    cut="; $(wc -l <"$OUT/runs/.cut.$1") cut without the script, timed to the log's last write"
  if [ "$count" -gt 1 ]; then
    echo "$1 $total s rc=0 ($count segments: $(paste -sd+ "$segments")$cut)" >>"$OUT/runs/walltimes.txt"
  else
    echo "$1 $total s rc=0" >>"$OUT/runs/walltimes.txt"
  fi
  rm -f "$segments" "$OUT/runs/.cut.$1"
  echo "trained $1: $total s" >&2
}

# sweep_logged NAME CMD...: one attack sweep, its output to OUT/sweeps/NAME.log.
sweep_logged() {
  local name="$1"
  shift
  local log="$OUT/sweeps/$name.log"
  echo "$*" >>"$OUT/commands.txt"
  # In a process group of its own (timeout's), listed for the interrupt handler as trainings are.
  local pid rc=0
  timeout -s INT -k 30 "${SWEEP_TIMEOUT:-31536000}" "$@" >"$log" 2>&1 &
  pid=$!
  echo "$pid" >"$OUT/sweeps/.running.$name"
  wait "$pid" || rc=$?
  rm -f "$OUT/sweeps/.running.$name"
  [ "$rc" = 0 ] || { echo "$PROG: sweep of $name failed (log: $log)" >&2; return 1; }
  echo "swept $name: $(tail -n 1 "$log" | sed 's/.*Wall time/wall time/')" >&2
}

# run_pool FUNCTION: FUNCTION ENV AGENT SEED for every seed, env and agent, JOBS at once; fails
# (after all have ended) if any did.
run_pool() {
  local run_one="$1" failed=0 seed env agent
  for seed in $SEEDS; do
    for env in $ENVS; do
      for agent in $AGENTS; do
        while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || failed=1; done
        "$run_one" "$env" "$agent" "$seed" &
      done
    done
  done
  while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || failed=1; done
  return "$failed"
}

# write_table FILE ARGS...: results_table.py ARGS to FILE (atomically), and shown.
write_table() {
  local file="$1"
  shift
  $PY "$ROOT/scripts/results_table.py" "$@" >"$file.tmp"
  mv "$file.tmp" "$file"
  cat "$file"
}
