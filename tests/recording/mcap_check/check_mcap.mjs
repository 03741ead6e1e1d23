// Reads a recording with the MCAP ecosystem's own readers, as a viewer would, and checks it:
//
//   node check_mcap.mjs FILE [--expect EXPECT.json]    indexed reader (@mcap/core): summary CRC,
//        every chunk's CRC, the data section's CRC (@foxglove/crc), statistics against what is read;
//        every message decoded with its channel's omgidl schema (@foxglove/omgidl-parser and
//        -serialization); with --expect, decoded field values against the expectations.
//   node check_mcap.mjs FILE --truncated --messages N  stream reader (@mcap/core) over a file whose
//        end is missing: exactly N messages decode before it ends.
//
// EXPECT.json: {"topics": {TOPIC: {"min_count": n, "max_count": m, "key": PATH, "ignore_others": b,
//   "messages": [{PATH: VALUE, ...}, ...]}}}. PATH is dotted ("header.stamp.sec", "seen.1.begin",
// "data.length"); every decoded message of TOPIC must equal the expected message whose key value it
// has (unless ignore_others: then messages of other keys are skipped), and every key must be seen
// at least once. 64-bit integers are given as strings.
// Prints one line per topic; exits 1 with the reason on the first problem.
import { readFileSync } from "node:fs";
import { crc32 } from "@foxglove/crc";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";

function fail(reason) {
  console.error(`check_mcap: ${reason}`);
  process.exit(1);
}

function parseArgs(argv) {
  const args = { file: undefined, expect: undefined, truncated: false, messages: undefined };
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === "--expect") args.expect = argv[++i];
    else if (argv[i] === "--truncated") args.truncated = true;
    else if (argv[i] === "--messages") args.messages = Number(argv[++i]);
    else args.file = argv[i];
  }
  if (!args.file) fail("usage: check_mcap.mjs FILE [--expect EXPECT.json] | FILE --truncated --messages N");
  return args;
}

