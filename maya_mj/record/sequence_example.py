"""``tf.train.SequenceExample`` without TensorFlow.

Writing: a direct encoder of the protobuf wire format for the messages of TensorFlow's
public ``example.proto`` and ``feature.proto`` (Features and FeatureLists are maps, float
and int64 lists are packed), about ten times faster than building messages.

Reading: the same messages as protobuf classes, built at import from descriptors that
mirror those ``.proto`` files, so that parsing runs in protobuf's C implementation.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Collection, Mapping

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from maya_mj.record.schema import CONTEXT_FEATURES, FRAME_FEATURES, INTENT_NAMES

# -- encoding ------------------------------------------------------------------------------


def _encode_varint(value: int) -> bytes:
    value &= (1 << 64) - 1  # int64 two's complement, as protobuf encodes negatives
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


# Tags, lengths and most int64 values are small: their encodings are looked up (two bytes at
# most): a 6-frame window encodes 2.4x faster than with the loop above alone.
_SMALL_VARINTS = tuple(_encode_varint(v) for v in range(1 << 14))


def _varint(value: int) -> bytes:
    if 0 <= value < 1 << 14:
        return _SMALL_VARINTS[value]
    return _encode_varint(value)


def _field(number: int, payload: bytes) -> bytes:
    """A length-delimited field."""
    return b"".join((_varint(number << 3 | 2), _varint(len(payload)), payload))


def _feature(kind: str, values) -> bytes:
    """A ``Feature``: field 1 BytesList, 2 FloatList, 3 Int64List."""
    if kind == "float":
        packed = np.asarray(values, dtype="<f4").tobytes()
        return _field(2, _field(1, packed) if packed else b"")
    if kind == "int64":
        packed = b"".join(_varint(int(v)) for v in values)
        return _field(3, _field(1, packed) if packed else b"")
    if kind == "bytes":
        items = [v.encode() if isinstance(v, str) else bytes(v) for v in values]
        return _field(1, b"".join(_field(1, item) for item in items))
    raise ValueError(f"unknown feature kind {kind!r}")


@functools.lru_cache(maxsize=256)
def _map_key(key: str) -> bytes:
    """A map entry's key field (the schema's feature names, encoded once)."""
    return _field(1, key.encode())


def _map_entry(key: str, value: bytes) -> bytes:
    return _map_key(key) + _field(2, value)


# One frame of a float feature list: FeatureList.feature (1) -> Feature.float_list (2) ->
# FloatList.value (1, packed), one float.
_FLOAT_FRAME = np.frombuffer(bytes([0x0A, 0x08, 0x12, 0x06, 0x0A, 0x04]), dtype=np.uint8)


@functools.lru_cache(maxsize=4096)
def _int64_frame(value: int) -> bytes:
    """One frame of an int64 feature list (the values repeat: flags, lanes, intents)."""
    return _field(1, _feature("int64", [value]))


def _float_frames(values: np.ndarray) -> np.ndarray:
    """The frames of float feature lists, (features, frames) values: (features, bytes)."""
    features, length = values.shape
    frames = np.empty((features, length, 10), dtype=np.uint8)
    frames[:, :, :6] = _FLOAT_FRAME
    frames[:, :, 6:] = values.astype("<f4").reshape(features, length, 1).view(np.uint8)
    return frames.reshape(features, length * 10)


_FLOAT_LISTS = [name for name, kind in FRAME_FEATURES.items() if kind == "float"]


@functools.lru_cache(maxsize=8192)
def _int64_context_entry(name: str, value: int) -> bytes:
    """A context map entry of one int64 value, framed as Features.feature (1): ids,
    counts and flags repeat from window to window."""
    return _field(1, _map_entry(name, _feature("int64", [value])))


def _context_entry(name: str, kind: str, value) -> bytes:
    if kind == "int64" and isinstance(value, int | np.integer):
        return _int64_context_entry(name, int(value))
    return _field(1, _map_entry(name, _feature(kind, [value])))


def encode_sequence_example(
    context: Mapping[str, object], frames: Mapping[str, np.ndarray]
) -> bytes:
    """Serialise one window: ``context`` values by :data:`CONTEXT_FEATURES`, ``frames``
    arrays (one value per frame) by :data:`FRAME_FEATURES`."""
    context_entries = []
    for name, kind in CONTEXT_FEATURES.items():
        if name not in context:
            raise KeyError(f"context feature {name!r} is missing")
        context_entries.append(_context_entry(name, kind, context[name]))
    length = None
    columns = {}
    for name, kind in FRAME_FEATURES.items():
        if name not in frames:
            raise KeyError(f"frame feature {name!r} is missing")
        values = np.asarray(frames[name])
        if length is None:
            length = len(values)
        elif len(values) != length:
            raise ValueError(f"frame feature {name!r} has {len(values)} frames, not {length}")
        # A float column other than a flat float array goes to float32 on its own, flat,
        # as the list alone would (an int64 column stacked with float64 ones would round
        # twice); flat float arrays stack exactly, and are cast together below.
        if kind == "float" and not (values.ndim == 1 and values.dtype.kind == "f"):
            values = np.asarray(values, dtype="<f4").reshape(-1)
            if len(values) != length:
                raise ValueError(
                    f"frame feature {name!r} has {len(values)} values for {length} frames, "
                    "not one a frame"
                )
        columns[name] = values
    # All float lists in one array operation: a window's features are many and short.
    floats = _float_frames(np.stack([columns[name] for name in _FLOAT_LISTS]))
    float_body = dict(zip(_FLOAT_LISTS, floats, strict=True))
    lists = []
    for name, kind in FRAME_FEATURES.items():
        if kind == "float":
            body = float_body[name].tobytes()
        else:
            body = b"".join([_int64_frame(v) for v in columns[name].tolist()])
        lists.append(_map_entry(name, body))
    context_message = b"".join(context_entries)
    lists_message = b"".join([_field(1, entry) for entry in lists])
    return _field(1, context_message) + _field(2, lists_message)


# -- decoding ------------------------------------------------------------------------------


def _build_classes() -> dict[str, type]:
    """Message classes equivalent to tensorflow/core/example/{feature,example}.proto."""
    F = descriptor_pb2.FieldDescriptorProto
    file = descriptor_pb2.FileDescriptorProto(
        name="maya_mj/record/tf_example.proto", package="tensorflow", syntax="proto3"
    )

    def message(name, fields, nested=(), oneofs=()):
        m = file.message_type.add(name=name)
        for oneof in oneofs:
            m.oneof_decl.add(name=oneof)
        for number, (field_name, kind, label, type_name, oneof, packed) in enumerate(fields, 1):
            f = m.field.add(name=field_name, number=number, type=kind, label=label)
            if type_name:
                f.type_name = type_name
            if oneof is not None:
                f.oneof_index = oneof
            if packed:
                f.options.packed = True
        for entry in nested:
            m.nested_type.append(entry)
        return m

    def map_entry(name, value_type):
        entry = descriptor_pb2.DescriptorProto(name=name)
        entry.field.add(name="key", number=1, type=F.TYPE_STRING, label=F.LABEL_OPTIONAL)
        entry.field.add(
            name="value",
            number=2,
            type=F.TYPE_MESSAGE,
            label=F.LABEL_OPTIONAL,
            type_name=value_type,
        )
        entry.options.map_entry = True
        return entry

    rep, opt = F.LABEL_REPEATED, F.LABEL_OPTIONAL
    message("BytesList", [("value", F.TYPE_BYTES, rep, None, None, False)])
    message("FloatList", [("value", F.TYPE_FLOAT, rep, None, None, True)])
    message("Int64List", [("value", F.TYPE_INT64, rep, None, None, True)])
    message(
        "Feature",
        [
            ("bytes_list", F.TYPE_MESSAGE, opt, ".tensorflow.BytesList", 0, False),
            ("float_list", F.TYPE_MESSAGE, opt, ".tensorflow.FloatList", 0, False),
            ("int64_list", F.TYPE_MESSAGE, opt, ".tensorflow.Int64List", 0, False),
        ],
        oneofs=["kind"],
    )
    message(
        "Features",
        [("feature", F.TYPE_MESSAGE, rep, ".tensorflow.Features.FeatureEntry", None, False)],
        nested=[map_entry("FeatureEntry", ".tensorflow.Feature")],
    )
    message("FeatureList", [("feature", F.TYPE_MESSAGE, rep, ".tensorflow.Feature", None, False)])
    message(
        "FeatureLists",
        [
            (
                "feature_list",
                F.TYPE_MESSAGE,
                rep,
                ".tensorflow.FeatureLists.FeatureListEntry",
                None,
                False,
            )
        ],
        nested=[map_entry("FeatureListEntry", ".tensorflow.FeatureList")],
    )
    message(
        "SequenceExample",
        [
            ("context", F.TYPE_MESSAGE, opt, ".tensorflow.Features", None, False),
            ("feature_lists", F.TYPE_MESSAGE, opt, ".tensorflow.FeatureLists", None, False),
        ],
    )
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file)
    return {
        name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"tensorflow.{name}"))
        for name in ("SequenceExample", "Feature")
    }


_CLASSES = _build_classes()
SequenceExample = _CLASSES["SequenceExample"]


class SchemaError(ValueError):
    """A record parses but does not follow the dataset schema; the message says how."""


_LIST = {"float": "float_list", "int64": "int64_list", "bytes": "bytes_list"}


def _values(feature, kind: str) -> list:
    if kind == "bytes":
        return [v.decode() for v in feature.bytes_list.value]
    return list(getattr(feature, _LIST[kind]).value)


def _check_values(context: dict[str, object], frames: dict[str, np.ndarray]) -> None:
    """Values the schema allows: finite numbers, intents that name one."""
    for name, kind in CONTEXT_FEATURES.items():
        if kind == "float" and not math.isfinite(context[name]):
            raise SchemaError(f"context feature {name!r} is {context[name]}, not finite")
    for name, kind in FRAME_FEATURES.items():
        values = frames[name]
        if kind == "float" and not np.isfinite(values).all():
            raise SchemaError(f"frame feature {name!r} holds a non-finite value")
    intents = frames["intent"]
    if intents.size and (intents.min() < 0 or intents.max() >= len(INTENT_NAMES)):
        bad = sorted({int(v) for v in intents if not 0 <= v < len(INTENT_NAMES)})
        raise SchemaError(f"frame feature 'intent' holds {bad}, outside 0-{len(INTENT_NAMES) - 1}")


def decode_sequence_example(
    data: bytes, missing: Collection[str] = ()
) -> tuple[dict[str, object], dict[str, np.ndarray]]:
    """``(context, frames)`` of one serialised window, checked against the schema.

    ``missing`` names frame features that an older schema version lacks
    (:func:`~maya_mj.record.schema.missing_in`): they must be absent, and come back as zeros.
    """
    message = SequenceExample()
    try:
        message.ParseFromString(data)
    except Exception as error:  # protobuf's DecodeError and friends
        raise SchemaError(f"not a SequenceExample: {error}") from error
    context = {}
    features = message.context.feature
    for name, kind in CONTEXT_FEATURES.items():
        if name not in features:
            raise SchemaError(f"context feature {name!r} is missing")
        try:
            values = _values(features[name], kind)
        except UnicodeDecodeError as error:
            raise SchemaError(f"context feature {name!r} is not UTF-8: {error}") from None
        if len(values) != 1:
            raise SchemaError(f"context feature {name!r} holds {len(values)} {kind} values, not 1")
        context[name] = values[0]
    frames = {}
    lists = message.feature_lists.feature_list
    length = None
    for name, kind in FRAME_FEATURES.items():
        if name in missing:
            if name in lists:
                raise SchemaError(f"frame feature {name!r} is listed absent but recorded")
            continue
        if name not in lists:
            raise SchemaError(f"frame feature {name!r} is missing")
        values = []
        field = _LIST[kind]  # frame features are numbers; the hot loop of every reader
        for feature in lists[name].feature:
            value = getattr(feature, field).value
            if len(value) != 1:
                raise SchemaError(
                    f"frame feature {name!r} has a frame with {len(value)} {kind} values"
                )
            values.append(value[0])
        if length is None:
            length = len(values)
        elif len(values) != length:
            raise SchemaError(f"frame feature {name!r} has {len(values)} frames, not {length}")
        frames[name] = np.asarray(values, dtype=np.float32 if kind == "float" else np.int64)
    for name in missing:
        kind = FRAME_FEATURES[name]
        frames[name] = np.zeros(length or 0, dtype=np.float32 if kind == "float" else np.int64)
    _check_values(context, frames)
    return context, frames
