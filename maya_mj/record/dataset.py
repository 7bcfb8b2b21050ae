"""Reading a dataset folder into arrays, and checking it: CRCs, schema, checksums."""

from __future__ import annotations

import hashlib
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from maya_mj.record.manifest import (
    MANIFEST,
    ManifestError,
    missing_features,
    read_manifest,
    regular_shard,
    sidecar_path,
    write_manifest,
)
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
    paths = [regular_shard(folder, s["file"]) for s in manifest["shards"] if s["split"] == split]
    for path in paths:
        if not path.exists():
            raise ManifestError(
                f"{path}: a shard that {MANIFEST} lists is missing (python -m maya_mj.dataset "
                f"verify {folder} names every problem)"
            )
    return paths


def read_split(folder: str | os.PathLike, split: str) -> Sequences:
    """Every sequence of ``split`` (``train`` or ``test``), CRC-checked, as arrays."""
    manifest = read_manifest(folder)
    if split not in manifest["splits"]:
        raise ManifestError(
            f"{folder}: no split {split!r}; have {', '.join(sorted(manifest['splits']))}"
        )
    frames: dict[str, list] = {name: [] for name in FRAME_FEATURES}
    context: dict[str, list] = {name: [] for name in CONTEXT_FEATURES}
    missing = missing_features(manifest)
    for path in shard_files(folder, split):
        for offset, data in read_records(path):
            try:
                ctx, values = decode_sequence_example(data, missing)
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
class Track:
    """One vehicle's consecutive frames: every schema feature, (N,) each."""

    episode: int
    vehicle_id: int
    first_frame: int
    frames: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.frames["intent"])


def read_splits(folder: str | os.PathLike, split: str) -> Sequences:
    """One split, or every split of the dataset for ``split="all"``."""
    if split != "all":
        splits = read_manifest(folder)["splits"]
        if split not in splits:
            have = ", ".join([*sorted(splits), "all"])
            raise ManifestError(f"{folder}: no split {split!r}; have {have}")
        return read_split(folder, split)
    parts = [read_split(folder, name) for name in read_manifest(folder)["splits"]]
    return Sequences(
        frames={k: np.concatenate([p.frames[k] for p in parts]) for k in parts[0].frames},
        context={k: np.concatenate([p.context[k] for p in parts]) for k in parts[0].context},
    )


def chain_windows(data: Sequences) -> list[Track]:
    """The tracks that a split's windows make up (earlier windows win a shared frame).

    A window's context says whose it is (``episode``, ``vehicle_id``) and where it starts
    (``start_frame``); windows of one vehicle that overlap or touch chain into one track.
    """
    context = data.context
    if len(data) == 0:
        return []
    length = data.frames["intent"].shape[1]
    order = np.lexsort((context["start_frame"], context["vehicle_id"], context["episode"]))
    tracks: list[Track] = []
    group: list[int] = []

    def close() -> None:
        if not group:
            return
        first = int(context["start_frame"][group[0]])
        last = int(context["start_frame"][group[-1]]) + length
        frames = {}
        for name, values in data.frames.items():
            column = np.empty(last - first, dtype=values.dtype)
            for row in reversed(group):  # earlier windows written last, so they win
                at = int(context["start_frame"][row]) - first
                column[at : at + length] = values[row]
            frames[name] = column
        row = group[0]
        tracks.append(
            Track(int(context["episode"][row]), int(context["vehicle_id"][row]), first, frames)
        )

    end = None
    key = None
    for row in order:
        this_key = (context["episode"][row], context["vehicle_id"][row])
        start = int(context["start_frame"][row])
        if this_key != key or end is None or start > end:
            close()
            group = []
        group.append(int(row))
        key, end = this_key, start + length
    close()
    return tracks


@dataclass
class VerifyReport:
    files: int = 0
    records: int = 0  # good records
    problems: list[str] = field(default_factory=list)  # everything found
    unresolved: list[str] = field(default_factory=list)  # what is still wrong
    skipped: int = 0  # records dropped by repair=true
    kept: int = 0  # the good records of the shards that repair=true rewrote
    repaired: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.unresolved


@dataclass
class ShardCheck:
    """What checking one shard found: small, so that a worker process can send it back."""

    records: int = 0  # good records that follow the schema
    problems: list[str] = field(default_factory=list)
    damaged: bool = False  # holds records that ``repair`` would drop


def _schema_errors(
    records: list[bytes], missing: tuple[str, ...] = ()
) -> list[tuple[int, SchemaError]]:
    errors = []
    for k, data in enumerate(records):
        try:
            decode_sequence_example(data, missing)
        except SchemaError as error:
            errors.append((k, error))
    return errors


def check_shard(path: Path, sha256: str, missing: tuple[str, ...] = ()) -> ShardCheck:
    """Every record's framing, CRCs and schema (less the ``missing`` features of an older
    schema version), and the file's checksum."""
    if not path.exists():
        return ShardCheck(problems=[f"{path}: missing"])
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    good, problems = scan(path)
    bad_schema = _schema_errors(good, missing)
    found = [str(p) for p in problems] + [f"{path}: record {k}: {e}" for k, e in bad_schema]
    if digest != sha256 and not found:
        found.append(f"{path}: checksum differs from the manifest's")
    return ShardCheck(len(good) - len(bad_schema), found, bool(problems or bad_schema))


