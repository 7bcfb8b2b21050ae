"""Reading a dataset folder into arrays, and checking it: CRCs, schema, checksums."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from maya_mj.record.manifest import read_manifest, write_manifest
from maya_mj.record.schema import CONTEXT_FEATURES, FRAME_FEATURES
from maya_mj.record.sequence_example import SchemaError, decode_sequence_example
from maya_mj.record.tfrecord import CorruptRecordError, RecordWriter, read_records, scan


@dataclass
class Sequences:
    """A split as arrays: ``frames[name]`` is (N, T), ``context[name]`` is (N,)."""

    frames: dict[str, np.ndarray]
    context: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(next(iter(self.context.values()))) if self.context else 0


def shard_files(folder: str | os.PathLike, split: str) -> list[Path]:
    manifest = read_manifest(folder)
    return [Path(folder) / s["file"] for s in manifest["shards"] if s["split"] == split]


def read_split(folder: str | os.PathLike, split: str) -> Sequences:
    """Every sequence of ``split`` (``train`` or ``test``), CRC-checked, as arrays."""
    manifest = read_manifest(folder)
    if split not in manifest["splits"]:
        raise KeyError(f"{folder}: no split {split!r}; have {sorted(manifest['splits'])}")
    frames: dict[str, list] = {name: [] for name in FRAME_FEATURES}
    context: dict[str, list] = {name: [] for name in CONTEXT_FEATURES}
    for path in shard_files(folder, split):
        for offset, data in read_records(path):
            try:
                ctx, values = decode_sequence_example(data)
            except SchemaError as error:
                raise SchemaError(f"{path}: record at byte offset {offset}: {error}") from error
            for name in FRAME_FEATURES:
                frames[name].append(values[name])
            for name in CONTEXT_FEATURES:
                context[name].append(ctx[name])
    lengths = {len(v) for v in frames["intent"]}
    if len(lengths) > 1:
        raise SchemaError(f"{folder}/{split}: sequences of different lengths {sorted(lengths)}")
    return Sequences(
        frames={k: np.stack(v) if v else np.zeros((0, 0)) for k, v in frames.items()},
        context={k: np.asarray(v) for k, v in context.items()},
    )


@dataclass
class VerifyReport:
    files: int = 0
    records: int = 0  # good records
    problems: list[str] = field(default_factory=list)  # everything found
    unresolved: list[str] = field(default_factory=list)  # what is still wrong
    skipped: int = 0  # records dropped by --repair
    repaired: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.unresolved


def verify(folder: str | os.PathLike, repair: bool = False) -> VerifyReport:
    """Check every shard against the manifest's checksum, every record's CRCs and schema.

    With ``repair``, a shard with bad records is rewritten without them (through a
    temporary file); every good record is kept, and the manifest's checksum is updated.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    report = VerifyReport()
    changed = False
    for entry in manifest["shards"]:
        path = folder / entry["file"]
        report.files += 1
        if not path.exists():
            report.problems.append(f"{path}: missing")
            report.unresolved.append(f"{path}: missing")
            continue
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        good, problems = scan(path)
        bad_schema = []
        for k, data in enumerate(good):
            try:
                decode_sequence_example(data)
            except SchemaError as error:
                bad_schema.append((k, error))
        report.records += len(good) - len(bad_schema)
        found = [str(p) for p in problems] + [f"{path}: record {k}: {e}" for k, e in bad_schema]
        if digest != entry["sha256"] and not found:
            found.append(f"{path}: checksum differs from the manifest's")
        report.problems += found
        if not (repair and (problems or bad_schema)):
            report.unresolved += found
        if repair and (problems or bad_schema):
            keep = [d for k, d in enumerate(good) if k not in {i for i, _ in bad_schema}]
            lost = entry["sequences"] - len(keep)
            with RecordWriter(path) as writer:
                for data in keep:
                    writer.write(data)
            report.skipped += max(lost, 0)
            entry["sequences"] = len(keep)
            entry["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
            entry["bytes"] = path.stat().st_size
            report.repaired.append(str(path))
            changed = True
    if changed:
        for split, info in manifest["splits"].items():
            info["sequences"] = sum(
                s["sequences"] for s in manifest["shards"] if s["split"] == split
            )
        manifest.setdefault("repairs", []).append({"skipped_records": report.skipped})
        write_manifest(folder, manifest)
    return report


__all__ = ["CorruptRecordError", "Sequences", "VerifyReport", "read_split", "verify"]
