#!/usr/bin/env python3
"""Every attack on one checkpoint, through evaluate.launch: the shape of the paper's Tables 1 and 2.

PPO checkpoints (Gaussian policies) get the SA-PPO reference's attacks and the KL certificate;
DDPG checkpoints (deterministic actors) the SA-DDPG reference's: the ball scaled per dimension by
the state std (--state-stats, or the checkpoint's eps_scale), MAD on the action MSE divided by
the action std, the critic attack on the agent's Q, Robust Sarsa by policy evaluation of the
actor (rs_train's deterministic version: --rs-sample-size steps, --rs-updates updates at
--rs-lr), and the action certificate (IBP l2 bound, --certificate-method).

DQN checkpoints (Q policies on MinAtar) get the SA-DQN reference's evaluation: natural, random,
PGD-10 and PGD-50 (untargeted l-inf PGD on the cross-entropy with the clean greedy action, step
eps/K from a random start, clipped to [0, 1]), the best attack, and the certified action rate
(IBP, on the states of the natural episodes at each eps). With several eps the table also names
the smallest eps at which PGD-10 costs >= 80% of the natural reward (how each game's eps is
picked). No critics are trained.

For each eps: natural (no attack, once), random, critic, MAD, RS over a grid of Robust Sarsa
critics (sarsa eps x lambda_RS, each trained once by rs_train and reused for every eps; the
lowest reward is reported) and RS+MAD with the best critic (over --rs-mad-alpha; the lowest is
reported). The best attack is the lowest mean reward over all attacks. Each evaluation runs
--episodes episodes with deterministic actions and writes its summary.json (and, with --bags,
its bag) under OUT/eps_<eps>/<attack>/.

Writes, each atomically: OUT/sweep.json (every evaluation's mean/std/median/min and the
commands), OUT/table.md (natural, critic, random, MAD, RS, RS+MAD, best attack, KL certificate
per eps), OUT/boxplot_eps_<eps>.png (episode returns per attack, appendix Figure 9) and, with
several eps, OUT/eps_sweep.png (reward against eps per attack, appendix Figure 10).
The default RS grid is the reference's: sarsa eps {0.02, 0.05, 0.1, 0.15, 0.2, 0.3} x lambda_RS
{0.1, 0.3, 1, 3, 10}. Wall times: every critic's training and every evaluation is timed into
OUT/timings.json (kept across --resume), and sweep.json's wall_seconds is their sum;
OUT/invocations.json holds each invocation's start, settings and elapsed time (up to its last
finished step), sweep.json's elapsed_seconds their sum: the time the sweep took.

Speed: up to --jobs critic trainings and evaluations run at once (each graph on a ROS master of its
own); a PPO checkpoint's critics are one rs_train --grid (the rollouts collected once for all of them,
--jobs threads; each critic equals the one trained alone), and each evaluation steps --envs env copies with one batched perturb call per step of all of
them. Episodes are counted in the order they start (the evaluator's rule), so several copies do not
favour short episodes; every evaluation and critic is seeded by itself, so the order the steps run
in changes no result.
"""
import argparse
import concurrent.futures
import json
import os
import queue
import signal
import sys
import threading
import time

# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find sarl_common here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from sarl_common import MasterError, package_dir, package_executable, policy_family, private_masters, run_with_deadline, stop_groups, write_atomically


class SweepError(Exception):
    """A step of the sweep failed; the message says which and where its log is."""


