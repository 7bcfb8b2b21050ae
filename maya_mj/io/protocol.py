"""The wire format of maya_mj's streams: one self-describing frame per message.

A frame is::

    u32   length      bytes that follow this field (header + payload), little-endian
    4s    magic       b"MAYA"
    u16   version     SCHEMA_VERSION; a reader refuses any other
    u16   type        MessageType
    u32   meta_len    bytes of the JSON that follows
    bytes meta        UTF-8 JSON: {"arrays": [{"name", "dtype", "shape"}...], ...fields},
                      padded with spaces to end on an 8-byte boundary of the body
    bytes payload     the arrays' bytes, C order, little-endian, each starting on an
                      8-byte boundary, in the order "arrays" lists them

So a reader needs no schema beforehand: the header names every array, its dtype and its
shape, and :func:`decode` returns numpy views into the received buffer (no copy). Every
count is checked against the caps below before anything is allocated, and any violation is
a :class:`ProtocolError` that says which field was wrong.
"""

from __future__ import annotations

import enum
import json
import math
import struct
from dataclasses import dataclass, field

import numpy as np

MAGIC = b"MAYA"
SCHEMA_VERSION = 1
LENGTH = struct.Struct("<I")
HEADER = struct.Struct("<4sHHI")  # magic, version, type, meta_len
MAX_MESSAGE_BYTES = 64 << 20  # a 1920x1080 RGB image is 6.2 MB; 64 MiB leaves room
# The HD map travels as meta JSON: 0.5 MB on the highway, 0.7 MB for the 2x2 town, 1.3 MB
# for a 3x3 one; 16 MiB holds a town of some 10x10 junctions. The control port's own caps
# (64 KiB a frame) keep a client from sending that much.
MAX_META_BYTES = 16 << 20
MAX_ARRAYS = 64
MAX_DIMS = 6
ALIGN = 8
# The dtypes a frame may carry, as numpy names them little-endian.
DTYPES = {"|u1", "|i1", "|b1", "<u2", "<i2", "<u4", "<i4", "<u8", "<i8", "<f4", "<f8"}


class MessageType(enum.IntEnum):
    VEHICLES = 1  # every vehicle's state at a readout
    LIDAR = 2  # one scan of the ego's LIDAR
    IMAGE = 3  # the ego's camera images
    HD_MAP = 4  # the map and the lights' states (in meta)
    CONTROL = 5  # client to simulator: the ego's controls
    GROUND_TRUTH = 6  # the perception ground truth (in meta)


class ProtocolError(ValueError):
    """A frame that breaks the format; the message says which field and how."""


@dataclass
class Message:
    type: MessageType
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


