#!/usr/bin/env python3
"""Reads a bag written by `softmesh export ros2` with the pure-Python rosbags
library (no softmesh code) and checks it against the recording it came from
(read with the mcap package):

- every connection's type is a standard ROS 2 type whose RIHS01 hash, as
  rosbags computes it from its Jazzy type store, is the bag's;
- every message decodes with the standard (Jazzy and Humble) definitions;
- each recorded fused message of quality ok or degraded is in the bag, on
  its topic with its stamp and values, and the bag holds nothing else.

Usage: python3 check_ros2_bag.py BAG_DIR REC.mcap SITE
Prints one JSON object: {"messages", "topics": {topic: count}}; problems on
stderr. Exit codes: 0 all good, 1 a mismatch, 3 a package missing.
"""

import json
import math
import sys
from collections import defaultdict
from pathlib import Path

try:
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
except ImportError as error:  # pragma: no cover - depends on the machine
    print(f"check_ros2_bag.py needs rosbags and mcap ({error})", file=sys.stderr)
    sys.exit(3)

SHAPES = {"circle": 0.0, "triangle": 1.0, "square": 2.0}


def same(a, b):
    """Equal floats, NaN equal to NaN."""
    return (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)) or a == b


def rotation_of(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def close_rotation(q, rotation):
    r = rotation_of(q)
    return max(abs(r[i][j] - rotation[i][j]) for i in range(3) for j in range(3)) < 1e-9


def xyz(v):
    return [v.x, v.y, v.z]


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def expected(recording, site):
    """(topic, stamp_ns) -> list of checks (a function of the decoded message)."""
    ns = f"/softmesh/{site}"
    want = defaultdict(list)
    with open(recording, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            parts = channel.topic.split("/")
            if len(parts) != 5 or parts[2] != "fused":
                continue
            device, kind = parts[3], parts[4]
            m = json.loads(message.data)
            if m["quality"] == "invalid":
                continue
            t = m["stamp"]["timestamp_ns"]
            topic = f"{ns}/{device.replace('.', '/').replace('-', '_')}"
            frame = device.replace(".", "_").replace("-", "_")
            if kind == "pose":
                want[(f"{topic}/pose", t)].append(lambda r, m=m, f=frame: (
                    r.header.frame_id == f"{f}_base" and xyz(r.pose.position) == m["position_m"]
                    and close_rotation(r.pose.orientation, m["rotation"])))
                want[("/tf", t, f"{frame}_top")].append(lambda r, m=m: (
                    xyz(r.transforms[0].transform.translation) == m["position_m"]
                    and close_rotation(r.transforms[0].transform.rotation, m["rotation"])))
            elif kind == "wrench":
                want[(f"{topic}/wrench", t)].append(lambda r, m=m, f=frame: (
                    r.header.frame_id == f"{f}_top"
                    and xyz(r.wrench.force) == [0.0, 0.0, m["force_z_n"]]
                    and xyz(r.wrench.torque) == [m["torque_x_nm"], m["torque_y_nm"], 0.0]))
            elif kind == "chain":
                want[(f"{topic}/tip", t)].append(lambda r, m=m: (
                    xyz(r.pose.position) == m["tip"]["position_m"]
                    and close_rotation(r.pose.orientation, m["tip"]["rotation"])))
                frames = [j["position_m"] for j in m["joints"]] + [m["tip"]["position_m"]]
                want[("/tf", t, f"{frame}_joint1")].append(lambda r, frames=frames: (
                    [xyz(x.transform.translation) for x in r.transforms] == frames))
            elif kind == "shape":
                want[(f"{topic}/centreline", t)].append(lambda r, m=m, f=frame: (
                    r.header.frame_id == f"{f}_base"
                    and [[p.pose.position.x, p.pose.position.y] for p in r.poses] == m["centreline_m"]))
            elif kind == "contact":
                data = [-1.0 if m["contact_segment"] is None else float(m["contact_segment"]),
                        math.nan if m["contact_position_m"] is None else m["contact_position_m"]]
                data += m["delta_curvature_per_m"]
                want[(f"{topic}/contact", t)].append(lambda r, data=data: (
                    len(r.data) == len(data) and all(same(float(a), b) for a, b in zip(r.data, data))))
            elif kind == "grasp":
                shape = m["shape"]
                data = [1.0 if m["contact"] else 0.0,
                        math.nan if m["size_m"] is None else m["size_m"],
                        -1.0 if shape is None else SHAPES[shape["class"]],
                        math.nan if shape is None else shape["confidence"]]
                data += [1.0 if x else 0.0 for x in m["fingers_in_contact"]]
                want[(f"{topic}/grasp", t)].append(lambda r, data=data: (
                    len(r.data) == len(data) and all(same(float(a), b) for a, b in zip(r.data, data))))
    return want


def main():
    bag, recording, site = Path(sys.argv[1]), sys.argv[2], sys.argv[3]
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    humble = get_typestore(Stores.ROS2_HUMBLE)
    want = expected(recording, site)
    problems = []
    counts = defaultdict(int)
    with Reader(bag) as reader:
        for connection in reader.connections:
            rihs = jazzy.hash_rihs01(connection.msgtype)
            if connection.digest != rihs:
                problems.append(f"{connection.topic}: hash {connection.digest} vs rosbags {rihs}")
        for connection, _, raw in reader.messages():
            msg = jazzy.deserialize_cdr(raw, connection.msgtype)
            humble.deserialize_cdr(raw, connection.msgtype)
            counts[connection.topic] += 1
            if connection.msgtype == "tf2_msgs/msg/TFMessage":
                key = ("/tf", stamp_ns(msg.transforms[0].header), msg.transforms[0].child_frame_id)
            elif connection.msgtype == "std_msgs/msg/Float64MultiArray":
                key = None
            else:
                key = (connection.topic, stamp_ns(msg.header))
            if key is None:
                # No header: any expected message of that topic it equals.
                candidates = [k for k in want if k[0] == connection.topic and want[k]]
                match = next((k for k in candidates if want[k][0](msg)), None)
                if match is None:
                    problems.append(f"{connection.topic}: {list(msg.data)} is no recorded message")
                else:
                    want[match].pop(0)
                continue
            checks = want.get(key)
            if not checks:
                problems.append(f"{key}: not in the recording (or in the bag twice)")
                continue
            if not checks.pop(0)(msg):
                problems.append(f"{key}: values differ from the recording")
    left = {str(k): len(v) for k, v in want.items() if v}
    if left:
        problems.append(f"recorded but not in the bag: {dict(list(left.items())[:5])} ({len(left)} keys)")
    print(json.dumps({"messages": sum(counts.values()), "topics": dict(counts)}))
    for p in problems[:20]:
        print(p, file=sys.stderr)
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
