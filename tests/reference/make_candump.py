#!/usr/bin/env python3
"""Independent reference for the edge agent's CAN decoding.

Encodes OSPJ board frames with `cantools` from deploy/can/ospj.dbc (not with
softmesh code), writes them as a candump log with python-can's
CanutilsLogWriter, appends a few deliberately malformed lines as text, and
writes the samples a correct decoder must produce as JSON.

Usage: python3 make_candump.py OUT.log OUT.json

JSON layout:
  {"dbc": ..., "interface": "can0",
   "samples": [{"node", "pressure_kpa", "range_mm", "seq", "status",
                "timestamp_ns", "line"}, ...],          # in log order
   "malformed": [{"line", "text", "kind"}, ...]}        # kind: fault kind

Exit codes: 0 ok, 2 usage, 3 missing Python packages.
"""

import json
import os
import random
import sys

MISSING_DEPS_EXIT = 3
INSTALL_HINT = "pip install cantools python-can"

try:
    import can
    import cantools
except ImportError as error:  # pragma: no cover - depends on the machine
    print(
        f"make_candump.py needs cantools and python-can ({error}); "
        f"install them with: {INSTALL_HINT}",
        file=sys.stderr,
    )
    sys.exit(MISSING_DEPS_EXIT)

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DBC = os.path.join(REPO, "deploy", "can", "ospj.dbc")

BOARD_ID_BASE = 0x100
NODES = [1, 2, 3, 4]          # joint j1, actuators a1..a4
RATE_HZ = 100
DURATION_S = 1.0
START_S = 1702468800.0        # 2023-12-13T12:00:00Z
SEED = 20231213
INTERFACE = "can0"
# Board seq counters start here so the 1 s log crosses the 255 -> 0 wrap.
FIRST_SEQ = {1: 200, 2: 0, 3: 128, 4: 250}

# Appended by text after the good frames: (text, fault kind).
MALFORMED = [
    ("(1702468801.100000 can0 101#0000000000", "malformed_line"),   # missing ')'
    ("(1702468801.100100) can0 101#00ZZ00000000", "malformed_line"),  # bad hex
    ("(1702468801.100200) can0 101#0000000", "malformed_line"),     # odd hex length
    ("(1702468801.100300) can0 101#000000000000000000", "malformed_line"),  # 9 bytes
    ("(1702468801.100400) can0 900#000000000000", "malformed_line"),  # 11-bit id > 0x7FF
    ("this is not a candump line", "malformed_line"),
    ("() can0 101#000000000000", "malformed_line"),                 # empty timestamp
    ("(1702468801.100500) can0 101##1000000000000", "bad_frame"),   # CAN FD
]


def board_message(db):
    return db.get_message_by_name("ActuatorSample")


def physical_values(rng, seq):
    """Random but seeded readings, quantised to the DBC resolution."""
    pressure = round(rng.uniform(-20.0, 120.0), 2)
    range_mm = round(rng.uniform(20.0, 80.0), 2)
    status = 0 if rng.random() > 0.1 else rng.choice([1, 2, 4, 5])
    return {"pressure_kpa": pressure, "range_mm": range_mm, "seq": seq, "status": status}


def make_messages(db):
    """The board frames in time order, with the values they encode."""
    template = board_message(db)
    rng = random.Random(SEED)
    messages, expected = [], []
    steps = int(RATE_HZ * DURATION_S)
    for k in range(steps):
        for slot, node in enumerate(NODES):
            seq = (FIRST_SEQ[node] + k) % 256
            values = physical_values(rng, seq)
            data = template.encode(values, strict=True)
            # Nodes answer 100 us apart within each 10 ms cycle.
            t_us = int(START_S * 1_000_000) + k * 10_000 + slot * 100
            msg = can.Message(
                timestamp=t_us / 1e6,
                arbitration_id=BOARD_ID_BASE + node,
                is_extended_id=False,
                data=data,
                channel=INTERFACE,
            )
            messages.append(msg)
            expected.append(dict(values, node=node, timestamp_ns=t_us * 1000))
    return messages, expected


def check_round_trip(db, messages, expected):
    """cantools decodes what it encoded (guards the DBC itself)."""
    template = board_message(db)
    for msg, want in zip(messages, expected):
        got = template.decode(msg.data, decode_choices=False)
        for name in ("pressure_kpa", "range_mm", "seq", "status"):
            if abs(got[name] - want[name]) > 1e-6:
                raise SystemExit(f"cantools round trip failed for {name}: {got} vs {want}")


def write_log(path, messages):
    writer = can.io.CanutilsLogWriter(path, channel=INTERFACE)
    try:
        for msg in messages:
            writer.on_message_received(msg)
    finally:
        writer.stop()
    with open(path, "a", encoding="ascii") as log:
        log.write("\n")  # a blank line, to be ignored
        for text, _ in MALFORMED:
            log.write(text + "\n")


def line_numbers(path):
    """1-based line number of every non-blank line, in order."""
    with open(path, encoding="ascii") as log:
        return [n for n, text in enumerate(log, start=1) if text.strip()]


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    log_path, json_path = argv[1], argv[2]
    db = cantools.database.load_file(DBC)
    messages, expected = make_messages(db)
    check_round_trip(db, messages, expected)
    write_log(log_path, messages)
    numbers = line_numbers(log_path)
    if len(numbers) != len(messages) + len(MALFORMED):
        raise SystemExit(f"unexpected line count in {log_path}: {len(numbers)}")
    for sample, line in zip(expected, numbers):
        sample["line"] = line
    malformed = [
        {"line": line, "text": text, "kind": kind}
        for (text, kind), line in zip(MALFORMED, numbers[len(messages):])
    ]
    with open(json_path, "w", encoding="utf-8") as out:
        json.dump(
            {"dbc": DBC, "interface": INTERFACE, "samples": expected, "malformed": malformed},
            out,
            indent=1,
        )
    print(f"wrote {len(messages)} frames and {len(malformed)} malformed lines to {log_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
