// Independent reader check: a Harrier recording opens in the official TypeScript
// MCAP reader (@mcap/core, streaming: the files are unchunked) and every CDR payload
// decodes with the OMG IDL schema recorded in the file (@foxglove/omgidl-parser +
// @foxglove/omgidl-serialization). Per topic and source it also checks header.seq
// continuity. Usage: node check_recording.mjs FILE.mcap [--min-topics N]
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";

const file = process.argv[2];
const minTopics = Number(process.argv[process.argv.indexOf("--min-topics") + 1] ?? 1) || 1;
const reader = new McapStreamReader({ validateCrcs: true });
reader.append(new Uint8Array(readFileSync(file)));

const schemas = new Map();
const channels = new Map();
const stats = new Map(); // topic -> {count, sources: Map(source -> {first,last,missing})}
let footer = false;
let failures = 0;
for (let rec; (rec = reader.nextRecord()); ) {
  if (rec.type === "Schema") {
    if (rec.encoding !== "omgidl") throw new Error(`schema ${rec.name}: encoding ${rec.encoding}`);
    const text = new TextDecoder().decode(rec.data);
    schemas.set(rec.id, { name: rec.name, reader: new MessageReader(rec.name, parseIDL(text)) });
  } else if (rec.type === "Channel") {
    if (rec.messageEncoding !== "cdr") throw new Error(`channel ${rec.topic}: ${rec.messageEncoding}`);
    channels.set(rec.id, { topic: rec.topic, schema: schemas.get(rec.schemaId), metadata: rec.metadata });
  } else if (rec.type === "Message") {
    const ch = channels.get(rec.channelId);
    let msg;
    try {
      msg = ch.schema.reader.readMessage(rec.data);
    } catch (e) {
      if (failures++ < 5) console.error(`${ch.topic}: decode failed: ${e.message}`);
      continue;
    }
    const s = stats.get(ch.topic) ?? { count: 0, type: ch.schema.name, sources: new Map(), example: msg };
    s.count++;
    const src = msg.header.source;
    const seq = Number(msg.header.seq);
    const q = s.sources.get(src);
    if (!q) s.sources.set(src, { first: seq, last: seq, missing: 0 });
    else {
      if (seq > q.last + 1) q.missing += seq - q.last - 1;
      q.last = Math.max(q.last, seq);
    }
    if (rec.publishTime > rec.logTime) failures++; // source stamp after receive: impossible
    stats.set(ch.topic, s);
  } else if (rec.type === "Footer") {
    footer = true;
  }
}
if (!reader.done()) throw new Error("the MCAP stream reader did not reach the end of the file");
console.log(`@mcap/core: ${schemas.size} schemas, ${channels.size} channels, footer ${footer}`);
for (const [topic, s] of stats) {
  for (const [src, q] of s.sources) {
    console.log(`${topic.padEnd(24)} ${s.type.padEnd(28)} ${String(s.count).padStart(7)} decoded  source ${src} seq ${q.first}..${q.last} missing ${q.missing}`);
  }
}
const state = stats.get("harrier/state");
if (state) {
  const e = state.example;
  console.log(`example harrier/state: seq ${e.header.seq} valid ${e.valid} x ${e.state[0].toFixed(4)} theta ${e.state[2].toFixed(4)} P00 ${e.covariance[0].toExponential(3)}`);
}
if (!footer) throw new Error("no footer");
if (failures > 0) throw new Error(`${failures} messages failed to decode or had impossible stamps`);
if (stats.size < minTopics) throw new Error(`only ${stats.size} topics with messages, expected >= ${minTopics}`);
console.log("independent reader check: PASS");
