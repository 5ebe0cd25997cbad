// protobufjs objects (from a Foxglove protobuf schema) -> the JSON form
// Foxglove's JSON Schemas describe: google.protobuf.Timestamp/Duration
// {seconds, nanos} become Foxglove's time {sec, nsec}. Shared by the other
// scripts here.
function foxgloveForm(value) {
  if (Array.isArray(value)) return value.map(foxgloveForm);
  if (value && typeof value === "object") {
    const keys = Object.keys(value);
    if (keys.length === 2 && keys.includes("seconds") && keys.includes("nanos")) {
      return { sec: Number(value.seconds), nsec: value.nanos };
    }
    return Object.fromEntries(keys.map((k) => [k, foxgloveForm(value[k])]));
  }
  return value;
}

module.exports = { foxgloveForm };
