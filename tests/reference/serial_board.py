#!/usr/bin/env python3
"""A two-finger gripper's serial board on a pseudo-terminal, written with
nothing but the Python standard library (independent of softmesh).

Usage: python3 serial_board.py ROWS.json SPEED LEAD_ROWS FAULT_ROWS

Opens a pty pair in raw mode and prints the slave's path. On a line on
stdin ("go") it prints the board's header
(t_ms,a1,a2,a3,b1,b2,b3,pressure) and then its rows, as an Arduino-style
board does: 10-bit ADC counts of the six segment channels (three per
finger), the finger pressure in kPa and the board's millis() in t_ms.

At SPEED s the board samples s times as fast as the gripper's 100 Hz board
(a row every 10/s ms, its t_ms 10/s ms apart): the same rows, s times as
many per second. SPEED must divide 10. Rows are written when due, in
uneven pieces (1, 7, 64 and 300 bytes), so the reader sees partial lines.

LEAD_ROWS clean rows come first; FAULT_ROWS rows follow with a fault every
20 rows, in turn:
  garbage    a line that is no row at all (counted as a fault, no row);
  saturated  segment a2 at the ADC's rail (1023): the row is dropped;
  short      a row missing its last column: dropped;
  clock      a row whose t_ms is an hour ahead: kept, stamped on arrival.
No two rows have the same counts and pressure, so a sample on the wire
names its row.

When the last row is written it prints "done", then keeps the line open
and silent until stdin closes (a board that stopped sending).

ROWS.json gets {"period_ms", "rows": [{"k", "t_ms", "counts",
"pressure_kpa", "fault"}]}, `fault` null for a clean row (the "garbage"
entries are lines, not rows, and have no counts).
"""

import json
import math
import os
import sys
import time
import tty

HEADER = "t_ms,a1,a2,a3,b1,b2,b3,pressure"
FAULTS = ["garbage", "saturated", "short", "clock"]
PIECES = [1, 7, 64, 300]


def counts_of(k):
    """Six distinct, smoothly varying counts well inside the ADC's range."""
    return [
        420 + int(300 * (0.5 + 0.5 * math.sin(0.013 * k + 1.1 * s))) + (k * 7 + s) % 5
        for s in range(6)
    ]


def pressure_of(k):
    """Finger pressure [kPa], 0.5-24.49 in steps of 0.01 kPa: a ramp that
    starts again every 2400 rows, so that with the counts (whose phase
    differs by then) no two rows look alike."""
    return round(0.5 + (k % 2400) * 0.01, 2)


def rows(speed, lead, faulty):
    period_ms = 10 // speed
    out = []
    for k in range(lead + faulty):
        fault = None
        if k >= lead and (k - lead) % 20 == 10:
            fault = FAULTS[((k - lead) // 20) % len(FAULTS)]
        out.append(
            {
                "k": k,
                "t_ms": 1000 + k * period_ms,
                "counts": counts_of(k),
                "pressure_kpa": pressure_of(k),
                "fault": fault,
            }
        )
    return period_ms, out


def line_of(row):
    counts = list(row["counts"])
    t_ms = row["t_ms"]
    fault = row["fault"]
    if fault == "garbage":
        return b"#\xff\xfe garbage, not a row\r\n"
    if fault == "saturated":
        counts[1] = 1023
    if fault == "clock":
        t_ms += 3_600_000
    fields = [str(t_ms)] + [str(c) for c in counts] + ["%.2f" % row["pressure_kpa"]]
    if fault == "short":
        fields = fields[:-1]
    return (",".join(fields) + "\r\n").encode()


def write_in_pieces(master, data, state):
    at = 0
    while at < len(data):
        n = PIECES[state["piece"] % len(PIECES)]
        state["piece"] += 1
        os.write(master, data[at:at + n])
        at += n


def main(argv):
    if len(argv) != 5:
        print(__doc__, file=sys.stderr)
        return 2
    rows_path, speed, lead, faulty = argv[1], int(argv[2]), int(argv[3]), int(argv[4])
    if speed <= 0 or 10 % speed != 0:
        print("SPEED must divide 10", file=sys.stderr)
        return 2
    period_ms, table = rows(speed, lead, faulty)
    with open(rows_path, "w") as f:
        json.dump({"period_ms": period_ms, "rows": table}, f)
    master, slave = os.openpty()
    tty.setraw(slave)
    print(os.ttyname(slave), flush=True)
    if sys.stdin.readline().strip() != "go":
        return 1
    state = {"piece": 0}
    write_in_pieces(master, (HEADER + "\r\n").encode(), state)
    start = time.monotonic()
    for row in table:
        due = start + row["k"] * period_ms / 1000.0
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        write_in_pieces(master, line_of(row), state)
    print("done", flush=True)
    sys.stdin.buffer.read()
    os.close(master)
    os.close(slave)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
