// Decode every message of every channel of mcap files the way Foxglove's app does for `cdr` channels:
// the schema text parsed by @foxglove/rosmsg (ros2msg) or @foxglove/ros2idl-parser (ros2idl), the
// messages read by @foxglove/rosmsg2-serialization, the file by @mcap/core with @mcap/support's
// decompression.  Prints one JSON object: {"counts": {topic: decoded}, "failures": [...]}, each failure
// {file, topic, schema, encoding, error, messages} (messages: how many it cost).
//
//   node decode.mjs FILE.mcap [FILE.mcap ...]
import { open } from "node:fs/promises";

import { parseRos2idl } from "@foxglove/ros2idl-parser";
import { parse as parseRosMsgDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";

const textDecoder = new TextDecoder();

// Foxglove's parseChannel for message encoding `cdr`: a decoder per channel, or the error it raises.
function cdrDecoder(channel, schema) {
  if (channel.messageEncoding !== "cdr") {
    throw new Error(`message encoding ${channel.messageEncoding} is not cdr`);
  }
  if (schema?.encoding !== "ros2msg" && schema?.encoding !== "ros2idl") {
    throw new Error(`schema encoding ${JSON.stringify(schema?.encoding)} is not supported (expected "ros2msg" or "ros2idl")`);
  }
  const text = textDecoder.decode(schema.data);
  const definitions = schema.encoding === "ros2idl" ? parseRos2idl(text) : parseRosMsgDefinition(text, { ros2: true });
  const reader = new MessageReader(definitions);
  return (data) => reader.readMessage(data);
}

const decompressHandlers = await loadDecompressHandlers();
const counts = {};
const failures = [];
for (const file of process.argv.slice(2)) {
  const handle = await open(file, "r");
  try {
    const reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    const decoders = new Map();
    const failed = new Map(); // channel id -> its failure record
    const fail = (channel, error) => {
      const schema = reader.schemasById.get(channel.schemaId);
      const failure = { file, topic: channel.topic, schema: schema?.name ?? "", encoding: schema?.encoding ?? "",
        error: String(error?.message ?? error), messages: 0 };
      failures.push(failure);
      failed.set(channel.id, failure);
    };
    for (const channel of reader.channelsById.values()) {
      counts[channel.topic] ??= 0;
      try {
        decoders.set(channel.id, cdrDecoder(channel, reader.schemasById.get(channel.schemaId)));
      } catch (error) {
        fail(channel, error);
      }
    }
    for await (const message of reader.readMessages()) {
      const channel = reader.channelsById.get(message.channelId);
      if (!failed.has(channel.id)) {
        try {
          decoders.get(channel.id)(message.data);
          counts[channel.topic] += 1;
          continue;
        } catch (error) {
          fail(channel, error);
        }
      }
      failed.get(channel.id).messages += 1;
    }
  } catch (error) {
    failures.push({ file, topic: "", schema: "", encoding: "", error: String(error?.message ?? error), messages: 0 });
  } finally {
    await handle.close();
  }
}
console.log(JSON.stringify({ counts, failures }));
