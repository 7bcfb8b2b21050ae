"""Dataset shards from the MJX backend: many episodes as one batch of worlds.

Each episode seed is one world. A round runs a few seeds for every unfinished shard as
one rollout, streams its readouts back in chunks while the device keeps stepping, cuts
each world's tracks into windows with the CPU backend's own recorder (through
:mod:`maya_mj.generation.batched`, in processes that start while the device steps) and
hands them to the shards' :class:`maya_mj.generation.shards.ShardFiller` s, so the
schema, sampling and sidecars are the CPU backend's.

Both scenes: the highway with its ramps (datasets A and B) and the town (C and D). The
realistic variant gives every world the episode the CPU backend would draw for its seed
(:func:`maya_mj.generation.scenes.episode_world`): its road (lane width, sway, speed
limit; a town's blocks, approaches and signal plan), its traffic density and its tracker's
noise, with the CPU backend's realistic drivers and planner. The same processes draw them,
before the round's rollout.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor

import numpy as np

from maya_mj.backends.mjx.world import World, WorldConfig, rollout
from maya_mj.generation.batched import EpisodeSetup, episode_setup, ready, record_world
from maya_mj.generation.episode import EpisodeResult
from maya_mj.generation.realism import Realism
from maya_mj.generation.scenes import congested_spacing, episode_world
from maya_mj.generation.shards import ShardFiller
from maya_mj.world import road_tables
from maya_mj.world.highway import SAMPLE_SPACING, HighwayConfig, build_highway
from maya_mj.world.road_tables import lane_km
from maya_mj.world.urban import UrbanConfig, build_urban

# The realistic highway's tightest sway (40 m over 700 m, maya_mj/generation/scenes.py)
# makes its roads 3.2 % longer than straight ones; the map tables hold 10 % more.
ROAD_ROOM = 1.1
# On its bends the ramps' way points, SAMPLE_SPACING apart on a straight road, close up:
# to 1.80 m at the least over 300 episodes' roads. The projection's search is sized for
# 15 % closer. (A town's connectors' closest way points, 0.54 m at the least over 150
# realistic episodes against the template's 0.556 m, get the same room.)
SEGMENT_ROOM = 0.85


def scene_world(cfg: dict) -> World:
    """The World of ``cfg["scene"]``'s episodes (:func:`highway_world`, :func:`town_world`)."""
    return town_world(cfg) if cfg["scene"] == "urban" else highway_world(cfg)


def _world_config(cfg: dict, sim, vehicles: int, spawn_spacing: float | None = None) -> WorldConfig:
    """The CPU backend's traffic, planner and drivers of an episode's ``sim`` config, with
    room for ``vehicles`` spawned no closer than ``spawn_spacing`` m (None: ``sim``'s)."""
    return WorldConfig(
        vehicles=vehicles,
        spawn_spacing=sim.traffic.spawn_spacing if spawn_spacing is None else spawn_spacing,
        spawn_speed=sim.traffic.spawn_speed,
        ramp_share=sim.traffic.ramp_share,
        turn_shares=dict(sim.traffic.turn_shares),
        ticks_per_readout=round(100.0 / cfg["rate_hz"] / 5.0),
        planner=sim.planner,
        drivers=sim.drivers,
    )


def town_world(cfg: dict) -> World:
    """The town. Plain: the default grid, the CPU backend's vehicle count for the density.
    Realistic: a template of the realistic towns' shortest links (the shortest blocks and
    approaches at the widest lanes, whose junction boxes are the largest), tables sized for
    the longest streets, every world's own town and density coming with its episode
    (:func:`episode_setups`), and room for the densest."""
    if cfg["variant"] == "plain":
        episode = episode_world("urban", "plain", 0, cfg["density"])
        vehicles = max(1, round(cfg["density"] * lane_km(episode.hd_map)))
        return World(episode.hd_map, _world_config(cfg, episode.sim_config, vehicles))
    realism = Realism.from_dict(cfg["realism"])
    width = realism.lane_width[1]
    (short_block, long_block), (short_way, long_way) = (
        realism.urban_block_length, realism.urban_approach_length
    )  # fmt: skip
    template = build_urban(
        UrbanConfig(lane_width=width, block_length=short_block, approach_length=short_way)
    )
    largest = build_urban(
        UrbanConfig(lane_width=width, block_length=long_block, approach_length=long_way)
    )
    packed = road_tables.pack_map(template)
    size = np.maximum(
        road_tables.map_size(packed), road_tables.map_size(road_tables.pack_map(largest))
    )
    sample = episode_world("urban", "realistic", 0, cfg["density"], True, realism).sim_config
    most = cfg["density"] * realism.density_factor[1] * lane_km(largest)
    shortest = SEGMENT_ROOM * road_tables.shortest_segment(packed)
    return World(
        template,
        _world_config(cfg, sample, math.ceil(most)),
        map_size=tuple(int(k) for k in size),
        shortest_segment=shortest,
    )


