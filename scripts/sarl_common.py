"""Helpers shared by the package's Python scripts (imported from scripts/, not run)."""
import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid

# A background job of a non-interactive shell (a reproduce script's `cmd &`) starts with SIGINT
# ignored, and an ignored signal stays ignored across exec: every step started from here would
# ignore the SIGINT that stop_group sends it (rs_train; roslaunch, whose nodes the SIGKILL after
# the deadline then orphans in their own sessions). A handled signal is reset to the default
# across exec, so handling it here gives the steps the default back.
if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# roslaunch sends its nodes SIGINT, SIGTERM 15 s later and SIGKILL 2 s after that: stop_group
# waits longer than that for a graph to stop on its own before it kills what is left.
STOP_SECONDS = 20.0
# The environment variable naming the step a process belongs to (see run_with_deadline).
STEP_VARIABLE = "SA_RL_STEP"


# state.json's policy_kind (the registry's PolicyKind, algorithms/policy.h) -> the family's name.
FAMILY_OF_KIND = {"gaussian": "ppo", "recurrent_gaussian": "ppo", "deterministic": "ddpg",
                  "q_network": "dqn"}


def policy_family(algorithm, policy_kind=None):
    """The kind of policy a checkpoint holds: "dqn" (a greedy Q network), "ddpg" (a deterministic
    actor and its critic Q(s, a)) or "ppo" (a Gaussian policy and V(s)). From state.json's
    policy_kind when it has one; a checkpoint from before it existed, by its algorithm's name
    (the registry's run names: dqn, adv_dqn, sa_dqn_*; ddpg, sa_ddpg_*; the rest Gaussian)."""
    if policy_kind is not None:
        if policy_kind not in FAMILY_OF_KIND:
            raise ValueError(f"policy_kind {policy_kind!r}: expected one of {sorted(FAMILY_OF_KIND)}")
        return FAMILY_OF_KIND[policy_kind]
    return "dqn" if "dqn" in algorithm else "ddpg" if "ddpg" in algorithm else "ppo"


def write_atomically(path, data):
    """Writes `data` (str or bytes) to `path` through a temporary file and a rename."""
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), prefix=".tmp-")
    with os.fdopen(fd, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide results from other users
    os.replace(tmp, path)


def loopback_unless_set(env=os.environ):
    """Nodes and masters bind loopback unless the user chose an address (multi-host use)."""
    if not env.get("ROS_IP") and not env.get("ROS_HOSTNAME"):
        env["ROS_IP"] = "127.0.0.1"
        env["ROS_HOSTNAME"] = "localhost"


def processes_of_step(step):
    """The processes whose environment has STEP_VARIABLE=`step`: a step and all it started, the
    nodes too (roslaunch starts each node in a session of its own but passes the environment on)."""
    entry = f"{STEP_VARIABLE}={step}".encode()
    found = []
    for name in os.listdir("/proc"):
        if not name.isdigit() or int(name) == os.getpid():
            continue
        try:
            with open(f"/proc/{name}/environ", "rb") as f:
                if entry in f.read().split(b"\0"):
                    found.append(int(name))
        except OSError:  # ended meanwhile, or not ours to read
            pass
    return found


def stop_groups(procs, seconds=STOP_SECONDS):
    """Stops each process's group at once: SIGINT (roslaunch shuts its nodes down on it), then,
    for what is still running after `seconds`, SIGKILL to the group and to every process of the
    step (a node roslaunch left behind), said on stderr."""
    for proc in procs:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
    deadline = time.monotonic() + seconds
    for proc in procs:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            print(f"{' '.join(map(str, proc.args))[:200]}: still running {seconds:g} s after SIGINT; killed",
                  file=sys.stderr, flush=True)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        step = getattr(proc, "sa_rl_step", None)
        left = processes_of_step(step) if step else []
        for pid in left:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if left:
            print(f"{' '.join(map(str, proc.args))[:200]}: {len(left)} of its processes outlived it; killed",
                  file=sys.stderr, flush=True)


def stop_group(proc):
    stop_groups([proc])


def run_with_deadline(cmd, out, seconds, env=None, started=None):
    """Runs `cmd` (output to the file `out`, environment `env` or ours) in its own process group;
    returns its exit code, or stops the whole group and raises TimeoutError after `seconds`.
    `started(proc)`, if given, is called with the running process (to stop it from elsewhere).
    The step's processes carry STEP_VARIABLE in their environment, for stop_groups to find."""
    step = uuid.uuid4().hex
    env = dict(os.environ if env is None else env, **{STEP_VARIABLE: step})
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True, env=env)
    proc.sa_rl_step = step
    if started:
        started(proc)
    try:
        return proc.wait(timeout=seconds)
    except subprocess.TimeoutExpired:
        stop_group(proc)
        raise TimeoutError(f"{cmd[0]} did not finish within {seconds:g} s")


