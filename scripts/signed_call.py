#!/usr/bin/env python3
"""Call a service of an sa_rl graph by hand, signed with the graph's key.

The nodes refuse a call that is not signed with the graph's key (docs/graph.md, "Authentication"),
so `rosservice call` gets "refused: the request ... is not signed". This is `rosservice call`
with the request signed and the answer's tag checked:

  ./sarl run signed_call.py /learner/save_checkpoint "{path: /tmp/run/snapshot}"
  ./sarl run signed_call.py /perturb "{attack: random, eps: 0.1, batch: 1, observation_size: 2,
                                       observations: [0.0, 1.0]}"

The key is --key-file, else the graph's default: $ROS_HOME/sa_rl/keys/<host>_<port>.key of
$ROS_MASTER_URI (ROS_HOME defaults to ~/.ros), the file the nodes create on first use. It prints
the answer as YAML. Exit status: 0 if the call went through and its answer is signed for this
call, 1 if the answer's tag is wrong, 2 on bad input (no such service, key or request field).
"""
import argparse
import hashlib
import hmac
import io
import os
import struct
import sys
import time
# The catkin devel relay (./sarl run NAME.py) runs this file from elsewhere: find graph_key here.
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from graph_key import default_key_path, load_key, ros_home  # noqa: E402


def tag_of(key, kind, sender, epoch, counter, payload):
    """common/auth.cpp's tag_of: HMAC-SHA256 over length-prefixed kind, sender, then epoch,
    counter and the length-prefixed payload, little-endian 64-bit integers."""
    def field(b):
        return struct.pack("<Q", len(b)) + b
    data = (field(kind.encode()) + field(sender.encode()) + struct.pack("<QQ", epoch, counter) +
            field(payload))
    return hmac.new(key, data, hashlib.sha256).digest()


def payload_of(msg):
    """The message's serialization up to its Auth field (its last), a header's seq (the first
    field, when there is one) as 0."""
    whole, auth = io.BytesIO(), io.BytesIO()
    msg.serialize(whole)
    msg.auth.serialize(auth)
    data = whole.getvalue()
    if getattr(msg, "_has_header", False):
        data = bytes(4) + data[4:]
    return data[:len(data) - len(auth.getvalue())]


def sign(msg, kind, sender, epoch, counter, key):
    msg.auth.sender, msg.auth.epoch, msg.auth.counter, msg.auth.tag = sender, epoch, counter, b""
    msg.auth.tag = tag_of(key, kind, sender, epoch, counter, payload_of(msg))


def answer_is_signed(response, service, request_tag, key):
    a = response.auth
    if len(a.tag) != 32:
        return False
    kind = service + "/response:" + request_tag.hex()
    return hmac.compare_digest(tag_of(key, kind, a.sender, a.epoch, a.counter,
                                      payload_of(response)), bytes(a.tag))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("service", help="the service's name, e.g. /learner/save_checkpoint")
    ap.add_argument("request", nargs="?", default="{}", help="the request as YAML (default {})")
    ap.add_argument("--key-file", default="", help="the graph's key; default: the master's")
    ap.add_argument("--timeout", type=float, default=10.0,
                    help="seconds to wait for the service and for its answer (default 10)")
    args = ap.parse_args(argv)

    import genpy.message
    import rosgraph
    import rospy
    import rosservice
    import yaml

    service = rosgraph.names.resolve_name(args.service, "/")
    try:
        key = load_key(args.key_file or default_key_path(rosgraph.get_master_uri(), ros_home()))
    except ValueError as e:
        print(f"signed_call: {e}", file=sys.stderr)
        return 2
    try:
        cls = rosservice.get_service_class_by_name(service)
    except Exception as e:  # rosservice raises several kinds for an unknown service
        print(f"signed_call: {service}: {e}", file=sys.stderr)
        return 2
    if cls is None or not hasattr(cls._request_class(), "auth"):
        print(f"signed_call: {service} is not a service of an authenticated sa_rl graph",
              file=sys.stderr)
        return 2
    request = cls._request_class()
    try:
        fields = yaml.safe_load(args.request)
        genpy.message.fill_message_args(request, [fields] if fields is not None else [])
    except Exception as e:
        print(f"signed_call: the request for {service}: {e}", file=sys.stderr)
        return 2
    sender = f"/signed_call_{os.getpid()}"
    sign(request, service + "/request", sender, time.time_ns(), 1, key)
    try:
        rospy.wait_for_service(service, timeout=args.timeout)
        response = rospy.ServiceProxy(service, cls)(request)
    except (rospy.ROSException, rospy.ServiceException) as e:
        print(f"signed_call: {service}: {e}", file=sys.stderr)
        return 2
    authentic = answer_is_signed(response, service, bytes(request.auth.tag), key)
    text = genpy.message.strify_message(response)
    cut = text.rfind("\nauth:")  # the last field: its tag is no reading matter
    print(text[:cut] if cut >= 0 else text)
    if not authentic:
        print(f"signed_call: the answer of {service} is not signed for this call with the graph's "
              "key: do not trust it", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
