// The live-view benchmark's client: subscribes, then counts messages, bytes and the latency
// from each message's log time (the publisher's wall clock, where the benchmark sets it) to
// its arrival. Usage: node bench.js ws://127.0.0.1:PORT '["/topic", ...]' (or '"*"': all).
// Prints {"ready": true} once subscribed; on stdin's end, the figures as one JSON line.
"use strict";

const { performance } = require("perf_hooks");
const { FoxgloveClient, finish, runMain } = require("./foxglove_client");

async function main() {
  const [url, topicsText] = process.argv.slice(2);
  const wanted = JSON.parse(topicsText);
  const client = await new FoxgloveClient(url).connect();
  client.keepPayloads = false;
  await client.waitFor(() => client.channels.size > 0 && (wanted === "*" || wanted.every((t) => client.channel(t))),
    () => `channels ${wanted}`);
  const channels = wanted === "*" ? [...client.channels.values()] : wanted.map((t) => client.channel(t));
  const arrivals = [];
  const onMessage = client._onMessage.bind(client);
  client._onMessage = (data, isBinary) => {
    const now = BigInt(Math.round((performance.timeOrigin + performance.now()) * 1e6));
    onMessage(data, isBinary);
    if (isBinary && data.readUInt8(0) === 1) arrivals.push(now);
  };
  client.subscribe(channels);
  process.stdout.write(JSON.stringify({ ready: true }) + "\n");
  process.stdin.resume();
  process.stdin.on("end", async () => {
    const out = { topics: {} };
    client.received.forEach((r, i) => {
      const t = (out.topics[r.topic] = out.topics[r.topic] || { count: 0, bytes: 0, latency_ms: [] });
      t.count += 1;
      t.bytes += r.size;
      t.latency_ms.push(Number(arrivals[i] - r.logTime) / 1e6);
    });
    await finish(client, out);
  });
}

runMain("bench", main);
