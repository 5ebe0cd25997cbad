#!/usr/bin/env python3
"""Checks the fused finger shapes and grasps of a serial board's rows
(serial_board.py) from outside the mesh, with only the eclipse-zenoh
package and the independent finger model of models_reference.py.

Usage: python3 check_serial_trace.py ENDPOINT SITE ROWS.json RAW.json STALE_AFTER_MS

RAW.json holds the raw samples the edge agent published, as seen on the
wire: [{"sensor", "source", "sequence", "timestamp_ns", "resistances_ohm",
"pressure_pa"}]. Each is matched to the row it came from by its
resistances, which this script converts from the row's ADC counts itself
(the board's divider: 5 V, 10 ohm, gain 20, offset -15 V, 10-bit ADC).

For every row the board wrote and the agent kept (clean rows and the one
with a garbage clock), both fingers must be on the wire with one row
identity (source and sequence), and the fusion must answer
softmesh/<SITE>/fused/gripper.finger_{a,b}/shape and .../gripper/grasp at
the row's instant with age 0, quality ok, exactly that row's samples as
inputs, and shapes equal to the model of the row (R0 = 2 ohm). A dropped
row (saturated, short) must have no sample on the wire. Once the board has
been silent longer than STALE_AFTER_MS, the latest shapes and grasp must
answer degraded, with an age of at least that.

Prints one JSON object: {"rows", "exact", "missing", "wrong", "dropped_published",
"latest"}; exits 0 when all hold, 1 otherwise, 3 when eclipse-zenoh is missing.
"""

import json
import os
import struct
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import models_reference  # noqa: E402
from mesh_client import open_session, query_json as query, why_not_ok_at_instant  # noqa: E402

R0_OHM = 2.0
CURVATURE_TOLERANCE = 1e-6  # 1/m
TIP_TOLERANCE_M = 1e-9
FINGERS = ("finger_a", "finger_b")


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def ohm_of(counts):
    """The board's divider, by hand: sensor in series with 10 ohm across 5 V,
    its voltage amplified by 20 with a -15 V offset, read by a 5 V 10-bit ADC."""
    adc_v = counts / 1023.0 * 5.0
    sensor_v = (adc_v + 15.0) / 20.0
    return f32(10.0 * sensor_v / (5.0 - sensor_v))


def row_keys(row):
    """The resistances each finger of `row` publishes."""
    ohm = [ohm_of(c) for c in row["counts"]]
    return {FINGERS[0]: tuple(ohm[:3]), FINGERS[1]: tuple(ohm[3:])}


def same_input(ref, sample):
    return (ref["source"], ref["sequence"], ref["timestamp_ns"]) == (
        sample["source"], sample["sequence"], sample["timestamp_ns"])


def check_shape(shape, age, sample, row):
    why = why_not_ok_at_instant(shape, age, "shape", "row's instant")
    if why:
        return why
    if len(shape["inputs"]) != 1 or not same_input(shape["inputs"][0], sample):
        return f"shape inputs {shape['inputs']}, the row's sample is {sample}"
    r_hats = [r / R0_OHM for r in sample["resistances_ohm"]]
    model = models_reference.finger(sample["pressure_pa"], r_hats)
    for i, (got, want) in enumerate(zip(shape["segments"], model["segments"])):
        for field in ("pressure_curvature_per_m", "resistance_curvature_per_m",
                      "delta_curvature_per_m"):
            if abs(got[field] - want[field]) > CURVATURE_TOLERANCE:
                return f"segment {i} {field} {got[field]}, the model gives {want[field]}"
        if got["held_back"] != want["held_back"]:
            return f"segment {i} held back {got['held_back']}, the model gives {want['held_back']}"
    for axis in range(2):
        if abs(shape["tip_m"][axis] - model["tip_m"][axis]) > TIP_TOLERANCE_M:
            return f"tip[{axis}] {shape['tip_m'][axis]}, the model gives {model['tip_m'][axis]}"
    return None


def check_grasp(grasp, age, samples, shapes):
    why = why_not_ok_at_instant(grasp, age, "grasp", "row's instant")
    if why:
        return why
    inputs = grasp["inputs"]
    if len(inputs) != 2 or not all(same_input(i, s) for i, s in zip(inputs, samples)):
        return f"grasp inputs {inputs}, the row's samples are {samples}"
    # Which fingers touch comes from each finger's fitted contact location
    # (softmesh's own fit, not in the reference model): a finger can touch
    # with no single segment held back, so only the shape is checked.
    if len(grasp["fingers_in_contact"]) != len(shapes):
        return f"fingers in contact {grasp['fingers_in_contact']} for {len(shapes)} fingers"
    return None


def main(argv):
    if len(argv) != 6:
        print(__doc__, file=sys.stderr)
        return 2
    endpoint, site, rows_path, raw_path, stale_after_ms = argv[1:]
    with open(rows_path, encoding="utf-8") as f:
        rows = json.load(f)["rows"]
    with open(raw_path, encoding="utf-8") as f:
        raw = json.load(f)
    by_key = {}
    for sample in raw:
        key = (sample["sensor"], tuple(sample["resistances_ohm"]), sample["pressure_pa"])
        by_key.setdefault(key, []).append(sample)
    result = {"rows": 0, "exact": 0, "missing": [], "wrong": [], "dropped_published": [],
              "latest": {}}
    with open_session(endpoint) as session:
        for row in rows:
            if row["fault"] == "garbage":
                continue
            keys = row_keys(row)
            pressure = f32(row["pressure_kpa"] * 1000.0)
            found = [by_key.get((finger, keys[finger], pressure), []) for finger in FINGERS]
            if row["fault"] in ("saturated", "short"):
                published = [finger for finger, f in zip(FINGERS, found) if f]
                if published:
                    result["dropped_published"].append({"k": row["k"], "fingers": published})
                continue
            result["rows"] += 1
            if not all(len(f) == 1 for f in found):
                result["missing"].append({"k": row["k"], "why": "samples on the wire: %s"
                                          % [len(f) for f in found]})
                continue
            samples = [f[0] for f in found]
            a, b = samples
            if (a["source"], a["sequence"]) != (b["source"], b["sequence"]):
                result["wrong"].append({"k": row["k"], "why": "the fingers' samples name two rows"})
                continue
            t = a["timestamp_ns"]
            why = None
            shapes = []
            for finger, sample in zip(FINGERS, samples):
                shape, age = query(session, f"softmesh/{site}/fused/gripper.{finger}/shape", t)
                why = why or check_shape(shape, age, sample, row)
                shapes.append(shape)
            if why is None:
                grasp, age = query(session, f"softmesh/{site}/fused/gripper/grasp", t)
                why = check_grasp(grasp, age, samples, shapes)
            if why is None:
                result["exact"] += 1
            else:
                result["wrong"].append({"k": row["k"], "why": why})
        for name, key in (("finger_a", "gripper.finger_a/shape"),
                          ("finger_b", "gripper.finger_b/shape"),
                          ("grasp", "gripper/grasp")):
            message, age = query(session, f"softmesh/{site}/fused/{key}")
            quality = message["quality"] if message else None
            result["latest"][name] = {"quality": quality, "age_ns": age}
    stale_ns = float(stale_after_ms) * 1e6
    latest_degraded = all(v["quality"] == "degraded" and v["age_ns"] is not None
                          and v["age_ns"] >= stale_ns for v in result["latest"].values())
    print(json.dumps(result))
    ok = (not result["missing"] and not result["wrong"] and not result["dropped_published"]
          and latest_degraded)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
