#!/usr/bin/env python3
"""An independent client of the fusion process's queryable, using only the
eclipse-zenoh package (no softmesh code): connects to ENDPOINT, asks
softmesh/<SITE>/fused/** for the latest state as JSON, and prints one JSON
object per reply: {"key", "age_ns", "message"}.

Usage: python3 query_fused.py ENDPOINT SITE
Exit codes: 0 replies printed, 1 no reply, 3 eclipse-zenoh missing.
"""

import json
import sys

try:
    import zenoh
except ImportError as error:  # pragma: no cover - depends on the machine
    print(f"query_fused.py needs eclipse-zenoh ({error}): pip install eclipse-zenoh", file=sys.stderr)
    sys.exit(3)


def main():
    endpoint, site = sys.argv[1], sys.argv[2]
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    replies = 0
    with zenoh.open(config) as session:
        for reply in session.get(f"softmesh/{site}/fused/**?format=json", timeout=5.0):
            if reply.ok is None:
                print(f"error reply: {reply.err.payload.to_string()}", file=sys.stderr)
                continue
            sample = reply.ok
            attachment = sample.attachment.to_string() if sample.attachment is not None else ""
            age = int(attachment.split("=", 1)[1]) if attachment.startswith("age_ns=") else None
            message = json.loads(sample.payload.to_string())
            print(json.dumps({"key": str(sample.key_expr), "age_ns": age, "message": message}))
            replies += 1
    sys.exit(0 if replies else 1)


if __name__ == "__main__":
    main()
