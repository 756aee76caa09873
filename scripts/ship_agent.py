#!/usr/bin/env python3
"""Copies a trained agent and its attack sweep into the repository's models/agents/NAME/ and
records it in models/agents/manifest.json: the training command and seed, the commit the code
was at, the training wall time, and the sweep's results (natural reward, best attack, the
certificate). Shipped: policy.json, value.json (a DQN agent has none: its policy is its Q
network), state.json of the checkpoint (not the optimizer state), the sweep's sweep.json and
table.md; for an ATLA run also its adversary's (adversary/). Each file and the manifest are
written atomically.

  ./sarl run ship_agent.py --run out/runs/ppo_hopper_seed2 --sweep out/sweeps/ppo_hopper_seed2 \\
      --command "roslaunch sa_rl train.launch ..." --train-seconds 172 --commit 6e93e33 [--note "..."]
"""
import argparse
import json
import os
import re
import sys

# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find sarl_common here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import policy_family, write_atomically

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
AGENTS = os.path.join(ROOT, "models", "agents")
CHECKPOINT_FILES = ("policy.json", "value.json", "state.json")
SWEEP_FILES = ("sweep.json", "table.md")


def checkpoint_files(run):
    """The files a checkpoint must have: no value.json for a Q policy (the DQN family)."""
    try:
        with open(os.path.join(run, "state.json")) as f:
            algorithm = json.load(f).get("algorithm", "ppo")
    except (OSError, ValueError):
        return CHECKPOINT_FILES  # reported as missing or unreadable below
    return tuple(f for f in CHECKPOINT_FILES if f != "value.json" or policy_family(algorithm) != "dqn")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", required=True, help="the learner's checkpoint directory")
    ap.add_argument("--sweep", required=True, help="attack_sweep.py's output directory for it")
    ap.add_argument("--name", help="the agent's name (default: the run directory's name)")
    ap.add_argument("--command", required=True, help="the command that trained it")
    ap.add_argument("--train-seconds", type=float, required=True, help="its training wall time")
    ap.add_argument("--commit", required=True, help="the commit the code was at when it trained")
    ap.add_argument("--note", default="", help="anything a reader should know (e.g. load)")
    args = ap.parse_args()
    name = args.name or os.path.basename(os.path.normpath(args.run))
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        ap.error(f"--name {name}: letters, digits, '_', '.', '-' only")
    files_of_run = checkpoint_files(args.run)
    for d, files in ((args.run, files_of_run), (args.sweep, SWEEP_FILES)):
        for f in files:
            if not os.path.isfile(os.path.join(d, f)):
                ap.error(f"{d}: no {f}")
    if not re.fullmatch(r"[0-9a-f]{7,40}", args.commit):
        ap.error(f"--commit {args.commit}: expected a git commit id")
    with open(os.path.join(args.run, "state.json")) as f:
        state = json.load(f)
    with open(os.path.join(args.sweep, "sweep.json")) as f:
        sweep = json.load(f)
    if os.path.abspath(sweep["checkpoint"]) != os.path.abspath(args.run):
        ap.error(f"--sweep {args.sweep}: a sweep of {sweep['checkpoint']}, not of {args.run}")
    seed = re.search(r"seed:=(\d+)", args.command)
    if not seed:
        ap.error("--command: names no seed:=N")
    out = os.path.join(AGENTS, name)
    os.makedirs(out, exist_ok=True)
    for d, files in ((args.run, files_of_run), (args.sweep, SWEEP_FILES)):
        for f in files:
            with open(os.path.join(d, f), "rb") as src:
                write_atomically(os.path.join(out, f), src.read())
    # ATLA: the adversary trained beside the agent, a checkpoint of its own.
    atla = os.path.isdir(os.path.join(args.run, "adversary"))
    if atla:
        os.makedirs(os.path.join(out, "adversary"), exist_ok=True)
        for f in CHECKPOINT_FILES:
            with open(os.path.join(args.run, "adversary", f), "rb") as src:
                write_atomically(os.path.join(out, "adversary", f), src.read())
    results = {}
    for eps, r in sweep["results"].items():
        results[eps] = {"natural": r["natural"]["mean"], "best_attack": r["best_attack"],
                        "certificate": (r.get("certificate") or {}).get("mean")}
    manifest_path = os.path.join(AGENTS, "manifest.json")
    manifest = {}
    if os.path.isfile(manifest_path):
        with open(manifest_path) as f:
            manifest = json.load(f)
    manifest[name] = {"env": state["env"], "algorithm": state.get("algorithm", "ppo"),
                      "training_attack": state.get("training_attack"), "iteration": state.get("iteration"),
                      "env_steps": state.get("env_steps"), "seed": int(seed.group(1)), "command": args.command,
                      "commit": args.commit, "train_seconds": args.train_seconds,
                      "sweep_command": sweep.get("command"), "sweep_elapsed_seconds":
                      sweep.get("elapsed_seconds", sweep.get("invocation_seconds")),
                      "sweep_episodes": sweep.get("episodes"), "results": results, "note": args.note}
    if atla:
        manifest[name]["atla_adversary"] = "adversary"
    write_atomically(manifest_path, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    print(f"ship_agent: {name} -> {os.path.relpath(out, ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
