#!/usr/bin/env python3
"""A graph's key file (docs/graph.md, "Authentication"), as the nodes make and read it.

  ./sarl key            the default key of the graph of $ROS_MASTER_URI
                        ($ROS_HOME/sa_rl/keys/<host>_<port>.key): created if absent; prints its path
  ./sarl key PATH       a new key at PATH (refused if PATH exists: a key is never overwritten)
  graph_key.py --reuse PATH
                        PATH made if absent, else kept; prints PATH (for a launch file's
                        <param name="auth_key_file" command="..."/>: several nodes, one key)

A key is 32 random bytes as 64 hex digits on one line, in a file only its owner may read or
write (mode 600), written to a private temporary file and linked into place, as
src/common/auth.cpp does. Give every host of a graph a copy (scp -p) and auth_key_file:=PATH.
Exit status 0, or 2 with the reason.
"""
import os
import re
import secrets
import stat
import sys


def ros_home():
    return os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros")


def default_key_path(master_uri, ros_home):
    """ros/auth.cpp's default_auth_key_path: <ros_home>/sa_rl/keys/<host>_<port>.key."""
    name = master_uri.split("://", 1)[-1].rstrip("/")
    name = re.sub(r"[^A-Za-z0-9.\-]", "_", name) or "default"
    return os.path.join(ros_home, "sa_rl", "keys", name + ".key")


def load_key(path):
    """The key's 32 bytes; ValueError naming the file if missing, open to others or malformed."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ValueError(f"auth key {path}: no such file (the nodes create it on first use; give "
                         "--key-file for a graph of another host)")
    if mode & 0o077:
        raise ValueError(f"auth key {path}: mode {stat.S_IMODE(mode):03o} lets others read or "
                         f"write it; expected 600 (chmod 600 {path})")
    with open(path) as f:
        line = f.readline().strip()
    if not re.fullmatch(r"[0-9a-fA-F]{64}", line):
        raise ValueError(f"auth key {path}: expected 64 hex digits on its first line")
    return bytes.fromhex(line)


def create_key(path, reuse=False):
    """A new key at `path`; FileExistsError if it exists, unless `reuse` (then it is loaded)."""
    if os.path.exists(path):
        if reuse:
            return load_key(path)
        raise FileExistsError(f"auth key {path}: exists already (a key is never overwritten)")
    folder = os.path.dirname(path)
    if folder and not os.path.isdir(folder):
        os.makedirs(folder, mode=0o700)
    tmp = f"{path}.tmp.{os.getpid()}"
    key = secrets.token_bytes(32)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
    try:
        os.write(fd, (key.hex() + "\n").encode())
        os.fsync(fd)
    finally:
        os.close(fd)
    try:
        os.link(tmp, path)  # fails if the name exists: two creators never overwrite each other
    except FileExistsError:
        if reuse:
            return load_key(path)
        raise FileExistsError(f"auth key {path}: exists already (a key is never overwritten)")
    finally:
        os.unlink(tmp)
    return key


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    reuse = bool(argv) and argv[0] == "--reuse"
    if reuse:
        argv = argv[1:]
    if len(argv) > 1 or (argv and argv[0].startswith("-")) or (reuse and not argv):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        if argv:
            path = os.path.abspath(argv[0])
            create_key(path, reuse=reuse)
        else:
            import rosgraph
            path = default_key_path(rosgraph.get_master_uri(), ros_home())
            create_key(path, reuse=True)
    except (OSError, ValueError) as e:
        print(f"graph_key: {e}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
