#!/usr/bin/env python3
"""One markdown table, shaped like the paper's Table 1, from several attack_sweep.py outputs.

Each SWEEP is a sweep.json; one row per (sweep, eps): env, algorithm, natural reward, critic,
random, MAD, RS, RS+MAD, best attack, the KL certificate, and the training and sweep wall times
when --walltimes gives the files train/sweep times were appended to ("<name> <seconds> s ...").
"""
import argparse
import json
import os
import re
import sys


def load_walltimes(paths):
    times = {}
    for path in paths or []:
        with open(path) as f:
            for line in f:
                m = re.match(r"(\S+)( sweep)? (\d+) s", line)
                if m:
                    times[(m.group(1), "sweep" if m.group(2) else "train")] = int(m.group(3))
    return times


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweeps", nargs="+", help="sweep.json files")
    ap.add_argument("--walltimes", nargs="*", help="files of '<name> <seconds> s' lines")
    args = ap.parse_args()
    times = load_walltimes(args.walltimes)
    print("| env | agent | eps | natural | critic | random | MAD | RS | RS+MAD | best attack | KL certificate | train / sweep wall time |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in args.sweeps:
        try:
            with open(path) as f:
                s = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            sys.exit(f"results_table: {path}: {e}")
        name = os.path.basename(os.path.dirname(os.path.abspath(path)))
        t = times.get((name, "train")), times.get((name, "sweep"))
        wall = " / ".join(f"{x} s" if x else "-" for x in t)
        for eps, r in s["results"].items():
            c = r.get("certificate") or {}
            cert = f"{c['mean']:.4g}" if c.get("mean") is not None else "-"
            cells = " | ".join(f"{r[k]['mean']:.0f} +- {r[k]['std']:.0f}" for k in ("natural", "critic", "random", "mad", "rs", "rs_mad"))
            print(f"| {s['env']} | {s['algorithm']} | {eps} | {cells} | {r['best_attack']['mean']:.0f} | {cert} | {wall} |")


if __name__ == "__main__":
    main()
