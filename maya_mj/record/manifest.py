"""``manifest.json``: what a dataset folder holds, how it was made, and every shard's checksum."""

from __future__ import annotations

import hashlib
import json
import os
import statistics
from collections import Counter
from pathlib import Path

from maya_mj.record.files import write_atomic
from maya_mj.record.schema import (
    CONTEXT_FEATURES,
    FRAME_FEATURES,
    INTENT_NAMES,
    READABLE_VERSIONS,
    SCHEMA_VERSION,
    missing_in,
)

MANIFEST = "manifest.json"


def sidecar_path(shard: Path) -> Path:
    """Where the generator keeps its account of a shard as written (``shard-NNNNN.json``
    beside it), which :func:`build_manifest` aggregates."""
    return shard.with_suffix(".json")


class ManifestError(ValueError):
    """The manifest is missing, malformed or disagrees with the files."""


def build_manifest(config: dict, shards: list[dict]) -> dict:
    """Aggregate the shards' sidecars into the dataset's manifest."""
    splits = {}
    for split in sorted({s["split"] for s in shards}):
        mine = sorted((s for s in shards if s["split"] == split), key=lambda s: s["index"])
        totals = {
            key: Counter()
            for key in (
                "sequences_by_intent",
                "frames_by_intent_in_sequences",
                "transitions",
                "dropped_windows",
                "frames_by_intent_recorded",
            )
        }
        durations = []
        for s in mine:
            for key, counter in totals.items():
                counter.update(s.get(key, {}))
            durations += s.get("lane_change_durations", [])
        diverged = [d for s in mine for d in s.get("diverged_episodes", [])]
        splits[split] = {
            **({"diverged_episodes": diverged} if diverged else {}),
            "sequences": sum(s["sequences"] for s in mine),
            "shards": len(mine),
            "episodes": sum(s["episodes"] for s in mine),
            "seeds": [s["seeds"] for s in mine],
            "candidate_windows": sum(s["candidate_windows"] for s in mine),
            "collisions": sum(s.get("collisions", 0) for s in mine),
            "lane_change_durations": _summary(durations),
            **{key: dict(sorted(counter.items())) for key, counter in totals.items()},
        }
    return {
        "schema": "maya_mj.dataset",
        "schema_version": SCHEMA_VERSION,
        "dataset": config["name"],
        "scene": config["scene"],
        "variant": config["variant"],
        "seq_len": config["seq_len"],
        "rate_hz": config["rate_hz"],
        "sampling": {
            "window_stride": config["window_stride"],
            "sample_fraction": config["sample_fraction"],
            "rarity": config["rarity"],
            "weighting": "per episode, each window by its majority intent's frequency^-rarity",
        },
        "drop_intents": config["drop_intents"],
        "intents": list(INTENT_NAMES),
        "context_features": CONTEXT_FEATURES,
        "frame_features": FRAME_FEATURES,
        "config": config,
        "splits": splits,
        "shards": [
            {k: s[k] for k in ("file", "split", "index", "sequences", "sha256", "bytes", "seeds")}
            for s in sorted(shards, key=lambda s: (s["split"], s["index"]))
        ],
    }