# Below this much data, starting worker processes costs more than it saves.
PARALLEL_BYTES = 32 << 20


def _check_shards(
    paths: list[Path], shards: list[dict], workers: int | None, missing: tuple[str, ...]
) -> list[ShardCheck]:
    sums = [s.get("sha256") for s in shards]
    gaps = [missing] * len(shards)
    if workers is None:
        large = sum(s.get("bytes", 0) for s in shards) >= PARALLEL_BYTES
        workers = (os.cpu_count() or 1) if large else 1
    workers = min(workers, len(shards))
    if workers <= 1:
        return list(map(check_shard, paths, sums, gaps))
    # spawn, not fork: the caller may be a multithreaded JAX or torch process
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        return list(pool.map(check_shard, paths, sums, gaps))


def _repair_shard(path: Path, entry: dict, missing: tuple[str, ...]) -> int:
    """Rewrite the shard with its good records only (through a temporary file) and update
    its manifest entry; returns how many records were dropped. The generator's sidecar
    (:func:`~maya_mj.record.manifest.sidecar_path`, which a resumed run reuses the shard
    by) no longer holds, and goes: a resumed run writes the shard anew."""
    good, _ = scan(path)
    bad = {k for k, _ in _schema_errors(good, missing)}
    keep = [data for k, data in enumerate(good) if k not in bad]
    with RecordWriter(path) as writer:
        for data in keep:
            writer.write(data)
    sidecar_path(path).unlink(missing_ok=True)
    lost = entry["sequences"] - len(keep)
    entry["sequences"] = len(keep)
    entry["sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
    entry["bytes"] = path.stat().st_size
    return max(lost, 0)


def verify(
    folder: str | os.PathLike, repair: bool = False, workers: int | None = None
) -> VerifyReport:
    """Check every shard against the manifest (its file in the folder, its checksum and its
    count of sequences), every record's CRCs and schema and every value's range, each
    split's total, and that every shard file in the folder is in the manifest.

    Shards are checked in ``workers`` processes (default: one a CPU for a dataset of more
    than ``PARALLEL_BYTES``, else in this process). With ``repair``, a shard with bad
    records is rewritten without them (through a temporary file); every good record is
    kept, and the manifest's checksums and counts are updated. A shard the manifest places
    outside the folder, or that is not a regular file, is never opened; a file the manifest
    does not list is reported, not deleted.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    shards = manifest["shards"]
    report = VerifyReport(files=len(shards))

    def problem(text: str, resolved: bool = False) -> None:
        report.problems.append(text)
        if not resolved:
            report.unresolved.append(text)

    usable, paths = [], []
    for entry in shards:
        try:
            paths.append(regular_shard(folder, entry.get("file")))
            usable.append(entry)
        except ManifestError as error:
            problem(str(error))

    def save() -> None:
        """The manifest with the shards' counts and checksums as they now are."""
        for split, info in manifest["splits"].items():
            info["sequences"] = sum(s["sequences"] for s in shards if s["split"] == split)
        write_manifest(folder, manifest)

    missing = missing_features(manifest)
    checks = _check_shards(paths, usable, workers, missing)
    recount = False
    for entry, path, check in zip(usable, paths, checks, strict=True):
        report.records += check.records
        if repair and check.damaged:
            report.problems += check.problems
            report.skipped += _repair_shard(path, entry, missing)
            report.kept += entry["sequences"]
            report.repaired.append(str(path))
            save()  # at once: stopped after this shard, the manifest still matches it
            recount = True
            continue
        for text in check.problems:
            problem(text)
        if path.exists() and not check.damaged and check.records != entry.get("sequences"):
            problem(
                f"{path}: the manifest says {entry.get('sequences')} sequences, the file "
                f"holds {check.records}",
                resolved=repair,
            )
            if repair:
                entry["sequences"], recount = check.records, True
    for split, info in manifest["splits"].items():
        total = sum(s.get("sequences", 0) for s in shards if s.get("split") == split)
        if info.get("sequences") != total:
            problem(
                f"{folder}: split {split!r} says {info.get('sequences')} sequences, its "
                f"shards {total}",
                resolved=repair,
            )
            recount = recount or repair
    listed = {path.resolve() for path in paths}
    for path in sorted(folder.rglob("*.tfrecord")):
        try:
            known = path.resolve() in listed
        except (OSError, RuntimeError) as error:  # a link loop
            problem(f"{path}: {error}")
            continue
        if not known:
            problem(f"{path}: a shard file that the manifest does not list")
    if recount:
        if report.repaired:
            manifest.setdefault("repairs", []).append({"skipped_records": report.skipped})
        save()
    return report


__all__ = [
    "CorruptRecordError",
    "Sequences",
    "Track",
    "chain_windows",
    "read_splits",
    "ShardCheck",
    "VerifyReport",
    "check_shard",
    "read_split",
    "verify",
]
