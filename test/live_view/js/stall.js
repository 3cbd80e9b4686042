// A client that stops reading: subscribes to a topic, reads a few messages, then pauses its
// socket (the server's writes back up) until stdin closes.
// Usage: node stall.js ws://127.0.0.1:PORT /cellworld/points
// Prints {"stalled": true, "size": <bytes of one message>} once it has stopped reading.
"use strict";

const { FoxgloveClient, runMain } = require("./foxglove_client");

async function main() {
  const [url, topic] = process.argv.slice(2);
  const client = await new FoxgloveClient(url).connect();
  client.keepPayloads = false;
  await client.waitFor(() => client.channel(topic), `the channel ${topic}`);
  client.subscribe([client.channel(topic)]);
  await client.waitFor(() => client.messages(topic).length >= 3, `three messages on ${topic}`);
  client.ws._socket.pause(); // read nothing more: the kernel buffers fill, then the server's
  const size = client.messages(topic)[0].size;
  process.stdout.write(JSON.stringify({ stalled: true, size }) + "\n");
  process.stdin.resume();
  process.stdin.on("end", () => process.exit(0));
}

runMain("stall", main);
