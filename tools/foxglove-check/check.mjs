#!/usr/bin/env node
// Checks an MCAP file the way the Foxglove app reads it (see README.md).
// Usage: node check.mjs [--strict] FILE.mcap -> one JSON line on stdout; exit 0 ok, 1 problems, 2 usage.
// --strict also fails channels with warnings (schemas Foxglove accepts but cannot describe).
import { open } from "node:fs/promises";
import { createRequire } from "node:module";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";
import { parse as parseRosMsg } from "@foxglove/rosmsg";
import { MessageReader as Ros1Reader } from "@foxglove/rosmsg-serialization";
import { MessageReader as Ros2Reader } from "@foxglove/rosmsg2-serialization";
import { parseRos2idl } from "@foxglove/ros2idl-parser";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader as IdlReader } from "@foxglove/omgidl-serialization";
import base64 from "@protobufjs/base64";

const foxgloveJsonSchemas = createRequire(import.meta.url)("@foxglove/schemas/jsonschema");
const text = new TextDecoder();

// ---- JSON Schema -> deserializer, with the rules of Foxglove's parseJsonSchema -----------------
// Every object schema (root, nested, array items) needs "type": "object" ("properties" optional);
// every property needs a numeric-const "oneOf" or a single "type" among boolean/string/number/
// integer/object/array; strings may only use contentEncoding "base64"; array "items" must be a
// schema whose type is boolean/string(no contentEncoding)/number/integer/object. Internal "$ref"s
// ("#/$defs/X", "#/definitions/X") are resolved, as the current app documents.
function compileJsonSchema(root, rootName, warnings) {
  const resolve = (s, seen = new Set()) => {
    if (s == null || typeof s !== "object" || typeof s.$ref !== "string") return s;
    if (!s.$ref.startsWith("#")) throw new Error(`Unsupported external $ref ${JSON.stringify(s.$ref)}`);
    if (seen.has(s.$ref)) throw new Error(`Circular $ref ${JSON.stringify(s.$ref)}`);
    seen.add(s.$ref);
    const target = s.$ref.slice(1).split("/").filter(Boolean)
      .map((p) => decodeURIComponent(p).replace(/~1/g, "/").replace(/~0/g, "~"))
      .reduce((o, k) => (o == null ? undefined : o[k]), root);
    if (target === undefined) throw new Error(`Unresolvable $ref ${JSON.stringify(s.$ref)}`);
    return resolve(target, seen);
  };
  const decodeB64 = (str, path) => {
    const out = new Uint8Array(base64.length(str));
    if (base64.decode(str, out, 0) !== out.byteLength) throw new Error(`Failed to decode base64 data for ${path}`);
    return out;
  };
  const objectSchema = (schemaIn, typeName, keyPath, depth) => {
    if (depth > 64) throw new Error(`Schema ${typeName} nests too deeply (recursive $ref?)`);
    const schema = resolve(schemaIn);
    if (schema?.type !== "object") {
      throw new Error(`Expected "type": "object" for schema ${typeName}, got ${JSON.stringify(schema?.type)}`);
    }
    // Since Foxglove Studio v1.77 (PR #7100) a missing "properties" means "any object" (no fields
    // known to the app's panels); older versions threw "Cannot convert undefined or null to object".
    if (schema.properties == null) warnings.push(`schema ${typeName} is "type": "object" without "properties": accepted as "any object", its fields are unknown to Foxglove`);
    const steps = [];
    for (const [key, fieldIn] of Object.entries(schema.properties ?? {})) {
      const field = resolve(fieldIn);
      const path = [...keyPath, key].join(".");
      if (field == null) throw new TypeError(`Cannot read properties of ${field} (reading 'oneOf') (property ${path})`);
      if (Array.isArray(field.oneOf)) {
        if (!field.oneOf.every((alt) => typeof alt?.const === "number")) {
          throw new Error(`Unsupported type for ${path}: oneOf alternatives must have number values`);
        }
        continue;
      }
      switch (field.type) {
        case "boolean": case "number": case "integer": break;
        case "string":
          if (field.contentEncoding === "base64") {
            steps.push((v) => { if (typeof v[key] === "string") v[key] = decodeB64(v[key], path); });
          } else if (field.contentEncoding !== undefined) {
            throw new Error(`Unsupported contentEncoding ${JSON.stringify(field.contentEncoding)} in ${path}`);
          }
          break;
        case "object": {
          const sub = objectSchema(field, `${typeName}.${key}`, [...keyPath, key], depth + 1);
          steps.push((v) => { const x = v[key]; if (x != undefined && typeof x === "object") v[key] = sub(x); });
          break;
        }
        case "array": {
          const items = resolve(field.items);
          if (items == null) throw new TypeError(`Cannot read properties of ${items} (reading 'type') (array ${path} has no "items")`);
          switch (items.type) {
            case "boolean": case "number": case "integer": break;
            case "string":
              if (items.contentEncoding != undefined) {
                throw new Error(`Unsupported contentEncoding ${JSON.stringify(items.contentEncoding)} for array item ${path}`);
              }
              break;
            case "object": {
              const sub = objectSchema(items, `${typeName}.${key}`, [...keyPath, key], depth + 1);
              steps.push((v) => { if (Array.isArray(v[key])) v[key] = v[key].map(sub); });
              break;
            }
            default: throw new Error(`Unsupported type ${JSON.stringify(items.type)} for array item ${path}`);
          }
          break;
        }
        default: throw new Error(`Unsupported type ${JSON.stringify(field.type)} for ${path}`);
      }
    }
    // Foxglove chains these so the last field's step runs first; keep that order (same first error).
    return (value) => { for (let i = steps.length - 1; i >= 0; i--) steps[i](value); return value; };
  };
  return objectSchema(root, rootName, [], 0);
}

