#!/usr/bin/env python3
"""Training curves of one run: return, losses, entropy, KL, clip fraction, the SA regularizer with
its eps ramp, and env steps/s, against env steps.

SOURCE is a checkpoint directory (the learner writes train_stats.csv into every checkpoint: one
row per TrainStats, up to the checkpoint's iteration, kept across resumes) or a bag recorded by
train.launch record:=true (its /train_stats messages). Writes to OUT_DIR (default:
<SOURCE>_train_report/), each file atomically:
  train_report.csv   the rows, one per iteration (off-policy: per published version), in order
  train_report.png   the curves; the SA panel only for SA runs, the update panels only where the
                     algorithm reports them (PPO: KL and clip fraction; DDPG/DQN: Q and updates/s)
"""
import argparse
import csv
import io
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find sarl_common here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import open_bag, write_atomically  # noqa: E402

COLUMNS = ["iteration", "policy_version", "env_steps", "seconds", "steps_per_second", "mean_return",
           "episodes", "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction",
           "update_seconds", "sa_regularizer", "sa_eps", "sa_seconds", "actors", "regrants",
           "updates", "update_ratio", "replay_size", "q_mean"]


def fail(message):
    sys.exit(f"train_report: {message}")


def number(text):
    return float(text) if text not in ("", None) else math.nan


def from_csv(path):
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in ("iteration", "env_steps", "mean_return") if c not in (reader.fieldnames or [])]
        if missing:
            fail(f"{path}: not a learner's train_stats.csv (no {', '.join(missing)})")
        # ATLA: the agent's curve (the adversary's iterations report the negated task return).
        return [{c: number(r.get(c)) for c in COLUMNS} for r in reader if r.get("atla_role") != "adversary"]


def from_bag(path):
    bag = open_bag(path, "train_report")
    rows, start = [], None
    with bag:
        for _, msg, _ in bag.read_messages(topics=["/train_stats"]):
            if getattr(msg, "atla_role", "") == "adversary":
                continue
            t = msg.header.stamp.to_sec()
            start = t if start is None else start
            row = {c: float(getattr(msg, c)) for c in COLUMNS if hasattr(msg, c)}
            row["seconds"] = t - start
            rows.append(row)
    if not rows:
        fail(f"{path}: no /train_stats messages (record with train.launch record:=true)")
    return rows


def deduplicated(rows):
    """The last row of each iteration, in iteration order (a resumed run repeats none, but a bag
    of a restarted learner may)."""
    by = {}
    for r in rows:
        by[int(r["iteration"])] = r
    return [by[k] for k in sorted(by)]


def plot(rows, title, path):
    steps = [r["env_steps"] / 1e6 for r in rows]
    has = lambda c: any(not math.isnan(r.get(c, math.nan)) and r.get(c, 0) != 0 for r in rows)  # noqa: E731
    panels = [("mean_return", "mean return (gaps: no episode ended)", None), ("policy_loss", "policy loss", None),
              ("value_loss", "value loss", "log"), ("steps_per_second", "env steps / s", None)]
    if has("entropy"):
        panels.append(("entropy", "policy entropy", None))
    if has("approx_kl"):
        panels.append(("approx_kl", "approx. KL of the update", None))
    if has("clip_fraction"):
        panels.append(("clip_fraction", "clip fraction", None))
    if has("q_mean"):
        panels.append(("q_mean", "mean Q(s, a)", None))
    if has("sa_regularizer"):
        panels.append(("sa_regularizer", "SA regularizer (eps on the right)", "sa"))
    cols = 4
    rows_n = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.2 * cols, 3.2 * rows_n), squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.axis("off")
    for ax, (key, label, kind) in zip(axes.flat, panels):
        values = [r.get(key, math.nan) for r in rows]
        ax.plot(steps, values, lw=0.9, color="tab:blue")
        if kind == "log" and all(v > 0 for v in values if not math.isnan(v)):
            ax.set_yscale("log")
        if kind == "sa":
            twin = ax.twinx()
            twin.plot(steps, [r.get("sa_eps", math.nan) for r in rows], lw=0.9, color="tab:orange")
            twin.set_ylabel("eps", color="tab:orange")
            twin.ticklabel_format(axis="y", useOffset=False, style="plain")
        if kind != "log":
            ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        ax.set_title(label)
        ax.set_xlabel("env steps (millions)")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=90)
    plt.close(fig)
    write_atomically(path, png.getvalue())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("source", help="a checkpoint directory (train_stats.csv) or a train.bag")
    ap.add_argument("--out", help="output directory (default: <SOURCE>_train_report)")
    ap.add_argument("--title", help="the figure's title (default: the source's name)")
    args = ap.parse_args()
    source = args.source.rstrip("/")
    if os.path.isdir(source):
        path = os.path.join(source, "train_stats.csv")
        if not os.path.isfile(path):
            fail(f"{source}: no train_stats.csv (checkpoints written before the learner kept one have none)")
        rows = from_csv(path)
    elif os.path.isfile(source):
        rows = from_bag(source)
    else:
        fail(f"{source}: no such directory or bag")
    rows = deduplicated(rows)
    if not rows:
        fail(f"{source}: no rows")
    base = source[:-4] if source.endswith(".bag") else source
    out = args.out or base + "_train_report"
    os.makedirs(out, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(["" if math.isnan(r.get(c, math.nan)) else f"{r[c]:.9g}" for c in COLUMNS])
    write_atomically(os.path.join(out, "train_report.csv"), buf.getvalue())
    plot(rows, args.title or os.path.basename(base), os.path.join(out, "train_report.png"))
    last = rows[-1]
    finite = [r["mean_return"] for r in rows if not math.isnan(r["mean_return"])]
    last_return = f"{finite[-1]:.1f}" if finite else "none (no episode ended)"
    print(f"train_report: {len(rows)} rows, iterations {int(rows[0]['iteration'])}-{int(last['iteration'])}, "
          f"{int(last['env_steps'])} env steps, last finite mean return {last_return}; "
          f"wrote {out}/train_report.csv, train_report.png")


if __name__ == "__main__":
    main()
