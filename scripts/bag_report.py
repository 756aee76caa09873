#!/usr/bin/env python3
"""Episode returns and perturbation magnitudes from a bag of sa_rl/Rollout messages.

Reads /rollouts (and the first /policy, for the observation filter) from a bag written by
evaluate.launch (bag:=...) or train.launch (record:=true). Episodes are rebuilt per (actor, env
copy) from the terminated/truncated flags; an episode still running at the end of the bag is
left out. The perturbation of a step is ||s_seen - normalize(s)||_inf in the policy's
normalized observation space (0 without an attack).

Writes to OUT_DIR (default: <bag without .bag>_report/), each file atomically:
  episodes.csv   episode, actor, copy, policy_version, return, length, mean/max perturbation
  report.md      summary (mean/std/median/min/max return) and the per-episode table
  report.png     return distribution and perturbation magnitude over time
"""
import argparse
import csv
import io
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sarl_common import write_atomically  # noqa: E402


def fail(message):
    sys.exit(f"bag_report: {message}")


class Normalizer:
    """The policy's observation filter, as PolicyParams carries it (see README)."""

    def __init__(self, state):
        self.count = state.count
        self.mean = np.asarray(state.mean, dtype=np.float64)
        m2 = np.asarray(state.m2, dtype=np.float64)
        if self.count > 1:
            var = m2 / (self.count - 1)
        else:
            var = self.mean**2
        self.std = np.sqrt(var)
        self.clip = state.clip

    def __call__(self, x):
        if self.count == 0:
            return np.clip(x, -self.clip, self.clip)
        return np.clip((x - self.mean) / (self.std + 1e-8), -self.clip, self.clip)