def highway_world(cfg: dict) -> World:
    """The highway, its ramps' traffic as the CPU backend's episodes have it (none with
    ``ramp_traffic=false``). Plain: the paper's highway, the CPU backend's vehicle count
    for the density. Realistic: a straight template of the realistic roads, every world's
    own road and density coming with its episode (:func:`episode_setups`), and room for
    the densest, congested ones included."""
    ramps = cfg["ramp_traffic"]
    if cfg["variant"] == "plain":
        episode = episode_world("highway", "plain", 0, cfg["density"], ramps)
        hd_map, sim = episode.hd_map, episode.sim_config
        return World(
            hd_map, _world_config(cfg, sim, max(1, round(cfg["density"] * lane_km(hd_map))))
        )
    realism = Realism.from_dict(cfg["realism"])
    width = realism.lane_width[0]
    template = build_highway(HighwayConfig(lane_width=width, road_width=6 * width + 4.0))
    # The drivers and planner of every episode (episode_setups checks that they are).
    sample = episode_world("highway", "realistic", 0, cfg["density"], ramps, realism).sim_config
    densest = max(
        cfg["density"] * realism.density_factor[1],
        realism.congested_density[1] if realism.congested_share > 0 else 0.0,
    )
    most = densest * lane_km(template) * ROAD_ROOM
    points = len(template.roads["east"].reference.points)
    entries = math.ceil(template.roads["east"].reference.length * ROAD_ROOM) + 2
    closest = (
        congested_spacing(sample.traffic, realism)
        if realism.congested_share > 0
        else sample.traffic.spawn_spacing
    )
    config = _world_config(cfg, sample, math.ceil(most), closest)
    shortest = SEGMENT_ROOM * SAMPLE_SPACING
    return World(template, config, map_size=(points, entries), shortest_segment=shortest)


def episode_setups(
    world: World, cfg: dict, seeds: list[int], pool: Executor | None
) -> list[EpisodeSetup]:
    """Each seed's realistic episode, drawn in ``pool``; an error names an episode whose
    drivers or planner differ from the World's (one World runs one population)."""
    args = ([cfg] * len(seeds), seeds, [world.map_size] * len(seeds))
    setups = list(pool.map(episode_setup, *args) if pool else map(episode_setup, *args))
    for seed, setup in zip(seeds, setups, strict=True):
        ours = (world.cfg.drivers, world.cfg.planner)
        if (setup.drivers, setup.planner) != ours:
            raise ValueError(
                f"episode {seed} draws drivers or a planner of its own "
                f"({dataclasses.asdict(setup.drivers)}, {dataclasses.asdict(setup.planner)}): "
                "the MJX backend runs one population a dataset"
            )
    return setups


def run_episodes(
    world: World, cfg: dict, seeds: list[int], pool=None, timings: dict | None = None
) -> Iterator[EpisodeResult]:
    """One episode per seed, all as one batch of worlds; ``pool`` (an executor) draws the
    realistic episodes and records the worlds in parallel once their readouts are in.
    Yields each seed's result in order as soon as it is recorded, so that the caller writes
    its shards while the other worlds are still recording. ``timings`` (if given) adds up
    the seconds spent on the rollout (compilation and the episodes' draws included) and on
    recording (with the caller's shard writes beside it), once all are taken."""
    start = time.perf_counter()
    setups = episode_setups(world, cfg, seeds, pool) if cfg["variant"] == "realistic" else None
    maps = world.world_maps([s.road for s in setups]) if setups else None
    capacity = np.array([s.vehicles for s in setups]) if setups else None
    spacing = np.array([s.spawn_spacing for s in setups]) if setups else None
    chunks = list(
        rollout(
            world, np.asarray(seeds), cfg["episode_seconds"], 25, maps, capacity, spacing=spacing
        )  # fmt: skip
    )
    rolled = time.perf_counter()
    frames = {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}
    collisions = world.last_collisions
    noises = [s.noise for s in setups] if setups else [None] * len(seeds)
    jobs = [
        (cfg, seed, {k: v[:, w] for k, v in frames.items()}, int(collisions[w]),
         world.readout_dt, world.types, noises[w])
        for w, seed in enumerate(seeds)
    ]  # fmt: skip
    record = map if pool is None else pool.map
    yield from record(record_world, *zip(*jobs, strict=True))
    if timings is not None:
        spent = {"rounds": 1, "worlds": len(seeds), "rollout_seconds": rolled - start,
                 "recording_seconds": time.perf_counter() - rolled}  # fmt: skip
        for key, value in spent.items():
            timings[key] = timings.get(key, 0) + value


def generate_shards(
    cfg: dict, shards: list[dict], advance: Callable[[int], None], timings: dict | None = None
) -> list[dict]:
    """Write ``shards`` (the generation plan's) on the MJX backend; their sidecars.
    ``timings`` (if given) gets the rounds, worlds and seconds of :func:`run_episodes`."""
    world = scene_world(cfg)
    fillers: list[ShardFiller] = []
    # Recording is Python; it runs on every core, in fresh processes (JAX does not fork).
    # They start now, so that they are ready by the time the first round's readouts are.
    workers = min(os.cpu_count() or 1, 16)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
    for _ in range(workers):
        pool.submit(ready)
    per_round = max(2, math.ceil(1.25 * cfg["min_episodes_per_shard"]))
    try:
        for shard in shards:  # one by one: each, once made, is in the list that aborts
            fillers.append(ShardFiller(cfg, shard))
        while unfinished := [f for f in fillers if not f.done]:
            batch = [(f, f.next_seed()) for f in unfinished for _ in range(per_round)]
            results = run_episodes(world, cfg, [seed for _, seed in batch], pool, timings)
            for (filler, seed), result in zip(batch, results, strict=True):
                if not filler.done:  # a shard that is full leaves the rest unused
                    advance(filler.add(seed, result))
        # Inside the guard: a Ctrl-C between two shards' renames leaves no temporary file.
        return [filler.finish() for filler in fillers]
    except BaseException:
        for filler in fillers:
            filler.abort()
        raise
    finally:
        pool.shutdown(cancel_futures=True)
