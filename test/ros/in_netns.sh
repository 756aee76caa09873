#!/usr/bin/env bash
# launch-prefix that runs a node in a network namespace, as if on another host: the namespace
# reaches this machine only through a veth pair (10.200.1.1 here, 10.200.1.2 there), the node
# advertises itself as ROS_IP=10.200.1.2 and finds the master at 10.200.1.1. Used by
# test/ros/train_netns.test; `in_netns.sh --down` removes the namespace.
# Without the privilege to create namespaces (CAP_NET_ADMIN) it writes the reason to
# $SA_RL_NETNS_STATUS (default /tmp/sa_rl_netns.status) and exits 3; the test node then skips.
# `in_netns.sh --up` only sets the namespace up (a master is then started on 10.200.1.1).
# `in_netns.sh --rostest ARGS...` runs rostest ARGS with its master bound to the host side of
# the veth (10.200.1.1), the one address the namespace can reach: still not a public interface
# (every other master of the project binds loopback). Without the privilege, on loopback.
# SA_RL_NETNS_HOST=K (default 1) picks "host" K: namespace sa_rl_test (K = 1) or sa_rl_testK,
# veth sa_rl_hK / sa_rl_nK (K = 1: sa_rl_h0 / sa_rl_n0), addresses 10.200.K.1 here and 10.200.K.2
# there. A node in host K finds the master at 10.200.M.1, M = SA_RL_NETNS_MASTER_HOST (default 1):
# that address is local here, so host K reaches it through its own veth. `--rostest` binds the
# master to host K's side. `in_netns.sh --cut` / `--restore` take host K's link down and up.
set -euo pipefail
K="${SA_RL_NETNS_HOST:-1}"
if [ "$K" = 1 ]; then
  NS="${SA_RL_NETNS:-sa_rl_test}"; H=sa_rl_h0; N=sa_rl_n0
else
  NS="${SA_RL_NETNS:-sa_rl_test$K}"; H="sa_rl_h$K"; N="sa_rl_n$K"
fi
HOST_IP="10.200.$K.1"
NS_IP="10.200.$K.2"
MASTER_IP="10.200.${SA_RL_NETNS_MASTER_HOST:-1}.1"
STATUS="${SA_RL_NETNS_STATUS:-/tmp/sa_rl_netns.status}"

down() {
  ip link del "$H" 2>/dev/null || true
  ip netns del "$NS" 2>/dev/null || true
}

up() {
  ip netns list | grep -qw "$NS" && { echo "ok" >"$STATUS"; return 0; }
  if ! err="$(ip netns add "$NS" 2>&1)"; then
    echo "cannot create a network namespace: $err" >"$STATUS"
    exit 3
  fi
  ip link add "$H" type veth peer name "$N"
  ip link set "$N" netns "$NS"
  ip addr add "$HOST_IP/24" dev "$H"
  ip link set "$H" up
  ip netns exec "$NS" ip addr add "$NS_IP/24" dev "$N"
  ip netns exec "$NS" ip link set "$N" up
  ip netns exec "$NS" ip link set lo up
  # This machine's other addresses (where nodes without ROS_IP would be) go through the veth.
  ip netns exec "$NS" ip route add default via "$HOST_IP"
  echo "ok" >"$STATUS"
}

if [ "${1:-}" = "--up" ]; then
  # The namespace and its veth before a master binds the host side (scripts/bench_capacity.py
  # --netns); exits 3 with the reason in $SA_RL_NETNS_STATUS without the privilege.
  exec 9>"/tmp/sa_rl_netns.lock"
  flock 9
  up
  exit 0
fi
if [ "${1:-}" = "--cut" ]; then
  ip link set "$H" down
  exit 0
fi
if [ "${1:-}" = "--restore" ]; then
  ip link set "$H" up
  exit 0
fi
if [ "${1:-}" = "--down" ]; then
  # Under --rostest the namespace carries the master's address: it goes when rostest is done.
  [ "${SA_RL_NETNS_KEEP:-0}" = 1 ] || down
  exit 0
fi
if [ "${1:-}" = "--rostest" ]; then
  shift
  exec 9>"/tmp/sa_rl_netns.lock"
  flock 9
  if (up); then
    flock -u 9
    exec 9>&-
    rc=0
    SA_RL_NETNS_KEEP=1 ROS_IP="$HOST_IP" ROS_HOSTNAME="$HOST_IP" rostest "$@" || rc=$?
    down
    exit "$rc"
  fi
  flock -u 9
  exec env ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost rostest "$@"
fi
# Two actors start at once: one sets the namespace up, the other waits for it.
exec 9>"/tmp/sa_rl_netns.lock"
flock 9
up
flock -u 9
port="${ROS_MASTER_URI##*:}"
port="${port%/}"
exec ip netns exec "$NS" env ROS_IP="$NS_IP" ROS_HOSTNAME="$NS_IP" \
  ROS_MASTER_URI="http://$MASTER_IP:$port" "$@"
