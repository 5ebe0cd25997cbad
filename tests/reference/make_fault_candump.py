#!/usr/bin/env python3
"""A candump log of one joint (boards 1..4 -> j1 a1..a4, 100 Hz, synchronous)
with faults injected on purpose, written by independent tools: `cantools`
encodes the frames from deploy/can/ospj.dbc, python-can's CanutilsLogWriter
writes the log, the faults are made here. Also writes, as JSON, every cycle
of the trace and whether it is complete (all four readings arrive usable).

Usage: python3 make_fault_candump.py OUT.log OUT.json LEAD_CYCLES

LEAD_CYCLES clean cycles come first (time for the mesh to settle its
routes), then FAULT_CYCLES cycles with these faults, seeded:

  lost       a frame is not written                    (its cycle incomplete)
  duplicate  a frame is written twice (the edge drops the repeat)
  reordered  a frame swaps places with the next line
  delayed    a frame is written 0.5 s of log time later, with its own stamp
             (never in the last 0.5 s of the log)
             (a sample that late is refused: its cycle is incomplete)
  status     the board flags its range reading        (its cycle incomplete)
  pressure   the board flags its pressure reading alone (the pose still comes)
  future     after a frame, a copy stamped one hour ahead
  past       after a frame, a copy stamped one hour back
  corrupted  a malformed line (bad hex) between frames

JSON: {"period_ns", "cycles": [{"k", "complete", "stamp_ns",
        "readings": [{"node", "timestamp_ns", "range_mm", "pressure_kpa",
                      "status"}]}],
       "faults": {kind: count}, "frames_written": N, "malformed": N}

Exit codes: 0 ok, 2 usage, 3 missing Python packages.
"""

import json
import math
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_candump  # noqa: E402  (exits 3 when cantools/python-can are missing)

can = make_candump.can
cantools = make_candump.cantools

NODES = [1, 2, 3, 4]
PERIOD_US = 10_000
SLOT_US = 100
START_S = 1702468800.0
FAULT_CYCLES = 200
SEED = 20261217
HOUR_US = 3_600_000_000
DELAY_US = 500_000

RATES = {"lost": 0.04, "duplicate": 0.03, "reordered": 0.05, "delayed": 0.01,
         "status": 0.02, "pressure": 0.02, "future": 0.01, "past": 0.01, "corrupted": 0.01}


def reading(k, slot):
    """Smooth, distinct chords and pressures per actuator, on the DBC grid."""
    t = k * PERIOD_US / 1e6
    range_mm = round(50.0 + 6.0 * math.sin(2 * math.pi * 0.7 * t + slot * math.pi / 2), 2)
    pressure = round(40.0 + 30.0 * math.sin(2 * math.pi * 0.4 * t + slot), 2)
    return range_mm, pressure