def _summary(durations: list[float]) -> dict:
    if not durations:
        return {"count": 0}
    ordered = sorted(durations)
    return {
        "count": len(ordered),
        "mean": round(statistics.fmean(ordered), 3),
        "median": round(statistics.median(ordered), 3),
        "p10": ordered[len(ordered) // 10],
        "p90": ordered[(9 * len(ordered)) // 10],
    }


def check_features(folder: str | os.PathLike, features: list[str]) -> None:
    """Refuse features the dataset marks absent (a real recording's throttle): its zeros
    there are not measurements."""
    absent = [f for f in features if f in read_manifest(folder).get("absent_features", [])]
    if absent:
        raise ValueError(
            f"{folder}: features {absent} are absent from this dataset's recordings "
            "(its manifest's absent_features); choose features it carries"
        )


def whole_tracks(manifest: dict) -> bool:
    """Whether every window of every track was kept, so that tracks chain back whole: what
    event scores need (an import of recordings, or a generation with window_stride=1,
    sample_fraction=1 and no dropped intents whose splits' sizes took every window the
    episodes gave: a quota that fills mid-episode cuts its tracks short)."""
    splits = manifest.get("splits", {}).values()
    return (
        manifest.get("sampling", {}).get("window_stride") == 1
        and manifest.get("sampling", {}).get("sample_fraction") == 1.0
        and not manifest.get("drop_intents")
        and all(s.get("sequences") == s.get("candidate_windows") for s in splits)
    )


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def count_labels(labels, sequences: Counter, frames: Counter, transitions: Counter) -> None:
    """Add one sequence's labels: its majority-vote class, its frames, its transitions."""
    values = [int(v) for v in labels]
    # Majority vote; a tie goes to the lower intent id, as numpy's argmax does.
    votes = Counter(values)
    best = max(votes.values())
    sequences[INTENT_NAMES[min(i for i, n in votes.items() if n == best)]] += 1
    for v in values:
        frames[INTENT_NAMES[v]] += 1
    for a, b in zip(values, values[1:], strict=False):
        if a != b:
            transitions[f"{INTENT_NAMES[a]}>{INTENT_NAMES[b]}"] += 1


def shard_path(folder: str | os.PathLike, name: object) -> Path:
    """The shard ``name`` of a manifest in ``folder``, as a path inside it. A manifest names
    files of its own folder: a name that leaves it (``..``, an absolute path, a link out)
    is a :class:`ManifestError`, so no reader or repair ever opens, let alone rewrites, a
    file elsewhere."""
    if not isinstance(name, str) or not name or "\0" in name:
        raise ManifestError(f"{folder}: a shard's file is {name!r}, not a path in the folder")
    path = Path(folder) / name
    try:
        inside = not Path(name).is_absolute() and path.resolve().is_relative_to(
            Path(folder).resolve()
        )
    except (OSError, RuntimeError) as error:  # a link loop
        raise ManifestError(f"{folder}: shard file {name!r}: {error}") from None
    if not inside:
        raise ManifestError(f"{folder}: shard file {name!r} lies outside the dataset folder")
    if not name.endswith(".tfrecord"):  # nor may a manifest have repair rewrite its notes
        raise ManifestError(f"{folder}: shard file {name!r} is not a .tfrecord file")
    return path


def regular_shard(folder: str | os.PathLike, name: object) -> Path:
    """:func:`shard_path`, which must also be a regular file (not a device or a folder)."""
    path = shard_path(folder, name)
    if path.exists() and not path.is_file():
        raise ManifestError(f"{path}: shard is not a regular file")
    return path


def write_manifest(folder: str | os.PathLike, manifest: dict) -> Path:
    path = Path(folder) / MANIFEST
    return write_atomic(path, json.dumps(manifest, indent=1))


def read_manifest(folder: str | os.PathLike) -> dict:
    path = Path(folder) / MANIFEST
    if not Path(folder).is_dir():
        raise ManifestError(f"{folder}: {'not a' if Path(folder).exists() else 'no such'} folder")
    if not path.exists():
        raise ManifestError(f"{folder}: no {MANIFEST}; not a dataset folder (or not finished)")
    if not path.is_file() or path.stat().st_size > MAX_MANIFEST_BYTES:
        raise ManifestError(f"{path}: not a regular file of at most {MAX_MANIFEST_BYTES} bytes")
    try:
        manifest = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as error:
        raise ManifestError(f"{path}: not JSON: {error}") from None
    if not isinstance(manifest, dict) or manifest.get("schema") != "maya_mj.dataset":
        raise ManifestError(f"{path}: not a maya_mj dataset manifest")
    _check_structure(path, manifest)
    version = manifest.get("schema_version")
    if version not in READABLE_VERSIONS:
        raise ManifestError(
            f"{path}: schema_version={version!r}, this reader knows "
            f"{', '.join(map(str, READABLE_VERSIONS))}"
        )
    if missing := missing_in(version):  # an older dataset: its later features are zeros
        absent = manifest.setdefault("absent_features", [])
        absent += [name for name in missing if name not in absent]
    return manifest


MAX_MANIFEST_BYTES = 64 << 20


def _check_structure(path: Path, manifest: dict) -> None:
    """The keys and types every reader of a manifest relies on, each named when wrong."""

    def whole(value) -> bool:
        return isinstance(value, int) and not isinstance(value, bool) and value >= 0

    splits, shards = manifest.get("splits"), manifest.get("shards")
    if not isinstance(splits, dict) or not isinstance(shards, list):
        raise ManifestError(f"{path}: 'splits' must be an object and 'shards' a list")
    for split, info in splits.items():
        if not isinstance(info, dict) or not whole(info.get("sequences")):
            raise ManifestError(f"{path}: splits.{split}.sequences must be a whole number")
    for k, entry in enumerate(shards):
        if not isinstance(entry, dict):
            raise ManifestError(f"{path}: shards[{k}] is not an object")
        if not isinstance(entry.get("split"), str) or not whole(entry.get("sequences")):
            raise ManifestError(
                f"{path}: shards[{k}] needs a 'split' name and a whole number of 'sequences'"
            )


def missing_features(manifest: dict) -> tuple[str, ...]:
    """Frame features the dataset's shards do not hold (its schema version predates them)."""
    return missing_in(manifest["schema_version"])
