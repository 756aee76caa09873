#!/usr/bin/env bash
# catkin_lint, and the install space as a user of the installed package gets it: `catkin_make install`, then in
# an environment that sources only install/setup.bash (no devel space, no source tree on any
# path): the package is found there, a tool reads the installed models, a short PPO run through
# train.launch trains and writes its checkpoint. Writes a JUnit file that ./sarl test counts.
#   test/install/check_install_space.sh WORKSPACE RESULTS_DIR LOG
set -uo pipefail
WS="$1"
RESULTS="$2"
LOG="$3"
mkdir -p "$RESULTS"
: >"$LOG"
cases=()
check() {  # check NAME COMMAND...: a test case, failed with the log's tail if COMMAND fails
  local name="$1"
  shift
  local out rc=0
  out="$("$@" 2>&1)" || rc=$?
  printf '== %s (rc %d)\n%s\n' "$name" "$rc" "$out" >>"$LOG"
  if [ "$rc" = 0 ]; then
    cases+=("<testcase classname=\"InstallSpace\" name=\"$name\"/>")
  else
    local why
    # Control characters (roslaunch's colour codes) are not allowed in XML: dropped.
    why="$(printf '%s' "$out" | tail -n 15 | tr -d '\000-\010\013\014\016-\037' |
      sed 's/&/\&amp;/g; s/</\&lt;/g; s/>/\&gt;/g')"
    cases+=("<testcase classname=\"InstallSpace\" name=\"$name\"><failure message=\"exit $rc\">$why</failure></testcase>")
  fi
}

install_space() { (cd "$WS" && catkin_make install); }
check catkin_make_install install_space

# catkin_lint -W2: no errors, no warnings (its notices are style hints, listed in the log).
lint() {
  local out
  out="$(catkin_lint -W2 "$WS/src/sa_rl" 2>&1)"
  echo "$out"
  ! printf '%s\n' "$out" | grep -E ': (error|warning): '
}
check catkin_lint_reports_no_errors_or_warnings lint

INSTALL="$WS/install"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
# A clean environment: only the install space (and the system's ROS) is sourced.
in_install() {
  env -i HOME="$HOME" PATH=/usr/local/bin:/usr/bin:/bin TMP="$TMP" INSTALL="$INSTALL" \
    bash -c 'set -e; source "$INSTALL/setup.bash"; export ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost; '"$1"
}
check package_found_in_install_space in_install '
  p="$(rospack find sa_rl)"; echo "$p"; [ "$p" = "$INSTALL/share/sa_rl" ]
  test -f "$p/launch/train.launch" -a -f "$p/config/ppo/Hopper-v3.yaml" -a -f "$p/nodelet_plugins.xml"
  test -f "$p/models/agents/manifest.json"'
check tools_read_the_installed_models in_install '
  out="$(rosrun sa_rl sarl_env --env Hopper-v3 --episodes 1 --json 2>/dev/null)"; echo "$out"
  case "$out" in *"\"model_file\":\"$INSTALL/share/sa_rl/models/hopper.xml\""*) ;; *) exit 1;; esac'
check train_launch_from_install_space in_install '
  port=$(python3 -c "import socket; s=socket.socket(); s.bind((\"\", 0)); print(s.getsockname()[1])")
  timeout -s INT -k 10 240 roslaunch -p "$port" sa_rl train.launch env:=InvertedPendulum-v2 \
    iterations:=3 actors:=2 out_dir:="$TMP/run"
  test -f "$TMP/run/policy.json"
  python3 -c "import json, sys; s = json.load(open(sys.argv[1])); print(s[\"iteration\"]); sys.exit(s[\"iteration\"] != 3)" "$TMP/run/state.json"'
check nodelets_load_from_install_space in_install '
  port=$(python3 -c "import socket; s=socket.socket(); s.bind((\"\", 0)); print(s.getsockname()[1])")
  timeout -s INT -k 10 240 roslaunch -p "$port" sa_rl train.launch env:=InvertedPendulum-v2 \
    iterations:=2 in_process:=true out_dir:="$TMP/run_nodelets"
  python3 -c "import json, sys; s = json.load(open(sys.argv[1])); sys.exit(s[\"iteration\"] != 2)" "$TMP/run_nodelets/state.json"'

failures=0
for c in "${cases[@]}"; do case "$c" in *"<failure"*) failures=$((failures + 1)) ;; esac; done
{
  echo '<?xml version="1.0" encoding="UTF-8"?>'
  echo "<testsuite name=\"install_space\" tests=\"${#cases[@]}\" failures=\"$failures\">"
  printf '%s\n' "${cases[@]}"
  echo '</testsuite>'
} >"$RESULTS/install_space.xml"
[ "$failures" = 0 ]
