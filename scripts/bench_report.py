#!/usr/bin/env python3
"""Summarizes Google Benchmark JSON files from `./sarl bench` as ratios within one run.

For bench_nn: per shape, the tape's forward time over the raw-Eigen forward (the tape's
overhead) and forward+backward over forward.
"""
import json
import re
import sys


def load(path):
    with open(path) as f:
        data = json.load(f)
    times = {}
    for b in data.get("benchmarks", []):
        if b.get("run_type", "iteration") != "iteration":
            continue
        times[b["name"]] = b["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
    return times


def report_nn(times):
    shapes = {"0": "11-64-64-3 tanh", "1": "111-400-300-8 relu"}
    print(f"{'shape':<20} {'batch':>6} {'forward':>11} {'fwd+bwd':>11} {'tape/raw':>9} {'fwd+bwd/fwd':>12}")
    for name, t in sorted(times.items()):
        m = re.match(r"BM_Forward/shape:(\d+)/batch:(\d+)$", name)
        if not m:
            continue
        shape, batch = m.groups()
        raw = times.get(f"BM_ForwardRawEigen/shape:{shape}/batch:{batch}")
        fb = times.get(f"BM_ForwardBackward/shape:{shape}/batch:{batch}")
        print(f"{shapes.get(shape, shape):<20} {batch:>6} {t * 1e6:>9.1f}us {fb * 1e6:>9.1f}us "
              f"{t / raw:>9.2f} {fb / t:>12.2f}")


def main(paths):
    for path in paths:
        times = load(path)
        print(f"== {path}")
        if any(n.startswith("BM_ForwardRawEigen") for n in times):
            report_nn(times)


if __name__ == "__main__":
    main(sys.argv[1:])
