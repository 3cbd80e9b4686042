"""Standard rosbag2 bags through rosbags: writing as Jazzy's rosbag2 does, and reading back.

No rclpy here. The writer is rosbags' ``Writer`` (metadata version 9, the Jazzy type store for
definitions and type hashes) with three changes that Jazzy's layout asks for: the storage file
is ``BAG/BAG_0.mcap`` (or ``.db3``), ``ros_distro`` is ``jazzy``, and MCAP chunks are written out
at least every ``FLUSH_PERIOD_S`` (rosbags closes a chunk only past 1 MiB), each followed by a
flush to the disk, so that a recorder killed with SIGKILL leaves every chunk written until then
readable by a streaming MCAP reader.
"""

from __future__ import annotations

import os
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.errors import ReaderError, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_typestore

from .errors import CliError

ROS_DISTRO = "jazzy"
METADATA_VERSION = 9
STORAGES = ("mcap", "sqlite3")
#: A pending MCAP chunk is written out (and flushed) at least this often.
FLUSH_PERIOD_S = 0.5
#: custom_data key: when the recorder started (wall-clock ns); messages stamped before it came
#: from the latched history of their publishers.
RECORDING_STARTED = "cellworld.recording_started_ns"


def typestore():
    """The Jazzy type store (definitions and RIHS01 hashes as Jazzy has them)."""
    return get_typestore(Stores.ROS2_JAZZY)


class _McapFile(McapWriter):
    """rosbags' MCAP storage, named ``BAG_0.mcap`` as Jazzy names it."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)
        first = path / f"{path.name}_0.mcap"
        os.rename(self.path, first)  # the file is open; the name is all that changes
        self.path = first

    def write_out(self) -> None:
        """Write the pending chunk (if any) and flush the file to the disk."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()
        os.fsync(self.bio.fileno())

    def close(self, version: int, metadata: str) -> None:
        super().close(version, _jazzy(metadata))


class _Sqlite3File(Sqlite3Writer):
    """rosbags' sqlite3 storage, named ``BAG_0.db3``, with ``ros_distro: jazzy``."""

    SQLITE_SCHEMA = Sqlite3Writer.SQLITE_SCHEMA.replace("'rosbags'", f"'{ROS_DISTRO}'")

    def __init__(self, path: Path, compression: CompressionMode) -> None:  # noqa: D107
        # as rosbags' own, with the file name changed (its __init__ fixes the name)
        if compression == CompressionMode.STORAGE:
            raise WriterError("sqlite3 has no storage compression")
        self.path = path / f"{path.name}_0.db3"
        # written from the recorder's spin thread, under the recorder's lock
        self.conn = sqlite3.connect(f"file:{self.path}", uri=True, check_same_thread=False)
        self.conn.executescript(self.SQLITE_SCHEMA)
        self.cursor = self.conn.cursor()

    def write_out(self) -> None:
        self.conn.commit()

    def close(self, version: int, metadata: str) -> None:
        super().close(version, _jazzy(metadata))


def _jazzy(metadata: str) -> str:
    return metadata.replace("ros_distro: rosbags", f"ros_distro: {ROS_DISTRO}")


class _JazzyWriter(Writer):
    STORAGE_PLUGINS = {StoragePlugin.SQLITE3: _Sqlite3File, StoragePlugin.MCAP: _McapFile}

    def close(self) -> None:
        super().close()
        text = self.metapath.read_text()
        tmp = self.metapath.with_suffix(".yaml.tmp")
        tmp.write_text(_jazzy(text))
        tmp.replace(self.metapath)


def check_new_bag(path: Path) -> None:
    """Refuse an existing path or a folder that cannot be written, before anything is made."""
    if path.exists() or path.is_symlink():
        raise CliError(f"{path} exists already; not overwriting (give a new name)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise CliError(f"cannot write {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise CliError(f"cannot write {path}: folder {parent} is not writable")


class BagWriter:
    """One new bag: topics added as they are found, messages written as they come."""

    def __init__(self, path: Path, storage: str = "mcap", compression: str = "none") -> None:
        if storage not in STORAGES:
            raise CliError(f"--storage must be one of {', '.join(STORAGES)}, got {storage!r}",
                           code=2)
        if compression == "zstd" and storage == "sqlite3":
            raise CliError("--compression zstd needs --storage mcap (rosbags compresses MCAP "
                           "chunks; sqlite3 has no storage compression)", code=2)
        check_new_bag(path)
        self.path = path
        self.store = typestore()
        self._writer = _JazzyWriter(path, version=METADATA_VERSION,
                                    storage_plugin=StoragePlugin[storage.upper()])
        if compression == "zstd":
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.bytes = 0
        self._flushed = time.monotonic()
        try:
            self._writer.open()
        except (OSError, WriterError) as exc:
            raise CliError(f"cannot write {path}: {exc}") from None
        self._writer.set_custom_data(RECORDING_STARTED, str(time.time_ns()))

    def add_topic(self, topic: str, msgtype: str, qos: list[Qos]) -> None:
        if msgtype not in self.store.types:
            raise CliError(f"topic {topic}: type {msgtype} is not in the ROS 2 Jazzy type store")
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.store, offered_qos_profiles=qos)
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        self._writer.write(self._connections[topic], timestamp_ns, data)
        self.counts[topic] += 1
        self.bytes += len(data)
        now = time.monotonic()
        if now - self._flushed >= FLUSH_PERIOD_S:
            self.write_out()

    def write_out(self) -> None:
        """Everything written so far onto the disk (a killed recorder keeps it)."""
        self._writer.storage.write_out()
        self._flushed = time.monotonic()

    def close(self) -> None:
        self._writer.close()

    def abort(self) -> None:
        """Give up a bag that never started: remove what was made."""
        self._writer.abort()
        for child in sorted(self.path.glob("*")):
            child.unlink()
        self.path.rmdir()


# -- QoS as rosbag2 writes it into metadata ------------------------------------------------------
def qos_profile(reliable: bool, transient_local: bool, depth: int) -> Qos:
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


# -- reading -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str
    count: int
    qos: list[dict]


def open_bag(path: Path) -> Reader:
    """An open rosbags reader of the bag folder ``path``; CliError naming what is wrong."""
    if not (path / "metadata.yaml").is_file():
        what = "does not exist" if not path.exists() else "has no metadata.yaml"
        raise CliError(f"{path} is not a bag: it {what}")
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError) as exc:
        raise CliError(f"cannot read bag {path}: {exc}") from None
    return reader


def topics(path: Path) -> list[Topic]:
    """Each topic of the bag with its type, count and offered QoS, from metadata.yaml."""
    document = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    found = []
    for entry in document["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        qos = meta.get("offered_qos_profiles") or []
        if isinstance(qos, str):  # metadata version 8 and older: a YAML string
            qos = yaml.safe_load(qos) or []
        found.append(Topic(meta["name"], meta["type"], int(entry["message_count"]), qos))
    return found


def messages(reader: Reader, topics_wanted: list[str] | None = None
             ) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type, timestamp ns, serialized CDR) of every message, in time order."""
    connections = [c for c in reader.connections
                   if topics_wanted is None or c.topic in topics_wanted]
    for connection, timestamp, data in reader.messages(connections=connections):
        yield connection.topic, connection.msgtype, timestamp, bytes(data)
