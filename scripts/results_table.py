#!/usr/bin/env python3
"""One markdown table, shaped like the paper's Table 1 (--table 1: PPO, SA-PPO), Table 2
(--table 2: DDPG, SA-DDPG) or Table 3 (--table 3: DQN, SA-DQN, the adversarial-training baseline
on MinAtar: natural, random, PGD-10, PGD-50, certified action rate), from attack_sweep.py outputs.
Table 3 keeps only each game's eps given by --game-eps ENV=EPS (the DQN eps sweeps hold many).

Each SWEEP is a sweep.json; one row per (sweep, eps): the run (the sweep's directory name),
env, algorithm, natural reward, critic, random, MAD, RS, RS+MAD, the learned SA-RL and PA-AD
attacks (when a sweep ran them: columns of their own, and the best attack names its attack),
best attack, the KL certificate,
the training wall time when --walltimes gives the files it was appended to ("<name> <seconds> s
...") and the sweep's wall time (sweep.json's elapsed_seconds; wall_seconds, the sum of its
steps' times, for sweeps written before steps ran side by side). Then, against the paper's targets,
each SA-PPO row's natural and best-attack reward over PPO's and PPO's KL certificate over its
own, PPO being the median over the PPO runs of the same env and eps among the SWEEPs; for agents
with several runs (seeds), also their medians. An agent is a run name without its "_seed<N>"
suffix (sa_ppo_sgld_walker_seed0 and _seed1 are one agent; a variant such as
sa_ppo_sgld_kappa0.3_walker_seed0 is another).
"""
import statistics
import argparse
import json
import os
import re
import sys


def sweep_seconds(s):
    """The time a sweep took: elapsed_seconds; before that was recorded, the one invocation's
    time when its steps ran side by side, else the sum of its steps' times (one at a time)."""
    if s.get("elapsed_seconds") is not None:
        return s["elapsed_seconds"]
    if s.get("jobs", 1) > 1:
        return s.get("invocation_seconds")
    return s.get("wall_seconds")


def agent_label(s):
    """The algorithm, and for an adversarially trained baseline how it was attacked."""
    t = s.get("training_attack")
    if not t:
        return s["algorithm"]
    return f"{s['algorithm']}, trained under {t['attack']} (eps {t['eps']:g}, {t['ratio']:g} of steps)"


def runs_label(count):
    return f"{count} run" if count == 1 else f"{count} runs"


def load_walltimes(paths):
    times = {}
    for path in paths or []:
        # None yet when every run was trained elsewhere (copied in): their times are not known here.
        if not os.path.exists(path):
            print(f"results_table: {path}: no wall times recorded (runs trained elsewhere)", file=sys.stderr)
            continue
        with open(path) as f:
            for line in f:
                m = re.match(r"(\S+)( sweep)? (\d+) s", line)
                if m:
                    times[(m.group(1), "sweep" if m.group(2) else "train")] = int(m.group(3))
    return times


ATTACK_LABELS = {"critic": "critic", "random": "random", "mad": "MAD", "rs": "RS", "rs_mad": "RS+MAD",
                 "optimal": "SA-RL", "paad": "PA-AD"}


