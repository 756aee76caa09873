#!/usr/bin/env python3
"""A table and box plots of several evaluations (summary.json files written by evaluate.launch).

One row per summary, in the order given: attack, eps, episodes, mean +- std, median, min, the
KL certificate (mean over the sampled states) and the policy version. Prints the markdown table
and, with --out, writes it to OUT.md and box plots of the episode returns per evaluation to
OUT.png (the shape of the appendix's Figure 9), each atomically.
"""
import argparse
import io
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from sarl_common import write_atomically  # noqa: E402


def load(path):
    try:
        with open(path) as f:
            s = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        sys.exit(f"summary_table: {path}: {e}")
    for key in ("attack", "eps", "returns", "mean", "std", "median", "min", "policy_version"):
        if key not in s:
            sys.exit(f"summary_table: {path}: not an evaluate.launch summary (no '{key}')")
    return s


def label(s):
    return "natural" if s["attack"] == "none" else f"{s['attack']} (eps {s['eps']:g})"


def table(summaries, title):
    rows = [
        f"### {title}" if title else "",
        "",
        "| evaluation | episodes | mean +- std | median | min | KL certificate (mean) | policy version |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        c = s.get("certificate") or {}
        cert = f"{c['mean']:.4g} ({c['method']}, eps {c['eps']:g})" if c.get("mean") is not None else "-"
        rows.append(
            f"| {label(s)} | {s['episodes']} | {s['mean']:.1f} +- {s['std']:.1f} | {s['median']:.1f} | "
            f"{s['min']:.1f} | {cert} | {s['policy_version']} |"
        )
    return "\n".join(rows).lstrip() + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("summaries", nargs="+", help="summary.json files")
    ap.add_argument("--out", help="write OUT.md and OUT.png")
    ap.add_argument("--title", default="", help="heading of the table")
    args = ap.parse_args()
    summaries = [load(p) for p in args.summaries]
    text = table(summaries, args.title)
    print(text, end="")
    if args.out:
        write_atomically(args.out + ".md", text)
        fig, ax = plt.subplots(figsize=(1.8 + 1.6 * len(summaries), 4))
        ax.boxplot([s["returns"] for s in summaries], labels=[label(s) for s in summaries])
        ax.set_ylabel("episode return")
        ax.set_title(args.title or summaries[0].get("env", ""))
        fig.tight_layout()
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=100)
        write_atomically(args.out + ".png", png.getvalue())


if __name__ == "__main__":
    main()
