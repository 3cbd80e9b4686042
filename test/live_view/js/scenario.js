// The live-view scenario: connect, subscribe to every channel, decode the world, the
// diagnostics and the voxel grid, call spawn through the Foxglove service, set parameters
// (one writable, one read-only), publish a clicked point, and see the world change.
// Usage: node scenario.js ws://127.0.0.1:PORT '{"box": [...], "click": [x, y, z], "frame": "world"}'
// Prints one JSON object (what was seen) on stdout.
"use strict";

const { FoxgloveClient, pointStampedCdr, cloudSummary, voxelSummary, parameterValue, finish, runMain } = require("./foxglove_client");

async function main() {
  const [url, planText] = process.argv.slice(2);
  const plan = JSON.parse(planText);
  const out = {};
  const client = await new FoxgloveClient(url).connect();
  out.protocol = client.protocol;
  await client.waitFor(() => client.serverInfo && client.channel("/cellworld/points") &&
    client.services.has("/cellworld/spawn"), "channels and services");
  out.capabilities = client.serverInfo.capabilities;
  out.channels = [...client.channels.values()].map((c) => ({
    topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding,
    dependsOn: (c.schema.match(/^MSG: .*$/gm) || []).map((line) => line.slice(5)),
  }));
  out.services = [...client.services.values()].map((s) => ({ name: s.name, type: s.type }));

  client.subscribe([...client.channels.values()]);
  // (the paused, empty world has no edits yet: ~/edits is checked after the spawn)
  const topics = ["/cellworld/points", "/cellworld/world_info", "/diagnostics", "/cellworld/voxel_grid",
    "/cellworld/markers", "/cellworld/camera_frames", `/cellworld/camera/${plan.camera}/image_raw`];
  // generous: on a fresh clone the first camera image waits for the ray caster's cold JIT
  await client.waitFor(() => topics.every((t) => client.messages(t).length > 0),
    () => `a message on each of ${topics.filter((t) => client.messages(t).length === 0)}`, 240000);
  await client.waitFor(() => client.times.length > 0, "server time");
  const first = client.messages("/cellworld/points")[0];
  out.cloud_before = { ...cloudSummary(first.message), logTime: first.logTime.toString() };
  out.world_info = client.messages("/cellworld/world_info")[0].message.data;
  const diag = client.messages("/diagnostics")[0].message;
  out.diagnostics = Object.fromEntries(diag.status[0].values.map((kv) => [kv.key, kv.value]));
  out.voxels_before = voxelSummary(client.messages("/cellworld/voxel_grid")[0].message);
  out.server_time = client.times[client.times.length - 1].toString();
  const image = client.messages(`/cellworld/camera/${plan.camera}/image_raw`)[0];
  out.image = {
    width: image.message.width, height: image.message.height, encoding: image.message.encoding,
    step: image.message.step, bytes: image.message.data.length, frame: image.message.header.frame_id,
    lit: image.message.data.some((v) => v !== image.message.data[0]), logTime: image.logTime.toString(),
  };
  out.frames = client.messages("/cellworld/camera_frames")[0].message.transforms.map((t) => ({
    parent: t.parentFrameId, child: t.childFrameId, translation: t.translation,
  }));

  // spawn through the Foxglove service
  const reply = await client.callService("/cellworld/spawn", {
    parameters: [
      { name: "box", value: parameterValue(8, plan.box) },
      { name: "element", value: parameterValue(4, "sand") },
    ],
  });
  out.spawn = reply.result;
  const bad = await client.callService("/cellworld/spawn", {
    parameters: [{ name: "box", value: parameterValue(8, plan.box) }, { name: "element", value: parameterValue(4, "unobtainium") }],
  });
  out.spawn_refused = bad.result;
  const sandAfterSpawn = (c) => (c.byElement[plan.sand] || 0);
  await client.waitFor(() => client.messages("/cellworld/points").some((m) =>
    sandAfterSpawn(cloudSummary(m.message)) >= plan.expect_sand), "a cloud with the spawned sand");
  const clouds = client.messages("/cellworld/points");
  out.cloud_after_spawn = cloudSummary(clouds[clouds.length - 1].message);

  // parameters: one the node may change at run time, one read-only
  out.set_writable = await client.setParameters([{ name: "/cellworld.markers_rate_hz", value: 3 }]);
  out.set_read_only = await client.setParameters([{ name: "/cellworld.seed", value: 99 }]);
  out.get = await client.getParameters(["/cellworld.markers_rate_hz", "/cellworld.seed", "/cellworld.frame_id"]);

  // the brush: a clicked point, published as Foxglove's "publish point" tool does
  const channelId = client.advertise("/clicked_point", "cdr", "geometry_msgs/msg/PointStamped");
  const refused = client.advertise("/cellworld/points", "cdr", "sensor_msgs/msg/PointCloud2");
  client.publish(refused, new Uint8Array([0, 1, 0, 0]));
  client.publish(channelId, pointStampedCdr(plan.frame, ...plan.click));
  const jsonChannel = client.nextId;
  client.ws.send(JSON.stringify({ op: "advertise", channels: [{ id: jsonChannel, topic: "/clicked_point", encoding: "json", schemaName: "geometry_msgs/msg/PointStamped" }] }));
  client.nextId++;
  client.publish(jsonChannel, Buffer.from(JSON.stringify({ header: { frame_id: plan.frame }, point: { x: plan.click_json[0], y: plan.click_json[1], z: plan.click_json[2] } })));
  await client.waitFor(() => client.messages("/cellworld/edits").filter((m) => m.message.node === "spawn").length >= 3,
    "the brush strokes in ~/edits");
  out.edits = client.messages("/cellworld/edits").map((m) => ({
    node: m.message.node,
    request: m.message.new_parameters.map((p) => p.name),
    changed: Number((m.message.changed_parameters.find((p) => p.name === "changed") || { value: { integer_value: -1n } }).value.integer_value),
  }));
  await client.waitFor(() => client.statuses.length > 0, "a status refusing the publish on /cellworld/points");
  out.statuses = client.statuses.map((s) => s.message);
  // the cloud that holds the strokes' sand (a quiet latched topic repeats its last message, so
  // "the next cloud" may be an earlier one again)
  const strokeSand = plan.expect_sand + out.edits.slice(1).reduce((sum, e) => sum + e.changed, 0);
  await client.waitFor(() => client.messages("/cellworld/points").some((m) =>
    sandAfterSpawn(cloudSummary(m.message)) === strokeSand), `a cloud with ${strokeSand} sand after the strokes`);
  const last = client.messages("/cellworld/points").findLast((m) => sandAfterSpawn(cloudSummary(m.message)) === strokeSand);
  out.cloud_last = { ...cloudSummary(last.message), logTime: last.logTime.toString() };
  out.received_topics = [...new Set(client.received.map((r) => r.topic))].sort();
  await finish(client, out, (k, v) => (typeof v === "bigint" ? Number(v) : v));
}

runMain("scenario", main);
