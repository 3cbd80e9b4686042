// A small Foxglove WebSocket client, independent of the node's code: npm's `ws` offering the
// subprotocol foxglove.sdk.v1, ROS 2 messages decoded and encoded by
// @foxglove/rosmsg2-serialization from the schemas the server advertises, Foxglove's own
// messages decoded by protobufjs from the advertised descriptor sets.
"use strict";

const WebSocket = require("ws");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader, MessageWriter } = require("@foxglove/rosmsg2-serialization");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");

const SUBPROTOCOL = "foxglove.sdk.v1";

function ros2Definitions(schemaText) {
  return parse(schemaText, { ros2: true });
}

class FoxgloveClient {
  constructor(url) {
    this.url = url;
    this.channels = new Map(); // id -> channel (with .decode)
    this.services = new Map(); // name -> service
    this.subscriptions = new Map(); // subscription id -> channel
    this.received = []; // {topic, logTime, receivedAt, size, message}
    this.statuses = [];
    this.times = [];
    this.timeArrivals = []; // Date.now() of each server time, beside this.times
    this.waiters = [];
    this.nextId = 1;
    this.pendingCalls = new Map();
    this.pendingParams = new Map();
    this.keepPayloads = true;
  }

  connect() {
    return new Promise((resolve, reject) => {
      this.ws = new WebSocket(this.url, [SUBPROTOCOL]);
      this.ws.binaryType = "nodebuffer";
      this.ws.on("error", reject);
      this.ws.on("message", (data, isBinary) => this._onMessage(data, isBinary));
      this.ws.on("close", (code, reason) => {
        this.closed = `closed by the server (code ${code}${reason.length ? `: ${reason}` : ""})`;
        for (const w of this.waiters) w.reject(new Error(`${this.closed} while waiting for ${w.what()}`));
        this.waiters = [];
      });
      this.ws.on("open", () => {
        this.protocol = this.ws.protocol;
        resolve(this);
      });
    });
  }

  // a clean close (the closing handshake), so that the server logs nothing
  close() {
    this.closed = "closed by the client";
    this.ws.removeAllListeners("close");
    return new Promise((resolve) => {
      this.ws.once("close", resolve);
      this.ws.close(1000);
      setTimeout(() => { this.ws.terminate(); resolve(); }, 2000);
    });
  }

  _notify() {
    for (const w of [...this.waiters]) {
      if (w.check()) {
        this.waiters.splice(this.waiters.indexOf(w), 1);
        w.resolve();
      }
    }
  }

  waitFor(check, what, timeoutMs = 30000) {
    return new Promise((resolve, reject) => {
      if (check()) return resolve();
      if (this.closed) return reject(new Error(this.closed));
      const w = { check, resolve, reject, what: () => (typeof what === "function" ? what() : what) };
      this.waiters.push(w);
      setTimeout(() => {
        if (this.waiters.includes(w)) {
          this.waiters.splice(this.waiters.indexOf(w), 1);
          reject(new Error(`timed out waiting for ${w.what()}`));
        }
      }, timeoutMs);
    });
  }

  _decoderFor(channel) {
    if (channel.encoding === "cdr" && channel.schemaEncoding === "ros2msg") {
      const reader = new MessageReader(ros2Definitions(channel.schema));
      return (bytes) => reader.readMessage(bytes);
    }
    if (channel.encoding === "protobuf") {
      const set = descriptor.FileDescriptorSet.decode(Buffer.from(channel.schema, "base64"));
      const type = protobuf.Root.fromDescriptor(set).lookupType(channel.schemaName);
      return (bytes) => type.toObject(type.decode(bytes), { longs: Number, bytes: Buffer, defaults: true });
    }
    if (channel.encoding === "json") {
      return (bytes) => JSON.parse(Buffer.from(bytes).toString("utf8"));
    }
    throw new Error(`no decoder for ${channel.topic}: ${channel.encoding}/${channel.schemaEncoding}`);
  }

  _onMessage(data, isBinary) {
    if (!isBinary) {
      const msg = JSON.parse(data.toString("utf8"));
      if (msg.op === "serverInfo") this.serverInfo = msg;
      else if (msg.op === "advertise") {
        for (const c of msg.channels) {
          c.decode = this._decoderFor(c);
          this.channels.set(c.id, c);
        }
      } else if (msg.op === "advertiseServices") {
        for (const s of msg.services) this.services.set(s.name, s);
      } else if (msg.op === "status") this.statuses.push(msg);
      else if (msg.op === "parameterValues" && this.pendingParams.has(msg.id)) {
        this.pendingParams.get(msg.id)(msg.parameters);
        this.pendingParams.delete(msg.id);
      } else if (msg.op === "serviceCallFailure" && this.pendingCalls.has(msg.callId)) {
        this.pendingCalls.get(msg.callId).reject(new Error(msg.message));
        this.pendingCalls.delete(msg.callId);
      }
      this._notify();
      return;
    }
    const op = data.readUInt8(0);
    if (op === 1) {
      const channel = this.subscriptions.get(data.readUInt32LE(1));
      const logTime = data.readBigUInt64LE(5);
      const payload = data.subarray(13);
      const entry = { topic: channel.topic, logTime, receivedAt: Date.now(), size: payload.length };
      if (this.keepPayloads) entry.message = channel.decode(new Uint8Array(payload));
      this.received.push(entry);
    } else if (op === 2) {
      this.times.push(data.readBigUInt64LE(1));
      this.timeArrivals.push(Date.now());
    } else if (op === 3) {
      const callId = data.readUInt32LE(5);
      const encodingLength = data.readUInt32LE(9);
      const payload = data.subarray(13 + encodingLength);
      const pending = this.pendingCalls.get(callId);
      if (pending) {
        this.pendingCalls.delete(callId);
        pending.resolve(pending.reader.readMessage(new Uint8Array(payload)));
      }
    }
    this._notify();
  }

