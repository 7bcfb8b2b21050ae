"""Shards: each is a seed range, written by one worker, complete only with its sidecar.

A shard's records go to ``{split}/shard-{index:05d}.tfrecord`` through a temporary file;
then a sidecar ``.json`` with its counts, its seeds and the SHA-256 of the file is written
the same way. A shard counts as done when the sidecar exists, names the same generation
fingerprint and quota, and the file's checksum matches: a rerun skips exactly those.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path

import numpy as np

from maya_mj.record.files import write_atomic
from maya_mj.record.manifest import count_labels, sha256_of, sidecar_path
from maya_mj.record.tfrecord import RecordWriter

MAX_EPISODES_PER_SHARD = 10_000


def shard_path(out: str | os.PathLike, shard: dict) -> Path:
    return Path(out) / shard["split"] / f"shard-{shard['index']:05d}.tfrecord"


def remove_partial_shards(out: str | os.PathLike) -> None:
    """Delete the temporary files of shards that were being written (by a run that was
    killed, or by workers stopped since); only complete shards keep a name."""
    for partial in Path(out).glob("*/.shard-*.tmp"):
        partial.unlink(missing_ok=True)


def remove_shards_outside(out: str | os.PathLike, plan: list[dict]) -> None:
    """Delete the shards (and sidecars) of ``out`` that ``plan`` does not hold: a rerun
    with another shard size leaves fewer shards, and the old ones would fail verify."""
    keep = {shard_path(out, shard) for shard in plan}
    keep |= {sidecar_path(path) for path in keep}
    for split in {shard["split"] for shard in plan}:
        for path in (Path(out) / split).glob("shard-*"):
            if path.suffix in (".tfrecord", ".json") and path not in keep:
                path.unlink(missing_ok=True)


def write_json(path: Path, data: dict) -> None:
    write_atomic(path, json.dumps(data, indent=1, sort_keys=True))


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


class ShardFiller:
    """Writes one shard from episodes as they come, until its quota is met.

    A shard's sequences come from at least ``min_episodes_per_shard`` episodes, a random
    subset of each episode's windows rather than its first vehicles'. Backends differ only
    in how they produce episodes: the CPU one runs them one by one
    (:func:`generate_shard`), the MJX one many at once, for many shards.
    """

    def __init__(self, cfg: dict, shard: dict) -> None:
        self.cfg, self.shard = cfg, shard
        self.path = shard_path(cfg["out"], shard)
        self.frames, self.dropped = Counter(), Counter()
        self.sequence_classes, self.frame_classes, self.transitions = (
            Counter(),
            Counter(),
            Counter(),
        )
        self.durations: list[float] = []
        self.seeds: list[int] = []
        self.diverged: list[dict] = []  # episodes whose physics diverged, left out
        self.candidates = self.collisions = self.written = 0
        self._reserved = 0  # seeds handed out by next_seed
        self.writer = RecordWriter(self.path)

    @property
    def done(self) -> bool:
        return self.written >= self.shard["sequences"]

    def next_seed(self) -> int:
        """The next unused seed of the shard's range (episodes may run ahead of ``add``)."""
        if self._reserved >= MAX_EPISODES_PER_SHARD:
            raise RuntimeError(
                f"shard {self.path} did not reach {self.shard['sequences']} sequences"
            )
        self._reserved += 1
        return self.shard["first_seed"] + self._reserved - 1

    def add(self, seed: int, result) -> int:
        """Take what the shard still needs from one episode; returns the count taken."""
        cfg, shard = self.cfg, self.shard
        self.seeds.append(seed)
        # (with 20 % slack, so that episodes a little short of the share still suffice).
        share = -(-6 * shard["sequences"] // (5 * cfg["min_episodes_per_shard"]))
        need = min(shard["sequences"] - self.written, share)
        pick = sorted(np.random.default_rng([seed, 13]).permutation(len(result.records))[:need])
        for k in pick:
            self.writer.write(result.records[k])
            count_labels(
                result.labels[k], self.sequence_classes, self.frame_classes, self.transitions
            )
        self.written += len(pick)
        self.frames.update(result.frames)
        self.dropped.update(result.dropped)
        self.candidates += result.candidates
        self.collisions += result.collisions
        self.durations += result.lane_change_durations
        return len(pick)

    def abort(self) -> None:
        """Drop the half-written shard: nothing of it is left under its name."""
        self.writer.abort()

    def finish(self) -> dict:
        """Close the shard (renamed into place) and write its sidecar."""
        self.writer.close()
        path, shard, seeds = self.path, self.shard, self.seeds
        meta = {
            "file": str(path.relative_to(self.cfg["out"])),
            "split": shard["split"],
            "index": shard["index"],
            "sequences": self.written,
            "seeds": [seeds[0], seeds[-1]],
            "episodes": len(seeds),
            "fingerprint": self.cfg["fingerprint"],
            "sha256": sha256_of(path),
            "bytes": path.stat().st_size,
            "sequences_by_intent": dict(self.sequence_classes),
            "frames_by_intent_in_sequences": dict(self.frame_classes),
            "transitions": dict(self.transitions),
            "candidate_windows": self.candidates,
            "dropped_windows": dict(self.dropped),
            "frames_by_intent_recorded": dict(self.frames),
            "lane_change_durations": [round(d, 2) for d in self.durations],
            "collisions": self.collisions,
        }
        if self.diverged:
            meta["diverged_episodes"] = self.diverged
        write_json(sidecar_path(path), meta)
        return meta


def episode_options(cfg: dict) -> dict:
    """The options of :func:`maya_mj.generation.episode.run_episode` from a config."""
    return {
        "dataset": cfg["name"],
        "scene": cfg["scene"],
        "variant": cfg["variant"],
        "seq_len": cfg["seq_len"],
        "seconds": cfg["episode_seconds"],
        "warmup": cfg["warmup_seconds"],
        "stride": cfg["window_stride"],
        "sample_fraction": cfg["sample_fraction"],
        "rarity": cfg["rarity"],
        "drop_intents": cfg["drop_intents"],
        "density": cfg["density"],
        "rate_hz": cfg["rate_hz"],
        "ramp_traffic": cfg["ramp_traffic"],
        "realism": cfg.get("realism"),
    }


def generate_shard(cfg: dict, shard: dict, progress=None) -> dict:
    """Write one shard on the CPU backend: run episodes from its first seed until its quota
    is met.

    ``cfg`` is the generation config as a dict (it crosses process boundaries);
    ``progress``, if given, is a queue that receives the sequence count of each episode.
    """
    from maya_mj.generation.episode import run_episode
    from maya_mj.vehicle.fleet import PhysicsDiverged

    filler = ShardFiller(cfg, shard)
    try:
        while not filler.done:
            seed = filler.next_seed()
            try:
                result = run_episode(seed=seed, **episode_options(cfg))
            except PhysicsDiverged as error:
                # A seed's episode is the same at every rerun: failing the generation on it
                # would fail every resume too. It is left out, and the manifest says so.
                filler.diverged.append({"seed": seed, "error": str(error)})
                continue
            taken = filler.add(seed, result)
            if progress is not None:
                progress.put(taken)
        # Inside the guard: closing syncs the file to disk, which takes a while, and a
        # SIGTERM then (a Ctrl-C as the shard ends) left the temporary file behind.
        return filler.finish()
    except BaseException:
        filler.abort()
        raise
