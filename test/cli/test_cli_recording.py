"""``cellworld record``, ``bag info``, ``play`` and ``replay`` against a live node in another
process; bags read back with two independent readers (rosbags with the Jazzy type store, and
the mcap library with its ROS 2 decoder)."""

from __future__ import annotations

import random
import signal
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.exceptions import EndOfFile
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import SetBool, Trigger

from cellworld_ros.client import Client

from cli_helpers import (STORE, Recording, cellworld, mcap_messages, rewrite, rosbags_messages,
                         start_node)

NODE_TOPICS = {"/cellworld/world_info", "/cellworld/points", "/cellworld/markers",
               "/cellworld/edits", "/clock", "/diagnostics"}
DEEP_LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    worlds = tmp_path_factory.mktemp("worlds")
    with start_node(worlds, scene="sandbox", world_size=[24, 24, 24], start_paused=False,
                    step_rate_hz=40.0, points_rate_hz=5.0) as process:
        process.worlds = worlds
        yield process


@pytest.fixture(scope="module")
def client(node):
    with Client("cellworld_recording_test") as c:
        yield c


def metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_record_reads_back_with_rosbags_and_mcap(node, client, tmp_path):
    clouds = client.collect("/cellworld/points", PointCloud2, qos=DEEP_LATCHED, raw=True)
    bag = tmp_path / "run"
    recording = Recording(bag, "--quiet")
    assert client.edit("/cellworld/spawn", box=[0.5, 0.5, 1.5, 1.5, 1.5, 2.0],
                       element="water").successful
    time.sleep(2.5)
    code, out, err = recording.stop(signal.SIGINT)
    assert code == 0, err
    assert out.splitlines()[-1].startswith(f"wrote {bag}: ")  # (Fast DDS may log on stdout)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    meta = metadata(bag)
    assert meta["version"] == 9 and meta["ros_distro"] == "jazzy"
    assert meta["storage_identifier"] == "mcap" and meta["relative_file_paths"] == ["run_0.mcap"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"][0]
           for t in meta["topics_with_message_count"]}
    assert set(qos) == NODE_TOPICS
    assert qos["/cellworld/edits"]["depth"] == 1000
    assert qos["/cellworld/edits"]["durability"] == "transient_local"
    assert qos["/diagnostics"]["durability"] == "volatile"
    assert all(q["reliability"] == "reliable" for q in qos.values())

    by_rosbags = rosbags_messages(bag)
    by_mcap = mcap_messages(bag / "run_0.mcap")
    assert by_rosbags == by_mcap
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {topic: len(found) for topic, found in by_rosbags.items()}
    assert counts["/clock"] > 50 and counts["/diagnostics"] >= 2 and counts["/cellworld/edits"]
    # what the recorder wrote is what a subscriber received, byte for byte
    received = set(bytes(c) for c in clouds)
    assert by_rosbags["/cellworld/points"] and set(by_rosbags["/cellworld/points"]) <= received
    with (bag / "run_0.mcap").open("rb") as stream:
        channels = make_reader(stream).get_summary().channels.values()
        for channel in channels:
            assert b"transient_local" in channel.metadata["offered_qos_profiles"].encode() or (
                channel.topic == "/diagnostics")
    info = cellworld("bag", "info", str(bag))
    assert info.returncode == 0, info.stderr
    assert "/cellworld/edits" in info.stdout and "keep_last 1000" in info.stdout
    assert "Runs:" in info.stdout and "jazzy" in info.stdout


def test_sqlite3_bag_stopped_by_sigterm(node, tmp_path):
    bag = tmp_path / "lite"
    recording = Recording(bag, "--storage", "sqlite3", "--quiet", "/clock", "~/world_info")
    time.sleep(1.5)
    code, _, err = recording.stop(signal.SIGTERM)
    assert code == 0, err
    assert sorted(p.name for p in bag.iterdir()) == ["lite_0.db3", "metadata.yaml"]
    meta = metadata(bag)
    assert meta["storage_identifier"] == "sqlite3" and meta["ros_distro"] == "jazzy"
    found = rosbags_messages(bag)
    assert set(found) == {"/clock", "/cellworld/world_info"}
    assert len(found["/clock"]) > 20 and len(found["/cellworld/world_info"]) == 1


def test_zstd_compressed_mcap_reads_back(node, tmp_path):
    bag = tmp_path / "packed"
    recording = Recording(bag, "--compression", "zstd", "--quiet")
    time.sleep(1.5)
    code, _, err = recording.stop(signal.SIGINT)
    assert code == 0, err
    assert rosbags_messages(bag) == mcap_messages(bag / "packed_0.mcap")


