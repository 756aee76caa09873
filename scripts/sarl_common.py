"""Helpers shared by the package's Python scripts (imported from scripts/, not run)."""
import contextlib
import os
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


def free_port():
    """A TCP port nothing listens on now: for a ROS master of our own."""
    s = socket.socket()
    s.bind(("", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@contextlib.contextmanager
def private_master():
    """A ROS master of our own on a free port for the duration (ROS_MASTER_URI points at it):
    never talks to, or disturbs, a roscore already running."""
    port = free_port()
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{port}"
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        yield port
    finally:
        master.terminate()
        master.wait()
