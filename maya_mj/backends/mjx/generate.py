"""Dataset shards from the MJX backend: many episodes as one batch of worlds.

Each episode seed is one world. A round runs a few seeds for every unfinished shard as
one rollout, streams its readouts back in chunks while the device keeps stepping, cuts
each world's tracks into windows with the CPU backend's own recorder (through
:mod:`maya_mj.generation.batched`, in processes that start while the device steps) and
hands them to the shards' :class:`maya_mj.generation.shards.ShardFiller` s, so the
schema, sampling and sidecars are the CPU backend's.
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
from maya_mj.generation.batched import ready, record_world
from maya_mj.generation.episode import EpisodeResult
from maya_mj.generation.shards import ShardFiller
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.lanes import LaneKind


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
    # They start now, so that they are ready by the time the first round's readouts are.
    workers = min(os.cpu_count() or 1, 16)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    for _ in range(workers):
        pool.submit(ready)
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
