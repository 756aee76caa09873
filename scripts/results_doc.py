#!/usr/bin/env python3
"""The generated tables of a results document (docs/results.md), checked or rewritten.

A generated table stands between two markers. The opening marker names the block and says how
results_table.py makes it, from the shipped sweeps (models/agents/<run>/sweep.json) in the
order given, with the training times of the shipped-agents manifest:

  <!-- table3-breakout: --table 3 --game-eps MinAtar/Breakout-v1=0.05 runs dqn_breakout_seed0 ... -->
  ...the table...
  <!-- /table3-breakout -->

Markers without a ':' (other scripts' blocks, records kept as they were) are left alone.

  ./sarl run results_doc.py --check docs/results.md   # exit 1 naming each block that differs
  ./sarl run results_doc.py --write docs/results.md   # regenerates them
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BLOCK = re.compile(r"<!-- ([\w.-]+): (.*?) -->\n(.*?)<!-- /\1 -->\n", re.S)


def walltimes_file(agents_dir):
    """results_table.py's --walltimes lines ("<run> <seconds> s") from the manifest."""
    with open(os.path.join(agents_dir, "manifest.json")) as f:
        manifest = json.load(f)
    fd, path = tempfile.mkstemp(prefix="walltimes-", suffix=".txt")
    with os.fdopen(fd, "w") as f:
        for run, entry in sorted(manifest.items()):
            if entry.get("train_seconds") is not None:
                f.write(f"{run} {int(round(entry['train_seconds']))} s\n")
    return path


def generate(spec, agents_dir, walltimes):
    """The table `spec` ("<results_table options> runs RUN...") describes."""
    options, sep, runs = spec.partition(" runs ")
    if not sep or not runs.split():
        raise ValueError(f"expected '<options> runs RUN...', got '{spec}'")
    sweeps = [os.path.join(agents_dir, run, "sweep.json") for run in runs.split()]
    missing = [s for s in sweeps if not os.path.isfile(s)]
    if missing:
        raise ValueError("no such sweep: " + ", ".join(missing))
    # Sweeps first: --game-eps and --walltimes take any number of values.
    cmd = [sys.executable, os.path.join(HERE, "results_table.py"), *sweeps, *options.split(),
           "--walltimes", walltimes]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise ValueError(f"results_table.py failed: {out.stderr.strip()}")
    return out.stdout if out.stdout.endswith("\n") else out.stdout + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="exit 1 if a generated block differs")
    mode.add_argument("--write", action="store_true", help="rewrite the generated blocks")
    ap.add_argument("doc", help="the markdown document (docs/results.md)")
    ap.add_argument("--agents", default=os.path.join(HERE, "..", "models", "agents"),
                    help="the shipped agents' directory (default models/agents)")
    args = ap.parse_args()
    with open(args.doc) as f:
        text = f.read()
    walltimes = walltimes_file(args.agents)
    stale, errors, count = [], [], 0
    try:
        def replace(m):
            nonlocal count
            count += 1
            name, spec, body = m.group(1), m.group(2), m.group(3)
            try:
                table = generate(spec, args.agents, walltimes)
            except ValueError as e:
                errors.append(f"{name}: {e}")
                return m.group(0)
            if table != body:
                stale.append(name)
            return f"<!-- {name}: {spec} -->\n{table}<!-- /{name} -->\n"
        new = BLOCK.sub(replace, text)
    finally:
        os.unlink(walltimes)
    for e in errors:
        print(f"{args.doc}: {e}", file=sys.stderr)
    if count == 0:
        print(f"{args.doc}: no generated block", file=sys.stderr)
        return 1
    if args.check:
        for name in stale:
            print(f"{args.doc}: block {name} is not what its sweeps give "
                  f"(./sarl run results_doc.py --write {args.doc})", file=sys.stderr)
        if not stale and not errors:
            print(f"{args.doc}: {count} generated blocks, all current")
        return 1 if stale or errors else 0
    if errors:
        return 1
    with open(args.doc + ".tmp", "w") as f:
        f.write(new)
    os.replace(args.doc + ".tmp", args.doc)
    print(f"{args.doc}: {count} generated blocks, {len(stale)} rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
