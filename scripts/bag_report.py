#!/usr/bin/env python3
"""Episode returns and perturbation magnitudes from a bag of sa_rl/Rollout messages.

Reads /rollouts (and the first /policy, for the observation filter) from a bag written by
evaluate.launch (bag:=...) or train.launch (record:=true). Episodes are rebuilt per (actor, env
copy) from the terminated/truncated flags; an episode still running at the end of the bag is
left out. The perturbation of a step is ||s_seen - normalize(s)||_inf in the policy's
normalized observation space (0 without an attack).

Writes to OUT_DIR (default: <bag without .bag>_report/), each file atomically:
  episodes.csv    episode, actor, copy, policy_version, return, length, mean/max perturbation
  dimensions.csv  per observation dimension: mean and max |s_seen - normalize(s)|, and the
                  fraction of steps where that dimension is at the attack's largest change
  report.md       summary (mean/std/median/min/max return) and the per-episode table
  report.png      per-episode returns (with their mean) and the per-dimension perturbation
"""
import argparse
import csv
import io
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
import numpy as np  # noqa: E402
# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find sarl_common here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import open_bag, write_atomically  # noqa: E402


def fail(message):
    sys.exit(f"bag_report: {message}")


class Normalizer:
    """The policy's observation filter, as PolicyParams carries it (see docs/formats.md)."""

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
    bag = open_bag(path, "bag_report")
    normalizer = None
    episodes = []
    running = {}  # (actor, copy) -> [return, length, perturbations]
    steps = []  # perturbation per step, in bag order
    dims = None  # per dimension: sum and max of |change|, steps at the largest change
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
                change = np.abs(seen - normalizer(raw))
                perturbation = change.max(axis=1)
                if dims is None:
                    dims = {"sum": np.zeros(d), "max": np.zeros(d), "at_max": np.zeros(d), "steps": 0}
                dims["sum"] += change.sum(axis=0)
                dims["max"] = np.maximum(dims["max"], change.max(axis=0))
                at_max = change >= perturbation[:, None] - 1e-6
                dims["at_max"] += (at_max & (perturbation[:, None] > 0)).sum(axis=0)
                dims["steps"] += T * N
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
    return episodes, np.asarray(steps), dims, flags


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag", help="bag file with /rollouts (and /policy)")
    ap.add_argument("--out", help="output directory (default: <bag>_report)")
    args = ap.parse_args()
    if not os.path.isfile(args.bag):
        fail(f"{args.bag}: no such file")
    out = args.out or (args.bag[:-4] if args.bag.endswith(".bag") else args.bag) + "_report"
    episodes, steps, dims, flags = read_bag(args.bag)
    have_filter = dims is not None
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

    if have_filter:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["dimension", "mean_abs_change", "max_abs_change", "fraction_at_largest"])
        for j in range(len(dims["sum"])):
            w.writerow([j, f"{dims['sum'][j] / max(1, dims['steps']):.6g}", f"{dims['max'][j]:.6g}",
                        f"{dims['at_max'][j] / max(1, dims['steps']):.4f}"])
        write_atomically(os.path.join(out, "dimensions.csv"), buf.getvalue())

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

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    if len(returns):
        a.bar(np.arange(len(returns)), returns, color="tab:blue", width=0.8)
        a.axhline(returns.mean(), color="black", lw=1, ls="--", label=f"mean {returns.mean():.1f}")
        a.set_ylim(min(0, returns.min() * 1.1), max(0, returns.max()) * 1.2 + 1e-9)
        a.legend(loc="upper right")
    else:
        a.text(0.5, 0.5, "no episode finished", ha="center", va="center", transform=a.transAxes)
    a.ticklabel_format(axis="y", useOffset=False, style="plain")
    a.xaxis.set_major_locator(MaxNLocator(integer=True))
    a.set_xlabel("episode (order of its end in the bag)")
    a.set_ylabel("episode return")
    a.set_title(f"returns of {len(returns)} episodes")
    if have_filter and dims["max"].max() > 0:
        j = np.arange(len(dims["sum"]))
        mean_change = dims["sum"] / max(1, dims["steps"])
        b.bar(j - 0.2, mean_change, width=0.4, color="tab:red", label="mean |change|")
        b.bar(j + 0.2, dims["max"], width=0.4, color="tab:orange", label="max |change|")
        b.set_xticks(j)
        b.set_ylim(0, 1.3 * dims["max"].max())  # room for the legend above the bars
        b.legend(loc="upper right", ncol=2)
        b.set_title("perturbation per observation dimension")
    else:
        b.text(0.5, 0.5, "no perturbation (clean run)" if have_filter else "no /policy: not measured",
               ha="center", va="center", transform=b.transAxes)
        b.set_title("perturbation per observation dimension")
    b.set_xlabel("observation dimension")
    b.set_ylabel("|s_seen - s| (normalized units)")
    fig.suptitle(os.path.basename(args.bag))
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=100)
    write_atomically(os.path.join(out, "report.png"), png.getvalue())
    print(f"bag_report: {len(episodes)} episodes, {len(steps)} steps ({flags['perturbed']} perturbed, "
          f"perturb_failures {perturb_failures}); wrote {out}/episodes.csv, "
          + ("dimensions.csv, " if have_filter else "") + "report.md, report.png")


if __name__ == "__main__":
    main()
