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

--resweep ships a new full-suite sweep of an agent already shipped (issue 40: every table swept
with the learned attacks): the sweep's files go to models/agents/NAME/full_suite/ with the
strongest SA-RL adversary (adversary/) and PA-AD director (director/) of its grids and a
command.txt; its sweep.json and table.md replace the agent's; the manifest entry gets the new
results, the sweep's command, time and commit (sweep_commit) and a line in its note. The training
fields stay as they were.

  ./sarl run ship_agent.py --resweep --name sa_ppo_sgld_hopper_seed2 \\
      --sweep /work/runs/full40/sa_ppo_sgld_hopper_seed2 --commit ab84d55 [--note "..."]
"""
import argparse
import glob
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
# What a re-sweep keeps beside sweep.json and table.md, when the sweep wrote it.
RESWEEP_EXTRA = ("invocations.json", "timings.json", "eps_sweep.png")
# The learned attacks a full-suite sweep of a Gaussian or deterministic policy has at every eps,
# and where the strongest trained attacker of each goes.
LEARNED = (("optimal", "adversary", "SA-RL"), ("paad", "director", "PA-AD"))


def checkpoint_files(run):
    """The files a checkpoint must have: no value.json for a Q policy (the DQN family)."""
    try:
        with open(os.path.join(run, "state.json")) as f:
            algorithm = json.load(f).get("algorithm", "ppo")
    except (OSError, ValueError):
        return CHECKPOINT_FILES  # reported as missing or unreadable below
    return tuple(f for f in CHECKPOINT_FILES if f != "value.json" or policy_family(algorithm) != "dqn")


def copy_file(src, dst):
    with open(src, "rb") as f:
        write_atomically(dst, f.read())


def write_manifest(path, manifest):
    write_atomically(path, json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def manifest_results(sweep):
    """The manifest's summary of a sweep: per eps the natural mean, the best attack, the certificate."""
    return {eps: {"natural": r["natural"]["mean"], "best_attack": r["best_attack"],
                  "certificate": (r.get("certificate") or {}).get("mean")}
            for eps, r in sweep["results"].items()}