def package_executable(name):
    """The package's executable `name` in the sourced workspace (catkin_find: unlike rosrun it
    does not also crawl the source tree, where other build trees may hold copies)."""
    try:
        found = subprocess.run(["catkin_find", "--libexec", "sa_rl", name], capture_output=True,
                               text=True, timeout=30).stdout.split()
    except (OSError, subprocess.TimeoutExpired):
        found = []
    for path in found:
        if os.access(path, os.X_OK):
            return path
    raise FileNotFoundError(f"{name}: not found in the sourced workspace (run through ./sarl run)")


def package_dir():
    """The sa_rl package's directory (config/, launch/, models/) as ROS finds it."""
    try:
        found = subprocess.run(["rospack", "find", "sa_rl"], capture_output=True, text=True,
                               timeout=30).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        found = ""
    if not found or not os.path.isdir(os.path.join(found, "config")):
        raise FileNotFoundError("sa_rl: package not found by rospack (run through ./sarl run)")
    return found


def open_bag(path, tool):
    """The bag at `path` for reading; exits with `tool: ...` saying what is wrong."""
    try:
        import rosbag
    except ImportError:
        sys.exit(f"{tool}: python3-rosbag is missing (use ./sarl run {tool}.py, or install debian-packages.txt)")
    try:
        return rosbag.Bag(path)
    except Exception as e:  # rosbag raises several unrelated types
        sys.exit(f"{tool}: {path}: not a readable bag ({e})")


def free_ports(count):
    """`count` distinct TCP ports nothing listens on now: for ROS masters of our own."""
    sockets = [socket.socket() for _ in range(count)]
    try:
        for s in sockets:
            s.bind(("127.0.0.1", 0))  # all bound at once, so no two are the same
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


def free_port():
    """A TCP port nothing listens on now: for a ROS master of our own."""
    return free_ports(1)[0]


MASTER_START_TIMEOUT = 60.0


class MasterError(RuntimeError):
    """A private master that did not come up."""


def wait_for_master(master, uri, timeout=MASTER_START_TIMEOUT):
    """Returns once the master at `uri` (process `master`) answers; raises MasterError if it
    exits first or stays silent past `timeout`. A roslaunch that found no master there would
    start one of its own, which then fights ours for the port: a loaded machine starts rosmaster
    in seconds, so a fixed pause is not enough."""
    import xmlrpc.client
    deadline = time.monotonic() + timeout
    while True:
        if master.poll() is not None:
            raise MasterError(f"rosmaster for {uri} exited with code {master.returncode} before answering "
                               "(was its port taken?)")
        try:
            code, _, _ = xmlrpc.client.ServerProxy(uri).getPid("/sarl_common")
            if code == 1:
                return
        except (OSError, xmlrpc.client.Error):
            pass
        if time.monotonic() > deadline:
            raise MasterError(f"rosmaster for {uri} did not answer within {timeout:g} s")
        time.sleep(0.1)


@contextlib.contextmanager
def private_masters(count, timeout=MASTER_START_TIMEOUT):
    """`count` ROS masters of our own on free ports for the duration, each answering; yields
    their ROS_MASTER_URIs. They never talk to, or disturb, a roscore already running, nor each
    other: graphs launched against different ones can run side by side with the same node names."""
    loopback_unless_set()
    masters, uris = [], []
    try:
        for port in free_ports(count):
            masters.append(subprocess.Popen(["rosmaster", "--core", "-p", str(port)],
                                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            uris.append(f"http://localhost:{port}")
        for master, uri in zip(masters, uris):
            wait_for_master(master, uri, timeout)
        yield uris
    finally:
        for master in masters:
            master.terminate()
        for master in masters:
            master.wait()


@contextlib.contextmanager
def private_master():
    """One private master for the duration, with ROS_MASTER_URI pointing at it."""
    with private_masters(1) as uris:
        os.environ["ROS_MASTER_URI"] = uris[0]
        yield int(uris[0].rsplit(":", 1)[1])
