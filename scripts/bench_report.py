#!/usr/bin/env python3
"""Summarizes Google Benchmark JSON files from `./sarl bench` as ratios within one run.

For bench_nn: per shape, the tape's forward time over the raw-Eigen forward (the tape's
overhead) and forward+backward over forward. For bench_ddpg: the update over the passes it
contains, SA-DDPG's updates over DDPG's. For bench_attacks: each attack's perturb call over the
victim's forward pass, PA-AD's over SA-RL's.
"""
import json
import re
import sys


def load(path):
    with open(path) as f:
        try:
            data = json.load(f)
        except json.JSONDecodeError:
            data = {}  # a filter that matched nothing leaves an empty file
    times = {}
    labels = {}
    medians = set()
    for b in data.get("benchmarks", []):
        name = b.get("run_name", b["name"])
        seconds = b["real_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") != "median":
                continue
            medians.add(name)  # with repetitions, the median of the runs is reported
        elif name in medians:
            continue
        times[name] = seconds
        labels.setdefault(name, b.get("label", ""))
    return times, labels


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


def report_envs(times, labels):
    if any(n.startswith("BM_EnvStep") for n in times):
        print(f"{'task':<20} {'env steps/s':>12} {'raw steps/s':>12} {'env/raw':>8}")
    for name, t in sorted(times.items()):
        m = re.match(r"BM_EnvStep/task:(\d+)$", name)
        if not m:
            continue
        raw = times.get(f"BM_RawMjStep/task:{m.group(1)}")
        if raw is None:
            continue
        print(f"{labels.get(name, name):<20} {1 / t:>12.0f} {1 / raw:>12.0f} {raw / t:>8.2f}")
    for copies in (8, 16):
        one = times.get(f"BM_VectorEnvStep/copies:{copies}/threads:1/real_time")
        two = times.get(f"BM_VectorEnvStep/copies:{copies}/threads:2/real_time")
        if one and two:
            print(f"vector env (Hopper-v3 x{copies}): 2 threads / 1 thread throughput = {one / two:.2f}")


def report_bounds(times, labels):
    print(f"{'method':<12} {'bounds':>10} {'+ gradient':>11} {'bounds / IBP':>13}")
    ibp = times.get("BM_Bounds/method:0")
    for i in range(3):
        t = times.get(f"BM_Bounds/method:{i}")
        g = times.get(f"BM_BoundsWithGradient/method:{i}")
        if t is None:
            continue
        gtxt = f"{g * 1e3:>9.1f}ms" if g else f"{'-':>11}"
        print(f"{labels.get(f'BM_Bounds/method:{i}', i):<12} {t * 1e3:>8.2f}ms {gtxt} {t / ibp:>13.1f}")


def dqn_update(times, variant, threads):
    return times.get(f"BM_DqnUpdate/{variant}/{threads}/real_time")


def report_dqn(times, labels, dqn):
    # MinAtar's Python games run ~1e4-1e5 steps/s; ours should be >= 10x that per core.
    for i in range(5):
        t = times.get(f"BM_MinAtarStep/{i}")
        if t:
            rate = 1.0 / t
            print(f"{labels.get(f'BM_MinAtarStep/{i}', i)}: {rate / 1e6:.2f} M steps/s on one core "
                  f"= {rate / 1e5:.0f}x MinAtar's upper figure of 1e5 (target >= 10x)")
    passes = times.get("BM_DqnPasses")
    dense = times.get("BM_DqnPassesDenseOnly")
    if passes:
        print(f"DQN update (MinAtar net, dueling, batch 32): {dqn * 1e3:.2f} ms = {dqn / passes:.2f}x the "
              f"conv net's forward+backward passes it contains ({passes * 1e3:.2f} ms"
              + (f"; the conv layer's share {1 - dense / passes:.0%})" if dense else ")"))
        print(f"  a 5M-step run at 1 update per step on one learner thread: {5e6 * dqn / 3600:.1f} h of updates")
    for i, name in {1: "SA-DQN convex, CROWN part on", 2: "SA-DQN convex, IBP only (after the ramp)",
                    3: "SA-DQN PGD (5 steps)"}.items():
        t = dqn_update(times, i, 1)
        if t:
            print(f"{name} update: {t * 1e3:.2f} ms = {t / dqn:.2f}x DQN's, {t / passes:.2f}x the passes")
    for i, name in {0: "DQN", 1: "SA-DQN convex, CROWN part on", 2: "SA-DQN convex, IBP only",
                    3: "SA-DQN PGD"}.items():
        one, two = dqn_update(times, i, 1), dqn_update(times, i, 2)
        if one and two:
            print(f"{name} with update_threads 2: {two * 1e3:.2f} ms wall = {one / two:.2f}x one thread's rate")
    for batch, steps in ((1, 10), (1, 50), (32, 10)):
        t = times.get(f"BM_PgdAttack/{batch}/{steps}")
        if t:
            print(f"pgd attack, PGD-{steps} on {batch} state(s): {t * 1e6:.0f} us per call"
                  + (f" ({t / steps * 1e6:.0f} us per step)" if batch == 1 else ""))
    per = times.get("BM_PrioritizedSample")
    if per:
        print(f"prioritized sampling of a batch of 32 + weights + priority update (100k slots): {per * 1e6:.1f} us")