class Sweep:
    def __init__(self, args):
        self.args = args
        self.out = os.path.abspath(args.out)
        self.checkpoint = os.path.abspath(args.checkpoint)
        self.commands = []
        self.lock = threading.Lock()
        self.masters = queue.Queue()  # ROS_MASTER_URIs free for a graph (see parallel())
        self.running = set()  # processes of the steps running now
        self.stopping = threading.Event()
        self.timings_path = os.path.join(self.out, "timings.json")
        self.timings = {}
        self.attack_steps = {"pgd10": "10", "pgd50": "50"}  # evaluation name -> its PGD steps
        with open(os.path.join(self.checkpoint, "state.json")) as f:
            state = json.load(f)
        self.algorithm = state.get("algorithm", "ppo")
        self.training_attack = state.get("training_attack")  # adversarially trained baselines
        family = policy_family(self.algorithm, state.get("policy_kind"))
        self.q_policy = family == "dqn"
        self.deterministic = family == "ddpg"
        self.certificate_method = args.certificate_method or (
            "ibp" if self.deterministic or self.q_policy else "crown")
        self.invocations_path = os.path.join(self.out, "invocations.json")
        self.invocations = []
        if args.resume and os.path.isfile(self.timings_path):
            with open(self.timings_path) as f:
                self.timings = json.load(f)
        if args.resume and os.path.isfile(self.invocations_path):
            with open(self.invocations_path) as f:
                self.invocations = json.load(f)
        self.started = time.time()
        self.invocations.append({"started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(self.started)),
                                 "jobs": args.jobs, "envs": args.envs, "seconds": 0.0})

    def timed(self, key, seconds):
        with self.lock:
            self.timings[key] = seconds
            write_atomically(self.timings_path, json.dumps(self.timings, indent=1, sort_keys=True) + "\n")
            self.record_invocation()

    def record_invocation(self):
        """This invocation's elapsed time so far beside the earlier ones' (after every step and
        at the end): steps run side by side, so their sum is not the time the sweep took."""
        self.invocations[-1]["seconds"] = time.time() - self.started
        write_atomically(self.invocations_path, json.dumps(self.invocations, indent=1) + "\n")

    def elapsed_seconds(self):
        return sum(i["seconds"] for i in self.invocations[:-1]) + time.time() - self.started

    def run(self, cmd, log, needs_master=False):
        """Runs one step; a graph gets a master of its own for the duration (graphs running side
        by side share node names)."""
        with self.lock:
            self.commands.append(" ".join(cmd))
        master = self.masters.get() if needs_master else None
        env = dict(os.environ, ROS_MASTER_URI=master) if master else None
        start = time.time()
        procs = []

        def started(proc):
            with self.lock:
                self.running.add(proc)
            procs.append(proc)

        try:
            if self.stopping.is_set():
                raise SweepError("stopped: another step failed")
            with open(log, "w") as f:
                rc = run_with_deadline(cmd, f, self.args.timeout, env=env, started=started)
        except TimeoutError:
            raise SweepError(f"{' '.join(cmd)} did not finish within {self.args.timeout:g} s "
                             f"(--timeout); stopped it (log: {log})") from None
        finally:
            with self.lock:
                self.running.difference_update(procs)
            if master:
                self.masters.put(master)
        if self.stopping.is_set():
            raise SweepError("stopped: another step failed")
        if rc != 0:
            raise SweepError(f"{' '.join(cmd)} failed (exit {rc}; log: {log})")
        return time.time() - start

    def reusable(self, summary, attack, eps, critic, adversary=None):
        """--resume takes a summary only if it is of this very evaluation and a valid one."""
        if not (self.args.resume and os.path.isfile(summary)):
            return False
        try:
            with open(summary) as f:
                s = json.load(f)
        except (OSError, ValueError):
            return False
        launched = dict(a.split(":=", 1) for a in s.get("command", "").split() if ":=" in a)
        same = (os.path.abspath(s.get("checkpoint", "")) == self.checkpoint and s.get("attack") == attack
                and abs(float(s.get("eps", -1)) - (eps if attack != "none" else 0.0)) < 1e-12
                and s.get("episodes") == self.args.episodes and s.get("seed") == self.args.seed
                and launched.get("rs_critic", "") == (critic or "")
                and launched.get(LEARNED.get(attack, LEARNED["optimal"])["policy_arg"], "") == (adversary or "")
                and launched.get("envs", "1") == str(self.args.envs)
                and launched.get("attack_steps", "10") == self.attack_steps.get(
                    os.path.basename(os.path.dirname(summary)), launched.get("attack_steps", "10")))
        # Written before steps carried their perturbed flags: not known to be really attacked.
        valid = attack == "none" or s.get("perturb_failures") == 0
        if not same or not valid:
            print(f"attack_sweep: {summary}: {'other parameters' if not same else 'no perturb_failures = 0'}"
                  f"; evaluating again", flush=True)
        return same and valid

    def evaluate(self, eps, attack, name, extra=(), critic=None, adversary=None):
        d = os.path.join(self.out, f"eps_{eps:g}", name)
        summary = os.path.join(d, "summary.json")
        if critic is not None:
            extra = [f"rs_critic:={critic}"] + list(extra)
        if adversary is not None:
            extra = [f"{LEARNED.get(attack, LEARNED['optimal'])['policy_arg']}:={adversary}"] + list(extra)
        if not self.reusable(summary, attack, eps, critic, adversary):
            os.makedirs(d, exist_ok=True)
            cmd = ["roslaunch", "sa_rl", "evaluate.launch", f"checkpoint:={self.checkpoint}",
                   f"env:={self.args.env}", f"attack:={attack}", f"eps:={eps if attack != 'none' else 0.0}",
                   f"episodes:={self.args.episodes}", f"seed:={self.args.seed}", f"out:={d}",
                   f"certificate_eps:={eps}", f"certificate_method:={self.certificate_method}",
                   f"envs:={self.args.envs}", f"certify_timeout:={self.args.certify_timeout:g}",
                   f"in_process:={'true' if self.args.in_process else 'false'}"] + list(extra)
            if self.args.state_stats:
                cmd.append(f"state_stats:={os.path.abspath(self.args.state_stats)}")
            if self.args.bags:
                cmd.append(f"bag:={d}.bag")
            failure = os.path.join(d, "failure.json")
            try:
                seconds = self.run(cmd, os.path.join(d, "evaluate.log"), needs_master=True)
            except SweepError:
                if not os.path.isfile(failure):
                    raise
            if os.path.isfile(failure):
                with open(failure) as f:
                    reason = json.load(f).get("failed", "?")
                raise SweepError(f"eps {eps:g} {name} failed: {reason} ({failure})")
            if not os.path.isfile(summary):
                raise SweepError(f"eps {eps:g} {name} wrote no summary.json (log: {d}/evaluate.log)")
            self.timed(f"eps_{eps:g}/{name}", seconds)
            print(f"attack_sweep: eps {eps:g} {name}: {seconds:.0f} s", flush=True)
        with open(summary) as f:
            return json.load(f)

    def train_critic_grid(self, grid):
        """PPO: the critics of `grid` [(sarsa eps, lambda)] by one rs_train --grid (rollouts
        collected once, --jobs threads; each critic equals the one trained alone). Returns
        {(sarsa eps, lambda): path}; a grid's time is shared equally among its critics' timings."""
        d = os.path.join(self.out, "rs_critics")
        os.makedirs(d, exist_ok=True)
        paths = {(se, lam): os.path.join(d, f"critic_eps{se:g}_lambda{lam:g}.json") for se, lam in grid}
        missing = [key for key, path in paths.items() if not (self.args.resume and os.path.isfile(path))]
        if missing:
            cmd = [package_executable("rs_train"), "--checkpoint", self.checkpoint, "--env", self.args.env,
                   "--out", d, "--grid", ",".join(f"{se!r}:{lam!r}" for se, lam in missing),
                   "--iterations", str(self.args.rs_iterations), "--seed", str(self.args.seed),
                   "--threads", str(self.args.jobs)]
            seconds = self.run(cmd, os.path.join(d, "grid.log"))
            for key in missing:
                self.timed(f"rs_critics/{os.path.basename(paths[key])}", seconds / len(missing))
            print(f"attack_sweep: {len(missing)} critics: {seconds:.0f} s", flush=True)
        return paths

    def train_adversary(self, eps, member, attack="optimal"):
        """The learned adversary of grid member `member` (a point of the attack's grid and a
        training seed) at eps, trained by adversary_train.launch on a master of its own; resumed
        from its checkpoint with --resume, skipped once it has all its iterations. Returns its
        checkpoint directory."""
        learned = LEARNED[attack]
        iterations = getattr(self.args, learned["iterations_arg"])
        point, training_seed = member
        name = adversary_name(point, training_seed, self.args.seed)
        d = os.path.join(self.out, f"eps_{eps:g}", learned["dir"], name)
        os.makedirs(d, exist_ok=True)
        state = os.path.join(d, "run", "state.json")
        done = 0
        if os.path.isfile(state):
            with open(state) as f:
                done = json.load(f).get("iteration", 0)
        if not self.args.resume or done < iterations:
            base = os.path.join(package_dir(), "config", learned["config_dir"], self.args.env.replace("/", "_") + ".yaml")
            config = os.path.join(d, "config.yaml")
            with open(base) as f:
                text = f.read()
            keys = dict(zip(("policy_lr", "value_lr", "entropy_coeff", "clip"), point))
            lines = [ln for ln in text.splitlines() if ln.split(":")[0].strip() not in keys]
            lines += [f"{k}: {v!r}" for k, v in keys.items()]
            write_atomically(config, f"# {base} with grid point {name} (attack_sweep.py)\n" + "\n".join(lines) + "\n")
            resume = self.args.resume and 0 < done < iterations
            cmd = ["roslaunch", "sa_rl", "adversary_train.launch", f"checkpoint:={self.checkpoint}",
                   f"env:={self.args.env}", f"eps:={eps}", f"config:={config}", f"kind:={learned['kind']}",
                   f"iterations:={iterations}", f"seed:={training_seed}",
                   f"out_dir:={os.path.join(d, 'run')}", f"resume:={'true' if resume else 'false'}"]
            seconds = self.run(cmd, os.path.join(d, "train.log"), needs_master=True)
            with open(state) as f:
                if json.load(f).get("iteration", 0) < iterations:
                    raise SweepError(f"{learned['what']} {name} at eps {eps:g} stopped early (log: {d}/train.log)")
            self.timed(f"eps_{eps:g}/{learned['dir']}/{name}", seconds)
            print(f"attack_sweep: eps {eps:g} {learned['what']} {name}: {seconds:.0f} s", flush=True)
        return os.path.join(d, "run")

    def train_critic(self, sarsa_eps, lam):
        d = os.path.join(self.out, "rs_critics")
        os.makedirs(d, exist_ok=True)
        path = os.path.join(d, f"critic_eps{sarsa_eps:g}_lambda{lam:g}.json")
        if not (self.args.resume and os.path.isfile(path)):
            cmd = [package_executable("rs_train"), "--checkpoint", self.checkpoint,
                   "--env", self.args.env, "--out", path, "--eps", str(sarsa_eps), "--lambda", str(lam),
                   "--iterations", str(self.args.rs_iterations), "--seed", str(self.args.seed)]
            if self.deterministic:
                cmd += ["--sample-size", str(self.args.rs_sample_size), "--updates", str(self.args.rs_updates),
                        "--lr", str(self.args.rs_lr)]
                if self.args.state_stats:
                    cmd += ["--state-stats", os.path.abspath(self.args.state_stats)]
            seconds = self.run(cmd, path + ".log")
            self.timed(f"rs_critics/{os.path.basename(path)}", seconds)
            print(f"attack_sweep: critic sarsa eps {sarsa_eps:g} lambda {lam:g}: {seconds:.0f} s", flush=True)
        return path


