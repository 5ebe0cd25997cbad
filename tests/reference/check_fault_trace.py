#!/usr/bin/env python3
"""Checks the fused poses of a fault trace (make_fault_candump.py) from
outside the mesh, with only the eclipse-zenoh package and the independent
joint model of models_reference.py: for every complete cycle of the trace
it asks softmesh/<SITE>/fused/j1/pose?at=<the cycle's instant>;format=json
and checks that a pose was fused at exactly that instant (age 0), marked
ok, from exactly that cycle's four readings, and equal to the model of
their chords; for every other cycle, that no pose claims that instant with
inputs outside it.

Usage: python3 check_fault_trace.py ENDPOINT SITE TRACE.json [FIRST_K]

Cycles before FIRST_K (default 0: every cycle) are not checked.

Prints one JSON object: {"complete", "exact", "missing": [k...],
"wrong": [{"k", "why"}...], "incomplete_fused": [k...]}; exits 0 when
nothing is missing or wrong, 1 otherwise, 3 when eclipse-zenoh is missing.
"""

import json
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import models_reference  # noqa: E402
from mesh_client import open_session, query_json, why_not_ok_at_instant  # noqa: E402

POSITION_TOLERANCE_M = 1e-6


def f32(x):
    """The chord as the edge publishes it (an f32 on the wire)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def query(session, site, t_ns):
    return query_json(session, f"softmesh/{site}/fused/j1/pose", t_ns)


def check_cycle(cycle, pose, age, half_period_ns):
    """Why `pose` is not this complete cycle's exact output, or None."""
    why = why_not_ok_at_instant(pose, age, "pose", "cycle's instant")
    if why:
        return why
    got = sorted(i["timestamp_ns"] for i in pose["inputs"])
    want = sorted(r["timestamp_ns"] for r in cycle["readings"])
    if got != want:
        return f"inputs {got}, the cycle's readings are {want}"
    if any(abs(t - cycle["stamp_ns"]) > half_period_ns for t in got):
        return "an input more than half a period from the pose's instant"
    chords = [f32(r["range_mm"] / 1000.0) for r in sorted(cycle["readings"], key=lambda r: r["node"])]
    model = models_reference.joint(chords, chords=True)
    for axis in range(3):
        diff = abs(pose["position_m"][axis] - model["position_m"][axis])
        if diff > POSITION_TOLERANCE_M:
            return f"position[{axis}] off the model by {diff:.3e} m"
    return None


def main(argv):
    if len(argv) not in (4, 5):
        print(__doc__, file=sys.stderr)
        return 2
    endpoint, site, trace_path = argv[1], argv[2], argv[3]
    first_k = int(argv[4]) if len(argv) == 5 else 0
    with open(trace_path, encoding="utf-8") as f:
        trace = json.load(f)
    half = trace["period_ns"] // 2
    result = {"complete": 0, "exact": 0, "missing": [], "wrong": [], "incomplete_fused": []}
    with open_session(endpoint) as session:
        for cycle in trace["cycles"]:
            if cycle["k"] < first_k:
                continue
            pose, age = query(session, site, cycle["stamp_ns"])
            if not cycle["complete"]:
                if pose is not None and age == 0:
                    result["incomplete_fused"].append(cycle["k"])
                    stamps = [i["timestamp_ns"] for i in pose["inputs"]]
                    if any(abs(t - cycle["stamp_ns"]) > half for t in stamps):
                        result["wrong"].append({"k": cycle["k"], "why": "mixed cycles"})
                continue
            result["complete"] += 1
            why = check_cycle(cycle, pose, age, half)
            if why is None:
                result["exact"] += 1
            elif pose is None or age != 0:
                result["missing"].append(cycle["k"])
            else:
                result["wrong"].append({"k": cycle["k"], "why": why})
    print(json.dumps(result))
    return 0 if not result["missing"] and not result["wrong"] else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