def report_attacks(times, labels):
    """Each attack's perturb call over the victim's forward pass on the same batch, and PA-AD's
    learned attack over SA-RL's (bench_attacks)."""
    print(f"{'attack':<10} {'batch':>6} {'per call':>11} {'/ forward':>10}")
    per = {}
    for name, t in sorted(times.items()):
        m = re.match(r"BM_Attack/attack:(\d+)/batch:(\d+)$", name)
        if not m:
            continue
        batch = m.group(2)
        forward = times.get(f"BM_VictimForward/batch:{batch}")
        attack = labels.get(name, name).split(" on ")[0]
        per[attack, batch] = t
        ratio = f"{t / forward:>10.2f}" if forward else f"{'-':>10}"
        print(f"{attack:<10} {batch:>6} {t * 1e6:>9.2f}us {ratio}")
    for batch in ("1", "10"):
        if ("paad", batch) in per and ("optimal", batch) in per:
            print(f"PA-AD / SA-RL per call, batch {batch}: "
                  f"{per['paad', batch] / per['optimal', batch]:.2f}x")


def main(paths):
    for path in paths:
        times, labels = load(path)
        print(f"== {path}")
        if any(n.startswith("BM_ForwardRawEigen") for n in times):
            report_nn(times)
        updates = {0: ("PPO", 0.05), 1: ("SA-PPO SGLD", 0.25), 2: ("SA-PPO convex, CROWN part on", 0.2),
                   3: ("SA-PPO convex, IBP only (after the ramp)", None)}
        ppo = times.get("BM_PpoUpdate/algorithm:0/min_time:2.000")
        for i, (name, target) in updates.items():
            t = times.get(f"BM_PpoUpdate/algorithm:{i}/min_time:2.000")
            if t is None:
                continue
            goal = f", target <= {target:g} s" if target else ""
            print(f"update per iteration, {name}: {t * 1e3:.1f} ms ({t / ppo:.1f}x PPO{goal})")
        ddpg = times.get("BM_DdpgUpdate/0")
        if ddpg:
            passes = times.get("BM_DdpgPasses")
            if passes:
                print(f"DDPG update (Hopper shapes, batch 64): {ddpg * 1e3:.2f} ms = {ddpg / passes:.2f}x the "
                      f"forward+backward passes it contains ({passes * 1e3:.2f} ms; target <= 2)")
            for i, (name, target) in {1: ("SA-DDPG SGLD", 3), 2: ("SA-DDPG convex, CROWN part on", 3),
                                      3: ("SA-DDPG convex, IBP only (after the ramp)", 3)}.items():
                t = times.get(f"BM_DdpgUpdate/{i}")
                if t:
                    print(f"{name} update: {t * 1e3:.2f} ms = {t / ddpg:.2f}x DDPG's (target <= {target})")
        for i, name in {0: "DDPG", 1: "SA-DDPG SGLD", 2: "SA-DDPG convex (ramp)"}.items():
            one = times.get(f"BM_DdpgUpdateThreads/{i}/1/real_time")
            two = times.get(f"BM_DdpgUpdateThreads/{i}/2/real_time")
            if one and two:
                print(f"{name} update, update_threads 2 against 1: {two * 1e3:.2f} ms against "
                      f"{one * 1e3:.2f} ms (speed-up {one / two:.2f}x)")
        dqn = dqn_update(times, 0, 1)
        if dqn:
            report_dqn(times, labels, dqn)
        core = times.get("BM_PpoCoreLoop/min_time:3.000")
        if core:
            print(f"core loop iteration (Hopper-v3, 2048 steps + update): {core * 1e3:.1f} ms")
        if any(n.startswith("BM_Attack/") for n in times):
            report_attacks(times, labels)
        if any(n.startswith("BM_Bounds") for n in times):
            report_bounds(times, labels)
        if any(n.startswith(("BM_EnvStep", "BM_VectorEnvStep")) for n in times):
            report_envs(times, labels)


if __name__ == "__main__":
    main(sys.argv[1:])