  channel(topic) {
    for (const c of this.channels.values()) if (c.topic === topic) return c;
    return undefined;
  }

  subscribe(channels) {
    const subscriptions = channels.map((c) => {
      const id = this.nextId++;
      this.subscriptions.set(id, c);
      return { id, channelId: c.id };
    });
    this.ws.send(JSON.stringify({ op: "subscribe", subscriptions }));
  }

  messages(topic) {
    return this.received.filter((r) => r.topic === topic);
  }

  callService(name, request, timeoutMs = 30000) {
    const service = this.services.get(name);
    if (!service) return Promise.reject(new Error(`no service ${name}`));
    const writer = new MessageWriter(ros2Definitions(service.request.schema));
    const reader = new MessageReader(ros2Definitions(service.response.schema));
    const payload = Buffer.from(writer.writeMessage(request));
    const callId = this.nextId++;
    const encoding = Buffer.from("cdr");
    const header = Buffer.alloc(13);
    header.writeUInt8(2, 0);
    header.writeUInt32LE(service.id, 1);
    header.writeUInt32LE(callId, 5);
    header.writeUInt32LE(encoding.length, 9);
    return new Promise((resolve, reject) => {
      this.pendingCalls.set(callId, { resolve, reject, reader });
      this.ws.send(Buffer.concat([header, encoding, payload]));
      setTimeout(() => reject(new Error(`no reply from ${name}`)), timeoutMs);
    });
  }

  _parameters(op, body) {
    const id = `p${this.nextId++}`;
    return new Promise((resolve, reject) => {
      this.pendingParams.set(id, resolve);
      this.ws.send(JSON.stringify({ op, id, ...body }));
      setTimeout(() => reject(new Error(`no reply to ${op}`)), 30000);
    });
  }

  getParameters(names) {
    return this._parameters("getParameters", { parameterNames: names });
  }

  setParameters(parameters) {
    return this._parameters("setParameters", { parameters });
  }

  advertise(topic, encoding, schemaName) {
    const id = this.nextId++;
    this.ws.send(JSON.stringify({ op: "advertise", channels: [{ id, topic, encoding, schemaName }] }));
    return id;
  }

  publish(clientChannelId, bytes) {
    const header = Buffer.alloc(5);
    header.writeUInt8(1, 0);
    header.writeUInt32LE(clientChannelId, 1);
    this.ws.send(Buffer.concat([header, Buffer.from(bytes)]));
  }
}

// Message definitions the client itself knows (as Foxglove does), to publish.
const POINT_STAMPED = `std_msgs/Header header
geometry_msgs/Point point
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
`;

function pointStampedCdr(frameId, x, y, z) {
  const writer = new MessageWriter(ros2Definitions(POINT_STAMPED));
  return writer.writeMessage({ header: { stamp: { sec: 0, nanosec: 0 }, frame_id: frameId }, point: { x, y, z } });
}

// PointCloud2 (decoded) -> {count, byElement: {id: n}, zMean: {id: mean}}
function cloudSummary(cloud) {
  const fields = Object.fromEntries(cloud.fields.map((f) => [f.name, f.offset]));
  const view = Buffer.from(cloud.data.buffer, cloud.data.byteOffset, cloud.data.byteLength);
  const byElement = {};
  for (let i = 0; i < cloud.width * cloud.height; i++) {
    const e = view.readUInt8(i * cloud.point_step + fields.element);
    byElement[e] = (byElement[e] || 0) + 1;
  }
  return { count: cloud.width * cloud.height, byElement, stamp: cloud.header.stamp, frame: cloud.header.frame_id };
}

// foxglove.VoxelGrid (decoded) -> {cells, opaque}
function voxelSummary(grid) {
  const data = grid.data;
  let opaque = 0;
  for (let i = grid.cellStride - 1; i < data.length; i += grid.cellStride) if (data[i] > 0) opaque++;
  return {
    cells: data.length / grid.cellStride, opaque, columns: grid.columnCount, rows: grid.rowCount,
    fields: grid.fields.map((f) => f.name), frame: grid.frameId,
  };
}

function parameterValue(type, value) {
  // rcl_interfaces/ParameterValue with every field set (the writer needs them all)
  const v = {
    type, bool_value: false, integer_value: 0n, double_value: 0, string_value: "",
    byte_array_value: new Uint8Array(), bool_array_value: [], integer_array_value: [],
    double_array_value: [], string_array_value: [],
  };
  const field = { 1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value", 8: "double_array_value" }[type];
  v[field] = type === 2 ? BigInt(value) : value;
  return v;
}

// How every script here ends: its result as one JSON line on stdout after a clean close, or
// its failure on stderr with exit code 1.
async function finish(client, out, replacer) {
  await client.close();
  process.stdout.write(JSON.stringify(out, replacer) + "\n");
  process.exit(0);
}

function runMain(name, main) {
  main().catch((err) => {
    process.stderr.write(`${name} failed: ${err.stack || err}\n`);
    process.exit(1);
  });
}

module.exports = { FoxgloveClient, SUBPROTOCOL, pointStampedCdr, cloudSummary, voxelSummary, parameterValue, finish, runMain };