// A decoder per schema id: the schema must be omgidl, self-contained, and name its root type.
function schemaReaders(schemasById) {
  const readers = new Map();
  for (const [id, schema] of schemasById) {
    if (schema.encoding !== "omgidl") fail(`schema ${id} (${schema.name}) has encoding '${schema.encoding}'`);
    const text = new TextDecoder().decode(schema.data);
    if (/^\s*#/m.test(text)) fail(`schema ${schema.name} holds a preprocessor line`);
    readers.set(id, new MessageReader(schema.name, parseIDL(text)));
  }
  return readers;
}

// A DDS topic's channel (rt/...) carries its type and QoS; camera_node's frames (camera_frames/<id>)
// their type and camera.
function checkChannel(channel) {
  if (channel.messageEncoding !== "cdr") fail(`channel ${channel.topic} has message encoding '${channel.messageEncoding}'`);
  const keys = channel.topic.startsWith("camera_frames/") ? ["dds_type", "camera_id"]
                                                          : ["dds_type", "reliability", "durability", "history", "history_depth"];
  for (const key of keys) {
    if (!(key in Object.fromEntries(channel.metadata))) fail(`channel ${channel.topic} has no metadata '${key}'`);
  }
}

function valueAt(object, path) {
  let v = object;
  for (const part of path.split(".")) {
    if (v === undefined || v === null) return undefined;
    v = part === "length" ? v.length : v[part];
  }
  return v;
}

function same(decoded, expected) {
  if (typeof decoded === "bigint") return decoded.toString() === String(expected);
  return decoded === expected;
}

// Every decoded message against its expectation (by key); every key seen.
function checkExpectations(expect, decodedByTopic) {
  for (const [topic, e] of Object.entries(expect.topics)) {
    const decoded = decodedByTopic.get(topic) ?? [];
    if (decoded.length < (e.min_count ?? 1) || decoded.length > (e.max_count ?? Infinity)) {
      fail(`${topic}: ${decoded.length} messages, expected ${e.min_count ?? 1} to ${e.max_count ?? "any"}`);
    }
    const seen = new Set();
    for (const message of decoded) {
      const key = valueAt(message, e.key);
      const wanted = e.messages.find((m) => same(key, m[e.key]));
      if (!wanted && e.ignore_others) continue;
      if (!wanted) fail(`${topic}: a message with ${e.key} = ${key} was not published`);
      for (const [path, value] of Object.entries(wanted)) {
        const got = valueAt(message, path);
        if (!same(got, value)) fail(`${topic} (${e.key} = ${key}): ${path} is ${got}, expected ${value}`);
      }
      seen.add(String(key));
    }
    for (const m of e.messages) {
      if (!seen.has(String(m[e.key]))) fail(`${topic}: no message with ${e.key} = ${m[e.key]}`);
    }
  }
}

async function checkIndexed(bytes, args) {
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
  if (reader.dataSectionCrc !== undefined && reader.dataSectionCrc !== 0) {
    const crc = crc32(bytes.subarray(0, Number(reader.dataEndOffset)));
    if (crc !== reader.dataSectionCrc) fail(`data section CRC ${crc} != ${reader.dataSectionCrc} in Data End`);
  }
  for (const channel of reader.channelsById.values()) checkChannel(channel);
  const readers = schemaReaders(reader.schemasById);
  const decodedByTopic = new Map();
  const readByChannel = new Map();  // a topic has a channel per writer
  let count = 0;
  for await (const message of reader.readMessages({ validateCrcs: true })) {
    const channel = reader.channelsById.get(message.channelId);
    readByChannel.set(message.channelId, (readByChannel.get(message.channelId) ?? 0n) + 1n);
    const decoded = readers.get(channel.schemaId).readMessage(message.data);
    if (!decodedByTopic.has(channel.topic)) decodedByTopic.set(channel.topic, []);
    decodedByTopic.get(channel.topic).push(decoded);
    ++count;
  }
  const stats = reader.statistics;
  if (!stats) fail("no Statistics record");
  if (stats.messageCount !== BigInt(count)) fail(`Statistics count ${stats.messageCount} messages, ${count} were read`);
  for (const [id, n] of stats.channelMessageCounts) {
    const topic = reader.channelsById.get(id).topic;
    if ((readByChannel.get(id) ?? 0n) !== n) fail(`Statistics count ${n} messages on channel ${id} (${topic})`);
  }
  if (args.expect) checkExpectations(JSON.parse(readFileSync(args.expect, "utf8")), decodedByTopic);
  for (const [topic, decoded] of decodedByTopic) console.log(`${topic}: ${decoded.length} messages decoded`);
  console.log(`indexed: ${count} messages, ${reader.chunkIndexes.length} chunks, CRCs checked`);
}

async function checkTruncated(bytes, args) {
  const stream = new McapStreamReader({ validateCrcs: true, decompressHandlers: await loadDecompressHandlers() });
  stream.append(bytes);
  const schemas = new Map(), channels = new Map();
  let readers = new Map();
  let count = 0;
  for (let record; (record = stream.nextRecord()); ) {
    if (record.type === "Schema") {
      schemas.set(record.id, record);
      readers = schemaReaders(schemas);
    }
    if (record.type === "Channel") {
      checkChannel(record);
      channels.set(record.id, record);
    }
    if (record.type === "Message") {
      readers.get(channels.get(record.channelId).schemaId).readMessage(record.data);
      ++count;
    }
  }
  if (stream.done()) fail("the file is complete, not truncated");
  if (args.messages !== undefined && count !== args.messages) fail(`${count} messages decoded, expected ${args.messages}`);
  console.log(`stream: ${count} messages decoded before the end (${stream.bytesRemaining()} bytes of a cut record left)`);
}

const args = parseArgs(process.argv.slice(2));
const bytes = new Uint8Array(readFileSync(args.file));
try {
  await (args.truncated ? checkTruncated(bytes, args) : checkIndexed(bytes, args));
} catch (e) {
  fail(e.message);
}
