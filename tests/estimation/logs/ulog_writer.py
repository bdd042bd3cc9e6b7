"""A minimal ULog writer for the tests, packed by hand from the published ULog format (PX4 "ULog File Format").

File layout: a 16-byte header (magic ``ULog`` 0x01 0x12 0x35, version byte, uint64 start timestamp in µs),
then messages, each ``uint16 msg_size, uint8 msg_type`` followed by ``msg_size`` bytes:

* ``B`` flag bits (8 compat bytes, 8 incompat bytes, 3 uint64 appended offsets), first;
* ``F`` format: ``"name:type field;type field;..."`` (arrays as ``float[3] name``);
* ``A`` add-logged: ``uint8 multi_id, uint16 msg_id, name``;
* ``D`` data: ``uint16 msg_id`` then the fields packed little-endian, in format order.

Only what the reader tests need; it lives in the tests, not in the package.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

HEADER_MAGIC = b"ULog\x01\x12\x35"

_CODES = {
    "int8_t": "b",
    "uint8_t": "B",
    "bool": "?",
    "char": "c",
    "int16_t": "h",
    "uint16_t": "H",
    "int32_t": "i",
    "uint32_t": "I",
    "int64_t": "q",
    "uint64_t": "Q",
    "float": "f",
    "double": "d",
}


@dataclass
class Topic:
    """One logged topic: ``fields`` as ``(type, name)`` (``type`` may be ``"float[3]"``), one value tuple per row.

    Array fields take a sequence in their row slot. ``timestamp`` must be a ``uint64_t`` field.
    """

    name: str
    fields: Sequence[tuple[str, str]]
    rows: list[Sequence[object]] = field(default_factory=list)
    multi_id: int = 0

    def struct_format(self) -> str:
        codes = []
        for type_str, _ in self.fields:
            base, _, size = type_str.partition("[")
            count = int(size.rstrip("]")) if size else 1
            codes.append(_CODES[base] * count)
        return "<" + "".join(codes)

    def timestamp_index(self) -> int:
        return [name for _, name in self.fields].index("timestamp")


def _message(msg_type: str, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), ord(msg_type)) + payload


def _flatten(row: Sequence[object]) -> list[object]:
    values: list[object] = []
    for value in row:
        if isinstance(value, list | tuple):
            values.extend(value)
        else:
            values.append(value)
    return values


def pack_ulog(topics: Sequence[Topic], start_us: int = 0) -> bytes:
    """The bytes of a ULog v1 file holding ``topics``, data messages sorted by timestamp."""
    out = bytearray(HEADER_MAGIC + bytes([1]) + struct.pack("<Q", start_us))
    out += _message("B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
    for topic in topics:
        fields_text = "".join(f"{type_str} {name};" for type_str, name in topic.fields)
        out += _message("F", f"{topic.name}:{fields_text}".encode())
    for msg_id, topic in enumerate(topics):
        out += _message("A", struct.pack("<BH", topic.multi_id, msg_id) + topic.name.encode())
    data = []
    for msg_id, topic in enumerate(topics):
        fmt = topic.struct_format()
        stamp = topic.timestamp_index()
        for row in topic.rows:
            payload = struct.pack("<H", msg_id) + struct.pack(fmt, *_flatten(row))
            data.append((int(row[stamp]), _message("D", payload)))
    for _, message in sorted(data, key=lambda item: item[0]):
        out += message
    return bytes(out)


def write_ulog(path: Path, topics: Sequence[Topic], start_us: int = 0) -> Path:
    """Write :func:`pack_ulog` to ``path`` and return it."""
    path.write_bytes(pack_ulog(topics, start_us))
    return path
