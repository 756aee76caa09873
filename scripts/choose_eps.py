#!/usr/bin/env python3
"""A game's eps for Table 3 (issue 15's rule) from its vanilla DQN agents' eps sweeps: each seed's
smallest swept eps at which PGD-10 costs >= 80% of the natural reward (attack_sweep.py's
eps_pgd10_loses_80_percent), then the largest over the seeds, so that the eps makes every DQN
seed lose 80%; "none" when some seed loses less at every eps swept.

  choose_eps.py SWEEP.json... --out OUT/eps/<game>.txt

OUT (written atomically) holds the eps (or "none") on its first line, then one comment line per
sweep with its seed's value, so the choice can be traced. The sweeps must be of one env. Every
sweep of the game that exists counts, whichever invocation of reproduce_table3.sh wrote it.

--override EPS makes EPS the game's eps whatever the rule gives (a game where no swept eps
meets it, e.g. Freeway); the file then says so on its second line, with the rule's own choice.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from sarl_common import write_atomically  # noqa: E402


def eps_below_half(text):
    # At 0.5 the ball around every 0/1 image holds the all-0.5 image: nothing is observable.
    try:
        eps = float(text)
    except ValueError:
        eps = float("nan")
    if not 0 < eps < 0.5:
        raise argparse.ArgumentTypeError(f"{text}: expected a number with 0 < EPS < 0.5")
    return eps


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweeps", nargs="+", help="the DQN agents' sweep.json files")
    ap.add_argument("--out", required=True, help="the eps file to write")
    ap.add_argument("--override", type=eps_below_half, metavar="EPS",
                    help="the game's eps instead of the rule's (0 < EPS < 0.5)")
    args = ap.parse_args()
    per_sweep, envs = [], set()
    for path in args.sweeps:
        try:
            with open(path) as f:
                s = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            sys.exit(f"choose_eps: {path}: {e}")
        if s.get("algorithm") != "dqn":
            sys.exit(f"choose_eps: {path}: a sweep of {s.get('algorithm')!r}, not of a vanilla DQN agent")
        if "eps_pgd10_loses_80_percent" not in s:
            sys.exit(f"choose_eps: {path}: no eps_pgd10_loses_80_percent (not an eps sweep of attack_sweep.py)")
        if len(s.get("results", {})) < 2:
            sys.exit(f"choose_eps: {path}: swept at {len(s.get('results', {}))} eps; an eps sweep needs several")
        envs.add(s.get("env"))
        pick = s["eps_pgd10_loses_80_percent"]
        run = os.path.basename(os.path.dirname(os.path.abspath(path)))
        per_sweep.append((path, run, pick, "none" if pick is None else f"{pick:g}",
                          sorted(s["results"], key=float)))
    if len(envs) != 1:
        sys.exit(f"choose_eps: the sweeps are of several envs ({', '.join(sorted(map(str, envs)))}); give one game's")
    picks = [pick for _, _, pick, _, _ in per_sweep]
    eps = "none" if None in picks else f"{max(picks):g}"
    lines = [eps]
    if args.override is not None:
        lines = [f"{args.override:g}", f"# --override {args.override:g}; the rule's eps: {eps}"]
    lines += [f"# {run}: {text} (eps swept: {' '.join(grid)}; {path})" for path, run, _, text, grid in per_sweep]
    write_atomically(args.out, "\n".join(lines) + "\n")
    seeds = ", ".join(f"{run} {text}" for _, run, _, text, _ in per_sweep)
    if args.override is None:
        print(f"eps of {envs.pop()}: {eps} ({seeds})")
    else:
        print(f"eps of {envs.pop()}: {args.override:g} (--override; the rule's: {eps}; {seeds})")

if __name__ == "__main__":
    main()
