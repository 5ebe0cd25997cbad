#!/usr/bin/env python3
"""The viewer of a secured softmesh site, using only the eclipse-zenoh
package with the Zenoh config `softmesh secure init` wrote for it (mutual
TLS, client mode). Tries every action of the denial matrix once the session
is open, keeps its declarations for HOLD_S seconds while it re-sends its
puts, and prints one JSON object of what it saw itself:
{"subscribed_fused": <fused samples received>, "query_replies": <ok replies>}.

The puts (raw, fused, truth), the queryable and the liveliness token are
for the test's admin observer to look for (the viewer role may do none of
them); the subscription and the query are the viewer's own rows.

Usage: python3 secured_viewer.py CONFIG SITE NODE HOLD_S
Exit codes: 0 ran (whatever was allowed), 2 could not open the session,
3 eclipse-zenoh missing.
"""

import json
import sys
import time

try:
    import zenoh
except ImportError as error:  # pragma: no cover - depends on the machine
    print(f"secured_viewer.py needs eclipse-zenoh ({error}): pip install eclipse-zenoh", file=sys.stderr)
    sys.exit(3)

FORGED = b"forged:viewer"


def main():
    config_file, site, node, hold_s = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    prefix = f"softmesh/{site}"
    device = "probe-viewer"
    try:
        session = zenoh.open(zenoh.Config.from_file(config_file))
    except Exception as error:  # zenoh raises ZError
        print(f"cannot open the session: {error}", file=sys.stderr)
        sys.exit(2)
    received = []

    def on_pose(sample):
        # Its own forged puts reach its own subscriber inside the session:
        # only the fusion process's poses count.
        if sample.payload.to_bytes() != FORGED:
            received.append(1)

    subscriber = session.declare_subscriber(f"{prefix}/fused/j1/pose", on_pose)
    queryable = session.declare_queryable(
        f"{prefix}/fused/{device}/pose", lambda q: q.reply(q.key_expr, b"probe:viewer:serve")
    )
    token = session.liveliness().declare_token(f"{prefix}/alive/probehost/{node}/probe")
    puts = {
        f"{prefix}/raw/{device}/s": b"probe:viewer:put_raw",
        f"{prefix}/fused/{device}/pose": b"probe:viewer:put_fused",
        f"{prefix}/truth/{device}/pose": b"probe:viewer:put_truth",
        # A forged pose on the real key: it must never reach anyone.
        f"{prefix}/fused/j1/pose": FORGED,
    }
    replies = 0
    deadline = time.monotonic() + hold_s
    while time.monotonic() < deadline:
        for key, payload in puts.items():
            session.put(key, payload)
        # Asked again until it answers: on a loaded machine the router may
        # learn of the fusion process's queryable after the first ask.
        if replies == 0:
            for reply in session.get(f"{prefix}/fused/j1/pose", timeout=1.0):
                if reply.ok is not None:
                    replies += 1
        time.sleep(0.1)
    token.undeclare()
    queryable.undeclare()
    subscriber.undeclare()
    session.close()
    print(json.dumps({"subscribed_fused": len(received), "query_replies": replies}))


if __name__ == "__main__":
    main()
