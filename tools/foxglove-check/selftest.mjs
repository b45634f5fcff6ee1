// Self-test: writes small MCAP files with @mcap/core's writer and runs check.mjs on them.
// Run: npm test --prefix tools/foxglove-check   (or: node --test tools/foxglove-check/selftest.mjs)
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { McapWriter, TempBuffer } from "@mcap/core";
import zstd from "@foxglove/wasm-zstd";

await zstd.isLoaded;
const dir = mkdtempSync(join(tmpdir(), "foxglove-check-"));
const enc = new TextEncoder();
const CHECK = new URL("./check.mjs", import.meta.url).pathname;
const POINT = { type: "object", properties: { x: { type: "number" }, label: { type: "string" }, blob: { type: "string", contentEncoding: "base64" } } };
const TF = { timestamp: { sec: 1, nsec: 0 }, parent_frame_id: "world", child_frame_id: "base",
  translation: { x: 0, y: 0, z: 1 }, rotation: { x: 0, y: 0, z: 0, w: 1 } };

// channels: [{ topic, schemaName?, schema? (object), messages: [object | string] }]
async function writeMcap(name, channels, { indexed = true, compress = true } = {}) {
  const buf = new TempBuffer();
  const w = new McapWriter({
    writable: buf, useChunks: indexed, useChunkIndex: indexed, useStatistics: indexed, useSummaryOffsets: indexed,
    useMessageIndex: indexed, useAttachmentIndex: indexed, useMetadataIndex: indexed, repeatSchemas: indexed, repeatChannels: indexed,
    compressChunk: compress ? (data) => ({ compression: "zstd", compressedData: zstd.compress(data) }) : undefined,
  });
  await w.start({ profile: "", library: "foxglove-check selftest" });
  let t = 0n;
  for (const ch of channels) {
    const schemaId = ch.schema === undefined ? 0 : await w.registerSchema({
      name: ch.schemaName ?? "test.Point", encoding: "jsonschema", data: enc.encode(JSON.stringify(ch.schema)) });
    const channelId = await w.registerChannel({ topic: ch.topic, schemaId, messageEncoding: "json", metadata: new Map() });
    for (const m of ch.messages) {
      t += 1000n;
      await w.addMessage({ channelId, sequence: 0, logTime: t, publishTime: t,
        data: enc.encode(typeof m === "string" ? m : JSON.stringify(m)) });
    }
  }
  await w.addMetadata({ name: "mvis", metadata: new Map([["k", "v"]]) });
  await w.addAttachment({ name: "a.txt", logTime: 0n, createTime: 0n, mediaType: "text/plain", data: enc.encode("hi") });
  await w.end();
  const file = join(dir, `${name}.mcap`);
  writeFileSync(file, buf.get());
  return file;
}
function check(file, ...flags) {
  try {
    return { code: 0, out: JSON.parse(execFileSync(process.execPath, [CHECK, ...flags, file], { encoding: "utf8" })) };
  } catch (e) {
    return { code: e.status, out: JSON.parse(e.stdout) };
  }
}
const good = [
  { topic: "/point", schema: POINT, messages: [{ x: 1, label: "a", blob: "AAEC" }, { x: 2 }] },
  { topic: "/free", messages: [{ anything: [1, 2] }] }, // schemaless JSON
  { topic: "/tf", schemaName: "foxglove.FrameTransform", schema: { type: "object", properties: {} }, messages: [TF] },
];

test("valid file passes (indexed, zstd)", async () => {
  const { code, out } = check(await writeMcap("good", good));
  assert.equal(code, 0, JSON.stringify(out));
  assert.equal(out.reader, "indexed");
  assert.deepEqual(out.channels.map((c) => [c.topic, c.messages, c.decoded, c.error]),
    [["/point", 2, 2, null], ["/free", 1, 1, null], ["/tf", 1, 1, null]]);
  assert.deepEqual(out.metadata, ["mvis"]);
  assert.deepEqual(out.attachments, ["a.txt"]);
});

test("valid file without index passes (streaming)", async () => {
  const { code, out } = check(await writeMcap("stream", good, { indexed: false, compress: false }));
  assert.equal(code, 0, JSON.stringify(out));
  assert.equal(out.reader, "stream");
});

test("invalid JSON message fails", async () => {
  const { code, out } = check(await writeMcap("badmsg", [{ topic: "/point", schema: POINT, messages: [{ x: 1 }, "{not json"] }]));
  assert.equal(code, 1);
  assert.equal(out.channels[0].decoded, 1);
  assert.match(out.channels[0].error, /Error decoding message on \/point/);
});

test("bad base64 fails", async () => {
  const { code, out } = check(await writeMcap("badb64", [{ topic: "/point", schema: POINT, messages: [{ blob: "@@@@" }] }]));
  assert.equal(code, 1);
  assert.match(out.channels[0].error, /Error decoding message/);
});

test("schema Foxglove cannot parse fails", async () => {
  const bad = { type: "object", properties: { x: { description: "no type" } } };
  const { code, out } = check(await writeMcap("badschema", [{ topic: "/point", schema: bad, messages: [{ x: 1 }] }]));
  assert.equal(code, 1);
  assert.match(out.channels[0].error, /Unsupported type undefined for x/);
});

test("array without items / nested arrays fail", async () => {
  for (const x of [{ type: "array" }, { type: "array", items: { type: "array", items: { type: "number" } } }]) {
    const { code } = check(await writeMcap("badarray", [{ topic: "/a", schema: { type: "object", properties: { x } }, messages: [{}] }]));
    assert.equal(code, 1, JSON.stringify(x));
  }
});

test("object without properties is accepted with a warning (fails with --strict)", async () => {
  const schema = { type: "object", properties: { pairs: { type: "array", items: { type: "object" } } } };
  const file = await writeMcap("anyobject", [{ topic: "/t", schema, messages: [{ pairs: [{ a: 1 }] }] }]);
  const { code, out } = check(file);
  assert.equal(code, 0);
  assert.equal(out.channels[0].warnings.length, 1);
  assert.equal(check(file, "--strict").code, 1);
});

test("foxglove.* message not matching @foxglove/schemas fails", async () => {
  const { rotation, ...noRotation } = TF;
  const { code, out } = check(await writeMcap("badtf", [{ topic: "/tf", schemaName: "foxglove.FrameTransform",
    schema: { type: "object", properties: {} }, messages: [noRotation] }]));
  assert.equal(code, 1);
  assert.match(out.channels[0].error, /rotation: missing required field/);
});

test("corrupted chunk fails", async () => {
  const file = await writeMcap("corrupt", good, { compress: false });
  const bytes = readFileSync(file);
  const at = bytes.indexOf("label");
  bytes[at] ^= 0x20;
  writeFileSync(file, bytes);
  const { code, out } = check(file);
  assert.equal(code, 1);
  assert.match(out.problems.join("\n"), /crc/i);
});
