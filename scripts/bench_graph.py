#!/usr/bin/env python3
"""Benchmarks of the training graph, run by `./sarl bench` after the Google Benchmarks.

Starts a master of its own on a free port, then runs train.launch on Hopper-v3 (one actor, 4
env copies, 2048 steps per iteration) in these layouts: actor and learner as separate processes
(rollouts over TCPROS) or as nodelets in one manager (in_process:=true, rollouts by pointer),
each clean and under the random and the critic attack (a perturb call per step of the 4 copies;
in one manager a direct call to the adversary nodelet, or over loopback TCP with
local_perturb:=false). From the learner's TrainStats it takes the median env steps/s of an
iteration (collection + transport + update) after a warm-up; from the actor's /diagnostics the
mean perturb round trip per call (a batch of 4 observations) and the part of it inside roscpp's
call, and from the adversary's the mean time per call inside its handler and inside the attack's
answer alone. The core loop's env steps/s
(BM_PpoCoreLoop in bench_ppo's JSON, the same iteration in one process) gives the graph's cost:
graph / core, target >= 0.85 (<= 15%); an attacked layout's rate over its clean layout's is the
price of the attack.
Each layout runs twice, back to back (the order alternating from one layout to the next), with auth:=true (every message and call signed and checked,
the default) and auth:=false: auth_on / auth_off is the price of the tags (target >= 0.98);
--no-auth-compare runs the signed graph only. --pairs N runs N such pairs per layout (the order
alternating from pair to pair) and reports every pair's ratio, their median and both graphs'
median perturb round trips: one pair's ratio varies by several percent on this machine.
The learned attacks' training (adversary_train.launch against the shipped PPO Hopper agent at
eps 0.075, as the sweeps train them): SA-RL's adversary and PA-AD's director, each against PPO's
own training in the same run (their "attacked/clean" column: the adversary's env steps/s over
PPO's, the tcpros layout).
Then DDPG on Hopper-v3 (algo:=ddpg, one actor): the learner's updates/s while the actor steps
on the other core, against one thread's update rate (bench_ddpg's BM_DdpgUpdate/0).
Writes out/bench/bench_graph.json atomically and prints a table.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find sarl_common here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import MasterError, private_master, write_atomically  # noqa: E402


ATTACK = {"random": ["attack:=random", "eps:=0.075"], "critic": ["attack:=critic", "eps:=0.075"]}
ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
VICTIM = ["checkpoint:=" + os.path.join(ROOT, "models", "agents", "ppo_hopper_seed2"), "eps:=0.075"]
LAYOUTS = {
    "tcpros": ["in_process:=false"],
    "in_process": ["in_process:=true"],
    "tcpros_random_attack": ["in_process:=false"] + ATTACK["random"],
    "in_process_random_attack": ["in_process:=true"] + ATTACK["random"],
    "in_process_random_attack_over_tcp": ["in_process:=true", "local_perturb:=false"] + ATTACK["random"],
    "tcpros_critic_attack": ["in_process:=false"] + ATTACK["critic"],
    "in_process_critic_attack": ["in_process:=true"] + ATTACK["critic"],
    "sa_rl_adversary_training": ["in_process:=false", "kind:=sa_rl"] + VICTIM,
    "paad_director_training": ["in_process:=false", "kind:=paad"] + VICTIM,
}
# The layouts that train a learned adversary of a fixed victim instead of the agent.
LAUNCH_FILE = {"sa_rl_adversary_training": "adversary_train.launch",
               "paad_director_training": "adversary_train.launch"}
# An attacked layout's clean counterpart: the same processes without the attack (for the
# adversaries' trainings, PPO's training of the agent).
CLEAN_OF = {n: ("in_process" if n.startswith("in_process") else "tcpros")
            for n in LAYOUTS if "attack" in n or n in LAUNCH_FILE}


def core_loop_steps_per_second(path):
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError):
        return None
    best = None
    for b in data.get("benchmarks", []):
        if b.get("run_name", b["name"]).startswith("BM_PpoCoreLoop"):
            if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
                continue
            best = b.get("env_steps_per_second", best)
    return best


def run_layout(name, launch_args, iterations, warmup, log_dir):
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from sa_rl.msg import TrainStats

    stats, round_trips, service_calls, handler = [], [], [], []

    def on_stats(msg):
        stats.append((msg.iteration, msg.steps_per_second, msg.update_seconds))

    def on_diagnostics(msg):
        for status in msg.status:
            if "actor" in status.name:
                values = {kv.key: kv.value for kv in status.values}
                if float(values.get("perturb_calls", 0)) > 0:
                    round_trips.append(float(values["perturb_round_trip_us"]))
                    service_calls.append(float(values.get("perturb_service_call_us", 0)))
            elif "adversary" in status.name:
                values = {kv.key: kv.value for kv in status.values}
                if float(values.get("perturb_handler_mean_us", 0)) > 0:
                    handler.append((float(values["perturb_handler_mean_us"]),
                                    float(values["perturb_answer_mean_us"])))

    subs = [rospy.Subscriber("/train_stats", TrainStats, on_stats, queue_size=1000),
            rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics, queue_size=100)]
    log = open(os.path.join(log_dir, f"bench_graph_{name}.log"), "w")
    cmd = ["roslaunch", "sa_rl", LAUNCH_FILE.get(name.replace("_auth_off", ""), "train.launch"),
           "env:=Hopper-v3", "steps_per_iteration:=2048", f"iterations:={iterations}",
           "seed:=0"] + launch_args
    start = time.time()
    proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=600)
    for s in subs:
        s.unregister()
    if proc.returncode != 0:
        sys.exit(f"bench_graph: {' '.join(cmd)} failed (log: {log.name})")
    rates = [r for (it, r, _) in stats if it > warmup]
    updates = [u for (it, _, u) in stats if it > warmup]
    if not rates:
        sys.exit(f"bench_graph: no TrainStats after iteration {warmup} from {' '.join(cmd)}")
    return {
        "command": " ".join(cmd),
        "iterations_measured": len(rates),
        "env_steps_per_second": statistics.median(rates),
        "update_seconds": statistics.median(updates),
        "perturb_round_trip_us": round_trips[-1] if round_trips else None,
        # Of the round trip: the time inside roscpp's call (TCP only; the rest is the hand-over to
        # the client's thread), the adversary's inside its handler, and inside the answer alone.
        "perturb_service_call_us": service_calls[-1] if service_calls and service_calls[-1] > 0 else None,
        "adversary_handler_us": handler[-1][0] if handler else None,
        "adversary_answer_us": handler[-1][1] if handler else None,
        "wall_seconds": time.time() - start,
    }


def run_ddpg(out_dir, total_steps, warmup):
    """DDPG through the graph on Hopper-v3: the learner's updates/s with the actor stepping on
    the other core (TrainStats.updates_per_second, median after the warm-up)."""
    import rospy
    from sa_rl.msg import TrainStats

    rates = []

    def on_stats(msg):
        if msg.env_steps > warmup + 2000:
            rates.append(msg.updates_per_second)

    sub = rospy.Subscriber("/train_stats", TrainStats, on_stats, queue_size=1000)
    config = os.path.join(out_dir, "bench_ddpg_hopper.yaml")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, "config", "ddpg", "Hopper-v3.yaml")) as f:
        text = f.read()
    text = "\n".join(l for l in text.splitlines() if not l.startswith(("warmup_steps", "total_steps", "eval_every")))
    write_atomically(config, text + f"\nwarmup_steps: {warmup}\ntotal_steps: {total_steps}\neval_every: 0\n")
    log = open(os.path.join(out_dir, "bench_graph_ddpg.log"), "w")
    cmd = ["roslaunch", "sa_rl", "train.launch", "env:=Hopper-v3", "algo:=ddpg", f"config:={config}", "seed:=0"]
    start = time.time()
    proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, timeout=900)
    sub.unregister()
    if proc.returncode != 0 or not rates:
        sys.exit(f"bench_graph: {' '.join(cmd)} failed or reported nothing (log: {log.name})")
    return {"command": " ".join(cmd), "reports": len(rates), "updates_per_second": statistics.median(rates),
            "wall_seconds": time.time() - start}


def ddpg_update_seconds(path):
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, json.JSONDecodeError):
        return None
    for b in data.get("benchmarks", []):
        if b.get("run_name", b["name"]) == "BM_DdpgUpdate/0" and b.get("aggregate_name", "median") == "median":
            return b["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/bench", help="directory of bench_ppo.json and bench_graph.json")
    ap.add_argument("--iterations", type=int, default=60, help="learner iterations per layout")
    ap.add_argument("--warmup", type=int, default=5, help="iterations left out of the medians")
    ap.add_argument("--ddpg-steps", type=int, default=20000, help="env steps of the DDPG graph run (0: skip it)")
    ap.add_argument("--no-auth-compare", action="store_true",
                    help="run each layout signed only (default: also with auth:=false, interleaved)")
    ap.add_argument("--pairs", type=int, default=1,
                    help="signed/unsigned pairs per layout (their median is reported)")
    ap.add_argument("--layouts", default=",".join(LAYOUTS),
                    help="comma-separated layouts to run (default all: " + ", ".join(LAYOUTS) + ")")
    args = ap.parse_args()
    layouts = [n for n in args.layouts.split(",") if n]
    unknown = [n for n in layouts if n not in LAYOUTS]
    if unknown or not layouts:
        ap.error(f"--layouts: unknown {', '.join(unknown) or '(none given)'}; expected some of {', '.join(LAYOUTS)}")
    if args.pairs < 1:
        ap.error(f"--pairs {args.pairs}: expected an integer >= 1")
    if args.pairs > 1 and args.no_auth_compare:
        ap.error("--pairs needs the auth comparison (drop --no-auth-compare)")
    os.makedirs(args.out, exist_ok=True)
    try:
        with private_master():
            import rospy

            rospy.init_node("bench_graph", anonymous=True, disable_signals=True)
            results, unsigned = {}, {}
            pair = 0
            for n in layouts:
                if args.no_auth_compare:
                    results[n] = run_layout(n, LAYOUTS[n] + ["auth:=true"], args.iterations,
                                            args.warmup, args.out)
                    continue
                signed_runs, unsigned_runs = [], []
                for _ in range(args.pairs):
                    # The order of each pair alternates, so that a drift over the run (or the
                    # second of two launches running warmer) does not fall on one side.
                    off_first = pair % 2 == 1
                    pair += 1
                    runs = [("off", LAYOUTS[n] + ["auth:=false"]), ("on", LAYOUTS[n] + ["auth:=true"])]
                    for side, launch in (runs if off_first else runs[::-1]):
                        r = run_layout(n + ("_auth_off" if side == "off" else ""), launch,
                                       args.iterations, args.warmup, args.out)
                        (unsigned_runs if side == "off" else signed_runs).append(r)
                ratios = [a["env_steps_per_second"] / b["env_steps_per_second"]
                          for a, b in zip(signed_runs, unsigned_runs)]
                results[n] = dict(signed_runs[-1])
                results[n]["env_steps_per_second"] = statistics.median(
                    r["env_steps_per_second"] for r in signed_runs)
                results[n]["auth_off_env_steps_per_second"] = statistics.median(
                    r["env_steps_per_second"] for r in unsigned_runs)
                results[n]["auth_on_over_off_pairs"] = ratios
                results[n]["auth_on_over_off"] = statistics.median(ratios)
                trips = [r["perturb_round_trip_us"] for r in signed_runs if r["perturb_round_trip_us"]]
                trips_off = [r["perturb_round_trip_us"] for r in unsigned_runs if r["perturb_round_trip_us"]]
                results[n]["perturb_round_trip_us"] = statistics.median(trips) if trips else None
                results[n]["perturb_round_trip_us_auth_off"] = statistics.median(trips_off) if trips_off else None
                for key in ("perturb_service_call_us", "adversary_handler_us", "adversary_answer_us"):
                    on = [r[key] for r in signed_runs if r[key]]
                    off = [r[key] for r in unsigned_runs if r[key]]
                    results[n][key] = statistics.median(on) if on else None
                    results[n][key + "_auth_off"] = statistics.median(off) if off else None
            ddpg = run_ddpg(args.out, args.ddpg_steps, 5000) if args.ddpg_steps > 0 else None
    except MasterError as e:
        sys.exit(f"bench_graph: {e}")
    core = core_loop_steps_per_second(os.path.join(args.out, "bench_ppo.json"))
    update = ddpg_update_seconds(os.path.join(args.out, "bench_ddpg.json"))
    report = {"core_loop_env_steps_per_second": core, "layouts": results, "ddpg": ddpg,
              "ddpg_update_seconds_one_thread": update}
    print(f"{'layout (Hopper-v3, 1 actor x 4 copies)':<40} {'env steps/s':>12} {'graph/core':>11} "
          f"{'attacked/clean':>15} {'update':>8} {'perturb round trip':>19} {'auth on/off':>12}")
    if core:
        print(f"{'core loop (BM_PpoCoreLoop, one process)':<40} {core:>12.0f} {1.0:>11.2f}")
    for n, r in results.items():
        ratio = f"{r['env_steps_per_second'] / core:>11.2f}" if core else f"{'-':>11}"
        clean = results.get(CLEAN_OF.get(n, ""))
        r["attacked_over_clean"] = r["env_steps_per_second"] / clean["env_steps_per_second"] if clean else None
        price = f"{r['attacked_over_clean']:>15.2f}" if clean else f"{'-':>15}"
        rt = f"{r['perturb_round_trip_us']:>16.0f} us" if r["perturb_round_trip_us"] else f"{'-':>19}"
        signed = f"{r['auth_on_over_off']:>12.3f}" if r.get("auth_on_over_off") else f"{'-':>12}"
        print(f"{n:<40} {r['env_steps_per_second']:>12.0f} {ratio} {price} {r['update_seconds'] * 1e3:>6.1f}ms {rt} {signed}")
        if len(r.get("auth_on_over_off_pairs", [])) > 1:
            trip_off = r.get("perturb_round_trip_us_auth_off")
            print(f"  {len(r['auth_on_over_off_pairs'])} pairs, auth on/off: "
                  + ", ".join(f"{x:.3f}" for x in r["auth_on_over_off_pairs"])
                  + (f"; perturb round trip {r['perturb_round_trip_us']:.0f} us signed, {trip_off:.0f} us unsigned"
                     if r["perturb_round_trip_us"] and trip_off else ""))
        if r.get("perturb_service_call_us") and r.get("perturb_service_call_us_auth_off"):
            print(f"  inside roscpp's call {r['perturb_service_call_us']:.0f} us signed, "
                  f"{r['perturb_service_call_us_auth_off']:.0f} us unsigned")
        if r.get("adversary_handler_us") and r.get("adversary_handler_us_auth_off"):
            print(f"  adversary handler {r['adversary_handler_us']:.1f} us signed "
                  f"({r['adversary_answer_us']:.1f} us of it the answer), "
                  f"{r['adversary_handler_us_auth_off']:.1f} us unsigned "
                  f"({r['adversary_answer_us_auth_off']:.1f} us the answer)")
    if ddpg:
        bound = f" = {ddpg['updates_per_second'] * update:.2f} of one thread's update rate (BM_DdpgUpdate/0)" if update else ""
        print(f"DDPG learner (Hopper-v3, actor on the other core): {ddpg['updates_per_second']:.0f} updates/s{bound}")
    write_atomically(os.path.join(args.out, "bench_graph.json"), json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
