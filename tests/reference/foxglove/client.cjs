// A Foxglove WebSocket client written by others (@foxglove/ws-protocol),
// run by tests/tests/integration/foxglove_view.rs against `softmesh view`.
//
// usage: node client.cjs ws://127.0.0.1:PORT TOPIC=WANTED ... [TIMEOUT_S]
//
// Subscribes to each TOPIC, decodes its messages with the protobuf schema
// the server advertised (protobufjs, from the FileDescriptorSet), and
// prints the first message of each TOPIC that holds WANTED (a frame's
// child_frame_id in a FrameTransforms, an entity id in a SceneUpdate) as
// one JSON line {topic, schemaName, message}. Exits 0 once every TOPIC
// printed, 1 on timeout, 2 on a protocol or decoding error. Times are
// printed as Foxglove's {sec, nsec} (foxglove_form.cjs).
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");
const { foxgloveForm } = require("./foxglove_form.cjs");

const [url, ...rest] = process.argv.slice(2);
const timeoutS = rest.length && !rest[rest.length - 1].includes("=") ? Number(rest.pop()) : 60;
const wanted = new Map(rest.map((arg) => arg.split("=", 2)));

function fail(code, text) {
  process.stderr.write(`foxglove client: ${text}\n`);
  process.exit(code);
}

setTimeout(() => fail(1, `timed out after ${timeoutS} s; still waiting for ${[...wanted.keys()]}`), timeoutS * 1000);

// The Foxglove SDK's server names the same protocol foxglove.sdk.v1 (the
// Foxglove app offers it too); the client library's own name is offered
// after it.
const client = new FoxgloveClient({
  ws: new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
});
const decoders = new Map(); // subscription id -> {topic, schemaName, type}

client.on("error", (error) => fail(2, `error: ${error}`));
client.on("advertise", (channels) => {
  for (const channel of channels) {
    if (!wanted.has(channel.topic)) continue;
    if (channel.encoding !== "protobuf") fail(2, `${channel.topic}: encoding ${channel.encoding}`);
    const set = descriptor.FileDescriptorSet.decode(Buffer.from(channel.schema, "base64"));
    const root = protobuf.Root.fromDescriptor(set);
    const type = root.lookupType(channel.schemaName);
    const id = client.subscribe(channel.id);
    decoders.set(id, { topic: channel.topic, schemaName: channel.schemaName, type });
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const decoder = decoders.get(subscriptionId);
  if (!decoder || !wanted.has(decoder.topic)) return;
  let message;
  try {
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    message = foxgloveForm(decoder.type.toObject(decoder.type.decode(bytes), { longs: Number, defaults: true }));
  } catch (e) {
    fail(2, `${decoder.topic}: cannot decode: ${e}`);
  }
  const want = wanted.get(decoder.topic);
  const holds =
    (message.transforms || []).some((t) => t.child_frame_id === want) ||
    (message.entities || []).some((e) => e.id === want);
  if (!holds) return;
  process.stdout.write(JSON.stringify({ topic: decoder.topic, schemaName: decoder.schemaName, message }) + "\n");
  wanted.delete(decoder.topic);
  if (wanted.size === 0) {
    client.close();
    process.exit(0);
  }
});