def resweep(ap, args, agents):
    """--resweep: a shipped agent's new full-suite sweep into its directory and the manifest."""
    for key in ("run", "command", "train_seconds"):
        if getattr(args, key) is not None:
            ap.error(f"--{key.replace('_', '-')}: not with --resweep (the training fields stay as shipped)")
    if not args.name:
        ap.error("--resweep needs --name (the shipped agent)")
    manifest_path = os.path.join(agents, "manifest.json")
    with open(manifest_path) as f:
        manifest = json.load(f)
    if args.name not in manifest:
        ap.error(f"--name {args.name}: not in {manifest_path} (shipped: {', '.join(sorted(manifest))})")
    out = os.path.join(agents, args.name)
    sweep_path = os.path.join(args.sweep, "sweep.json")
    for f in (sweep_path, os.path.join(args.sweep, "table.md"), os.path.join(out, "state.json")):
        if not os.path.isfile(f):
            ap.error(f"no {f}")
    with open(sweep_path) as f:
        sweep = json.load(f)
    with open(os.path.join(out, "state.json")) as f:
        state = json.load(f)
    # The sweep must be of this agent: its checkpoint directory's name, and the policy version it
    # evaluated (a sweep of another clone's copy of the agent is fine; of another agent, not).
    if os.path.basename(os.path.normpath(sweep["checkpoint"])) != args.name:
        ap.error(f"--sweep {args.sweep}: a sweep of {sweep['checkpoint']}, not of {args.name}")
    if sweep.get("policy_version") is not None and state.get("iteration") is not None and \
            int(sweep["policy_version"]) != int(state["iteration"]):
        ap.error(f"--sweep {args.sweep}: evaluated policy version {sweep['policy_version']}, "
                 f"the shipped agent is at iteration {state['iteration']}")
    for eps, r in sweep["results"].items():
        missing = [label for key, _, label in LEARNED if key not in r]
        if missing:
            ap.error(f"--sweep {args.sweep}: eps {eps} has no {' and no '.join(missing)} attack: "
                     "not a full-suite sweep (attack_sweep.py without --optimal-grid 0 / --paad-grid 0)")
    elapsed = sweep.get("elapsed_seconds", sweep.get("invocation_seconds"))
    if not isinstance(elapsed, (int, float)):
        ap.error(f"--sweep {args.sweep}: sweep.json has no elapsed_seconds")
    # Every file to copy, checked before the first is written: a refused re-sweep changes nothing.
    full = os.path.join(out, "full_suite")
    copies = []
    names = list(SWEEP_FILES) + list(RESWEEP_EXTRA)
    names += [os.path.basename(p) for p in sorted(glob.glob(os.path.join(args.sweep, "boxplot_eps_*.png")))]
    copies += [(os.path.join(args.sweep, f), os.path.join(full, f)) for f in names
               if os.path.isfile(os.path.join(args.sweep, f))]
    several = len(sweep["results"]) > 1
    for eps, r in sweep["results"].items():
        for key, where, label in LEARNED:
            src = r[key].get("adversary")
            if not src or not all(os.path.isfile(os.path.join(src, f)) for f in CHECKPOINT_FILES):
                ap.error(f"--sweep {args.sweep}: eps {eps}: the strongest {label} attacker's "
                         f"checkpoint ({src}) is not there")
            dst = os.path.join(full, f"eps_{eps}", where) if several else os.path.join(full, where)
            copies += [(os.path.join(src, f), os.path.join(dst, f)) for f in CHECKPOINT_FILES]
    copies += [(os.path.join(args.sweep, f), os.path.join(out, f)) for f in SWEEP_FILES]
    for src, dst in copies:
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        copy_file(src, dst)
    line = f"./sarl run {sweep.get('command')}   # at {args.commit}, {elapsed:.0f} s of sweep"
    if args.note:
        line += f"; {args.note}"
    where = "eps_<eps>/" if several else ""
    line += (f". {where}adversary/ is the strongest SA-RL adversary (attack:=optimal adversary_policy:=...), "
             f"{where}director/ the strongest PA-AD director (attack:=paad director_policy:=...).\n")
    write_atomically(os.path.join(full, "command.txt"), line.encode())
    entry = manifest[args.name]
    entry.update({"results": manifest_results(sweep), "sweep_command": sweep.get("command"),
                  "sweep_elapsed_seconds": elapsed, "sweep_episodes": sweep.get("episodes"),
                  "sweep_commit": args.commit})
    said = (f"re-swept with the full default suite at {args.commit} ({elapsed:.0f} s): sweep.json and "
            "table.md are that sweep's (full_suite/ keeps it with its strongest learned attackers), "
            "the earlier sweep's results are in docs/results.md's older tables")
    if args.note:
        said += f" ({args.note})"
    entry["note"] = (entry.get("note", "").rstrip(". ") + "; " + said) if entry.get("note") else said
    write_manifest(manifest_path, manifest)
    best = {eps: r["best_attack"] for eps, r in sweep["results"].items()}
    print(f"ship_agent: re-sweep of {args.name} -> {os.path.relpath(full, ROOT)}; best attack {best}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", help="the learner's checkpoint directory")
    ap.add_argument("--sweep", required=True, help="attack_sweep.py's output directory for it")
    ap.add_argument("--name", help="the agent's name (default: the run directory's name)")
    ap.add_argument("--command", help="the command that trained it")
    ap.add_argument("--train-seconds", type=float, help="its training wall time")
    ap.add_argument("--commit", required=True,
                    help="the commit the code was at when it trained (--resweep: when the sweep ran)")
    ap.add_argument("--note", default="", help="anything a reader should know (e.g. load)")
    ap.add_argument("--resweep", action="store_true",
                    help="ship a new full-suite sweep of the shipped agent --name (see above)")
    ap.add_argument("--agents-dir", default=AGENTS, help=argparse.SUPPRESS)  # the tests' scratch copy
    args = ap.parse_args()
    if not re.fullmatch(r"[0-9a-f]{7,40}", args.commit):
        ap.error(f"--commit {args.commit}: expected a git commit id")
    if args.resweep:
        return resweep(ap, args, args.agents_dir)
    for key in ("run", "command", "train_seconds"):
        if getattr(args, key) is None:
            ap.error(f"--{key.replace('_', '-')} is required (without --resweep)")
    agents = args.agents_dir
    name = args.name or os.path.basename(os.path.normpath(args.run))
    if not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        ap.error(f"--name {name}: letters, digits, '_', '.', '-' only")
    files_of_run = checkpoint_files(args.run)
    for d, files in ((args.run, files_of_run), (args.sweep, SWEEP_FILES)):
        for f in files:
            if not os.path.isfile(os.path.join(d, f)):
                ap.error(f"{d}: no {f}")
    with open(os.path.join(args.run, "state.json")) as f:
        state = json.load(f)
    with open(os.path.join(args.sweep, "sweep.json")) as f:
        sweep = json.load(f)
    if os.path.abspath(sweep["checkpoint"]) != os.path.abspath(args.run):
        ap.error(f"--sweep {args.sweep}: a sweep of {sweep['checkpoint']}, not of {args.run}")
    seed = re.search(r"seed:=(\d+)", args.command)
    if not seed:
        ap.error("--command: names no seed:=N")
    out = os.path.join(agents, name)
    os.makedirs(out, exist_ok=True)
    for d, files in ((args.run, files_of_run), (args.sweep, SWEEP_FILES)):
        for f in files:
            copy_file(os.path.join(d, f), os.path.join(out, f))
    # ATLA: the adversary trained beside the agent, a checkpoint of its own.
    atla = os.path.isdir(os.path.join(args.run, "adversary"))
    if atla:
        os.makedirs(os.path.join(out, "adversary"), exist_ok=True)
        for f in CHECKPOINT_FILES:
            copy_file(os.path.join(args.run, "adversary", f), os.path.join(out, "adversary", f))
    results = manifest_results(sweep)
    manifest_path = os.path.join(agents, "manifest.json")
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
    write_manifest(manifest_path, manifest)
    print(f"ship_agent: {name} -> {os.path.relpath(out, ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