// ---- parseChannel: same dispatch and rules as Foxglove's mcap-support parseChannel --------------
const EMPTY_OK = ["std_msgs/Empty", "std_msgs/msg/Empty"];
const expectSchema = (enc, schema, want) => {
  if (!want.includes(schema?.encoding)) {
    throw new Error(`Message encoding ${enc} with ${schema == undefined ? "no encoding" : `schema encoding '${schema.encoding}'`} is not supported (expected ${want.join(" or ")})`);
  }
};
function parseChannel({ messageEncoding: enc, schema }, warnings = []) {
  if (["ros1msg", "ros2msg", "ros2idl"].includes(schema?.encoding) && schema.data.length === 0 && !EMPTY_OK.includes(schema.name)) {
    throw new Error(`Schema for ${schema.name} is empty`);
  }
  switch (enc) {
    case "json": {
      if (schema != undefined && schema.encoding !== "jsonschema") {
        throw new Error(`Message encoding json with schema encoding '${schema.encoding}' is not supported (expected jsonschema or no schema)`);
      }
      const parsed = schema && schema.data.length > 0 ? JSON.parse(text.decode(schema.data)) : undefined;
      if (parsed == undefined) return (data) => JSON.parse(text.decode(data));
      if (typeof parsed !== "object") throw new Error(`Invalid schema, expected JSON object, got ${typeof parsed}`);
      const post = compileJsonSchema(parsed, schema.name, warnings);
      return (data) => post(JSON.parse(text.decode(data)));
    }
    case "protobuf": {
      expectSchema(enc, schema, ["protobuf"]);
      const root = protobufFromBinaryDescriptor(schema.data);
      root.resolveAll();
      const type = root.lookupType(schema.name);
      return (data) => type.toObject(type.decode(data), { defaults: true });
    }
    case "ros1": {
      expectSchema(enc, schema, ["ros1msg"]);
      const reader = new Ros1Reader(parseRosMsg(text.decode(schema.data)));
      return (data) => reader.readMessage(data);
    }
    case "cdr": {
      expectSchema(enc, schema, ["ros2msg", "ros2idl", "omgidl"]);
      const src = text.decode(schema.data);
      if (schema.encoding === "omgidl") {
        const reader = new IdlReader(schema.name, parseIDL(src));
        return (data) => reader.readMessage(data);
      }
      const reader = new Ros2Reader(schema.encoding === "ros2idl" ? parseRos2idl(src) : parseRosMsg(src, { ros2: true }));
      return (data) => reader.readMessage(data);
    }
    case "flatbuffer":
      expectSchema(enc, schema, ["flatbuffer"]);
      throw new Error("flatbuffer channels are not supported by this checker");
    default:
      throw new Error(`Unsupported encoding ${enc}`);
  }
}