def load_rows(paths, keep=None):
    """(run name, sweep, eps, result) for every eps of every sweep.json; `keep` (env -> eps)
    keeps only that eps of an env's sweeps."""
    rows = []
    for path in paths:
        try:
            with open(path) as f:
                s = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            sys.exit(f"results_table: {path}: {e}")
        name = os.path.basename(os.path.dirname(os.path.abspath(path)))
        for eps, r in s["results"].items():
            if keep and s["env"] in keep and abs(float(eps) - keep[s["env"]]) > 1e-12:
                continue
            rows.append((name, s, eps, r))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweeps", nargs="+", help="sweep.json files")
    ap.add_argument("--walltimes", nargs="*", help="files of '<name> <seconds> s' lines")
    ap.add_argument("--table", type=int, choices=[1, 2, 3], default=1,
                    help="1: SA-PPO against PPO; 2: SA-DDPG against DDPG; 3: SA-DQN against DQN")
    ap.add_argument("--game-eps", nargs="*", default=[], help="table 3: ENV=EPS ..., the eps kept per game (after the sweeps)")
    args = ap.parse_args()
    if args.table == 3:
        table3(args)
        return
    base = "ppo" if args.table == 1 else "ddpg"
    cert_name = "KL certificate" if args.table == 1 else "l2 action certificate"
    times = load_walltimes(args.walltimes)
    rows = load_rows(args.sweeps)
    # The learned attacks get columns of their own when a sweep ran them (the full default suite).
    learned = [(k, label) for k, label in (("optimal", "SA-RL"), ("paad", "PA-AD"))
               if any(k in r for _, _, _, r in rows)]
    keys = ["natural", "critic", "random", "mad", "rs", "rs_mad"] + [k for k, _ in learned]
    heads = "".join(f" {label} |" for _, label in learned)
    print(f"| run | env | agent | eps | natural | critic | random | MAD | RS | RS+MAD |{heads} best attack | {cert_name} | train / sweep wall time |")
    print("|---|---|---|---|---|---|---|---|---|---|" + "---|" * len(learned) + "---|---|---|")
    for name, s, eps, r in rows:
        train = times.get((name, "train"))
        sweep = sweep_seconds(s)
        wall = f"{f'{train} s' if train else '-'} / {f'{sweep:.0f} s' if sweep else '-'}"
        c = r.get("certificate") or {}
        cert = f"{c['mean']:.4g}" if c.get("mean") is not None else "-"
        digits = 2 if abs(r["natural"]["mean"]) < 100 else 0  # Reacher's returns are small
        def cell(k):
            if k not in r:
                return "-"
            text = f"{r[k]['mean']:.{digits}f} +- {r[k]['std']:.{digits}f}"
            if k == "rs" and "sarsa_eps" in r[k]:  # the best critic of the grid
                text += f" ({r[k]['sarsa_eps']:g}, {r[k]['lambda']:g})"
            return text
        cells = " | ".join(cell(k) for k in keys)
        best = r["best_attack"]
        which = f" ({ATTACK_LABELS.get(best['attack'], best['attack'])})" if learned and best.get("attack") else ""
        print(f"| {name} | {s['env']} | {agent_label(s)} | {eps} | {cells} | {best['mean']:.{digits}f}{which} | {cert} | {wall} |")

    def ppo_median(env, eps, key):
        values = [key(r) for _, s, e, r in rows
                  if s["env"] == env and e == eps and s["algorithm"] == base and not s.get("training_attack")]
        return statistics.median(values) if values else None

    def ratios(label, env, eps, natural, best, cert):
        p_natural = ppo_median(env, eps, lambda r: r["natural"]["mean"])
        p_best = ppo_median(env, eps, lambda r: r["best_attack"]["mean"])
        p_kl = ppo_median(env, eps, lambda r: (r.get("certificate") or {}).get("mean"))
        if p_natural is None:
            return None
        kl = f"{p_kl / cert:.0f}" if p_kl and cert else "-"
        return f"| {label} | {env} | {eps} | {natural / p_natural:.2f} | {best / p_best:.2f} | {kl} |"

    targets = []
    groups = {}
    if args.table == 2:
        table2_targets(rows, ppo_median)
        return
    for name, s, eps, r in rows:
        if s["algorithm"] == "ppo" and not s.get("training_attack"):
            continue
        cert = (r.get("certificate") or {}).get("mean")
        line = ratios(name, s["env"], eps, r["natural"]["mean"], r["best_attack"]["mean"], cert)
        if line:
            targets.append(line)
            agent = re.sub(r"_seed\d+$", "", name)
            groups.setdefault((agent, s["env"], eps), []).append(r)
    # Medians over the runs (seeds) of each agent, as the paper reports agents.
    for (agent, env, eps), rs in sorted(groups.items()):
        if len(rs) < 2:
            continue
        certs = [(r.get("certificate") or {}).get("mean") for r in rs]
        targets.append(ratios(f"{agent}: median of {len(rs)} runs", env, eps,
                              statistics.median(r["natural"]["mean"] for r in rs),
                              statistics.median(r["best_attack"]["mean"] for r in rs),
                              statistics.median(certs) if None not in certs else None))
    if targets:
        print()
        print("SA-PPO against PPO (PPO: the median over its runs of the same env and eps):")
        print()
        print("| run | env | eps | natural / PPO's (target >= 0.9) | best attack / PPO's (target >= 1.5) | PPO's KL / KL (target >= 10) |")
        print("|---|---|---|---|---|---|")
        print("\n".join(targets))

