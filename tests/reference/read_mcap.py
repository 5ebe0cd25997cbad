#!/usr/bin/env python3
"""Independent reader of softmesh MCAP recordings, using the `mcap` package.

    python3 tests/reference/read_mcap.py FILE.mcap

Prints one JSON object on stdout:

    {"library": ..., "messages": N, "channels": [{"topic", "schema_name",
     "schema_encoding", "message_encoding", "messages"}, ...],
     "statistics": {...}, "problems": [...]}

Every softmesh message is decoded as JSON and checked against its channel's JSON
Schema (a small validator for the keywords softmesh schemas use, written
here so the check does not share code with the Rust writer), against the
schema name, and its publish_time against the message stamp. Exits 1 when
any problem was found, 2 when the file cannot be read.

Requires `pip install mcap` (listed in tests/requirements.txt).
"""

import json
import re
import sys
from collections import OrderedDict

try:
    from mcap.reader import make_reader
except ImportError:  # pragma: no cover - reported to the Rust test
    print("the Python `mcap` package is missing: pip install mcap", file=sys.stderr)
    sys.exit(3)

MAX_PROBLEMS = 50

JSON_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
}


def validate(value, schema, path="$"):
    """Returns a list of messages for every way `value` breaks `schema`."""
    errors = []
    if "anyOf" in schema:
        if all(validate(value, option, path) for option in schema["anyOf"]):
            errors.append(f"{path}: matches none of anyOf")
        return errors
    expected = schema.get("type")
    if expected is not None:
        types = expected if isinstance(expected, list) else [expected]
        if not any(JSON_TYPES[t](value) for t in types):
            return [f"{path}: expected {expected}, got {type(value).__name__}"]
    if "const" in schema and value != schema["const"]:
        errors.append(f"{path}: expected {schema['const']!r}, got {value!r}")
    if "enum" in schema and value not in schema["enum"]:
        errors.append(f"{path}: {value!r} not in {schema['enum']}")
    if "minimum" in schema and value < schema["minimum"]:
        errors.append(f"{path}: {value} < minimum {schema['minimum']}")
    if "maximum" in schema and value > schema["maximum"]:
        errors.append(f"{path}: {value} > maximum {schema['maximum']}")
    if "maxLength" in schema and len(value) > schema["maxLength"]:
        errors.append(f"{path}: longer than {schema['maxLength']}")
    if "pattern" in schema and not re.search(schema["pattern"], value):
        errors.append(f"{path}: {value!r} does not match {schema['pattern']}")
    if isinstance(value, list):
        errors += validate_array(value, schema, path)
    if isinstance(value, dict):
        errors += validate_object(value, schema, path)
    return errors


def validate_array(value, schema, path):
    errors = []
    if "minItems" in schema and len(value) < schema["minItems"]:
        errors.append(f"{path}: fewer than {schema['minItems']} items")
    if "maxItems" in schema and len(value) > schema["maxItems"]:
        errors.append(f"{path}: more than {schema['maxItems']} items")
    if "items" in schema:
        for i, item in enumerate(value):
            errors += validate(item, schema["items"], f"{path}[{i}]")
    return errors


def validate_object(value, schema, path):
    errors = []
    properties = schema.get("properties", {})
    for name in schema.get("required", []):
        if name not in value:
            errors.append(f"{path}: required field {name!r} is missing")
    if schema.get("additionalProperties") is False:
        for name in value:
            if name not in properties:
                errors.append(f"{path}: unexpected field {name!r}")
    for name, sub in properties.items():
        if name in value:
            errors += validate(value[name], sub, f"{path}.{name}")
    return errors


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
    problems += [f"{where}: {e}" for e in validate(decoded, schema_doc)]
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
