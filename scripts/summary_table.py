#!/usr/bin/env python3
"""A table and box plots of several evaluations (summary.json files written by evaluate.launch).

One row per summary, in the order given: attack, eps, episodes, mean +- std, median, min, the
KL certificate (mean over the sampled states) and the policy version. Prints the markdown table
and, with --out, writes it to OUT.md and box plots of the episode returns per evaluation to
OUT.png (the shape of the appendix's Figure 9), each atomically.

Summaries given as AGENT=PATH compare agents instead: one row per agent, one column per attack
(mean +- std), the worst attack's share of the natural reward and the KL certificate; the box
plots are grouped by attack, one colour per agent.
"""
import argparse
import io
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find sarl_common here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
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


def agent_table(groups, title):
    attacks = []
    for _, summaries in groups:
        for s in summaries:
            if label(s) not in attacks:
                attacks.append(label(s))
    rows = [f"### {title}" if title else "", "",
            "| agent | " + " | ".join(attacks) + " | worst attack / natural | KL certificate (mean) |",
            "|---|" + "---|" * (len(attacks) + 2)]
    for agent, summaries in groups:
        by = {label(s): s for s in summaries}
        cells = [f"{by[a]['mean']:.1f} +- {by[a]['std']:.1f}" if a in by else "-" for a in attacks]
        natural = by.get("natural")
        attacked = [s for s in summaries if s["attack"] != "none"]
        share = "-"
        if natural and attacked and natural["mean"] > 0:
            worst = min(attacked, key=lambda s: s["mean"])
            share = f"{worst['mean'] / natural['mean']:.2f} ({worst['attack']})"
        cert = next((s["certificate"] for s in summaries if (s.get("certificate") or {}).get("mean") is not None), None)
        cert_text = f"{cert['mean']:.4g} ({cert['method']}, eps {cert['eps']:g})" if cert else "-"
        rows.append(f"| {agent} | " + " | ".join(cells) + f" | {share} | {cert_text} |")
    return "\n".join(rows).lstrip() + "\n", attacks


def agent_plot(groups, attacks, title, path):
    fig, ax = plt.subplots(figsize=(2.2 + 2.2 * len(attacks), 4.2))
    width = 0.8 / len(groups)
    colours = ["tab:red", "tab:green", "tab:blue", "tab:orange", "tab:purple"]
    for k, (agent, summaries) in enumerate(groups):
        by = {label(s): s for s in summaries}
        positions = [i + (k - (len(groups) - 1) / 2) * width for i, a in enumerate(attacks) if a in by]
        data = [by[a]["returns"] for a in attacks if a in by]
        box = ax.boxplot(data, positions=positions, widths=width * 0.85, patch_artist=True,
                         manage_ticks=False)
        for patch in box["boxes"]:
            patch.set_facecolor(colours[k % len(colours)])
            patch.set_alpha(0.6)
        ax.plot([], [], color=colours[k % len(colours)], lw=8, alpha=0.6, label=agent)
    ax.set_xticks(range(len(attacks)))
    ax.set_xticklabels(attacks)
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    ax.set_ylabel("episode return")
    ax.set_xlabel("evaluation")
    ax.legend(loc="best")
    ax.set_title(title)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=100)
    write_atomically(path, png.getvalue())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("summaries", nargs="+", help="summary.json files")
    ap.add_argument("--out", help="write OUT.md and OUT.png")
    ap.add_argument("--title", default="", help="heading of the table")
    args = ap.parse_args()
    if all("=" in p for p in args.summaries):
        groups = []
        for p in args.summaries:
            agent, path = p.split("=", 1)
            if not groups or groups[-1][0] != agent:
                groups.append((agent, []))
            groups[-1][1].append(load(path))
        text, attacks = agent_table(groups, args.title)
        print(text, end="")
        if args.out:
            write_atomically(args.out + ".md", text)
            agent_plot(groups, attacks, args.title, args.out + ".png")
        return
    if any("=" in p for p in args.summaries):
        sys.exit("summary_table: give every summary as AGENT=PATH, or none")
    summaries = [load(p) for p in args.summaries]
    text = table(summaries, args.title)
    print(text, end="")
    if args.out:
        write_atomically(args.out + ".md", text)
        fig, ax = plt.subplots(figsize=(1.8 + 1.6 * len(summaries), 4))
        ax.boxplot([s["returns"] for s in summaries], labels=[label(s) for s in summaries])
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        ax.set_ylabel("episode return")
        ax.set_title(args.title or summaries[0].get("env", ""))
        fig.tight_layout()
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=100)
        write_atomically(args.out + ".png", png.getvalue())


if __name__ == "__main__":
    main()