def table3(args):
    """Issue 15's rows and targets: each agent's medians against DQN's at the game's eps."""
    keep = {}
    for kv in args.game_eps:
        env, _, eps = kv.partition("=")
        try:
            keep[env] = float(eps)
        except ValueError:
            sys.exit(f"results_table: --game-eps {kv}: expected ENV=EPS")
    times = load_walltimes(args.walltimes)
    rows = load_rows(args.sweeps, keep)
    for name, s, _, r in rows:
        if "pgd10" not in r:
            sys.exit(f"results_table: {name}/sweep.json: not a DQN sweep (no PGD results)")

    def rate(r):
        return (r.get("certificate") or {}).get("mean")

    print("| run | env | agent | eps | natural | random | PGD-10 | PGD-50 | best attack | certified action rate | train / sweep wall time |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, s, eps, r in rows:
        train = times.get((name, "train"))
        sweep = sweep_seconds(s)
        wall = f"{f'{train} s' if train else '-'} / {f'{sweep:.0f} s' if sweep else '-'}"
        cells = " | ".join(f"{r[k]['mean']:.1f} +- {r[k]['std']:.1f}" for k in ("natural", "random", "pgd10", "pgd50"))
        c = rate(r)
        print(f"| {name} | {s['env']} | {s['algorithm']} | {eps} | {cells} | {r['best_attack']['mean']:.1f} | "
              f"{f'{c:.3f}' if c is not None else '-'} | {wall} |")
    groups = {}
    for name, s, eps, r in rows:
        groups.setdefault((re.sub(r"_seed\d+$", "", name), s["algorithm"], s["env"], eps), []).append(r)

    def med(rs, f):
        values = [f(r) for r in rs]
        return statistics.median(values) if values and None not in values else None

    dqn = {(env, eps): rs for (_, algorithm, env, eps), rs in groups.items() if algorithm == "dqn"}
    lines = []
    for (agent, algorithm, env, eps), rs in sorted(groups.items()):
        natural = med(rs, lambda r: r["natural"]["mean"])
        pgd10 = med(rs, lambda r: r["pgd10"]["mean"])
        pgd50 = med(rs, lambda r: r["pgd50"]["mean"])
        cert = med(rs, rate)
        cert_text = f"{cert:.3f}" if cert is not None else "-"
        if algorithm == "dqn":
            share = f"{pgd10 / natural:.2f}" if natural else "-"
            lines.append(f"| {agent} ({runs_label(len(rs))}) | {env} | {eps} | {natural:.1f} | {pgd10:.1f} | {pgd50:.1f} | "
                         f"{cert_text} | PGD-10 / natural {share} (target <= 0.2); certified rate {cert_text} (target near 0) |")
            continue
        base = dqn.get((env, eps))
        d_natural = med(base, lambda r: r["natural"]["mean"]) if base else None
        vs = f"natural / DQN's {natural / d_natural:.2f}" if d_natural else "natural / DQN's -"
        if algorithm == "sa_dqn_convex":
            held = f"{pgd50 / natural:.2f}" if natural else "-"
            text = (f"{vs} (target >= 0.8); PGD-50 / natural {held} (target >= 0.9); "
                    f"certified rate {cert_text} (target >= 0.9)")
        else:
            text = f"{vs}; PGD-50 / natural {pgd50 / natural:.2f}" if natural else vs
        lines.append(f"| {agent} ({runs_label(len(rs))}) | {env} | {eps} | {natural:.1f} | {pgd10:.1f} | {pgd50:.1f} | "
                     f"{cert_text} | {text} |")
    if lines:
        print()
        print("Medians over the runs of each agent (DQN: the median over its runs of the same game and eps):")
        print()
        print("| agent | env | eps | natural | PGD-10 | PGD-50 | certified rate | targets |")
        print("|---|---|---|---|---|---|---|---|")
        print("\n".join(lines))


def table2_targets(rows, base_median):
    """Issue 14's targets: each agent's median against DDPG's (the median over its runs)."""
    groups = {}
    for name, s, eps, r in rows:
        groups.setdefault((re.sub(r"_seed\d+$", "", name), s["algorithm"], s["env"], eps), []).append(r)
    lines = []
    for (agent, algorithm, env, eps), rs in sorted(groups.items()):
        natural = statistics.median(r["natural"]["mean"] for r in rs)
        best = statistics.median(r["best_attack"]["mean"] for r in rs)
        certs = [(r.get("certificate") or {}).get("mean") for r in rs]
        cert = statistics.median(certs) if None not in certs else None
        d_natural = base_median(env, eps, lambda r: r["natural"]["mean"])
        d_best = base_median(env, eps, lambda r: r["best_attack"]["mean"])
        d_cert = base_median(env, eps, lambda r: (r.get("certificate") or {}).get("mean"))
        reacher = env.startswith("Reacher")
        if algorithm == "ddpg":
            collapse = (f"{best:.2f} (target < -15)" if reacher
                        else f"{best / natural:.2f} of natural (target < 0.4)")
            lines.append(f"| {agent} ({runs_label(len(rs))}) | {env} | {natural:.2f} | {best:.2f} | vanilla: best attack {collapse} | - | - |")
            continue
        if d_natural is None:
            continue
        nat = (f"{natural - d_natural:+.2f} (target >= -1.5)" if reacher
               else f"{natural / d_natural:.2f} (target >= 0.9)")
        if env.startswith("Hopper"):
            robust = f"{best / d_best:.2f}x DDPG's (target >= 2)"
        elif env.startswith("InvertedPendulum") and "convex" in algorithm:
            robust = f"{best:.0f} (target >= 900)"
        else:
            robust = f"{best / d_best:.2f}x DDPG's" if d_best and not reacher else f"{best:.2f} vs DDPG's {d_best:.2f}"
        tighter = f"{d_cert / cert:.1f}x (target >= 5)" if d_cert and cert else "-"
        lines.append(f"| {agent} ({runs_label(len(rs))}) | {env} | {natural:.2f} | {best:.2f} | natural vs DDPG's: {nat} | {robust} | {tighter} |")
    if lines:
        print()
        print("Medians over the runs of each agent, against DDPG's (the median over its runs of the same env and eps):")
        print()
        print("| agent | env | natural | best attack | natural target | best-attack target | DDPG's l2 / l2 |")
        print("|---|---|---|---|---|---|---|")
        print("\n".join(lines))


if __name__ == "__main__":
    main()