def test_refuses_existing_bag_unwritable_path_and_unknown_topic(node, tmp_path):
    existing = tmp_path / "taken"
    existing.mkdir()
    result = cellworld("record", "-o", str(existing))
    assert result.returncode == 1 and "exists already" in result.stderr
    assert list(existing.iterdir()) == []
    nowhere = tmp_path / "no" / "such" / "bag"
    result = cellworld("record", "-o", str(nowhere))
    assert result.returncode == 1 and "does not exist" in result.stderr
    assert not (tmp_path / "no").exists()
    bag = tmp_path / "typo"
    result = cellworld("record", "-o", str(bag), "--timeout", "5", "/cellworld/pionts")
    assert result.returncode == 1 and "no publisher of /cellworld/pionts" in result.stderr
    assert "/cellworld/points" in result.stderr  # what the node does publish
    assert not bag.exists()
    assert cellworld("record", str(bag)).returncode == 2  # no -o


def test_sigkill_leaves_every_written_chunk_readable(node, tmp_path):
    bag = tmp_path / "killed"
    recording = Recording(bag, "--quiet")
    time.sleep(3.0)
    killed_at = time.time_ns()
    recording.proc.kill()
    recording.proc.wait(10)
    assert not (bag / "metadata.yaml").exists()  # close() never ran
    topics, stamps = {}, []
    with (bag / "killed_0.mcap").open("rb") as stream:
        decoder = DecoderFactory()
        schemas, decoders = {}, {}
        try:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=False).records:
                kind = type(record).__name__
                if kind == "Schema":
                    schemas[record.id] = record
                elif kind == "Channel":
                    decoders[record.id] = (record.topic, decoder.decoder_for(
                        record.message_encoding, schemas[record.schema_id]))
                elif kind == "Message":
                    topic, decode = decoders[record.channel_id]
                    decode(record.data)
                    topics[topic] = topics.get(topic, 0) + 1
                    stamps.append(record.log_time)
        except EndOfFile:  # the kill may cut the last record short: everything before it counts
            pass
    assert set(topics) == NODE_TOPICS
    assert topics["/clock"] > 40
    # chunks are written out twice a second: at most the last moments are lost
    assert max(stamps) > killed_at - 2.0e9


def random_edits(client: Client, rng: random.Random, count: int) -> None:
    for _ in range(count):
        x, y = rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0)
        kind = rng.choice(["spawn", "spawn", "remove", "sphere"])
        if kind == "spawn":
            r = client.edit("/cellworld/spawn", box=[x, y, 1.6, x + 0.3, y + 0.3, 2.2],
                            element=rng.choice(["sand", "water", "stone", "lava"]),
                            mode=rng.choice(["fill", "replace"]))
        elif kind == "sphere":
            r = client.edit("/cellworld/spawn", sphere=[x, y, 1.8, 0.25], element="water")
        else:
            r = client.edit("/cellworld/remove", box=[x, y, 0.0, x + 0.4, y + 0.4, 2.4])
        assert r.successful, r.reason
        time.sleep(rng.uniform(0.0, 0.15))


@pytest.fixture(scope="module")
def recorded_run(node, client, tmp_path_factory):
    """A bag of a running node: random edits, a reset, more edits, two edits at one step of a
    paused stretch (seq 3 and 4 of the second run), then more random edits."""
    bag = tmp_path_factory.mktemp("replay") / "edits"
    rng = random.Random(11)
    recording = Recording(bag, "--quiet")
    random_edits(client, rng, 6)
    assert client.call("/cellworld/reset_simulation", Trigger).success
    random_edits(client, rng, 1)
    client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=True))
    time.sleep(0.2)
    assert client.edit("/cellworld/spawn", box=[1.0, 1.0, 1.0, 1.4, 1.4, 1.4],
                       element="sand").successful
    assert client.edit("/cellworld/spawn", box=[1.0, 1.0, 1.5, 1.4, 1.4, 1.9],
                       element="water").successful
    client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=False))
    random_edits(client, rng, 5)
    time.sleep(2.2)  # two more /diagnostics
    code, _, err = recording.stop()
    assert code == 0, err
    return bag


def test_replay_of_a_recorded_run_gives_identical_hashes(recorded_run):
    result = cellworld("replay", str(recorded_run))
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert "2 runs, every hash identical" in lines[-1]
    assert "run 2:" in result.stdout and "identical" in lines[1]
    checked = [int(line.split(" hashes checked")[0].rsplit(" ", 1)[1]) for line in lines[:2]]
    assert checked[0] > 6 and checked[1] > 7  # edits and /diagnostics hashes
    info = cellworld("bag", "info", str(recorded_run))
    assert "Runs:               2" in info.stdout, info.stdout