def read_bag(path):
    try:
        import rosbag
    except ImportError:
        fail("python3-rosbag is missing (use ./sarl run bag_report.py, or install debian-packages.txt)")
    try:
        bag = rosbag.Bag(path)
    except Exception as e:  # rosbag raises several unrelated types
        fail(f"{path}: not a readable bag ({e})")
    normalizer = None
    episodes = []
    running = {}  # (actor, copy) -> [return, length, perturbations]
    steps = []  # perturbation per step, in bag order
    rollouts = 0
    flags = {"perturbed": 0, "clean": 0, "unknown": 0}  # Rollout.perturbed (absent in old bags)
    with bag:
        for topic, msg, _ in bag.read_messages(topics=["/policy", "/rollouts"]):
            if topic == "/policy":
                if normalizer is None:
                    normalizer = Normalizer(msg.observation_filter)
                continue
            rollouts += 1
            T, N, d = msg.steps, msg.envs, msg.observation_size
            raw = np.asarray(msg.observations, dtype=np.float64).reshape(T * N, d)
            seen = np.asarray(msg.policy_observations, dtype=np.float64).reshape(T * N, d)
            rewards = np.asarray(msg.rewards, dtype=np.float64)
            done = np.asarray(bytearray(msg.terminated)) | np.asarray(bytearray(msg.truncated))
            perturbed = bytearray(getattr(msg, "perturbed", b""))
            if len(perturbed) == T * N:
                flags["perturbed"] += sum(1 for p in perturbed if p)
                flags["clean"] += sum(1 for p in perturbed if not p)
            else:
                flags["unknown"] += T * N
            if normalizer is not None:
                perturbation = np.abs(seen - normalizer(raw)).max(axis=1)
            else:
                perturbation = np.full(T * N, np.nan)
            for t in range(T):
                for i in range(N):
                    r = t * N + i
                    key = (msg.actor_id, i)
                    e = running.setdefault(key, [0.0, 0, [], msg.policy_version])
                    e[0] += rewards[r]
                    e[1] += 1
                    e[2].append(perturbation[r])
                    steps.append(perturbation[r])
                    if done[r]:
                        p = np.asarray(e[2])
                        episodes.append(
                            {
                                "actor": key[0],
                                "copy": key[1],
                                "policy_version": e[3],
                                "return": e[0],
                                "length": e[1],
                                "mean_perturbation": float(np.mean(p)),
                                "max_perturbation": float(np.max(p)),
                            }
                        )
                        del running[key]
    if rollouts == 0:
        fail(f"{path}: no /rollouts messages (record a bag with evaluate.launch bag:=FILE)")
    return episodes, np.asarray(steps), normalizer is not None, flags


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag file with /rollouts (and /policy)")
    ap.add_argument("--out", help="output directory (default: <bag>_report)")
    args = ap.parse_args()
    if not os.path.isfile(args.bag):
        fail(f"{args.bag}: no such file")
    out = args.out or (args.bag[:-4] if args.bag.endswith(".bag") else args.bag) + "_report"
    episodes, steps, have_filter, flags = read_bag(args.bag)
    # An attacked run perturbs every step; a step the adversary did not answer for is a failure.
    attacked = flags["perturbed"] > 0
    perturb_failures = flags["clean"] if attacked else 0
    os.makedirs(out, exist_ok=True)

    fields = ["episode", "actor", "copy", "policy_version", "return", "length", "mean_perturbation",
              "max_perturbation"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(fields)
    for k, e in enumerate(episodes):
        w.writerow([k, e["actor"], e["copy"], e["policy_version"], f"{e['return']:.4f}", e["length"],
                    f"{e['mean_perturbation']:.6g}", f"{e['max_perturbation']:.6g}"])
    write_atomically(os.path.join(out, "episodes.csv"), buf.getvalue())

    returns = np.asarray([e["return"] for e in episodes])
    lines = [f"# Episodes in {os.path.basename(args.bag)}", ""]
    if len(returns):
        lines += [
            "| episodes | mean | std | median | min | max | mean perturbation (l-inf) |",
            "|---|---|---|---|---|---|---|",
            f"| {len(returns)} | {returns.mean():.2f} | {returns.std():.2f} | {np.median(returns):.2f} | "
            f"{returns.min():.2f} | {returns.max():.2f} | {np.nanmean(steps):.4g} |",
            "",
            "| episode | actor | copy | return | length | max perturbation |",
            "|---|---|---|---|---|---|",
        ]
        lines += [f"| {k} | {e['actor']} | {e['copy']} | {e['return']:.2f} | {e['length']} | "
                  f"{e['max_perturbation']:.4g} |" for k, e in enumerate(episodes)]
    else:
        lines.append("No episode finished in this bag.")
    if not have_filter:
        lines += ["", "The bag has no /policy message: perturbations could not be measured."]
    lines += ["", f"Steps the adversary answered for: {flags['perturbed']} of {len(steps)}; "
                  f"perturb_failures: {perturb_failures}"
                  + (" (a valid attacked result has 0)" if attacked else " (not attacked)")
                  + (f"; {flags['unknown']} steps from a bag without the perturbed flags" if flags["unknown"] else "")]
    write_atomically(os.path.join(out, "report.md"), "\n".join(lines) + "\n")

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    if len(returns):
        a.hist(returns, bins=min(30, max(5, len(returns) // 2)), color="tab:blue")
    a.set_xlabel("episode return")
    a.set_ylabel("episodes")
    a.set_title(f"{len(returns)} episodes")
    b.plot(np.arange(len(steps)), steps, lw=0.4, color="tab:red")
    b.set_xlabel("step (bag order)")
    b.set_ylabel("||s_seen - s||_inf (normalized)")
    b.set_title("perturbation magnitude")
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=100)
    write_atomically(os.path.join(out, "report.png"), png.getvalue())
    print(f"bag_report: {len(episodes)} episodes, {len(steps)} steps ({flags['perturbed']} perturbed, "
          f"perturb_failures {perturb_failures}); wrote {out}/episodes.csv, report.md, report.png")


if __name__ == "__main__":
    main()