// ---- Conformance of JSON messages on "foxglove.X" channels to the official @foxglove/schemas --------
function conform(s, v, path) {
  if (Array.isArray(s.oneOf)) {
    return s.oneOf.some((alt) => alt.const === v) ? undefined : `${path}: expected one of ${s.oneOf.map((a) => a.const).join("/")}, got ${JSON.stringify(v)}`;
  }
  const bad = (what) => `${path}: expected ${what}, got ${v === null ? "null" : Array.isArray(v) ? "array" : typeof v}`;
  switch (s.type) {
    case "object":
      if (v === null || typeof v !== "object" || Array.isArray(v)) return bad("object");
      for (const k of s.required ?? []) if (!(k in v)) return `${path}.${k}: missing required field`;
      for (const [k, sub] of Object.entries(s.properties ?? {})) {
        const e = k in v ? conform(sub, v[k], `${path}.${k}`) : undefined;
        if (e) return e;
      }
      return undefined;
    case "array":
      if (!Array.isArray(v)) return bad("array");
      for (let i = 0; i < v.length; i++) { const e = conform(s.items, v[i], `${path}[${i}]`); if (e) return e; }
      return undefined;
    case "integer": case "number":
      if (typeof v !== "number" || (s.type === "integer" && !Number.isInteger(v))) return bad(s.type);
      if ((s.minimum !== undefined && v < s.minimum) || (s.maximum !== undefined && v > s.maximum)) return `${path}: ${v} out of range [${s.minimum ?? ""}, ${s.maximum ?? ""}]`;
      return undefined;
    case "string": case "boolean":
      return typeof v === s.type ? undefined : bad(s.type);
    default:
      return undefined;
  }
}
const officialSchema = (channel, schema) =>
  channel.messageEncoding === "json" && schema?.name?.startsWith("foxglove.") ? foxgloveJsonSchemas[schema.name.slice(9)] : undefined;

