"""Dataset shards from the MJX backend: many episodes as one batch of worlds.

Each episode seed is one world. A round runs a few seeds for every unfinished shard as
one rollout, streams its readouts back in chunks while the device keeps stepping, cuts
each world's tracks into windows with the CPU backend's own recorder
(:func:`maya_mj.generation.episode.record_tracks`) and hands them to the shards'
:class:`maya_mj.generation.shards.ShardFiller` s, so the schema, sampling and sidecars are
the CPU backend's.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from maya_mj.backends.mjx.world import World, WorldConfig, rollout
from maya_mj.generation.episode import EpisodeResult, record_tracks
from maya_mj.generation.shards import ShardFiller
from maya_mj.record.schema import FRAME_FEATURES
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.lanes import LaneKind

_FIELDS = list(FRAME_FEATURES)
_LANE_CHANGE = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))


def highway_world(cfg: dict) -> World:
    """The plain highway's carriageways with the CPU backend's vehicle count for the
    density (no exits: the MJX backend has no ramps)."""
    hd_map = build_highway(HighwayConfig())
    lane_km = (
        sum(lane.length for lane in hd_map.lanes.values() if lane.kind == LaneKind.DRIVING) / 1000.0
    )
    ticks = round(100.0 / cfg["rate_hz"] / 5.0)
    return World(
        hd_map,
        WorldConfig(
            vehicles=max(1, round(cfg["density"] * lane_km)),
            ticks_per_readout=ticks,
            planner=PlannerConfig(exit_share=0.0),
        ),
    )


def tracks_of(frames: dict[str, np.ndarray], world_index: int, first_readout: int):
    """``(tracks, kinds)`` of one world from stacked readouts (readouts, worlds, vehicles):
    uid -> [(readout index, row of FRAME_FEATURES, lane width)], in readout order."""
    active = frames["active"][:, world_index]
    readout, slot = np.nonzero(active)
    keep = readout >= first_readout
    readout, slot = readout[keep], slot[keep]
    uids = frames["uid"][:, world_index][readout, slot]
    rows = np.stack([frames[k][:, world_index][readout, slot] for k in _FIELDS], axis=1)
    widths = frames["lane_width"][:, world_index][readout, slot]
    kinds_of = frames["kind"][:, world_index][readout, slot]
    order = np.lexsort((readout, uids))
    tracks: dict[int, list] = {}
    kinds: dict[int, int] = {}
    for k in order:
        uid = int(uids[k])
        tracks.setdefault(uid, []).append((int(readout[k]), rows[k].astype(float), widths[k]))
        kinds[uid] = int(kinds_of[k])
    return tracks, kinds


def lane_change_durations(intents: np.ndarray, dt: float) -> list[float]:
    """Durations of whole lane changes in one vehicle's intent sequence (readout steps)."""
    changing = np.isin(intents, _LANE_CHANGE).astype(int)
    edges = np.diff(np.concatenate([[0], changing, [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(b - a) * dt for a, b in zip(starts, ends, strict=True) if a > 0 and b < len(intents)]


def record_world(
    cfg: dict, seed: int, frames: dict, collisions: int, readout_dt: float, types: list[str]
) -> EpisodeResult:
    """One world's episode, from its readouts (readouts, vehicles), to records."""
    first = int(round(cfg["warmup_seconds"] / readout_dt))
    tracks, kind_ids = tracks_of({k: v[:, None] for k, v in frames.items()}, 0, first)
    durations = []
    for track in tracks.values():
        intents = np.array([t[1][_FIELDS.index("intent")] for t in track])
        durations += lane_change_durations(intents, readout_dt)
    result = EpisodeResult(lane_change_durations=durations, collisions=collisions)
    return record_tracks(
        result,
        tracks,
        {uid: types[k] for uid, k in kind_ids.items()},
        dataset=cfg["name"],
        scene=cfg["scene"],
        seed=seed,
        seq_len=cfg["seq_len"],
        stride=cfg["window_stride"],
        sample_fraction=cfg["sample_fraction"],
        rarity=cfg["rarity"],
        drop_intents=cfg["drop_intents"],
        rate_hz=cfg["rate_hz"],
    )


def run_episodes(
    world: World, cfg: dict, seeds: list[int], pool=None, timings: dict | None = None
) -> list[EpisodeResult]:
    """One episode per seed, all as one batch of worlds; ``pool`` (an executor) records
    the worlds in parallel once their readouts are in. ``timings`` (if given) adds up the
    seconds spent on the rollout (compilation included) and on recording."""
    start = time.perf_counter()
    chunks = list(rollout(world, np.asarray(seeds), cfg["episode_seconds"]))
    rolled = time.perf_counter()
    frames = {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}
    collisions = world.last_collisions
    jobs = [
        (cfg, seed, {k: v[:, w] for k, v in frames.items()}, int(collisions[w]),
         world.readout_dt, world.types)
        for w, seed in enumerate(seeds)
    ]  # fmt: skip
    if pool is None:
        results = [record_world(*job) for job in jobs]
    else:
        results = list(pool.map(record_world, *zip(*jobs, strict=True)))
    if timings is not None:
        spent = {"rounds": 1, "worlds": len(seeds), "rollout_seconds": rolled - start,
                 "recording_seconds": time.perf_counter() - rolled}  # fmt: skip
        for key, value in spent.items():
            timings[key] = timings.get(key, 0) + value
    return results


def generate_shards(
    cfg: dict, shards: list[dict], advance: Callable[[int], None], timings: dict | None = None
) -> list[dict]:
    """Write ``shards`` (the generation plan's) on the MJX backend; their sidecars.
    ``timings`` (if given) gets the rounds, worlds and seconds of :func:`run_episodes`."""
    world = highway_world(cfg)
    fillers = [ShardFiller(cfg, shard) for shard in shards]
    # Recording is Python; it runs on every core, in fresh processes (JAX does not fork).
    pool = ProcessPoolExecutor(
        max_workers=min(os.cpu_count() or 1, 16), mp_context=multiprocessing.get_context("spawn")
    )
    per_round = max(2, math.ceil(1.25 * cfg["min_episodes_per_shard"]))
    try:
        while unfinished := [f for f in fillers if not f.done]:
            batch = [(f, f.next_seed()) for f in unfinished for _ in range(per_round)]
            results = run_episodes(world, cfg, [seed for _, seed in batch], pool, timings)
            for (filler, seed), result in zip(batch, results, strict=True):
                if not filler.done:  # a shard that is full leaves the rest unused
                    advance(filler.add(seed, result))
    except BaseException:
        for filler in fillers:
            filler.abort()
        raise
    finally:
        pool.shutdown(cancel_futures=True)
    return [filler.finish() for filler in fillers]
