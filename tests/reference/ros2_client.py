#!/usr/bin/env python3
"""An independent ROS 2 client of the fusion process's `[ros2]` topics: the
PyPI package zenoh-ros2-sdk (rmw_zenoh's conventions in pure Python, not
softmesh code) subscribes to a joint's PoseStamped and WrenchStamped, lists
the ROS graph's topics, and every message received is compared with the
fused state queried over plain Zenoh (`softmesh/<SITE>/fused/<JOINT>/...`,
`?format=json;at=<the message's stamp>`).

The message definitions come from rosbags' ROS 2 Jazzy type store, written
as .msg files for the SDK's registry (it would otherwise clone them from
git); the SDK computes the type hashes of the keys it subscribes to from
them itself.

Usage: python3 ros2_client.py ROUTER_PORT SITE DOMAIN_ID JOINT COUNT
Prints one JSON object per line: {"topics": [[name, [types]], ...]}, then
{"topic", "stamp_ns", "ok", "detail"} per message checked.
Exit codes: 0 every message matches, 1 a mismatch, 2 too few messages,
3 a package missing.
"""

import json
import math
import pathlib
import sys
import tempfile
import threading
import time

try:
    from rosbags.typesys import Stores, get_typestore
    import zenoh_ros2_sdk
    from zenoh_ros2_sdk.message_registry import get_registry
except ImportError as error:  # pragma: no cover - depends on the machine
    print(f"ros2_client.py needs zenoh-ros2-sdk and rosbags ({error})", file=sys.stderr)
    sys.exit(3)

SEPARATOR = "=" * 80 + "\n"
POSE = "geometry_msgs/msg/PoseStamped"
WRENCH = "geometry_msgs/msg/WrenchStamped"


def write_definitions(root, types):
    """Writes each type's .msg file and those of the types it uses."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for top in types:
        text, _ = store.generate_msgdef(top, ros_version=2)
        parts = text.split(SEPARATOR)
        blocks = [(top, parts[0])]
        for part in parts[1:]:
            head, _, body = part.partition("\n")
            package, _, name = head.removeprefix("MSG: ").partition("/")
            blocks.append((f"{package}/msg/{name}", body))
        for full_name, body in blocks:
            package, _, name = full_name.split("/")
            path = pathlib.Path(root, package, "msg", f"{name}.msg")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(body)


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def rotation_of(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def fused_at(session, site, joint, kind, t_ns):
    key = f"softmesh/{site}/fused/{joint}/{kind}?format=json;at={t_ns}"
    for reply in session.get(key, timeout=5.0):
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_string())
    return None


def check_pose(msg, fused, joint):
    problems = []
    if fused["stamp"]["timestamp_ns"] != stamp_ns(msg.header):
        problems.append(f"stamp {stamp_ns(msg.header)} vs {fused['stamp']['timestamp_ns']}")
    if msg.header.frame_id != f"{joint}_base":
        problems.append(f"frame_id {msg.header.frame_id}")
    p = msg.pose.position
    if [p.x, p.y, p.z] != fused["position_m"]:
        problems.append(f"position {[p.x, p.y, p.z]} vs {fused['position_m']}")
    rotation = rotation_of(msg.pose.orientation)
    worst = max(abs(rotation[i][j] - fused["rotation"][i][j]) for i in range(3) for j in range(3))
    if worst > 1e-9:
        problems.append(f"rotation off by {worst}")
    return problems


def check_wrench(msg, fused, joint):
    problems = []
    if fused["stamp"]["timestamp_ns"] != stamp_ns(msg.header):
        problems.append(f"stamp {stamp_ns(msg.header)} vs {fused['stamp']['timestamp_ns']}")
    if msg.header.frame_id != f"{joint}_top":
        problems.append(f"frame_id {msg.header.frame_id}")
    f, t = msg.wrench.force, msg.wrench.torque
    got = [f.x, f.y, f.z, t.x, t.y, t.z]
    want = [0.0, 0.0, fused["force_z_n"], fused["torque_x_nm"], fused["torque_y_nm"], 0.0]
    if got != want:
        problems.append(f"wrench {got} vs {want}")
    return problems


def main():
    port, site, domain, joint, count = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
    definitions = tempfile.mkdtemp(prefix="softmesh-ros2-msgs-")
    write_definitions(definitions, [POSE, WRENCH])
    get_registry(definitions)
    received = {POSE: [], WRENCH: []}
    lock = threading.Lock()

    def keep(kind):
        def callback(msg):
            with lock:
                received[kind].append(msg)
        return callback

    namespace = f"/softmesh/{site}/{joint}"
    subscribers = [
        zenoh_ros2_sdk.ROS2Subscriber(
            topic=f"{namespace}/pose", msg_type=POSE, callback=keep(POSE),
            domain_id=domain, router_ip="127.0.0.1", router_port=int(port)),
        zenoh_ros2_sdk.ROS2Subscriber(
            topic=f"{namespace}/wrench", msg_type=WRENCH, callback=keep(WRENCH),
            domain_id=domain, router_ip="127.0.0.1", router_port=int(port)),
    ]
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        with lock:
            if all(len(v) >= count for v in received.values()):
                break
        time.sleep(0.05)
    topics = zenoh_ros2_sdk.get_topic_names_and_types(
        domain_id=domain, router_ip="127.0.0.1", router_port=int(port), timeout=2.0)
    print(json.dumps({"topics": [[name, types] for name, types in topics]}), flush=True)
    for subscriber in subscribers:
        subscriber.close()
    with lock:
        taken = {k: list(v[:count]) for k, v in received.items()}
    if any(len(v) < count for v in taken.values()):
        print(f"too few messages: {[(k, len(v)) for k, v in taken.items()]}", file=sys.stderr)
        sys.exit(2)
    session = zenoh_ros2_sdk.ZenohSession.get_instance().session
    failed = False
    for kind, check, leaf in [(POSE, check_pose, "pose"), (WRENCH, check_wrench, "wrench")]:
        for msg in taken[kind]:
            t = stamp_ns(msg.header)
            fused = fused_at(session, site, joint, leaf, t)
            problems = ["no fused state at its stamp"] if fused is None else check(msg, fused, joint)
            failed |= bool(problems)
            print(json.dumps({"topic": f"{namespace}/{leaf}", "stamp_ns": t,
                              "ok": not problems, "detail": problems}), flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
