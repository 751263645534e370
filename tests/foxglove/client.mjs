// A real client of the Foxglove WebSocket protocol (@foxglove/ws-protocol over `ws`), run by
// tests/foxglove.rs against `flotilla foxglove`:
//
//   node client.mjs URL PUBLISHED_SCHEMAS_DIR MESSAGES TIMEOUT_S TOPIC...
//
// Connects (retrying while the server starts), subscribes to every advertised channel, decodes
// each message as JSON and validates it against its channel's advertised JSON schema, compares
// the Foxglove channels' schemas with Foxglove's published ones, and stops once every TOPIC has
// MESSAGES messages or TIMEOUT_S has passed. Prints one JSON report on its last line.

import { readFileSync, readdirSync } from "node:fs";
import { join } from "node:path";
import wsProtocol from "@foxglove/ws-protocol"; // CommonJS: no named exports

import WebSocket from "ws";
import Ajv2020Module from "ajv/dist/2020.js";

const { FoxgloveClient } = wsProtocol;
const Ajv2020 = Ajv2020Module.default ?? Ajv2020Module;
const [url, publishedDir, messagesArg, timeoutArg, ...wanted] = process.argv.slice(2);
const needed = Number(messagesArg);
const deadline = Date.now() + Number(timeoutArg) * 1000;

// Foxglove's published definitions by schema name (`foxglove.SceneUpdate`).
const published = {};
for (const file of readdirSync(publishedDir).filter((f) => f.endsWith(".json"))) {
  const schema = JSON.parse(readFileSync(join(publishedDir, file), "utf8"));
  published[schema.title] = schema;
}

const report = {
  server: null,
  channels: {},
  received: {},
  invalid: {},
  samples: {},
  foxglove_mismatches: [],
  foxglove_checked: [],
  errors: [],
  connect_attempts: 0,
};
const ajv = new Ajv2020({ strict: false, allErrors: false });
const validators = new Map();
const publishedValidators = new Map();
const bySubscription = new Map();
const decoder = new TextDecoder();

// The parts of a JSON schema that say what a message is: everything but prose, keys in order.
const PROSE = new Set(["description", "$comment"]);
function shape(schema) {
  if (Array.isArray(schema)) return schema.map(shape);
  if (schema && typeof schema === "object") {
    return Object.fromEntries(
      Object.keys(schema)
        .filter((k) => !PROSE.has(k))
        .sort()
        .map((k) => [k, shape(schema[k])]),
    );
  }
  return schema;
}

function finish() {
  console.log(JSON.stringify(report));
  process.exit(0);
}

function done() {
  return wanted.every((t) => (report.received[t] ?? 0) >= needed);
}

// The SDK's server speaks `foxglove.sdk.v1`, the protocol the older name covers too.
const SUBPROTOCOLS = ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL];

function connect() {
  report.connect_attempts += 1;
  const ws = new WebSocket(url, SUBPROTOCOLS);
  const client = new FoxgloveClient({ ws });
  let opened = false;
  client.on("open", () => {
    opened = true;
  });
  client.on("error", (error) => {
    if (opened) report.errors.push(`client: ${error?.message ?? error}`);
  });
  client.on("close", () => {
    if (!opened && Date.now() < deadline) {
      setTimeout(connect, 200);
    } else if (!done()) {
      report.errors.push("the server closed the connection");
      finish();
    }
  });
  client.on("serverInfo", (info) => {
    report.server = {
      name: info.name,
      capabilities: info.capabilities,
      metadata: info.metadata ?? {},
    };
  });
  client.on("advertise", (channels) => {
    for (const channel of channels) {
      report.channels[channel.topic] = {
        encoding: channel.encoding,
        schemaName: channel.schemaName,
        schemaEncoding: channel.schemaEncoding,
      };
      let schema;
      try {
        schema = JSON.parse(channel.schema);
      } catch (error) {
        report.errors.push(`${channel.topic}: schema is not JSON: ${error.message}`);
        continue;
      }
      const expected = published[channel.schemaName];
      if (expected) {
        report.foxglove_checked.push(channel.schemaName);
        if (JSON.stringify(shape(expected)) !== JSON.stringify(shape(schema))) {
          report.foxglove_mismatches.push(channel.schemaName);
        }
        // Messages are checked against the published definition too, not only the advertised.
        try {
          publishedValidators.set(channel.topic, ajv.compile(expected));
        } catch (error) {
          report.errors.push(`${channel.schemaName}: published schema does not compile: ${error.message}`);
        }
      }
      try {
        validators.set(channel.topic, ajv.compile(schema));
      } catch (error) {
        report.errors.push(`${channel.topic}: schema does not compile: ${error.message}`);
      }
      bySubscription.set(client.subscribe(channel.id), channel);
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const channel = bySubscription.get(subscriptionId);
    if (!channel) return;
    const topic = channel.topic;
    let message;
    try {
      message = JSON.parse(decoder.decode(data));
    } catch (error) {
      report.errors.push(`${topic}: message is not JSON: ${error.message}`);
      return;
    }
    report.received[topic] = (report.received[topic] ?? 0) + 1;
    if (!(topic in report.samples)) report.samples[topic] = message;
    const validate = validators.get(topic);
    if (validate && !validate(message)) {
      report.invalid[topic] = (report.invalid[topic] ?? 0) + 1;
      if (report.errors.length < 20) {
        report.errors.push(`${topic}: ${ajv.errorsText(validate.errors)}`);
      }
    }
    const reference = publishedValidators.get(topic);
    if (reference && !reference(message)) {
      report.invalid[topic] = (report.invalid[topic] ?? 0) + 1;
      if (report.errors.length < 20) {
        report.errors.push(`${topic} (published schema): ${ajv.errorsText(reference.errors)}`);
      }
    }
    if (done()) {
      client.close();
      finish();
    }
  });
}

setTimeout(() => {
  report.errors.push("timed out");
  finish();
}, Math.max(0, deadline - Date.now()));
connect();
