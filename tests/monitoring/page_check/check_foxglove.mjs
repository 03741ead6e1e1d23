// Reads the bridge as Foxglove's own client does (tests/monitoring/bridge_test.cc):
//   node check_foxglove.mjs ws://HOST:PORT TOPIC...
// Connects with @foxglove/ws-protocol's FoxgloveClient (subprotocol foxglove.websocket.v1), builds a
// decoder of every advertised channel from its omgidl schema (@foxglove/omgidl-parser, and
// @foxglove/omgidl-serialization for the cdr bytes), subscribes to the TOPICs and prints the first
// message of each as one JSON line {"topic", "schemaName", "message"} (byte arrays as
// {"length", "head": first 8 bytes}). Exit 0 once every topic printed, 1 naming what failed.
import wsProtocol from '@foxglove/ws-protocol';
import { parseIDL } from '@foxglove/omgidl-parser';
import { MessageReader } from '@foxglove/omgidl-serialization';
import WebSocket from 'ws';

const { FoxgloveClient } = wsProtocol;

const [url, ...topics] = process.argv.slice(2);
const pending = new Set(topics);
const decoders = new Map();  // subscription id -> { topic, schemaName, reader }

function fail(what) {
  console.log(`FAIL: ${what}`);
  process.exit(1);
}

function plain(key, value) {
  if (typeof value === 'bigint') return Number(value);
  if (ArrayBuffer.isView(value)) return { length: value.length, head: Array.from(value.slice(0, 8)) };
  return value;
}

setTimeout(() => fail(`no message of ${[...pending].join(', ')} within 15 s`), 15000);
const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
client.on('error', (e) => fail(`connection: ${e.message ?? e}`));
client.on('advertise', (channels) => {
  for (const c of channels) {
    if (c.encoding !== 'cdr' || c.schemaEncoding !== 'omgidl') fail(`${c.topic}: encoding ${c.encoding}, schema ${c.schemaEncoding}`);
    let reader;
    try {
      reader = new MessageReader(c.schemaName, parseIDL(c.schema));
    } catch (e) {
      fail(`${c.topic}: its schema does not parse: ${e.message}`);
    }
    if (pending.has(c.topic)) decoders.set(client.subscribe(c.id), { topic: c.topic, schemaName: c.schemaName, reader });
  }
});
client.on('message', ({ subscriptionId, data }) => {
  const d = decoders.get(subscriptionId);
  if (!d || !pending.has(d.topic)) return;
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  let message;
  try {
    message = d.reader.readMessage(bytes);
  } catch (e) {
    fail(`${d.topic}: a message does not decode: ${e.message}`);
  }
  console.log(JSON.stringify({ topic: d.topic, schemaName: d.schemaName, message }, plain));
  pending.delete(d.topic);
  if (pending.size === 0) {
    client.close();
    process.exit(0);
  }
});
