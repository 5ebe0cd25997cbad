"""What the Python clients of the tests share: eclipse-zenoh (exit 3 with
an install hint when it is missing), a client session to one endpoint with
multicast scouting off, and a fused-state query answered as JSON with the
age the fusion process attaches (`age_ns=<n>`)."""

import json
import sys

try:
    import zenoh
except ImportError as error:  # pragma: no cover - depends on the machine
    print(f"{sys.argv[0]} needs eclipse-zenoh ({error}): pip install eclipse-zenoh",
          file=sys.stderr)
    sys.exit(3)


def open_session(endpoint):
    """A Zenoh client session connected to `endpoint`, without scouting."""
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(config)


def query_json(session, key, at_ns=None):
    """(message, age_ns) of the first good reply to `key` (at `at_ns` if
    given), as JSON; (None, None) when nothing answers."""
    selector = f"{key}?format=json" + (f";at={at_ns}" if at_ns is not None else "")
    for reply in session.get(selector, timeout=5.0):
        if reply.ok is None:
            continue
        sample = reply.ok
        attachment = sample.attachment.to_string() if sample.attachment is not None else ""
        age = int(attachment.split("=", 1)[1]) if attachment.startswith("age_ns=") else None
        return json.loads(sample.payload.to_string()), age
    return None, None


def why_not_ok_at_instant(message, age, what, instant):
    """Why `message` (with `age`, from query_json) is not a `what` fused
    exactly at `instant` and marked ok, or None."""
    if message is None:
        return f"no {what}"
    if age != 0:
        return f"no {what} at the {instant} (nearest {age} ns older)"
    if message["quality"] != "ok":
        return f"{what} quality {message['quality']}"
    return None
