// Server time as a client sees it: every time message that arrives in a window of wall-clock
// time. Usage: node time_rate.js ws://127.0.0.1:PORT WINDOW_MS
// Prints {"window_ms": ..., "times": ["ns", ...]} (the simulation times, in arrival order).
"use strict";

const { FoxgloveClient, finish, runMain } = require("./foxglove_client");

async function main() {
  const [url, windowText] = process.argv.slice(2);
  const windowMs = Number(windowText);
  const client = await new FoxgloveClient(url).connect();
  await client.waitFor(() => client.times.length > 0, "a first server time");
  const start = Date.now();
  await new Promise((resolve) => setTimeout(resolve, windowMs));
  const end = Date.now();
  const times = client.times.filter((t, i) => client.timeArrivals[i] >= start && client.timeArrivals[i] < end);
  await finish(client, { window_ms: end - start, times: times.map(String) });
}

runMain("time_rate", main);
