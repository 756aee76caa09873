#!/usr/bin/env python3
"""Heatmaps of V-tilde over (p21, p31) for p11 in {0, 0.5, 1}: the appendix's Figures 6-8.

Input: the CSV written by `samdp_solve --grid` (columns p11, p21, p31, then one per state).
Output: one PNG per p11 value in OUT_DIR, named samdp_p11_<value>.png.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(path):
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        if header[:3] != ["p11", "p21", "p31"] or len(header) < 4:
            sys.exit(f"plot_samdp: {path}: expected columns p11,p21,p31,<states>, got {','.join(header)}")
        rows = np.array([[float(x) for x in row] for row in reader])
    return header[3:], rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("grid_csv")
    ap.add_argument("out_dir")
    args = ap.parse_args()
    states, rows = load(args.grid_csv)
    os.makedirs(args.out_dir, exist_ok=True)
    written = []
    for p11 in sorted(set(rows[:, 0])):
        sel = rows[rows[:, 0] == p11]
        p21 = np.unique(sel[:, 1])
        p31 = np.unique(sel[:, 2])
        fig, axes = plt.subplots(1, len(states), figsize=(4.2 * len(states), 3.8))
        for k, (ax, name) in enumerate(zip(np.atleast_1d(axes), states)):
            grid = np.full((len(p31), len(p21)), np.nan)
            i = np.searchsorted(p21, sel[:, 1])
            j = np.searchsorted(p31, sel[:, 2])
            grid[j, i] = sel[:, 3 + k]
            im = ax.imshow(grid, origin="lower", extent=(0, 1, 0, 1), vmin=0, vmax=100, cmap="viridis")
            ax.set_xlabel("p21")
            ax.set_ylabel("p31")
            ax.set_title(f"V-tilde({name})")
            fig.colorbar(im, ax=ax, fraction=0.046)
        fig.suptitle(f"SA-MDP values under the optimal adversary, p11 = {p11:g}")
        fig.tight_layout()
        out = os.path.join(args.out_dir, f"samdp_p11_{p11:g}.png")
        tmp = out + ".tmp.png"
        fig.savefig(tmp, dpi=90)
        os.replace(tmp, out)  # atomic: readers never see a half-written image
        plt.close(fig)
        written.append(out)
    for w in written:
        print(w)


if __name__ == "__main__":
    main()
