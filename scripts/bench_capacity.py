#!/usr/bin/env python3
"""The capacity of one learner: train.launch with N actor processes (actors:=N, default 16, 64
and 128) on a master of its own, for on-policy (PPO) and off-policy (DDPG) training on
InvertedPendulum-v2, the cheapest MuJoCo task, so that the actors cost little beside the learner.

- off-policy: the run stays in DDPG's warm-up (uniform random actions, no update), so the
  learner does nothing but take chunks into its replay buffer: its ingest ceiling.
- on-policy: PPO's iterations as they are (steps_per_iteration split over the N actors, then
  the update), so the figure is the iteration's pace with N actors.

Over a window after every actor is admitted it reads the learner's /diagnostics (chunks and
steps received, wall time in its rollout handler, the chunks' latency from the actor's stamp,
rejections by kind), its TrainStats, and from /proc the learner's and the actors' CPU seconds
and the learner's resident memory. Every step is counted once or refused: the steps received
must equal the steps the learner accounted for plus those it refused (its rejection counts).
The learner's ceiling is chunks received / its handler seconds (one callback thread) and steps
received / its CPU seconds. Each report is one diagnostics snapshot, so the two counts can differ
by the chunks in the handler at that moment. Writes out/bench/bench_capacity.json atomically and prints a table.
"""
import argparse
import json
import os
import subprocess
import sys
import time
import xmlrpc.client

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import MasterError, private_master, stop_group, write_atomically  # noqa: E402

CLOCK = os.sysconf("SC_CLK_TCK")
# Actors "on another host": in a network namespace reached through a veth pair (10.200.1.2 there,
# 10.200.1.1 here), as test/ros/train_netns.test runs them.
NETNS_SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "test", "ros", "in_netns.sh")
NETNS_HOST_IP = "10.200.1.1"
PAGE = os.sysconf("SC_PAGE_SIZE")


def cpu_seconds(pid):
    """utime + stime of a process (its threads included), or None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLOCK
    except (OSError, IndexError, ValueError):
        return None


def resident_bytes(pid):
    try:
        with open(f"/proc/{pid}/statm") as f:
            return int(f.read().split()[1]) * PAGE
    except (OSError, IndexError, ValueError):
        return None


def node_pids():
    """{node name: (pid, the host its API is at)} of every node on the master (getPid)."""
    master = xmlrpc.client.ServerProxy(os.environ["ROS_MASTER_URI"])
    _, _, state = master.getSystemState("/bench_capacity")
    names = {n for group in state for _, nodes in group for n in nodes}
    pids = {}
    for name in names:
        try:
            _, _, uri = master.lookupNode("/bench_capacity", name)
            code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/bench_capacity")
            if code == 1:
                pids[name] = (pid, uri.split("//", 1)[1].rsplit(":", 1)[0])
        except (OSError, xmlrpc.client.Error):
            pass
    return pids


def config_file(out_dir, algo):
    """The task's config with what the benchmark needs: DDPG never leaves its warm-up."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, "config", algo, "InvertedPendulum-v2.yaml")) as f:
        text = f.read()
    if algo == "ddpg":
        drop = ("warmup_steps", "total_steps", "eval_every", "publish_every")
        text = "\n".join(l for l in text.splitlines() if not l.startswith(drop))
        text += "\nwarmup_steps: 1000000000\ntotal_steps: 1000000000\neval_every: 0\npublish_every: 1000\n"
    path = os.path.join(out_dir, f"bench_capacity_{algo}.yaml")
    write_atomically(path, text)
    return path