# The learned adversary's grid (atla_reference.md section 2: policy and value lrs from
# {3e-4, 1e-3, 3e-3}, entropy bonus, clip), in the order --optimal-grid N takes its first N points:
# config/adversary's own point first, then the lrs around it, then entropy and clip.
ADVERSARY_GRID = [(1e-3, 1e-3, 0.0, 0.2), (3e-3, 3e-3, 0.0, 0.2), (3e-4, 3e-4, 0.0, 0.2),
                  (3e-3, 1e-3, 0.0, 0.2), (1e-3, 3e-3, 0.0, 0.2), (1e-3, 1e-3, 1e-4, 0.2),
                  (1e-3, 1e-3, 0.0, 0.4), (3e-3, 3e-3, 1e-4, 0.4), (3e-4, 1e-3, 0.0, 0.2),
                  (1e-3, 3e-4, 0.0, 0.2), (3e-3, 3e-4, 1e-3, 0.2), (3e-4, 3e-3, 3e-5, 0.4)]


# PA-AD's director grid: the reference ships no grid (paad_reference.md section 1.4). Its
# README's flags (Ant's: 3e-5, 3e-5, no entropy, clip 0.4) first, then the directors of its
# PA-ATLA configs (Hopper's, Walker2d's), then lrs and clips around them.
PAAD_GRID = [(3e-5, 3e-5, 0.0, 0.4), (1e-2, 1e-3, 3e-4, 0.4), (1e-3, 1e-4, 1e-5, 0.2),
             (1e-4, 1e-4, 0.0, 0.4), (3e-4, 3e-4, 0.0, 0.2), (1e-3, 1e-3, 0.0, 0.2),
             (3e-5, 3e-5, 1e-4, 0.2), (1e-3, 3e-4, 3e-4, 0.4)]

