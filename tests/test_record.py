"""The dataset format: TFRecord framing with CRCs, and SequenceExamples TensorFlow can read."""

from __future__ import annotations

import importlib
import struct
import sys

import numpy as np
import pytest
from repository import ROOT

from maya_mj.record.schema import CONTEXT_FEATURES, FRAME_FEATURES
from maya_mj.record.sequence_example import (
    SchemaError,
    decode_sequence_example,
    encode_sequence_example,
)
from maya_mj.record.tfrecord import CorruptRecordError, RecordWriter, masked_crc, read_records, scan

CONTEXT = {
    "dataset": "A",
    "scene": "highway",
    "seed": 12,
    "episode": 12,
    "vehicle_id": 3,
    "vehicle_type": "truck",
    "start_frame": 40,
    "rate_hz": 5.0,
    "lane_width": 6.5,
}


def window(length: int = 12, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    frames = {
        name: rng.normal(size=length) * 100 if kind == "float" else rng.integers(-1, 7, length)
        for name, kind in FRAME_FEATURES.items()
    }
    frames["intent"] = rng.integers(0, 7, length)
    return frames


def test_masked_crc_matches_tensorflows_definition():
    # crc32c("123456789") = 0xE3069283, the standard check value; TFRecord masks it.
    crc = 0xE3069283
    assert masked_crc(b"123456789") == (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def test_records_round_trip_and_the_file_appears_only_when_closed(tmp_path):
    path = tmp_path / "x.tfrecord"
    with RecordWriter(path) as writer:
        for k in range(5):
            writer.write(f"record {k}".encode())
        assert not path.exists(), "no half-written file under the final name"
    assert [data for _, data in read_records(path)] == [f"record {k}".encode() for k in range(5)]
    assert not list(tmp_path.glob(".*tmp"))


def test_a_writer_that_fails_leaves_nothing(tmp_path):
    path = tmp_path / "x.tfrecord"
    with pytest.raises(RuntimeError), RecordWriter(path) as writer:
        writer.write(b"one")
        raise RuntimeError("worker died")
    assert list(tmp_path.iterdir()) == []


def _three_records(tmp_path):
    path = tmp_path / "shard.tfrecord"
    with RecordWriter(path) as writer:
        for k in range(3):
            writer.write(bytes([k]) * 100)
    return path, 12 + 100 + 4  # bytes per record


def test_a_flipped_byte_is_an_error_that_names_the_file_and_offset(tmp_path):
    path, size = _three_records(tmp_path)
    data = bytearray(path.read_bytes())
    data[size + 12 + 50] ^= 0xFF  # inside the second record's data
    path.write_bytes(bytes(data))
    with pytest.raises(
        CorruptRecordError, match=rf"shard.tfrecord: corrupt record at byte offset {size}: data CRC"
    ):
        list(read_records(path))
    good, problems = scan(path)
    assert good == [bytes([0]) * 100, bytes([2]) * 100], "the records around it survive"
    assert [p.offset for p in problems] == [size]


def test_a_truncated_file_is_an_error_at_the_last_records_offset(tmp_path):
    path, size = _three_records(tmp_path)
    path.write_bytes(path.read_bytes()[: 2 * size + 40])
    with pytest.raises(CorruptRecordError, match=rf"offset {2 * size}: truncated data"):
        list(read_records(path))


def _windows(tmp_path, count: int) -> tuple:
    """A shard of ``count`` windows, and each record's (start, end) byte range."""
    path = tmp_path / "shard.tfrecord"
    records = [encode_sequence_example(CONTEXT, window(seed=k)) for k in range(count)]
    with RecordWriter(path) as writer:
        for data in records:
            writer.write(data)
    ends = np.cumsum([16 + len(data) for data in records])
    return path, records, list(zip([0, *ends[:-1]], ends, strict=True))


def test_a_bad_length_loses_only_its_record(tmp_path):
    path, records, spans = _windows(tmp_path, 3)
    data = bytearray(path.read_bytes())
    start = spans[1][0]
    data[start : start + 8] = struct.pack("<Q", 10**9)
    path.write_bytes(bytes(data))
    good, problems = scan(path)
    assert good == [records[0], records[2]], "the framing picks up again at the next record"
    assert problems[0].reason == "length CRC mismatch" and problems[0].offset == start


def test_bytes_gone_missing_inside_a_record_lose_only_that_record(tmp_path):
    path, records, spans = _windows(tmp_path, 4)
    data = bytearray(path.read_bytes())
    del data[spans[0][0] + 40]  # one byte of the first record's data
    path.write_bytes(bytes(data))
    good, problems = scan(path)
    assert good == records[1:] and len(problems) == 1


def test_repair_keeps_every_record_that_a_random_flip_left_intact(tmp_path):
    """Bytes flipped at random offsets (one to five a trial, anywhere: lengths, CRCs, data):
    the scan returns every record none of whose bytes changed, and nothing else."""
    path, records, spans = _windows(tmp_path, 30)
    clean = path.read_bytes()
    rng = np.random.default_rng(11)
    for _ in range(150):
        data = bytearray(clean)
        hits = rng.integers(0, len(data), int(rng.integers(1, 6)))
        for offset in hits:
            data[offset] ^= int(rng.integers(1, 256))
        path.write_bytes(bytes(data))
        good, problems = scan(path)
        intact = [
            r for r, (a, b) in zip(records, spans, strict=True) if not any(a <= h < b for h in hits)
        ]
        assert good == intact
        assert problems, "the damage is reported"


def test_values_outside_the_schema_are_errors():
    frames = window()
    frames["intent"][3] = 99
    with pytest.raises(SchemaError, match=r"'intent' holds \[99\], outside 0-6"):
        decode_sequence_example(encode_sequence_example(CONTEXT, frames))
    frames = window()
    frames["speed"][0] = np.nan
    with pytest.raises(SchemaError, match="'speed' holds a non-finite value"):
        decode_sequence_example(encode_sequence_example(CONTEXT, frames))
    data = encode_sequence_example({**CONTEXT, "scene": "highwaz"}, window())
    broken = data.replace(b"highwaz", b"highwa\xff")
    with pytest.raises(SchemaError, match="'scene' is not UTF-8"):
        decode_sequence_example(broken)


def test_a_sequence_example_round_trips():
    frames = window()
    context, decoded = decode_sequence_example(encode_sequence_example(CONTEXT, frames))
    assert context == CONTEXT
    for name, kind in FRAME_FEATURES.items():
        expected = frames[name].astype(np.float32 if kind == "float" else np.int64)
        assert np.array_equal(decoded[name], expected), name


def test_values_and_lengths_past_the_encoders_lookup_tables_round_trip():
    """Varints of 14 bits and under are looked up; wider ones (big ids, negative int64s,
    a window of thousands of frames, whose lists run past 16 kB) take the general path."""
    context = {**CONTEXT, "seed": 2**40 + 7, "episode": -3, "vehicle_id": 16384}
    frames = window(length=2000, seed=5)
    frames["lane_index"] = np.full(2000, -(2**40))
    decoded_context, decoded = decode_sequence_example(encode_sequence_example(context, frames))
    assert decoded_context == context
    for name, kind in FRAME_FEATURES.items():
        expected = frames[name].astype(np.float32 if kind == "float" else np.int64)
        assert np.array_equal(decoded[name], expected), name


def test_bad_input_names_the_feature():
    frames = window()
    with pytest.raises(KeyError, match="'intent'"):
        encode_sequence_example(CONTEXT, {k: v for k, v in frames.items() if k != "intent"})
    frames["speed"] = frames["speed"][:5]
    with pytest.raises(ValueError, match="'speed' has 5 frames"):
        encode_sequence_example(CONTEXT, frames)
    frames = window()
    frames["d"] = np.stack([frames["d"], frames["d"]], axis=1)  # two values a frame
    with pytest.raises(ValueError, match="'d' has 24 values for 12 frames"):
        encode_sequence_example(CONTEXT, frames)
    with pytest.raises(SchemaError, match="not a SequenceExample|missing"):
        decode_sequence_example(b"\x0a\xff\xff")


@pytest.fixture(scope="module")
def tensorflow_messages(tmp_path_factory):
    """TensorFlow's own messages, compiled by protoc from the public .proto files."""
    protoc = pytest.importorskip("grpc_tools.protoc")
    out = tmp_path_factory.mktemp("tf_proto")
    proto_root = ROOT / "tests" / "proto"
    files = [
        str(proto_root / "tensorflow/core/example" / f) for f in ("feature.proto", "example.proto")
    ]
    assert protoc.main(["protoc", f"-I{proto_root}", f"--python_out={out}", *files]) == 0
    sys.path.insert(0, str(out))
    try:
        return importlib.import_module("tensorflow.core.example.example_pb2")
    finally:
        sys.path.remove(str(out))


def test_tensorflows_own_messages_parse_our_records(tensorflow_messages):
    frames = window(length=6, seed=3)
    message = tensorflow_messages.SequenceExample()
    message.ParseFromString(encode_sequence_example(CONTEXT, frames))
    context = message.context.feature
    assert context["vehicle_type"].bytes_list.value == [b"truck"]
    assert context["seed"].int64_list.value == [12]
    assert context["rate_hz"].float_list.value == [5.0]
    lists = message.feature_lists.feature_list
    assert set(lists) == set(FRAME_FEATURES)
    for name, kind in FRAME_FEATURES.items():
        values = [
            (f.float_list.value if kind == "float" else f.int64_list.value)[0]
            for f in lists[name].feature
        ]
        assert np.allclose(values, frames[name].astype(np.float32)), name
    assert set(context) == set(CONTEXT_FEATURES)