// ---- Main ---------------------------------------------------------------------------------------
const errMsg = (e) => (e instanceof Error ? e.message : String(e));
async function main(file, strict) {
  const out = { ok: true, file, reader: "stream", channels: [], metadata: [], attachments: [], problems: [], notes: [] };
  const fail = (msg) => { out.ok = false; out.problems.push(msg); };
  const infos = new Map(); // channel id -> output entry (+ deserializer while running)
  const addChannel = (ch, schema) => {
    const info = { topic: ch.topic, schema: schema?.name ?? null, schema_encoding: schema?.encoding ?? null,
      message_encoding: ch.messageEncoding, messages: 0, decoded: 0, error: null, warnings: [] };
    infos.set(ch.id, info);
    if (ch.schemaId !== 0 && schema == undefined) {
      info.error = `Missing schema info for schema id ${ch.schemaId} (channel ${ch.id}, topic ${ch.topic})`;
      return;
    }
    try {
      info.deserialize = parseChannel({ messageEncoding: ch.messageEncoding,
        schema: schema && { name: schema.name, encoding: schema.encoding, data: schema.data } }, info.warnings);
      info.official = officialSchema(ch, schema);
    } catch (e) {
      info.error = `Error in topic ${ch.topic} (channel ${ch.id}): ${errMsg(e)}`;
    }
  };
  const decode = (m) => {
    const info = infos.get(m.channelId);
    if (!info) return fail(`message on unknown channel id ${m.channelId}`);
    info.messages++;
    if (!info.deserialize) return;
    try {
      if (info.official && !info.error) {
        const e = conform(info.official, JSON.parse(text.decode(m.data)), info.schema);
        if (e) info.error = `Message at log_time ${m.logTime} does not match Foxglove schema ${info.schema}: ${e}`;
      }
      info.deserialize(m.data);
      info.decoded++;
    } catch (e) {
      info.error ??= `Error decoding message on ${info.topic} at log_time ${m.logTime}: ${errMsg(e)}`;
    }
  };

  const decompressHandlers = await loadDecompressHandlers();
  const fh = await open(file, "r");
  try {
    // 1. Indexed reader: what the app uses when the file has a summary with chunk indexes.
    let indexed;
    try {
      const size = BigInt((await fh.stat()).size);
      const readable = {
        size: async () => size,
        read: async (offset, length) => {
          const b = new Uint8Array(Number(length));
          const { bytesRead } = await fh.read(b, 0, b.length, Number(offset));
          if (bytesRead !== b.length) throw new Error(`short read at ${offset}`);
          return b;
        },
      };
      const r = await McapIndexedReader.Initialize({ readable, decompressHandlers });
      if (r.chunkIndexes.length > 0 && r.channelsById.size > 0) indexed = r;
      else out.notes.push("no chunk indexes: the app reads this file with its streaming reader");
    } catch (e) {
      out.notes.push(`indexed reader unavailable (the app falls back to streaming): ${errMsg(e)}`);
    }

    // 2. Stream every record with CRC validation; decode here too if there is no usable index.
    const schemas = new Map(), streamCounts = new Map();
    try {
      const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
      const buf = new Uint8Array(1 << 20);
      for (let pos = 0; ; ) {
        const { bytesRead } = await fh.read(buf, 0, buf.length, pos);
        if (bytesRead === 0) break;
        pos += bytesRead;
        reader.append(buf.slice(0, bytesRead));
        for (let r; (r = reader.nextRecord()); ) {
          if (r.type === "Schema") schemas.set(r.id, r);
          else if (r.type === "Channel" && !indexed && !infos.has(r.id)) addChannel(r, schemas.get(r.schemaId));
          else if (r.type === "Message") {
            streamCounts.set(r.channelId, (streamCounts.get(r.channelId) ?? 0) + 1);
            if (!indexed) decode(r);
          } else if (r.type === "Metadata") out.metadata.push(r.name);
          else if (r.type === "Attachment") out.attachments.push(r.name);
        }
      }
      if (!reader.done()) fail(`stream reader: truncated file (${reader.bytesRemaining()} unparsed bytes, no footer)`);
    } catch (e) {
      fail(`stream reader: ${errMsg(e)}`);
    }

    // 3. With an index: parseChannel for every channel, decode every message via readMessages().
    if (indexed) {
      out.reader = "indexed";
      for (const ch of indexed.channelsById.values()) addChannel(ch, indexed.schemasById.get(ch.schemaId));
      try {
        for await (const m of indexed.readMessages({ validateCrcs: true })) decode(m);
        const meta = [], att = [];
        for await (const m of indexed.readMetadata()) meta.push(m.name);
        for await (const a of indexed.readAttachments({ validateCrcs: true })) att.push(a.name);
        if (meta.length !== out.metadata.length || att.length !== out.attachments.length) {
          fail(`indexed reader found ${meta.length} metadata/${att.length} attachments, stream reader ${out.metadata.length}/${out.attachments.length}`);
        }
      } catch (e) {
        fail(`indexed reader: ${errMsg(e)}`);
      }
      for (const [id, info] of infos) {
        const n = streamCounts.get(id) ?? 0;
        if (n !== info.messages) fail(`${info.topic}: indexed reader returned ${info.messages} messages, stream reader ${n}`);
      }
    }
  } finally {
    await fh.close();
  }
  for (const info of infos.values()) {
    delete info.deserialize; delete info.official;
    if (info.error || (strict && info.warnings.length > 0)) out.ok = false;
    out.channels.push(info);
  }
  return out;
}

const args = process.argv.slice(2);
const strict = args[0] === "--strict";
const file = strict ? args[1] : args[0];
if (!file || args.length !== (strict ? 2 : 1)) {
  process.stderr.write("usage: node check.mjs [--strict] FILE.mcap\n");
  process.exit(2);
}
main(file, strict).then(
  (out) => { process.stdout.write(JSON.stringify(out) + "\n"); process.exitCode = out.ok ? 0 : 1; },
  (e) => { process.stdout.write(JSON.stringify({ ok: false, file, error: errMsg(e), channels: [], metadata: [], attachments: [] }) + "\n"); process.exitCode = 1; },
);