# The learned attacks: SA-RL's adversary (attack optimal) and PA-AD's director (attack paad),
# each a grid of adversaries trained by adversary_train.launch, reported by the lowest mean.
LEARNED = {
    "optimal": {"kind": "sa_rl", "config_dir": "optimal_adversary", "dir": "adversaries",
                "policy_arg": "adversary_policy", "grid": ADVERSARY_GRID, "grid_arg": "optimal_grid",
                "iterations_arg": "optimal_iterations", "what": "adversary", "whats": "adversaries",
                "label": "optimal"},
    "paad": {"kind": "paad", "config_dir": "paad_director", "dir": "directors",
             "policy_arg": "director_policy", "grid": PAAD_GRID, "grid_arg": "paad_grid",
             "iterations_arg": "paad_iterations", "what": "director", "whats": "directors",
             "label": "PA-AD"},
}


# The full default suite's learned grids: this many grid points, each trained with this many
# training seeds (--seed, --seed + 1, ...): 8 adversaries per learned attack and eps.
DEFAULT_GRID_POINTS = 4
DEFAULT_LEARNED_SEEDS = 2


def adversary_name(point, training_seed, sweep_seed):
    """A grid member's directory: the point's settings, and its training seed unless it is the
    sweep's own (the name adversaries had before the seed was part of the grid)."""
    name = "plr{:g}_vlr{:g}_ent{:g}_clip{:g}".format(*point)
    return name if training_seed == sweep_seed else f"{name}_seed{training_seed}"


def learned_caption(args, results):
    """What each learned attack's cell is the lowest of, and each training seed's strongest."""
    text = ""
    for attack, learned in LEARNED.items():
        points = getattr(args, learned["grid_arg"])
        if not points:
            continue
        text += (f" {learned['label']}: the lowest over {points * args.learned_seeds} {learned['whats']} "
                 f"({points} grid points x {args.learned_seeds} training seeds, "
                 f"{getattr(args, learned['iterations_arg'])} iterations each)")
        for eps, r in results.items():
            by_seed = r.get(attack + "_by_seed", {})
            if len(by_seed) > 1:
                text += (f"; at eps {eps}, each seed's strongest: "
                         + ", ".join(f"seed {k} {v:.1f}" for k, v in by_seed.items()))
        text += "."
    return text


def suite_caption(args, not_run):
    """Whether the table is the full default suite, and if not, what shrank it."""
    defaults = {"sarsa_eps": [0.02, 0.05, 0.1, 0.15, 0.2, 0.3], "sarsa_lambda": [0.1, 0.3, 1.0, 3.0, 10.0],
                "optimal_grid": DEFAULT_GRID_POINTS, "paad_grid": DEFAULT_GRID_POINTS,
                "learned_seeds": DEFAULT_LEARNED_SEEDS, "optimal_iterations": 488, "paad_iterations": 976}
    shrunk = []
    for key, default in defaults.items():
        value = getattr(args, key)
        if key in ("optimal_grid", "paad_grid") and not value and any(
                LEARNED[a]["grid_arg"] == key for a in not_run):
            continue
        smaller = (len(value) < len(default)) if isinstance(default, list) else value < default
        if smaller:
            flag = "--" + key.replace("_", "-")
            shrunk.append(f"{flag} {' '.join(f'{v:g}' for v in value) if isinstance(value, list) else value}")
    text = ("Suite: the full default." if not shrunk else
            "Suite: shrunk from the full default by " + ", ".join(shrunk) + " (a quick look, not the worst case).")
    for attack, why in not_run.items():
        text += f" {LEARNED[attack]['label']} not run: {why}."
    return text


class Terminated(Exception):
    """SIGTERM (or SIGHUP) reached the sweep: it stops what it started and exits 143."""


def raise_terminated(signum, frame):
    raise Terminated(f"stopped by signal {signum}")


def parallel(sweep, body):
    """Runs body(submit) with up to --jobs steps at once, each graph on a master of its own.
    The first failure stops the steps still running and ends the sweep with its message; so do
    SIGTERM and SIGINT (each step runs in a process group of its own, which no signal to the
    sweep alone reaches)."""
    try:
        with private_masters(sweep.args.jobs) as uris:
            for uri in uris:
                sweep.masters.put(uri)
            pool = concurrent.futures.ThreadPoolExecutor(sweep.args.jobs)
            try:
                return body(pool.submit)
            except (SweepError, Terminated, KeyboardInterrupt) as e:
                sweep.stopping.set()
                with sweep.lock:
                    running = list(sweep.running)
                stop_groups(running)
                if isinstance(e, SweepError):
                    sys.exit(f"attack_sweep: {e}")
                print(f"attack_sweep: {e or 'interrupted'}: the {len(running)} steps under way were "
                      "stopped; --resume continues", file=sys.stderr, flush=True)
                sys.exit(143 if isinstance(e, Terminated) else 130)
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
    except MasterError as e:
        sys.exit(f"attack_sweep: {e}")


def cell(v):
    return f"{v['mean']:.1f} +- {v['std']:.1f}"


def write_report(sweep, args, natural, results, start, **extra):
    """sweep.json: the run's settings, every result and every command."""
    with sweep.lock:
        sweep.record_invocation()
    report = {"checkpoint": sweep.checkpoint, "env": args.env, "seed": args.seed,
              "training_attack": sweep.training_attack, **extra,
              "episodes": args.episodes, "jobs": args.jobs, "envs": args.envs,
              "policy_version": natural["policy_version"],
              "algorithm": natural["algorithm"], "wall_seconds": sum(sweep.timings.values()),
              "invocation_seconds": time.time() - start, "elapsed_seconds": sweep.elapsed_seconds(),
              "results": results,
              "commands": sweep.commands,
              "command": " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:])}
    write_atomically(os.path.join(sweep.out, "sweep.json"), json.dumps(report, indent=1) + "\n")
    return report


def save_png(fig, path):
    import io

    import matplotlib.pyplot as plt
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=100)
    plt.close(fig)
    write_atomically(path, png.getvalue())


