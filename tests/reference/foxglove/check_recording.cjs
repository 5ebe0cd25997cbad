// Checks a softmesh recording's Foxglove channels against Foxglove's
// published schemas; run by the Rust tests (tools/tests/integration/
// record_foxglove.rs).
//
// usage: node check_recording.cjs FILE.mcap
//
// Reads the file with @mcap/core. For every channel whose schema is a
// foxglove.* protobuf schema: the schema must be one Foxglove publishes
// (@foxglove/schemas), every message must decode with the protobuf
// descriptor the file carries (protobufjs), and the decoded message must
// be valid against Foxglove's published JSON Schema of that type (ajv);
// protobuf's google.protobuf.Timestamp {seconds, nanos} is Foxglove's
// time {sec, nsec}. Prints {"channels": [{topic, schemaName, messages,
// frames, entities}], "problems": [...]} and exits 1 when any problem was
// found, 2 when the file cannot be read.
const fs = require("fs");
const { McapStreamReader } = require("@mcap/core");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");
const published = require("@foxglove/schemas/jsonschema");
const Ajv = require("ajv");
const { foxgloveForm } = require("./foxglove_form.cjs");

const ajv = new Ajv({ strict: false, allErrors: true });
const problems = [];
const schemas = new Map(); // id -> {name, type, validate}
const channels = new Map(); // id -> summary entry (+ decoder)

function schemaOf(record) {
  const short = record.name.replace(/^foxglove\./, "");
  const jsonSchema = published[short];
  if (!jsonSchema || jsonSchema.title !== record.name) {
    problems.push(`${record.name}: not a schema Foxglove publishes`);
    return undefined;
  }
  const set = descriptor.FileDescriptorSet.decode(record.data);
  const type = protobuf.Root.fromDescriptor(set).lookupType(record.name);
  return { name: record.name, type, validate: ajv.compile(jsonSchema) };
}

let bytes;
try {
  bytes = fs.readFileSync(process.argv[2]);
} catch (e) {
  process.stderr.write(`cannot read ${process.argv[2]}: ${e}\n`);
  process.exit(2);
}
const reader = new McapStreamReader({ validateCrcs: true });
reader.append(bytes);
for (let record; (record = reader.nextRecord()); ) {
  if (record.type === "Schema" && record.encoding === "protobuf" && record.name.startsWith("foxglove.")) {
    const schema = schemaOf(record);
    if (schema) schemas.set(record.id, schema);
  } else if (record.type === "Channel" && schemas.has(record.schemaId) && !channels.has(record.id)) {
    if (record.messageEncoding !== "protobuf") problems.push(`${record.topic}: message encoding ${record.messageEncoding}`);
    channels.set(record.id, {
      topic: record.topic,
      schemaName: schemas.get(record.schemaId).name,
      messages: 0,
      frames: [],
      entities: [],
      schema: schemas.get(record.schemaId),
    });
  } else if (record.type === "Message" && channels.has(record.channelId)) {
    const channel = channels.get(record.channelId);
    const where = `${channel.topic} #${record.sequence}`;
    channel.messages += 1;
    let message;
    try {
      const decoded = channel.schema.type.decode(record.data);
      message = foxgloveForm(channel.schema.type.toObject(decoded, { longs: Number, enums: Number, defaults: true, arrays: true }));
    } catch (e) {
      problems.push(`${where}: cannot decode: ${e}`);
      continue;
    }
    if (!channel.schema.validate(message)) {
      problems.push(`${where}: ${ajv.errorsText(channel.schema.validate.errors)}`);
    }
    for (const t of message.transforms || []) {
      if (!channel.frames.includes(t.child_frame_id)) channel.frames.push(t.child_frame_id);
    }
    for (const e of message.entities || []) {
      if (!channel.entities.includes(e.id)) channel.entities.push(e.id);
    }
  }
}
const summary = [...channels.values()].map(({ schema, ...rest }) => rest);
process.stdout.write(JSON.stringify({ channels: summary, problems: problems.slice(0, 50) }, null, 2) + "\n");
process.exit(problems.length ? 1 : 0);
