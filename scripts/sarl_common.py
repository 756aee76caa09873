"""Helpers shared by the package's Python scripts (imported from scripts/, not run)."""
import contextlib
import os
import signal
import socket
import subprocess
import tempfile
import time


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


def run_with_deadline(cmd, out, seconds):
    """Runs `cmd` (output to the file `out`) in its own process group; returns its exit code,
    or stops the whole group (SIGINT, then SIGKILL) and raises TimeoutError after `seconds`."""
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        return proc.wait(timeout=seconds)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)  # roslaunch shuts its nodes down on SIGINT
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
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


def free_port():
    """A TCP port nothing listens on now: for a ROS master of our own."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@contextlib.contextmanager
def private_master():
    """A ROS master of our own on a free port for the duration (ROS_MASTER_URI points at it):
    never talks to, or disturbs, a roscore already running."""
    port = free_port()
    loopback_unless_set()
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{port}"
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        yield port
    finally:
        master.terminate()
        master.wait()
