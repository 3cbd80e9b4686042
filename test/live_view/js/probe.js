// A general probe: subscribe to some topics, publish JSON messages on others, and print what
// arrived, decoded. Usage: node probe.js ws://127.0.0.1:PORT '{"subscribe": {"/topic": count},
//   "publish": [{"topic": ..., "schemaName": ..., "message": {...}}], "after": {"/topic": count}}'
// "after": counts to reach (on the subscribed topics) after publishing.
"use strict";

const { FoxgloveClient, finish, runMain } = require("./foxglove_client");

function plain(value) {
  return JSON.parse(JSON.stringify(value, (k, v) => {
    if (typeof v === "bigint") return Number(v);
    if (v && v.type === "Buffer") return { bytes: v.data.length };
    if (v instanceof Uint8Array) return { bytes: v.length };
    return v;
  }));
}

async function main() {
  const [url, planText] = process.argv.slice(2);
  const plan = JSON.parse(planText);
  const client = await new FoxgloveClient(url).connect();
  const wanted = Object.keys(plan.subscribe || {});
  await client.waitFor(() => wanted.every((t) => client.channel(t)), () => `channels ${wanted}`);
  client.subscribe(wanted.map((t) => client.channel(t)));
  const reached = (counts) => () => Object.entries(counts).every(([t, n]) => client.messages(t).length >= n);
  await client.waitFor(reached(plan.subscribe || {}), () => `messages ${JSON.stringify(plan.subscribe)}`);
  for (const p of plan.publish || []) {
    const id = client.advertise(p.topic, "json", p.schemaName);
    client.publish(id, Buffer.from(JSON.stringify(p.message)));
  }
  await client.waitFor(reached(plan.after || {}), () => `messages ${JSON.stringify(plan.after)}`);
  const out = { received: {}, statuses: client.statuses.map((s) => s.message) };
  for (const t of wanted) out.received[t] = client.messages(t).map((m) => ({ logTime: Number(m.logTime), message: plain(m.message) }));
  await finish(client, out);
}

runMain("probe", main);