def _padded(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


def encode(message: Message) -> bytes:
    """The frame of ``message``, length prefix included."""
    specs, blobs, offset = [], [], 0
    for name, array in message.arrays.items():
        a = np.asarray(array)
        if not a.flags.c_contiguous:
            a = a.copy(order="C")
        if a.dtype.byteorder == ">":
            a = a.astype(a.dtype.newbyteorder("<"))
        dtype = a.dtype.str
        if dtype not in DTYPES:
            raise ProtocolError(f"array {name!r}: dtype {a.dtype} cannot be sent")
        specs.append({"name": name, "dtype": dtype, "shape": list(a.shape)})
        raw = a.tobytes()
        pad = _padded(len(raw)) - len(raw)
        blobs.append(raw + b"\0" * pad)
        offset += len(raw) + pad
    if len(specs) > MAX_ARRAYS:
        raise ProtocolError(f"{len(specs)} arrays; at most {MAX_ARRAYS}")
    meta = json.dumps({**message.meta, "arrays": specs}, separators=(",", ":")).encode()
    # Pad the JSON with spaces so that the payload starts 8-byte aligned in the body.
    meta += b" " * (-(HEADER.size + len(meta)) % ALIGN)
    if len(meta) > MAX_META_BYTES:
        raise ProtocolError(f"meta is {len(meta)} bytes; at most {MAX_META_BYTES}")
    header = HEADER.pack(MAGIC, SCHEMA_VERSION, int(message.type), len(meta))
    body_length = len(header) + len(meta) + offset
    if body_length > MAX_MESSAGE_BYTES:
        raise ProtocolError(f"message is {body_length} bytes; at most {MAX_MESSAGE_BYTES}")
    return b"".join([LENGTH.pack(body_length), header, meta, *blobs])


def check_length(length: int) -> None:
    """Refuse a length prefix before reading (or allocating for) the body behind it."""
    if length < HEADER.size:
        raise ProtocolError(f"length {length} is shorter than the {HEADER.size}-byte header")
    if length > MAX_MESSAGE_BYTES:
        raise ProtocolError(f"length {length} exceeds the cap of {MAX_MESSAGE_BYTES} bytes")


def decode(body: bytes | bytearray | memoryview) -> Message:
    """A message from one frame's body (the bytes after the length prefix). The arrays are
    read-only views into ``body``."""
    view = memoryview(body)
    if len(view) < HEADER.size:
        raise ProtocolError(f"frame of {len(view)} bytes is shorter than its header")
    magic, version, kind, meta_len = HEADER.unpack_from(view, 0)
    if magic != MAGIC:
        raise ProtocolError(f"magic {bytes(magic)!r} is not {MAGIC!r}: not a maya_mj frame")
    if version != SCHEMA_VERSION:
        raise ProtocolError(f"schema version {version}; this reader speaks {SCHEMA_VERSION}")
    try:
        message_type = MessageType(kind)
    except ValueError:
        raise ProtocolError(f"message type {kind} is unknown") from None
    start = HEADER.size
    if meta_len > MAX_META_BYTES or start + meta_len > len(view):
        raise ProtocolError(f"meta length {meta_len} runs past the frame ({len(view)} bytes)")
    try:
        meta = json.loads(bytes(view[start : start + meta_len]).decode())
    except (UnicodeDecodeError, ValueError) as error:  # JSONDecodeError, a 5000-digit number
        raise ProtocolError(f"meta is not UTF-8 JSON: {error}") from None
    except RecursionError:
        raise ProtocolError("meta is JSON nested too deep") from None
    if not isinstance(meta, dict):
        raise ProtocolError("meta is not a JSON object")
    specs = meta.pop("arrays", [])
    if not isinstance(specs, list) or len(specs) > MAX_ARRAYS:
        raise ProtocolError(f"meta.arrays must be a list of at most {MAX_ARRAYS} entries")
    offset = start + meta_len
    arrays = {}
    for k, spec in enumerate(specs):
        name, dtype, shape = _spec(spec, k)
        count = math.prod(shape)  # Python ints: no overflow on hostile shapes
        size = count * np.dtype(dtype).itemsize
        if size > MAX_MESSAGE_BYTES or offset + size > len(view):
            raise ProtocolError(
                f"array {name!r} ({dtype}, shape {shape}) runs past the frame's end"
            )
        arrays[name] = np.frombuffer(view, dtype=dtype, count=count, offset=offset).reshape(shape)
        offset += _padded(size)
    return Message(message_type, arrays, meta)


def _spec(spec, k: int) -> tuple[str, str, tuple[int, ...]]:
    if not isinstance(spec, dict):
        raise ProtocolError(f"meta.arrays[{k}] is not an object")
    name, dtype, shape = spec.get("name"), spec.get("dtype"), spec.get("shape")
    if not isinstance(name, str) or not name:
        raise ProtocolError(f"meta.arrays[{k}].name must be a non-empty string")
    if not isinstance(dtype, str) or dtype not in DTYPES:
        raise ProtocolError(f"meta.arrays[{k}].dtype {dtype!r} is not one of {sorted(DTYPES)}")
    if (
        not isinstance(shape, list)
        or len(shape) > MAX_DIMS
        or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape)
    ):
        raise ProtocolError(f"meta.arrays[{k}].shape {shape!r} must be up to {MAX_DIMS} sizes >= 0")
    return name, dtype, tuple(shape)
