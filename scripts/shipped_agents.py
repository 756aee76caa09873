#!/usr/bin/env python3
"""The results' tables of the shipped agents (models/agents/), made from manifest.json, so that they
list every agent with the figures its sweep measured and cannot fall behind the manifest.

One table per family (PPO: the KL certificate; DDPG: the IBP l2 bound of the action change; DQN:
the certified action rate), a row per agent at its env's comparison eps: the eps that most of the
env's shipped agents were swept at (ties: the largest; e.g. Freeway's DQN sweeps, which share
every eps of their grid and have no eps chosen).

  ./sarl run shipped_agents.py                   # prints the tables
  ./sarl run shipped_agents.py --readme docs/results.md          # rewrites the block between the markers
  ./sarl run shipped_agents.py --readme docs/results.md --check  # exit 1 when the block is not the tables
"""
import argparse
import collections
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import policy_family, write_atomically

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN, END = "<!-- shipped-agents -->", "<!-- /shipped-agents -->"
ATTACKS = {"rs": "RS", "rs_mad": "RS+MAD", "mad": "MAD", "critic": "critic", "random": "random",
           "optimal": "optimal", "paad": "PA-AD", "pgd10": "PGD-10", "pgd50": "PGD-50"}
# (family, title, certificate column, certificate format)
FAMILIES = (
    ("ppo", "PPO family (Table 1)", "KL certificate (CROWN)", "%.4g"),
    ("ddpg", "DDPG family (Table 2; eps in units of the state std)", "l2 action certificate (IBP)", "%.4g"),
    ("dqn", "DQN family (Table 3; eps in [0, 1] pixel units)", "certified action rate (IBP)", "%.3f"),
)


def number(x):
    return "%.1f" % x if abs(x) >= 10 else "%.2f" % x


def comparison_eps(manifest):
    """env -> the eps most of its agents were swept at (ties: the largest)."""
    counts = collections.defaultdict(collections.Counter)
    for entry in manifest.values():
        for eps in entry["results"]:
            counts[entry["env"]][eps] += 1
    return {env: max(c, key=lambda e: (c[e], float(e))) for env, c in counts.items()}


def tables(manifest):
    chosen = comparison_eps(manifest)
    # Vanilla agents first within an env, then the robust ones by name.
    def order(name):
        e = manifest[name]
        robust = e["algorithm"] != policy_family(e["algorithm"]) or e.get("training_attack") is not None
        return (e["env"], robust, name)

    out = []
    for fam, title, cert_title, cert_format in FAMILIES:
        names = sorted((n for n, e in manifest.items() if policy_family(e["algorithm"]) == fam), key=order)
        if not names:
            continue
        out.append("%s, %d agents:\n" % (title, len(names)))
        out.append("| agent | env | algorithm | eps | natural | best attack | %s |" % cert_title)
        out.append("|---|---|---|---|---|---|---|")
        for name in names:
            e = manifest[name]
            eps = chosen[e["env"]]
            r = e["results"].get(eps)
            if r is None:  # swept at other eps only: its own first one
                eps = sorted(e["results"], key=float)[0]
                r = e["results"][eps]
            best = r["best_attack"]
            cert = "-" if r.get("certificate") is None else cert_format % r["certificate"]
            out.append("| `%s` | %s | %s | %s | %s | %s (%s) | %s |" % (
                name, e["env"], e["algorithm"], eps, number(r["natural"]), number(best["mean"]),
                ATTACKS.get(best["attack"], best["attack"]), cert))
        out.append("")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--manifest", default=os.path.join(ROOT, "models", "agents", "manifest.json"))
    ap.add_argument("--readme", help="a file whose block between %s and %s is the tables" % (BEGIN, END))
    ap.add_argument("--check", action="store_true", help="with --readme: only compare, exit 1 if it differs")
    args = ap.parse_args()
    with open(args.manifest) as f:
        manifest = json.load(f)
    text = tables(manifest)
    if not args.readme:
        print(text, end="")
        return 0
    with open(args.readme) as f:
        readme = f.read()
    if readme.count(BEGIN) != 1 or readme.count(END) != 1 or readme.index(BEGIN) > readme.index(END):
        ap.error("--readme %s: expected one %s ... %s block" % (args.readme, BEGIN, END))
    head, rest = readme.split(BEGIN)
    _, tail = rest.split(END)
    updated = head + BEGIN + "\n" + text + END + tail
    if args.check:
        if updated != readme:
            print("shipped_agents: %s's table of shipped agents is not the manifest's; run "
                  "./sarl run shipped_agents.py --readme %s" % (args.readme, args.readme), file=sys.stderr)
            return 1
        return 0
    write_atomically(args.readme, updated.encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