def replay_rewritten(source: Path, target: Path, topic: str, change):
    """``cellworld replay`` of a rewritten copy of the bag (see :func:`rewrite`), which must
    fail; its result."""
    rewrite(source, target, topic, change)
    result = cellworld("replay", str(target))
    assert result.returncode == 1, result.stdout
    return result


def _seq(event) -> int:
    return next(p.value.integer_value for p in event.changed_parameters if p.name == "seq")


def _paused_edit(bag: Path) -> tuple[int, int]:
    """(run start count, step) of the second run's seq 3 edit: the first of the paused pair."""
    events = [STORE.deserialize_cdr(d, "rcl_interfaces/msg/ParameterEvent")
              for d in rosbags_messages(bag)["/cellworld/edits"]]
    starts = [i for i, e in enumerate(events) if e.node == "reset_simulation"]
    target = events[starts[-1] + 2]
    assert _seq(target) == 3
    step = next(p.value.integer_value for p in target.changed_parameters if p.name == "step")
    return starts[-1], step


def test_a_removed_edit_is_caught_at_its_step(recorded_run, tmp_path):
    reset_at, step = _paused_edit(recorded_run)
    seen = []

    def drop_one(event):
        seen.append(event)
        if len(seen) - 1 == reset_at + 2:  # the second run's seq 3
            return None
        return event

    result = replay_rewritten(recorded_run, tmp_path / "gap", "/cellworld/edits", drop_one)
    assert "run 2: scene sandbox" in result.stderr
    assert f"seq gap caught at step {step}: expected edit seq 3" in result.stderr

    # the same edit removed and the later ones renumbered: the hashes catch it
    seen.clear()

    def drop_and_renumber(event):
        seen.append(event)
        index = len(seen) - 1
        if index == reset_at + 2:
            return None
        if index > reset_at + 2:  # the second run is the bag's last
            for p in event.changed_parameters:
                if p.name == "seq":
                    p.value.integer_value -= 1
        return event

    result = replay_rewritten(recorded_run, tmp_path / "renumbered", "/cellworld/edits",
                              drop_and_renumber)
    assert f"state differs at step {step}: after edit seq 3 (spawn)" in result.stderr


def test_play_refuses_a_topic_not_in_the_bag(recorded_run):
    result = cellworld("play", str(recorded_run), "--topics", "/nope")
    assert result.returncode == 1 and "not in" in result.stderr and "/clock" in result.stderr


def test_replay_live_drives_the_node_through_the_run(recorded_run, node):
    result = cellworld("replay", "--live", str(recorded_run), timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 runs, every hash identical" in result.stdout




def test_replay_live_refuses_another_world(recorded_run, node, tmp_path):
    def resize(message):
        document = yaml.safe_load(message.data)
        document["world_size"] = [16, 16, 16]
        message.data = yaml.safe_dump(document, sort_keys=False)
        return message

    other = tmp_path / "other_world"
    rewrite(recorded_run, other, "/cellworld/world_info", resize)
    result = cellworld("replay", "--live", str(other))
    assert result.returncode == 1, result.stdout
    assert "refused" in result.stderr and "world_size differ" in result.stderr


def test_a_run_from_load_world_takes_its_snapshot_from_the_worlds_dir(node, client, tmp_path):
    assert client.edit("/cellworld/save_world", name="snap_a").successful
    bag = tmp_path / "loaded"
    recording = Recording(bag, "--quiet")
    assert client.edit("/cellworld/load_world", name="snap_a").successful
    random_edits(client, random.Random(5), 3)
    time.sleep(1.2)
    code, _, err = recording.stop()
    assert code == 0, err
    result = cellworld("replay", str(bag), "--worlds-dir", str(node.worlds))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "snapshot 'snap_a'" in result.stdout and "every hash identical" in result.stdout
    result = cellworld("replay", str(bag), "--worlds-dir", str(tmp_path))
    assert result.returncode == 1
    assert "needs snapshot 'snap_a', not found in" in result.stderr
    assert client.edit("/cellworld/save_world", name="snap_a").successful  # another state now
    result = cellworld("replay", str(bag), "--worlds-dir", str(node.worlds))
    assert result.returncode == 1
    assert "snapshot 'snap_a'" in result.stderr and "is not the one loaded" in result.stderr


def test_a_wrong_diagnostics_hash_is_caught_at_its_step(recorded_run, tmp_path):
    changed = []

    def corrupt_the_third(message):
        values = {kv.key: kv for kv in message.status[0].values}
        changed.append(int(values["step"].value))
        if len(changed) == 3:
            values["state_hash"].value = "0" * 32
        return message

    result = replay_rewritten(recorded_run, tmp_path / "bad_diagnostics", "/diagnostics",
                              corrupt_the_third)
    assert f"state differs at step {changed[2]}: /diagnostics recorded {'0' * 32}" in result.stderr