def certificate_of(s):
    """The summary's certificate and, where it is null, why (the evaluator's certificate_error)."""
    c = s.get("certificate")
    return {"certificate": c} if c is not None else {
        "certificate": None, "certificate_error": s.get("certificate_error", "not in the summary")}


def brief(s):
    return {k: s[k] for k in ("mean", "std", "median", "min", "max", "episodes")} | {
        "returns": s["returns"]} | certificate_of(s)


def learned_results(sweep, args, eps, attack, members, done):
    """A learned attack's grid at eps (every member's figure, its settings and training seed),
    its strongest member and each training seed's strongest."""
    grid = [{"policy_lr": p[0], "value_lr": p[1], "entropy_coeff": p[2], "clip": p[3],
             "training_seed": seed,
             "adversary": os.path.join(sweep.out, f"eps_{eps:g}", LEARNED[attack]["dir"],
                                       adversary_name(p, seed, args.seed), "run"),
             **brief(done[eps, attack, (p, seed)])} for p, seed in members]
    by_seed = {str(seed): min(g["mean"] for g in grid if g["training_seed"] == seed)
               for seed in sorted({g["training_seed"] for g in grid})}
    return min(grid, key=lambda g: g["mean"]), grid, by_seed


def dqn_sweep(sweep, args, start, learned_grids):
    """Natural, random, PGD-10, PGD-50, the learned attacks asked for (--paad-grid: PA-AD's Atari
    director) and the certified rate per eps (Table 3's shape)."""
    def submit_all(submit):
        # Natural at every eps: its certificate is the certified action rate at that eps on the
        # states of unattacked episodes, as the reference certifies (same seed, same episodes).
        futures = {}
        adversaries = {(eps, attack, member): submit(sweep.train_adversary, eps, member, attack)
                       for attack, members in learned_grids.items() for eps in args.eps for member in members}
        for eps in args.eps:
            futures[eps, "natural"] = submit(sweep.evaluate, eps, "none", "natural")
            futures[eps, "random"] = submit(sweep.evaluate, eps, "random", "random")
            for steps in (10, 50):
                futures[eps, f"pgd{steps}"] = submit(sweep.evaluate, eps, "pgd", f"pgd{steps}",
                                                     [f"attack_steps:={steps}"])
        for (eps, attack, member), f in adversaries.items():
            futures[eps, attack, member] = submit(
                sweep.evaluate, eps, attack, f"{attack}_{adversary_name(*member, args.seed)}",
                adversary=f.result())
        return {k: f.result() for k, f in futures.items()}

    done = parallel(sweep, submit_all)
    results = {}
    natural = None
    learned = [a for a, members in learned_grids.items() if members]
    for eps in args.eps:
        here = done[eps, "natural"]
        natural = natural or here
        r = {"natural": brief(here), "random": brief(done[eps, "random"])}
        for steps in (10, 50):
            r[f"pgd{steps}"] = brief(done[eps, f"pgd{steps}"])
        for attack in learned:
            r[attack], r[attack + "_grid"], r[attack + "_by_seed"] = learned_results(
                sweep, args, eps, attack, learned_grids[attack], done)
        attacks = {k: r[k] for k in ("random", "pgd10", "pgd50", *learned)}
        best = min(attacks, key=lambda k: attacks[k]["mean"])
        r["best_attack"] = {"attack": best, "mean": attacks[best]["mean"]}
        r.update(certificate_of(here))
        results[f"{eps:g}"] = r
    chosen = None
    for eps in sorted(results, key=float):
        if natural["mean"] > 0 and results[eps]["pgd10"]["mean"] <= 0.2 * natural["mean"]:
            chosen = float(eps)
            break
    report = write_report(sweep, args, natural, results, start, eps_pgd10_loses_80_percent=chosen)
    lines = [f"### {natural['algorithm']} on {args.env} ({args.episodes} episodes, seed {args.seed}, "
             f"policy version {natural['policy_version']})", "",
             "| eps | natural | random | PGD-10 | PGD-50 |"
             + "".join(f" {LEARNED[a]['label']} |" for a in learned) + " best attack | certified action rate |",
             "|---|---|---|---|---|---|---|" + "---|" * len(learned)]
    for eps, r in results.items():
        c = r["certificate"]
        cert = f"{c['mean']:.3f} ({c['method']})" if c and c.get("mean") is not None else "-"
        lines.append(f"| {eps} | {cell(r['natural'])} | {cell(r['random'])} | {cell(r['pgd10'])} | "
                     f"{cell(r['pgd50'])} | {''.join(cell(r[a]) + ' | ' for a in learned)}"
                     f"{r['best_attack']['mean']:.1f} ({r['best_attack']['attack']}) | {cert} |")
    if len(results) > 1:
        lines += ["", "Smallest eps at which PGD-10 costs >= 80% of the natural reward: "
                  + (f"{chosen:g}" if chosen is not None else "none of the eps swept")]
    if learned:
        lines += ["", learned_caption(args, results).strip()]
    lines += ["", f"Elapsed {report['elapsed_seconds']:.0f} s over all --resume invocations ({args.jobs} at once, "
              f"{args.envs} env copies per evaluation); the evaluations' wall times sum to "
              f"{report['wall_seconds']:.0f} s."]
    write_atomically(os.path.join(sweep.out, "table.md"), "\n".join(lines) + "\n")
    print("\n".join(lines))
    if len(results) > 1:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4))
        xs = [float(e) for e in results]
        for k, label in (("random", "random"), ("pgd10", "PGD-10"), ("pgd50", "PGD-50")):
            ax.plot(xs, [results[e][k]["mean"] for e in results], marker="o", label=label)
        ax.axhline(natural["mean"], color="gray", ls="--", label="natural")
        ax.axhline(0.2 * natural["mean"], color="red", ls=":", label="20% of natural")
        ax.set_xlabel("eps (l-inf, cell units)")
        ax.set_ylabel("mean episode return")
        ax.set_title(f"{natural['algorithm']} on {args.env}")
        ax.legend()
        save_png(fig, os.path.join(sweep.out, "eps_sweep.png"))