def measure(algo, actors, window, out_dir, admit_timeout, netns=False):
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from sa_rl.msg import TrainStats

    learner = {}
    stats = []

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name.startswith("learner"):
                learner.clear()
                learner.update({kv.key: kv.value for kv in status.values})
                learner["_time"] = time.monotonic()

    def on_stats(msg):
        stats.append((time.monotonic(), msg.env_steps, msg.iteration))

    subs = [rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics, queue_size=100),
            rospy.Subscriber("/train_stats", TrainStats, on_stats, queue_size=1000)]
    log = open(os.path.join(out_dir, f"bench_capacity_{algo}_{actors}{'_netns' if netns else ''}.log"), "w")
    cmd = ["roslaunch", "sa_rl", "train.launch", "env:=InvertedPendulum-v2", f"algo:={algo}",
           f"config:={config_file(out_dir, algo)}", f"actors:={actors}", "iterations:=1000000",
           "steps_per_iteration:=2048", "respawn:=false", "seed:=0"]
    if netns:
        cmd.append(f"actor_launch_prefix:={NETNS_SCRIPT}")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + admit_timeout
        while int(learner.get("live_actors", 0)) < actors:
            if proc.poll() is not None:
                sys.exit(f"bench_capacity: {' '.join(cmd)} ended (log: {log.name})")
            if time.monotonic() > deadline:
                sys.exit(f"bench_capacity: {learner.get('live_actors', 0)} of {actors} actors admitted "
                         f"within {admit_timeout:g} s (log: {log.name})")
            time.sleep(0.5)
        time.sleep(3)  # past the admissions' burst
        pids = node_pids()
        learner_pid = pids.get("/learner", (None, None))[0]
        actor_pids = [p for n, (p, _) in pids.items() if n.startswith("/actor")]
        actor_hosts = sorted({h for n, (_, h) in pids.items() if n.startswith("/actor")})

        def sample():
            stamp = learner.get("_time")
            while learner.get("_time") == stamp:  # the next report after now
                time.sleep(0.05)
            return dict(learner), cpu_seconds(learner_pid), sum(cpu_seconds(p) or 0 for p in actor_pids)

        d0, c0, a0 = sample()
        t0 = time.monotonic()
        time.sleep(window)
        d1, c1, a1 = sample()
        t1 = time.monotonic()
        rss = resident_bytes(learner_pid)
    finally:
        stop_group(proc)
        for s in subs:
            s.unregister()

    def delta(key):
        return float(d1.get(key, 0)) - float(d0.get(key, 0))

    seconds = t1 - t0
    chunks, steps = delta("chunks_received"), delta("chunk_steps_received")
    handler = delta("ingest_handler_seconds")
    rejected = {k: int(float(d1[k]) - float(d0.get(k, 0))) for k in d1
                if k.startswith("rejected") and float(d1[k]) != float(d0.get(k, 0))}
    in_window = [(t, s, i) for t, s, i in stats if t0 <= t <= t1]
    return {
        "command": " ".join(cmd),
        "actors": actors,
        "live_actors": int(d1.get("live_actors", 0)),
        "actor_hosts": actor_hosts,  # where the actors' APIs are: 10.200.1.2 with --netns
        "window_seconds": seconds,
        "chunks_per_second": chunks / seconds,
        "steps_per_second": steps / seconds,
        # The learner's own count of the steps it took (on-policy: finished iterations plus the
        # current one's), beside what reached its handler.
        "steps_accounted": delta("env_steps") + (delta("received_steps") if algo == "ppo" else 0),
        "steps_received": steps,
        "rejected": rejected,
        "iterations": (in_window[-1][2] - in_window[0][2]) if len(in_window) > 1 else 0,
        "handler_seconds_per_chunk": handler / chunks if chunks else None,
        "chunk_latency_mean_seconds": delta("chunk_latency_seconds_sum") / chunks if chunks else None,
        "chunk_latency_max_seconds": float(d1.get("chunk_latency_max_seconds", 0)),
        "learner_cpu_share": (c1 - c0) / seconds if c0 is not None and c1 is not None else None,
        "actors_cpu_share": (a1 - a0) / seconds,
        "learner_rss_mb": rss / 2**20 if rss else None,
        "handler_ceiling_chunks_per_second": chunks / handler if handler > 0 else None,
        "cpu_ceiling_steps_per_second": steps / (c1 - c0) if c0 is not None and c1 and c1 > c0 else None,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/bench", help="directory of bench_capacity.json and the logs")
    ap.add_argument("--actors", type=int, nargs="+", default=[16, 64, 128], help="actor processes per run")
    ap.add_argument("--algos", nargs="+", default=["ddpg", "ppo"], choices=["ddpg", "ppo"])
    ap.add_argument("--window", type=float, default=30.0, help="seconds measured once every actor is in")
    ap.add_argument("--admit-timeout", type=float, default=300.0,
                    help="seconds for the N actors to start and be admitted")
    ap.add_argument("--netns", action="store_true",
                    help="the actors in a network namespace, as on another host (test/ros/in_netns.sh; needs "
                         "CAP_NET_ADMIN): the learner and the master advertise 10.200.1.1, the chunks cross a veth")
    args = ap.parse_args()
    if any(n < 1 for n in args.actors) or not args.window > 0:
        ap.error("--actors must be >= 1 and --window > 0")
    os.makedirs(args.out, exist_ok=True)
    results = []
    if args.netns:
        status = os.path.join(os.path.abspath(args.out), "netns.status")
        os.environ["SA_RL_NETNS_STATUS"] = status
        if subprocess.run(["bash", NETNS_SCRIPT, "--up"]).returncode != 0:
            with open(status) as f:
                sys.exit(f"bench_capacity: --netns: {f.read().strip()}")
        os.environ["ROS_IP"] = os.environ["ROS_HOSTNAME"] = NETNS_HOST_IP
    try:
        with private_master():
            import rospy

            rospy.init_node("bench_capacity", disable_signals=True)
            for algo in args.algos:
                for n in args.actors:
                    results.append({"algo": algo, "netns": args.netns,
                                    **measure(algo, n, args.window, args.out, args.admit_timeout, args.netns)})
                    r = results[-1]
                    print(f"bench_capacity: {algo} x {n} actors: {r['steps_per_second']:.0f} steps/s, "
                          f"{r['chunks_per_second']:.0f} chunks/s", flush=True)
    except MasterError as e:
        sys.exit(f"bench_capacity: {e}")
    finally:
        if args.netns:
            subprocess.run(["bash", NETNS_SCRIPT, "--down"])
    print(f"{'run':<12} {'live':>5} {'chunks/s':>9} {'steps/s':>9} {'iters':>6} {'handler/chunk':>14} "
          f"{'latency mean/max':>17} {'learner CPU':>12} {'actors CPU':>11} {'RSS':>7} {'refused':>8}")
    for r in results:
        hc = f"{r['handler_seconds_per_chunk'] * 1e6:.0f} us" if r["handler_seconds_per_chunk"] else "-"
        lat = (f"{r['chunk_latency_mean_seconds'] * 1e3:.1f}/{r['chunk_latency_max_seconds'] * 1e3:.0f} ms"
               if r["chunk_latency_mean_seconds"] is not None else "-")
        print(f"{r['algo'] + ' x ' + str(r['actors']):<12} {r['live_actors']:>5} {r['chunks_per_second']:>9.0f} "
              f"{r['steps_per_second']:>9.0f} {r['iterations']:>6} {hc:>14} {lat:>17} "
              f"{(r['learner_cpu_share'] or 0) * 100:>10.0f} % {r['actors_cpu_share'] * 100:>9.0f} % "
              f"{(r['learner_rss_mb'] or 0):>5.0f}MB {sum(r['rejected'].values()):>8}")
    name = "bench_capacity_netns.json" if args.netns else "bench_capacity.json"
    write_atomically(os.path.join(args.out, name), json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