def make_trace(lead_cycles, rng):
    """(lines, cycles, faults): lines are (t_us, node, values) frames or
    ("bad", text), in log order."""
    db = cantools.database.load_file(make_candump.DBC)
    template = make_candump.board_message(db)
    faults = {kind: 0 for kind in RATES}
    cycles, lines, delayed = [], [], []
    t0 = int(START_S * 1_000_000)
    for k in range(lead_cycles + FAULT_CYCLES):
        faulty = k >= lead_cycles
        usable = True
        readings = []
        for slot, node in enumerate(NODES):
            t_us = t0 + k * PERIOD_US + slot * SLOT_US
            range_mm, pressure = reading(k, slot)
            status = 0
            fault = pick_fault(rng, faulty)
            if fault == "delayed" and k >= lead_cycles + FAULT_CYCLES - DELAY_US // PERIOD_US:
                # Too near the end to be written a full 0.5 s later.
                fault = None
            if fault == "status":
                status = 2  # the range is flagged: the pose cannot use it
            if fault == "pressure":
                status = 1  # the pressure alone is flagged: the pose still can
            values = {"pressure_kpa": pressure, "range_mm": range_mm, "seq": k % 256, "status": status}
            frame = (t_us, node, values)
            readings.append({"node": node, "timestamp_ns": t_us * 1000, "range_mm": range_mm,
                             "pressure_kpa": pressure, "status": status})
            if fault is not None:
                faults[fault] += 1
            if fault in ("lost", "delayed", "status"):
                usable = False
            if fault == "lost":
                continue
            if fault == "delayed":
                delayed.append((t_us + DELAY_US, frame))
                continue
            if fault == "corrupted":
                lines.append(("bad", f"({t_us / 1e6:.6f}) can0 10{node}#00ZZ0000"))
            lines.append(frame)
            # A forged copy right after the frame, with a counter the board
            # never sent (so the edge passes it on rather than dropping it
            # as a repeat, and the frame itself is not the repeat).
            forged = dict(values, seq=(k + 128) % 256)
            if fault == "future":
                lines.append((t_us + HOUR_US, node, forged))
            if fault == "past":
                lines.append((t_us - HOUR_US, node, forged))
            if fault == "duplicate":
                lines.append(frame)
            if fault == "reordered":
                lines.append(("swap", None))
        # Delayed frames go in once the log has passed their due time.
        due = [d for d in delayed if d[0] <= t0 + k * PERIOD_US]
        for d in due:
            lines.append(d[1])
            delayed.remove(d)
        stamp = max(r["timestamp_ns"] for r in readings)
        cycles.append({"k": k, "complete": usable, "stamp_ns": stamp, "readings": readings})
    lines.extend(d[1] for d in delayed)
    return resolve_swaps(lines), cycles, faults, template


def pick_fault(rng, faulty):
    if not faulty:
        return None
    draw = rng.random()
    for kind, rate in RATES.items():
        if draw < rate:
            return kind
        draw -= rate
    return None


def resolve_swaps(lines):
    """A ("swap", None) marker swaps the frame before it with the line after."""
    out = []
    pending = None
    for line in lines:
        if line[0] == "swap":
            pending = out.pop() if out else None
            continue
        out.append(line)
        if pending is not None:
            out.append(pending)
            pending = None
    if pending is not None:
        out.append(pending)
    return out


def write_log(path, lines, template):
    frames = 0
    bad = 0
    writer = can.io.CanutilsLogWriter(path, channel=make_candump.INTERFACE)
    text_lines = []
    try:
        for line in lines:
            if line[0] == "bad":
                text_lines.append(line[1])
                bad += 1
                continue
            t_us, node, values = line
            msg = can.Message(timestamp=t_us / 1e6,
                              arbitration_id=make_candump.BOARD_ID_BASE + node,
                              is_extended_id=False,
                              data=template.encode(values, strict=True),
                              channel=make_candump.INTERFACE)
            writer.on_message_received(msg)
            frames += 1
    finally:
        writer.stop()
    if text_lines:
        splice_bad_lines(path, lines)
    return frames, bad


def splice_bad_lines(path, lines):
    """python-can writes frames only: put the malformed lines back in place."""
    with open(path, encoding="ascii") as log:
        written = [l for l in log.read().splitlines() if l.strip()]
    out, frames = [], iter(written)
    for line in lines:
        out.append(line[1] if line[0] == "bad" else next(frames))
    with open(path, "w", encoding="ascii") as log:
        log.write("\n".join(out) + "\n")


def main(argv):
    if len(argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    log_path, json_path, lead = argv[1], argv[2], int(argv[3])
    rng = random.Random(SEED)
    lines, cycles, faults, template = make_trace(lead, rng)
    frames, bad = write_log(log_path, lines, template)
    with open(json_path, "w", encoding="utf-8") as out:
        json.dump({"period_ns": PERIOD_US * 1000, "cycles": cycles, "faults": faults,
                   "frames_written": frames, "malformed": bad}, out)
    complete = sum(c["complete"] for c in cycles)
    print(f"wrote {frames} frames, {bad} malformed lines, {len(cycles)} cycles "
          f"({complete} complete), faults {faults}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
