// A client that falls behind: subscribes to some topics, reads a message on each, then stops
// reading (the server's writes back up and its backlog drops the oldest) until a line on stdin,
// then reads on and prints the poses it received from then on.
// Usage: node lossy.js ws://127.0.0.1:PORT POSE_TOPIC OTHER_TOPIC
// Prints {"stalled": true} once it has stopped reading, then, after the line on stdin and
// SECONDS (the line's number) of reading, {"poses": [x of each pose received after resuming]}.
"use strict";

const readline = require("readline");
const { FoxgloveClient, finish, runMain } = require("./foxglove_client");

async function main() {
  const [url, poseTopic, otherTopic] = process.argv.slice(2);
  const client = await new FoxgloveClient(url).connect();
  await client.waitFor(() => client.channel(poseTopic) && client.channel(otherTopic), "the channels");
  client.subscribe([client.channel(poseTopic), client.channel(otherTopic)]);
  await client.waitFor(() => client.messages(poseTopic).length > 0 && client.messages(otherTopic).length > 0,
    "a message on each topic");
  client.ws._socket.pause();
  process.stdout.write(JSON.stringify({ stalled: true }) + "\n");
  const line = await new Promise((resolve) => readline.createInterface({ input: process.stdin }).once("line", resolve));
  const before = client.received.length;
  client.ws._socket.resume();
  await new Promise((resolve) => setTimeout(resolve, Number(line) * 1000));
  const poses = client.received.slice(before).filter((r) => r.topic === poseTopic)
    .map((r) => r.message.pose.position.x);
  await finish(client, { poses });
}

runMain("lossy", main);
