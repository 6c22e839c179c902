"""A real Foxglove WebSocket client for the live-view tests (protocol ``foxglove.sdk.v1``).

Speaks the protocol the foxglove-sdk server speaks: JSON text frames ``serverInfo``,
``advertise`` and ``subscribe``; binary frames ``messageData`` (opcode 1: uint32
subscription id, uint64 log time ns, payload) and ``time`` (opcode 2: uint64 ns), little
endian. Payloads are decoded per their channel's encoding: ``json`` with ``json.loads``,
``protobuf`` with the message class built from the channel's schema (a base64
FileDescriptorSet) by ``google.protobuf``.
"""

from __future__ import annotations

import base64
import json
import struct
import time
from collections import defaultdict

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 1
TIME = 2


def protobuf_class(schema_name: str, schema: bytes):
    """The protobuf message class of ``schema_name`` from a serialised FileDescriptorSet."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


class LiveClient:
    """Connect (retrying until ``timeout_s``), read the server's info and channels."""

    def __init__(self, url: str, timeout_s: float = 30.0, server=None) -> None:
        """``server``: the process that serves (a Popen); its exit ends the retries at once."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=5, legacy=True,
                                  max_size=None)
                break
            except (OSError, TimeoutError):
                if server is not None and server.poll() is not None:
                    raise AssertionError(f'the server exited ({server.returncode}) before '
                                         f'{url} accepted a connection') from None
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        assert self.ws.subprotocol == SUBPROTOCOL
        self.server_info = None
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.times: list[int] = []
        self._decoders: dict[int, tuple[str, object]] = {}  # subscription id -> (topic, dec)
        while self.server_info is None or not self.channels:
            self._handle(self.ws.recv(timeout=max(0.1, deadline - time.monotonic())))

    def _handle(self, frame) -> tuple[str, int, object] | None:
        if isinstance(frame, str):
            op = json.loads(frame)
            if op['op'] == 'serverInfo':
                self.server_info = op
            elif op['op'] == 'advertise':
                for ch in op['channels']:
                    self.channels[ch['topic']] = ch
            return None
        opcode = frame[0]
        if opcode == TIME:
            self.times.append(struct.unpack_from('<Q', frame, 1)[0])
            return None
        if opcode != MESSAGE_DATA:
            return None
        sub_id, log_ns = struct.unpack_from('<IQ', frame, 1)
        topic, decode = self._decoders[sub_id]
        return topic, log_ns, decode(bytes(frame[13:]))

    def subscribe(self, topics) -> None:
        """Subscribe to ``topics`` (each must be advertised)."""
        subs = []
        for topic in topics:
            ch = self.channels[topic]
            sub_id = len(self._decoders) + 1
            if ch['encoding'] == 'json':
                decode = json.loads
            else:
                assert ch['encoding'] == 'protobuf' and ch['schemaEncoding'] == 'protobuf', ch
                decode = protobuf_class(ch['schemaName'],
                                        base64.b64decode(ch['schema'])).FromString
            self._decoders[sub_id] = (topic, decode)
            subs.append({'id': sub_id, 'channelId': ch['id']})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def receive(self, done, timeout_s: float) -> dict[str, list]:
        """Decoded messages per topic, ``[(log time ns, message), ...]``.

        Read until ``done(messages)`` is true, ``timeout_s`` passed or the server closed.
        """
        out: dict[str, list] = defaultdict(list)
        deadline = time.monotonic() + timeout_s
        while not done(out) and time.monotonic() < deadline:
            try:
                frame = self.ws.recv(timeout=max(0.05, min(1.0, deadline - time.monotonic())))
            except TimeoutError:
                continue
            except ConnectionClosed:
                break
            got = self._handle(frame)
            if got is not None:
                out[got[0]].append(got[1:])
        return out

    def close(self) -> None:
        self.ws.close()


def decode_message(msg):
    """A ``foxglove.messages`` object → its protobuf message (through its own schema)."""
    schema = type(msg).get_schema()
    return protobuf_class(schema.name, schema.data).FromString(msg.encode())
