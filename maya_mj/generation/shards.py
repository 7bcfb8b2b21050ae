"""Shards: each is a seed range, written by one worker, complete only with its sidecar.

A shard's records go to ``{split}/shard-{index:05d}.tfrecord`` through a temporary file;
then a sidecar ``.json`` with its counts, its seeds and the SHA-256 of the file is written
the same way. A shard counts as done when the sidecar exists, names the same generation
fingerprint and quota, and the file's checksum matches: a rerun skips exactly those.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

from maya_mj.record.schema import INTENT_NAMES
from maya_mj.record.tfrecord import RecordWriter

MAX_EPISODES_PER_SHARD = 10_000


def shard_path(out: str | os.PathLike, shard: dict) -> Path:
    return Path(out) / shard["split"] / f"shard-{shard['index']:05d}.tfrecord"


def sidecar_path(path: Path) -> Path:
    return path.with_suffix(".json")


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(handle, "w") as f:
        json.dump(data, f, indent=1, sort_keys=True)
    os.chmod(name, 0o644)
    os.replace(name, path)


def completed(out: str | os.PathLike, shard: dict, fingerprint: str) -> dict | None:
    """The shard's sidecar if the shard is complete and verified, else None."""
    path = shard_path(out, shard)
    side = sidecar_path(path)
    if not (path.exists() and side.exists()):
        return None
    try:
        meta = json.loads(side.read_text())
    except json.JSONDecodeError:
        return None
    if (
        meta.get("fingerprint") != fingerprint
        or meta.get("sequences") != shard["sequences"]
        or meta.get("sha256") != sha256_of(path)
    ):
        return None
    return meta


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


def generate_shard(cfg: dict, shard: dict, progress=None) -> dict:
    """Write one shard: run episodes from its first seed until its quota is met.

    ``cfg`` is the generation config as a dict (it crosses process boundaries);
    ``progress``, if given, is a queue that receives the sequence count of each episode.
    """
    from maya_mj.generation.episode import run_episode

    path = shard_path(cfg["out"], shard)
    frames, dropped = Counter(), Counter()
    sequence_classes, frame_classes, transitions = Counter(), Counter(), Counter()
    durations, seeds = [], []
    candidates = collisions = 0
    written = 0
    with RecordWriter(path) as writer:
        for episode in range(MAX_EPISODES_PER_SHARD):
            if written >= shard["sequences"]:
                break
            seed = shard["first_seed"] + episode
            result = run_episode(
                dataset=cfg["name"],
                scene=cfg["scene"],
                variant=cfg["variant"],
                seed=seed,
                seq_len=cfg["seq_len"],
                seconds=cfg["episode_seconds"],
                warmup=cfg["warmup_seconds"],
                stride=cfg["window_stride"],
                sample_fraction=cfg["sample_fraction"],
                rarity=cfg["rarity"],
                drop_intents=cfg["drop_intents"],
                density=cfg["density"],
                rate_hz=cfg["rate_hz"],
            )
            seeds.append(seed)
            # Spread a shard over at least ``min_episodes`` episodes, and take a random
            # subset of an episode's windows rather than its first vehicles'.
            # (with 20 % slack, so that episodes a little short of the share still suffice).
            share = -(-6 * shard["sequences"] // (5 * cfg["min_episodes_per_shard"]))
            need = min(shard["sequences"] - written, share)
            pick = np.random.default_rng([seed, 13]).permutation(len(result.records))[:need]
            take = [result.records[k] for k in sorted(pick)]
            labels_taken = [result.labels[k] for k in sorted(pick)]
            for record, labels in zip(take, labels_taken, strict=True):
                writer.write(record)
                count_labels(labels, sequence_classes, frame_classes, transitions)
            written += len(take)
            frames.update(result.frames)
            dropped.update(result.dropped)
            candidates += result.candidates
            collisions += result.collisions
            durations += result.lane_change_durations
            if progress is not None:
                progress.put(len(take))
        else:
            raise RuntimeError(f"shard {path} did not reach {shard['sequences']} sequences")
    meta = {
        "file": str(path.relative_to(cfg["out"])),
        "split": shard["split"],
        "index": shard["index"],
        "sequences": written,
        "seeds": [seeds[0], seeds[-1]],
        "episodes": len(seeds),
        "fingerprint": cfg["fingerprint"],
        "sha256": sha256_of(path),
        "bytes": path.stat().st_size,
        "sequences_by_intent": dict(sequence_classes),
        "frames_by_intent_in_sequences": dict(frame_classes),
        "transitions": dict(transitions),
        "candidate_windows": candidates,
        "dropped_windows": dict(dropped),
        "frames_by_intent_recorded": dict(frames),
        "lane_change_durations": [round(d, 2) for d in durations],
        "collisions": collisions,
    }
    write_json(sidecar_path(path), meta)
    return meta
