"""Helpers of the ``cellworld`` tests: the command run as a user runs it (its own process), a
node in another, a recorder, bags read back (import as ``from cli_helpers import ...``)."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

from cellworld_ros.client import NodeProcess

CELLWORLD = Path(sys.executable).parent / "cellworld"
#: A small paused world: 16^3 cells of 0.1 m, nothing in it, no camera.
SMALL = {"scene": "empty_box", "world_size": [16, 16, 16], "start_paused": True,
         "points_rate_hz": 20.0, "cameras": []}


STORE = get_typestore(Stores.ROS2_JAZZY)


def cellworld(*args: str, timeout: float = 60.0, **kwargs) -> subprocess.CompletedProcess:
    """Run ``cellworld ARGS``; its exit code, stdout and stderr (less Fast DDS's own log lines,
    which it prints on stdout, for example about shared-memory ports of killed processes)."""
    result = subprocess.run([str(CELLWORLD), *args], capture_output=True, text=True,
                            timeout=timeout, env=kwargs.pop("env", os.environ.copy()), **kwargs)
    result.stdout = "".join(line for line in result.stdout.splitlines(keepends=True)
                            if "RTPS_" not in line)
    return result


def start_node(worlds: Path, **params) -> NodeProcess:
    return NodeProcess({**SMALL, "worlds_dir": str(worlds), **params})


class Recording:
    """``cellworld record`` in its own process, started and ready."""

    def __init__(self, bag: Path, *args: str, timeout: float = 60.0) -> None:
        self.bag = bag
        self.proc = subprocess.Popen([str(CELLWORLD), "record", "-o", str(bag), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # a recorder that never starts (no node: it waits for its topics) must fail the test,
        # not hang the suite on a read
        started, _, _ = select.select([self.proc.stderr], [], [], timeout)
        line = self.proc.stderr.readline() if started else ""
        if not line.startswith("recording"):
            self.proc.kill()
            rest = self.proc.stderr.read()
            pytest.fail(f"recorder did not start within {timeout} s: {line}{rest}")
        time.sleep(1.0)  # the latched history arrives

    def stop(self, sig: int = signal.SIGINT) -> tuple[int, str, str]:
        self.proc.send_signal(sig)
        out, err = self.proc.communicate(timeout=30)
        return self.proc.returncode, out, err


def rosbags_messages(bag: Path) -> dict[str, list[bytes]]:
    """Every message of the bag, serialized, by topic (each one deserialized on the way)."""
    found: dict[str, list[bytes]] = {}
    with Reader(bag) as reader:
        for connection, _, data in reader.messages():
            STORE.deserialize_cdr(data, connection.msgtype)
            found.setdefault(connection.topic, []).append(bytes(data))
    return found


def mcap_messages(path: Path) -> dict[str, list[bytes]]:
    found: dict[str, list[bytes]] = {}
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            assert decoded is not None
            found.setdefault(channel.topic, []).append(message.data)
    return found


def rewrite(source: Path, target: Path, topic: str, change) -> None:
    """A copy of the bag with each message of ``topic`` passed through ``change`` (decoded
    message in, message or None to drop it out)."""
    with Reader(source) as reader, Writer(target, version=9) as writer:
        connections = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=STORE)
                       for c in reader.connections}
        for connection, stamp, data in reader.messages():
            if connection.topic == topic:
                message = change(STORE.deserialize_cdr(data, connection.msgtype))
                if message is None:
                    continue
                data = STORE.serialize_cdr(message, connection.msgtype)
            writer.write(connections[connection.id], stamp, data)