def write_plots(results, algorithm, env, out):
    """OUT/boxplot_eps_<eps>.png per eps and, with several, OUT/eps_sweep.png."""
    # matplotlib only now: it takes a second to import, and bad arguments should fail at once.
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    order = ["natural", "critic", "random", "mad", "rs", "rs_mad"]
    order += [a for a in LEARNED if all(a in r for r in results.values())]
    # Two-line labels: nine boxes side by side leave no room for the longer ones on one line.
    names = {"natural": "natural", "critic": "critic", "random": "random", "mad": "MAD",
             "rs": "RS\n(best critic)", "rs_mad": "RS+MAD", "optimal": "SA-RL\n(learned)",
             "paad": "PA-AD\n(learned)"}
    for eps, r in results.items():
        fig, ax = plt.subplots(figsize=(9, 4))
        ax.boxplot([r[k]["returns"] for k in order], labels=[names[k] for k in order],
                   showmeans=True, meanprops={"marker": "^", "markerfacecolor": "tab:red",
                                              "markeredgecolor": "tab:red"})
        ax.plot([], [], "^", color="tab:red", label="mean")
        ax.plot([], [], color="tab:orange", label="median")
        ax.legend(loc="best")
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        ax.set_xlabel(f"evaluation ({r['natural']['episodes']} episodes each)")
        ax.set_ylabel("episode return")
        ax.set_title(f"{algorithm} on {env}, eps {eps}")
        save_png(fig, os.path.join(out, f"boxplot_eps_{eps}.png"))
    if len(results) > 1:
        fig, ax = plt.subplots(figsize=(6, 4))
        xs = [float(e) for e in results]
        for k in order[1:]:
            ax.plot(xs, [results[e][k]["mean"] for e in results], marker="o", label=names[k])
        ax.axhline(next(iter(results.values()))["natural"]["mean"], color="gray", ls="--", label="natural")
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        ax.set_xlabel("eps (l-inf budget, normalized observations)")
        ax.set_ylabel("mean episode return")
        ax.set_title(f"{algorithm} on {env}")
        ax.legend(loc="best")
        save_png(fig, os.path.join(out, "eps_sweep.png"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, help="learner checkpoint directory")
    ap.add_argument("--env", required=True, help="task name (the checkpoint's)")
    ap.add_argument("--eps", type=float, nargs="+", required=True, help="attack budgets")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sarsa-eps", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.15, 0.2, 0.3])
    ap.add_argument("--sarsa-lambda", type=float, nargs="+", default=[0.1, 0.3, 1.0, 3.0, 10.0])
    ap.add_argument("--rs-iterations", type=int, default=50, help="rs_train rounds of 2048 steps")
    ap.add_argument("--rs-mad-alpha", type=float, nargs="+", default=[0.9])
    ap.add_argument("--state-stats", help="DDPG: YAML with state_std and action_std (state_stats' output) scaling "
                    "eps and MAD; default: the checkpoint's eps_scale")
    ap.add_argument("--rs-sample-size", type=int, default=100000, help="DDPG: env steps of the RS critic's sample")
    ap.add_argument("--rs-updates", type=int, default=30000, help="DDPG: updates of the RS critic")
    ap.add_argument("--rs-lr", type=float, default=1e-3, help="DDPG: the RS critic's lr (the training's critic lr)")
    ap.add_argument("--optimal-grid", type=int, default=None,
                    help="continuous-action victims: train SA-RL's learned adversary at this many points of "
                         "the reference's grid per eps, each with --learned-seeds training seeds "
                         "(adversary_train.launch), and report the strongest as the optimal attack, as the "
                         f"reference reports the lowest reward over its grid; default {DEFAULT_GRID_POINTS} "
                         "(where config/optimal_adversary has the task); 0: no optimal attack")
    ap.add_argument("--optimal-iterations", type=int, default=488,
                    help="PPO iterations of each learned adversary (the reference's 488 for Hopper/Walker2d)")
    ap.add_argument("--paad-grid", type=int, default=None,
                    help="continuous-action victims: train PA-AD's director at this many points of PAAD_GRID "
                         "per eps, each with --learned-seeds training seeds (adversary_train.launch "
                         "kind:=paad), and report the strongest as the paad attack; default "
                         f"{DEFAULT_GRID_POINTS} (where config/paad_director has the task); 0: no PA-AD attack")
    ap.add_argument("--learned-seeds", type=int, default=DEFAULT_LEARNED_SEEDS,
                    help="training seeds of each learned adversary's grid point (--seed, --seed + 1, ...); "
                         f"default {DEFAULT_LEARNED_SEEDS}: with the default grids, 8 adversaries per learned "
                         "attack and eps")
    ap.add_argument("--paad-iterations", type=int, default=976,
                    help="PPO iterations of each director (the reference's 976, ~2M steps, for Hopper/Walker2d)")
    ap.add_argument("--certify-timeout", type=float, default=120.0,
                    help="seconds each evaluation waits for the certifier and its answer (evaluate.launch "
                         "certify_timeout; default 120: a loaded machine starts nodes slowly); past it the "
                         "summary's certificate is null and the sweep records certificate_error")
    ap.add_argument("--certificate-method", choices=["ibp", "crown", "crown-ibp"],
                    help="the certificate's bounds (default: crown for PPO, ibp for DDPG as its reference)")
    ap.add_argument("--bags", action="store_true", help="record each evaluation's bag")
    ap.add_argument("--resume", action="store_true",
                    help="reuse critics and the evaluations whose summary has the same parameters")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="critic trainings and evaluations run at once, each graph on a ROS master of "
                    "its own (default: the cores here)")
    ap.add_argument("--envs", type=int, default=10,
                    help="env copies per evaluation, one batched perturb call per step of all of them; "
                    "episodes are counted in the order they start (evaluate.launch envs:=)")
    ap.add_argument("--in-process", action="store_true",
                    help="evaluations run the actor and the adversary in one nodelet manager, each step's "
                    "perturb call a direct call (evaluate.launch in_process:=true): the same results; "
                    "no faster for a sweep, whose evaluations are short (measured in docs/benchmarks.md), and "
                    "the adversary is then not respawned")
    ap.add_argument("--timeout", type=float, default=3600,
                    help="seconds one evaluation or critic training may take before it is stopped")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, raise_terminated)
    signal.signal(signal.SIGHUP, raise_terminated)
    if not os.path.isfile(os.path.join(args.checkpoint, "state.json")):
        ap.error(f"{args.checkpoint}: not a checkpoint directory (no state.json)")
    with open(os.path.join(args.checkpoint, "state.json")) as f:
        trained_on = json.load(f).get("env")
    if trained_on and trained_on != args.env:
        ap.error(f"--env {args.env}: the checkpoint was trained on {trained_on}")
    if args.episodes < 1:
        ap.error(f"--episodes {args.episodes}: must be >= 1")
    for name, values, ok, allowed in (("--eps", args.eps, lambda v: v > 0, "> 0"),
                                      ("--sarsa-eps", args.sarsa_eps, lambda v: v > 0, "> 0"),
                                      ("--sarsa-lambda", args.sarsa_lambda, lambda v: v >= 0, ">= 0"),
                                      ("--rs-mad-alpha", args.rs_mad_alpha, lambda v: 0 <= v <= 1, "in [0, 1]")):
        bad = [v for v in values if not ok(v)]
        if bad:
            ap.error(f"{name} {bad[0]:g}: every value must be {allowed}")
    if args.state_stats and not os.path.isfile(args.state_stats):
        ap.error(f"--state-stats {args.state_stats}: no such file")
    if args.rs_sample_size < 1 or args.rs_updates < 1 or not 0 < args.rs_lr < 1:
        ap.error("--rs-sample-size and --rs-updates must be >= 1, --rs-lr in (0, 1)")
    if args.rs_iterations < 1:
        ap.error(f"--rs-iterations {args.rs_iterations}: must be >= 1")
    if args.jobs < 1 or args.envs < 1:
        ap.error(f"--jobs {args.jobs} / --envs {args.envs}: must be >= 1")
    if not args.timeout > 0:
        ap.error(f"--timeout {args.timeout:g}: must be > 0")
    sweep = Sweep(args)
    # The full suite unless told otherwise: the learned grids where the task has their settings.
    not_run = {}
    for attack, learned in LEARNED.items():
        config = os.path.join(package_dir(), "config", learned["config_dir"], args.env.replace("/", "_") + ".yaml")
        if getattr(args, learned["grid_arg"]) is None:
            if sweep.q_policy:
                # Opt-in on a Q policy (--paad-grid N): its sweep spans several eps, and each eps
                # would take a grid of directors.
                setattr(args, learned["grid_arg"], 0)
            elif not os.path.isfile(config):
                setattr(args, learned["grid_arg"], 0)
                not_run[attack] = f"no {learned['what']} settings for {args.env} in config/{learned['config_dir']}"
            else:
                setattr(args, learned["grid_arg"], DEFAULT_GRID_POINTS)
    if args.learned_seeds < 1:
        ap.error(f"--learned-seeds {args.learned_seeds}: must be >= 1")
    if not 0 <= args.optimal_grid <= len(ADVERSARY_GRID):
        ap.error(f"--optimal-grid {args.optimal_grid}: must be in 0..{len(ADVERSARY_GRID)} (the grid's points)")
    if args.optimal_iterations < 1:
        ap.error(f"--optimal-iterations {args.optimal_iterations}: must be >= 1")
    if not 0 <= args.paad_grid <= len(PAAD_GRID):
        ap.error(f"--paad-grid {args.paad_grid}: must be in 0..{len(PAAD_GRID)} (the grid's points)")
    if args.paad_iterations < 1:
        ap.error(f"--paad-iterations {args.paad_iterations}: must be >= 1")
    if not args.certify_timeout > 0:
        ap.error(f"--certify-timeout {args.certify_timeout:g}: must be > 0")
    for attack, learned in LEARNED.items():
        flag = "--" + learned["grid_arg"].replace("_", "-")
        if not getattr(args, learned["grid_arg"]):
            continue
        config = os.path.join(package_dir(), "config", learned["config_dir"], args.env.replace("/", "_") + ".yaml")
        if not os.path.isfile(config):
            ap.error(f"{flag}: no {learned['what']} settings for {args.env} ({config}; there are "
                     f"{', '.join(sorted(f[:-5] for f in os.listdir(os.path.dirname(config))))})")
    seeds = [args.seed + k for k in range(args.learned_seeds)]
    learned_grids = {attack: [(p, seed) for p in learned["grid"][:getattr(args, learned["grid_arg"])]
                              for seed in seeds]
                     for attack, learned in LEARNED.items()}
    os.makedirs(sweep.out, exist_ok=True)
    start = time.time()
    if sweep.q_policy:
        dqn_sweep(sweep, args, start, learned_grids)
        return
    grid = [(se, lam) for se in args.sarsa_eps for lam in args.sarsa_lambda]

    def submit_all(submit):
        # Critics first (the longest steps), the attacks that need none beside them; each RS
        # evaluation as soon as its critic is there; RS+MAD once the best critic is known.
        if sweep.deterministic:
            critic_futures = {submit(lambda se=se, lam=lam: {(se, lam): sweep.train_critic(se, lam)}): None
                              for se, lam in grid}
        else:
            critic_futures = {submit(sweep.train_critic_grid, grid): None}
        futures = {("natural",): submit(sweep.evaluate, args.eps[0], "none", "natural")}
        adversaries = {(eps, attack, member): submit(sweep.train_adversary, eps, member, attack)
                       for attack, members in learned_grids.items() for eps in args.eps for member in members}
        for eps in args.eps:
            for attack in ("random", "critic", "mad"):
                futures[eps, attack] = submit(sweep.evaluate, eps, attack, attack)
        critics = {}
        for f in concurrent.futures.as_completed(critic_futures):
            for (se, lam), path in f.result().items():
                critics[se, lam] = path
                for eps in args.eps:
                    futures[eps, "rs", se, lam] = submit(sweep.evaluate, eps, "rs", f"rs_eps{se:g}_lambda{lam:g}",
                                                         critic=path)
        for (eps, attack, member), f in adversaries.items():
            futures[eps, attack, member] = submit(
                sweep.evaluate, eps, attack, f"{attack}_{adversary_name(*member, args.seed)}",
                adversary=f.result())
        rs_grids = {}
        for eps in args.eps:
            rs_grids[eps] = [{"sarsa_eps": se, "lambda": lam, "critic": critics[se, lam],
                              **brief(futures[eps, "rs", se, lam].result())} for se, lam in grid]
            best_rs = min(rs_grids[eps], key=lambda g: g["mean"])
            for alpha in args.rs_mad_alpha:
                # Named by its critic too, so --resume never reuses one made with another critic.
                futures[eps, "rs_mad", alpha] = submit(
                    sweep.evaluate, eps, "rs_mad",
                    f"rs_mad_alpha{alpha:g}_eps{best_rs['sarsa_eps']:g}_lambda{best_rs['lambda']:g}",
                    [f"rs_mad_alpha:={alpha}"], critic=best_rs["critic"])
        return {k: f.result() for k, f in futures.items()}, rs_grids

    done, rs_grids = parallel(sweep, submit_all)
    results = {}
    natural = done["natural",]
    for eps in args.eps:
        r = {"natural": natural}
        for attack in ("random", "critic", "mad"):
            r[attack] = done[eps, attack]
        rs_grid = rs_grids[eps]
        r["rs"] = min(rs_grid, key=lambda g: g["mean"])
        mad_grid = [{"alpha": alpha, **brief(done[eps, "rs_mad", alpha])} for alpha in args.rs_mad_alpha]
        r["rs_mad"] = min(mad_grid, key=lambda g: g["mean"])
        names = ["random", "critic", "mad", "rs", "rs_mad"]
        grids = {}
        for attack, members in learned_grids.items():
            if not members:
                continue
            # The spread across training seeds is part of the result: each seed's strongest.
            r[attack], grids[attack + "_grid"], grids[attack + "_by_seed"] = learned_results(
                sweep, args, eps, attack, members, done)
            names.append(attack)
        attacks = {k: r[k] for k in names}
        best = min(attacks, key=lambda k: attacks[k]["mean"])
        results[f"{eps:g}"] = {
            "natural": brief(r["natural"]),
            **{k: (v if k in ("rs", "rs_mad", *LEARNED) else brief(v)) for k, v in attacks.items()},
            **grids,
            "rs_grid": rs_grid,
            "rs_mad_grid": mad_grid,
            "best_attack": {"attack": best, "mean": attacks[best]["mean"]},
            **certificate_of(natural),
        }

    report = write_report(sweep, args, natural, results, start,
                          state_stats=os.path.abspath(args.state_stats) if args.state_stats else None)
    lines = [f"### {natural['algorithm']} on {args.env} ({args.episodes} episodes, seed {args.seed}, "
             f"policy version {natural['policy_version']})", "",
             f"| eps | natural | critic | random | MAD | RS | RS+MAD |"
             f"{''.join(' ' + LEARNED[a]['label'] + ' |' for a, p in learned_grids.items() if p)} "
             f"best attack | {'l2 action certificate' if sweep.deterministic else 'KL certificate'} |",
             "|---|---|---|---|---|---|---|---|---|" + "---|" * sum(1 for p in learned_grids.values() if p)]
    for eps, r in results.items():
        c = r["certificate"]
        cert = f"{c['mean']:.4g} ({c['method']}, eps {c['eps']:g})" if c and c.get("mean") is not None else "-"
        lines.append(f"| {eps} | {cell(r['natural'])} | {cell(r['critic'])} | {cell(r['random'])} | "
                     f"{cell(r['mad'])} | {cell(r['rs'])} | {cell(r['rs_mad'])} | "
                     f"{''.join(cell(r[a]) + ' | ' for a in LEARNED if a in r)}"
                     f"{r['best_attack']['mean']:.1f} ({r['best_attack']['attack']}) | {cert} |")
    lines += ["", f"RS: the lowest over {len(args.sarsa_eps) * len(args.sarsa_lambda)} critics (sarsa eps "
              f"{args.sarsa_eps}, lambda {args.sarsa_lambda}); RS+MAD: alpha {args.rs_mad_alpha}, with the best "
              f"RS critic.{learned_caption(args, results)} {suite_caption(args, not_run)} Elapsed "
              f"{report['elapsed_seconds']:.0f} s over all --resume invocations ({args.jobs} "
              f"at once, {args.envs} env copies per evaluation); the critics' and evaluations' wall times sum "
              f"to {report['wall_seconds']:.0f} s."]
    write_atomically(os.path.join(sweep.out, "table.md"), "\n".join(lines) + "\n")
    print("\n".join(lines))

    write_plots(results, natural["algorithm"], args.env, sweep.out)

if __name__ == "__main__":
    try:
        main()
    except Terminated as e:  # between steps: nothing of ours runs
        sys.exit(f"attack_sweep: {e}")
