// Foxglove's own client library (@foxglove/ws-protocol FoxgloveClient over the `ws` package,
// subprotocol foxglove.websocket.v1) subscribing to a vehicle_sim node's Foxglove server, and
// Foxglove's own ROS 2 decoder (@foxglove/rosmsg parses the advertised ros2msg schema,
// @foxglove/rosmsg2-serialization's MessageReader decodes the CDR), as the Foxglove app does.
//
//   node client.cjs URL SECONDS TOPIC...
//
// Prints one JSON object a line: {"event": "open", "protocol": ...}, "serverInfo", "advertise"
// (every channel), then "message" (topic, log time in ns as a string, the decoded message) and
// "time" (the server's broadcast time), for SECONDS after subscribing; exit 0, or 1 on an error.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const WebSocket = require("ws");

const [url, secondsText, ...topics] = process.argv.slice(2);
const seconds = Number(secondsText);
const out = (obj) =>
  process.stdout.write(
    JSON.stringify(obj, (_k, v) =>
      typeof v === "bigint" ? v.toString() : ArrayBuffer.isView(v) ? Array.from(v) : v,
    ) + "\n",
  );
const fail = (message) => {
  out({ event: "error", message: String(message) });
  process.exit(1);
};

function connect(deadline) {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  ws.on("error", (err) => {
    // the node may still be starting: retry until the deadline
    if (Date.now() < deadline && err.code === "ECONNREFUSED") {
      setTimeout(() => connect(deadline), 200);
    } else {
      fail(err.message);
    }
  });
  ws.on("open", () => {
    out({ event: "open", protocol: ws.protocol });
    run(ws);
  });
}

function run(ws) {
  const client = new FoxgloveClient({ ws });
  const readers = new Map();   // subscription id -> [topic, MessageReader]
  const wanted = new Set(topics);
  let subscribed = false;
  client.on("error", (err) => fail(err.message ?? err));
  client.on("serverInfo", (info) => out({ event: "serverInfo", info }));
  client.on("time", ({ timestamp }) => out({ event: "time", t: timestamp }));
  client.on("advertise", (channels) => {
    out({
      event: "advertise",
      channels: channels.map(({ id, topic, encoding, schemaName, schemaEncoding }) => ({
        id, topic, encoding, schemaName, schemaEncoding,
      })),
    });
    for (const channel of channels) {
      if (!wanted.has(channel.topic)) continue;
      wanted.delete(channel.topic);
      if (channel.encoding !== "cdr" || channel.schemaEncoding !== "ros2msg") {
        fail(`${channel.topic}: encoding ${channel.encoding}, schema ${channel.schemaEncoding}`);
      }
      const reader = new MessageReader(parse(channel.schema, { ros2: true }));
      readers.set(client.subscribe(channel.id), [channel.topic, reader]);
    }
    if (!subscribed && wanted.size === 0) {
      subscribed = true;
      setTimeout(() => { client.close(); process.exit(0); }, seconds * 1000);
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const [topic, reader] = readers.get(subscriptionId);
    out({ event: "message", topic, t: timestamp, message: reader.readMessage(data) });
  });
}

connect(Date.now() + 120000);   // a node starting on a loaded machine
