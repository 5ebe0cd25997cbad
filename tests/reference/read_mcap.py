#!/usr/bin/env python3
"""Independent reader of softmesh MCAP recordings, using the `mcap` package.

    python3 tests/reference/read_mcap.py FILE.mcap

Prints one JSON object on stdout:

    {"library": ..., "messages": N, "channels": [{"topic", "schema_name",
     "schema_encoding", "message_encoding", "messages"}, ...],
     "statistics": {...}, "problems": [...]}

Every softmesh message is decoded as JSON and checked against its channel's JSON
Schema by the `jsonschema` package (an implementation that shares nothing with
the Rust writer's schemars), against the schema name, and its publish_time
against the message stamp. Exits 1 when
any problem was found, 2 when the file cannot be read.

Requires `mcap` and `jsonschema` (tests/requirements.txt).
"""

import json
import sys
from collections import OrderedDict

try:
    from jsonschema import Draft202012Validator
    from jsonschema.exceptions import SchemaError
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover - reported to the Rust test
    print("the Python `mcap` or `jsonschema` package is missing: "
          "pip install -r tests/requirements.txt", file=sys.stderr)
    sys.exit(3)

MAX_PROBLEMS = 50

# One validator per schema record (a recording repeats a schema per channel).
VALIDATORS = {}


def schema_problems(schema_doc, decoded, schema_id):
    """Every way `decoded` breaks `schema_doc`, by the `jsonschema` package
    (JSON Schema 2020-12, the dialect the schemas declare); a schema that is
    not itself a valid 2020-12 schema is a problem too."""
    validator = VALIDATORS.get(schema_id)
    if validator is None:
        try:
            Draft202012Validator.check_schema(schema_doc)
        except SchemaError as e:
            return [f"the channel's schema is not valid JSON Schema: {e.message}"]
        validator = Draft202012Validator(schema_doc)
        VALIDATORS[schema_id] = validator
    return [
        f"$.{'.'.join(str(p) for p in error.absolute_path)}: {error.message}"
        for error in validator.iter_errors(decoded)
    ]


def check_message(schema, channel, message, problems):
    """Decodes one message and records every problem with it."""
    where = f"{channel.topic} #{message.sequence}"
    if schema is None:
        problems.append(f"{where}: channel has no schema")
        return
    if schema.encoding == "protobuf" and schema.name.startswith("foxglove."):
        # The Foxglove 3D channels: Foxglove's own protobuf schemas, checked
        # by tests/reference/foxglove/check_recording.cjs, not here.
        return
    try:
        decoded = json.loads(message.data)
        schema_doc = json.loads(schema.data)
    except ValueError as e:
        problems.append(f"{where}: not JSON: {e}")
        return
    problems += [f"{where}: {e}" for e in schema_problems(schema_doc, decoded, schema.id)]
    if isinstance(decoded, dict):
        if decoded.get("schema") != schema.name:
            problems.append(f"{where}: schema field {decoded.get('schema')!r} != {schema.name!r}")
        stamp = decoded.get("stamp")
        devices = decoded.get("devices")
        if stamp is None and isinstance(devices, list) and devices:
            # A BusCycle has none either: its time is its first device's
            # first entry's.
            first_device = devices[0] if isinstance(devices[0], dict) else {}
            decoded = first_device.get("cycle") or {}
        samples = decoded.get("samples")
        if stamp is None and isinstance(samples, list) and samples:
            # An ActuatorCycle has no stamp of its own: its time is its
            # first sample's (schema/WIRE.md).
            first = samples[0] if isinstance(samples[0], dict) else {}
            stamp = (first.get("sample") or {}).get("stamp")
        stamp = stamp if isinstance(stamp, dict) else {}
        if stamp.get("timestamp_ns") != message.publish_time:
            problems.append(f"{where}: publish_time {message.publish_time} != stamp")


def summarize(path):
    channels = OrderedDict()
    problems = []
    total = 0
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            total += 1
            entry = channels.setdefault(channel.topic, {
                "topic": channel.topic,
                "schema_name": schema.name if schema else None,
                "schema_encoding": schema.encoding if schema else None,
                "message_encoding": channel.message_encoding,
                "messages": 0,
            })
            entry["messages"] += 1
            check_message(schema, channel, message, problems)
    statistics = None
    if summary is not None and summary.statistics is not None:
        s = summary.statistics
        statistics = {
            "message_count": s.message_count,
            "channel_count": s.channel_count,
            "schema_count": s.schema_count,
            "chunk_count": s.chunk_count,
        }
    return {
        "library": header.library,
        "messages": total,
        "channels": sorted(channels.values(), key=lambda c: c["topic"]),
        "statistics": statistics,
        "problems": problems[:MAX_PROBLEMS],
        "problem_count": len(problems),
    }


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        result = summarize(argv[1])
    except Exception as e:  # the reader's own errors: report, exit 2
        print(f"cannot read {argv[1]}: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    print(json.dumps(result, indent=2))
    return 1 if result["problem_count"] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
