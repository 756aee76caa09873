#!/usr/bin/env python3
"""Writes the SA-DDPG configs of a task, config/sa_ddpg_sgld/ENV.yaml and
config/sa_ddpg_convex/ENV.yaml: DDPG's config (config/ddpg/ENV.yaml) with the regularizer of
the reference's *_robust_sgld.json / *_robust.json (its per-task eps and kappa), and into all
three the state and action std that `state_stats` measured on a trained DDPG agent
(config/state_stats/ENV.yaml, whose comment lines say which agent and command; they are copied
along). The DDPG config keeps its settings; its std block (after `regularizer: none`) is
replaced: the attacks and the certificate of a DDPG run scale eps by it.

  ./sarl run state_stats --checkpoint RUN/best --env Walker2d-v3 --episodes 50 \\
      --output config/state_stats/Walker2d-v3.yaml
  ./sarl run sa_ddpg_configs.py --env Walker2d-v3

Each file is written atomically; an existing one is replaced (--check instead compares and
exits 1 on a difference, writing nothing).
"""

import argparse
import os
import re
import sys

# The reference's per-task settings (huanzhang12/SA_DDPG config/): eps in units of the state
# std (also the attack and certificate eps of Table 2), kappa of the convex and SGLD variants.
REFERENCE = {
    "Ant-v3": (0.2, 100, 300),
    "Hopper-v3": (0.075, 1000, 1000),
    "InvertedPendulum-v2": (0.3, 1, 1),
    "Reacher-v2": (1.5, 1, 3),
    "Walker2d-v3": (0.05, 300, 1000),
}

DDPG_HEADER = re.compile(r"\A# DDPG on .*\n# defaults\.json\); no regularizer .*\n")


def number(v):
    return "%g" % v


def std_block(env, stats_text):
    stats = {}
    for key in ("state_std", "action_std"):
        m = re.search(r"^%s: (\[.*\])\n" % key, stats_text, re.M)
        if not m:
            raise ValueError(f"config/state_stats/{env}.yaml: no {key}")
        stats[key] = m.group(1)
    provenance = [line for line in stats_text.splitlines() if line.startswith("#")]
    if not provenance:
        raise ValueError(f"config/state_stats/{env}.yaml: no comment saying which agent it measured")
    return ([f"# state std and action std: config/state_stats/{env}.yaml, computed by"] + provenance +
            [f"state_std: {stats['state_std']}", f"action_std: {stats['action_std']}"])


def configs(env, ddpg_text, stats_text):
    """{agent: text} for ddpg (its std block replaced), sa_ddpg_sgld and sa_ddpg_convex."""
    eps, kappa_convex, kappa_sgld = REFERENCE[env]
    header = DDPG_HEADER.match(ddpg_text)
    if not header:
        raise ValueError(f"config/ddpg/{env}.yaml: expected its two-line '# DDPG on ...' header")
    parts = re.split(r"^regularizer: none\n", ddpg_text[header.end():], maxsplit=1, flags=re.M)
    if len(parts) != 2:
        raise ValueError(f"config/ddpg/{env}.yaml: expected 'regularizer: none'")
    # What follows `regularizer: none` is the std block this script writes.
    settings = parts[0].rstrip("\n")
    std = std_block(env, stats_text)
    out = {"ddpg": "\n".join([header.group(0).rstrip("\n"), settings, "regularizer: none"] + std) + "\n"}
    short = env.split("-v")[0]
    for solver in ("sgld", "convex"):
        reference_file = f"{short}_robust_sgld.json" if solver == "sgld" else f"{short}_robust.json"
        kappa = kappa_sgld if solver == "sgld" else kappa_convex
        lines = [
            f"# SA-DDPG ({solver}) on {env}: DDPG's settings (config/ddpg/{env}.yaml) plus the regularizer.",
            settings,
            f"# SA-DDPG ({solver}): the regularizer on the actor (huanzhang12/SA_DDPG config/{reference_file})",
            f"regularizer: {solver}",
            f"kappa: {number(kappa)}",
            f"robust_eps: {number(eps)}          # in units of state_std; also the attack and certificate eps of Table 2",
            "eps_start_steps: 1000000  # no regularizer for the first 1M steps",
            "eps_ramp_steps: 500000    # then eps ramps 0 -> robust_eps (convex: CROWN-IBP -> IBP) over 500k",
        ]
        if solver == "sgld":
            lines += [
                "sgld_steps: 5             # step eps * std / 5, from a random corner of one step",
                "sgld_beta: 1.0e-5",
            ]
        else:
            lines += ['convex_inner: crown-ibp   # the reference\'s "IBP+backward"']
        out["sa_ddpg_" + solver] = "\n".join(lines + std) + "\n"
    return out


def write_atomically(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", required=True, help="one of " + ", ".join(sorted(REFERENCE)))
    ap.add_argument("--config-dir", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "config"),
                    help="the config tree (default: the package's config/)")
    ap.add_argument("--check", action="store_true", help="compare with the files instead of writing them")
    args = ap.parse_args()
    if args.env not in REFERENCE:
        sys.exit(f"sa_ddpg_configs: --env: expected one of {', '.join(sorted(REFERENCE))}, got '{args.env}'")
    root = args.config_dir
    try:
        with open(os.path.join(root, "ddpg", args.env + ".yaml")) as f:
            ddpg_text = f.read()
        stats_path = os.path.join(root, "state_stats", args.env + ".yaml")
        if not os.path.exists(stats_path):
            sys.exit(f"sa_ddpg_configs: no {stats_path}: measure it first (state_stats --checkpoint "
                     f"RUN/best --env {args.env} --episodes 50 --output {stats_path})")
        with open(stats_path) as f:
            stats_text = f.read()
        texts = configs(args.env, ddpg_text, stats_text)
    except (OSError, ValueError) as e:
        sys.exit(f"sa_ddpg_configs: {e}")
    differ = []
    for agent, text in texts.items():
        path = os.path.join(root, agent, args.env + ".yaml")
        if args.check:
            try:
                with open(path) as f:
                    same = f.read() == text
            except OSError:
                same = False
            if not same:
                differ.append(path)
            continue
        os.makedirs(os.path.dirname(path), exist_ok=True)
        write_atomically(path, text)
        print(f"sa_ddpg_configs: wrote {path}")
    if differ:
        sys.exit("sa_ddpg_configs: differs from what the DDPG settings and the state std give: " + ", ".join(differ))
    if args.check:
        print(f"sa_ddpg_configs: {args.env}'s configs are DDPG's settings, the regularizer and the state std")


if __name__ == "__main__":
    main()
