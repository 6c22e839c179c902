"""Write rosbag2 directories: ``metadata.yaml`` version 9 + one MCAP file, zstd chunks.

No ROS import: the recorder node hands serialized CDR bytes, topic names, type names, QoS
profiles (rosbag2 v9 dicts) and RIHS01 type hashes to :class:`BagWriter`, which writes them
with rosbags' ``Writer(path, version=9, storage_plugin=MCAP)``.

Crash safety: rosbags buffers messages in an in-memory chunk and writes it once it exceeds
1 MiB. :class:`BagWriter` also closes the chunk whenever it has held messages for
``flush_period_s`` of wall time (checked on every write and by :meth:`BagWriter.flush`, which
the recorder calls from a timer) and flushes the file, so a SIGKILL loses at most about one
flush period of messages; ``ppc-bag reindex`` rebuilds the bag from the chunks on disk.
"""

from __future__ import annotations

import struct
import time
import zlib
from collections.abc import Mapping, Sequence
from io import BytesIO
from pathlib import Path
from typing import Any

from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, write_channel, write_string

from ppc_ros.conversions.typestore import jazzy_typestore
from ppc_ros.errors import BagError

QosDict = dict[str, Any]


def default_qos(
    reliability: str = 'reliable', durability: str = 'volatile', depth: int = 10
) -> QosDict:
    """A rosbag2 v9 QoS profile dict (keep_last, no deadline/lifespan, automatic liveliness)."""
    zero = {'sec': 0, 'nsec': 0}
    return {
        'history': 'keep_last',
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': dict(zero),
        'lifespan': dict(zero),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(zero),
        'avoid_ros_namespace_conventions': False,
    }


class _McapWriter(McapWriter):
    """rosbags' MCAP writer with rosbag2 Jazzy's ``topic_type_hash`` channel metadata.

    Adds an explicit :meth:`flush` that closes the pending chunk and pushes it to disk, and
    the chunk's uncompressed CRC-32 (rosbags writes 0 = "no CRC"), so that readers and
    ``ppc-bag reindex`` detect a chunk whose bytes changed but still decompress.
    """

    def close_chunk(self) -> None:  # noqa: D102
        crc = zlib.crc32(self.chunk.bio.getbuffer())
        start = self.bio.tell()
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + 1 + 8 + 8 + 8 + 8)  # opcode, length, start, end, size
        self.bio.write(struct.pack('<I', crc))
        self.bio.seek(end)

    def add_connection(self, connection, offered_qos_profiles: str) -> None:  # noqa: D102
        metadata = BytesIO()
        write_string(metadata, 'offered_qos_profiles')
        write_string(metadata, offered_qos_profiles)
        write_string(metadata, 'topic_type_hash')
        write_string(metadata, connection.digest)
        self.channels.append(
            Channel(
                connection.id,
                connection.msgtype,
                connection.topic,
                connection.ext.serialization_format,
                metadata.getvalue(),
            )
        )
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def flush(self) -> None:
        """Write the pending chunk (if it holds a message) and flush the file to the OS."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()

    def pending_messages(self) -> bool:
        """True when the in-memory chunk holds at least one message."""
        return bool(self.chunk.msgs)


class _Writer(Writer):
    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _McapWriter}


class BagWriter:
    """A rosbag2 (v9, MCAP, zstd chunk compression) bag being written.

    Args:
        path: bag directory to create (must not exist); the MCAP file is
            ``<path>/<name>.mcap``.
        flush_period_s: longest wall time a message waits in memory before its chunk is
            written (s); bounds what a SIGKILL loses.
        custom_data: string key/values stored in ``metadata.yaml`` ``custom_data`` (e.g.
            ``ppc_ros.scenario``, ``ppc_ros.robot_radius``).
        compress: zstd-compress MCAP chunks.

    Raises:
        BagError: the directory exists or cannot be created.

    """

    def __init__(
        self,
        path: str | Path,
        *,
        flush_period_s: float = 0.5,
        custom_data: Mapping[str, str] | None = None,
        compress: bool = True,
    ) -> None:
        self.path = Path(path)
        self.flush_period_s = float(flush_period_s)
        data = {'ppc_ros.writer': 'ppc_ros.bags.writer'}
        data.update({str(k): str(v) for k, v in (custom_data or {}).items()})
        try:
            self._writer = _Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            if compress:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in data.items():
                self._writer.set_custom_data(key, value)
            self._writer.open()
        except Exception as exc:  # rosbags WriterError, OSError
            raise BagError(f'{self.path}: cannot create bag: {exc}') from None
        self._connections: dict[str, Any] = {}
        self._chunk_started: float | None = None
        self.closed = False

    @property
    def topics(self) -> list[str]:
        """Topics added so far."""
        return list(self._connections)

    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {t: self._writer.counts[c.id] for t, c in self._connections.items()}

    def has_topic(self, topic: str) -> bool:
        """True when ``topic`` has a connection in the bag."""
        return topic in self._connections

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        qos: Sequence[QosDict] = (),
        type_hash: str | None = None,
        msgdef: str | None = None,
    ) -> None:
        """Add a topic (one connection) before writing its first message.

        Args:
            topic: topic name, e.g. ``/odom``.
            msgtype: ROS 2 type name, ``pkg/msg/Name``.
            qos: offered QoS profiles of its publishers (rosbag2 v9 dicts).
            type_hash: ``RIHS01_<hex>`` advertised by the publisher; from the Jazzy
                typestore when None.
            msgdef: message definition text (ros2msg); from the Jazzy typestore when None.

        Raises:
            BagError: the type is unknown to the typestore and no definition was given.

        """
        store = jazzy_typestore()
        if msgdef is None:
            try:
                msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            except Exception:  # rosbags raises KeyError/TypesysError for unknown types
                raise BagError(f'{self.path}: unknown message type {msgtype!r}') from None
        if not type_hash:
            type_hash = store.hash_rihs01(msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic,
            msgtype,
            msgdef=msgdef,
            rihs01=type_hash,
            offered_qos_profiles=parse_qos(list(qos)),
        )

    def write(self, topic: str, data: bytes | memoryview, t_ns: int) -> None:
        """Append one serialized CDR message received at ``t_ns`` (log time, ns)."""
        self._writer.write(self._connections[topic], int(t_ns), data)
        now = time.monotonic()
        if self._chunk_started is None:
            self._chunk_started = now
        if now - self._chunk_started >= self.flush_period_s:
            self.flush()

    def flush(self) -> None:
        """Write the pending chunk to disk now (called by the recorder's timer)."""
        if self.closed:
            return
        self._writer.storage.flush()
        self._chunk_started = None

    def flush_due(self) -> bool:
        """True when pending messages have waited ``flush_period_s`` or longer."""
        return (
            self._chunk_started is not None
            and time.monotonic() - self._chunk_started >= self.flush_period_s
        )

    def close(self) -> None:
        """Write the last chunk, the MCAP summary/footer and ``metadata.yaml``. Idempotent."""
        if self.closed:
            return
        self.closed = True
        self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def qos_dicts(qos: Sequence[Any]) -> list[QosDict]:
    """rosbags ``Qos`` tuples → rosbag2 v9 dicts (the inverse of what :class:`BagWriter` takes)."""
    return dump_qos_v9(list(qos))
