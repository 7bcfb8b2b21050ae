"""Records from a batch of worlds' readouts, as the MJX backend streams them back.

This module imports no JAX, on purpose: the MJX backend records its worlds in spawned
processes while the device keeps stepping, and a process that imports only this starts in
a second, where one that imports JAX takes several.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from maya_mj.generation.episode import EpisodeResult, record_tracks
from maya_mj.generation.realism import MeasurementNoise, Realism
from maya_mj.generation.scenes import episode_world
from maya_mj.record.schema import FRAME_FEATURES
from maya_mj.traffic.drivers import DriverConfig
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.world.road_tables import WorldMap, lane_km, pack_map

_FIELDS = list(FRAME_FEATURES)
_LANE_CHANGE = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))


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


@dataclass(frozen=True)
class EpisodeSetup:
    """What one episode of the realistic variant draws, for a world of a batch: its road
    (packed for the device), how many vehicles it holds, its tracker, and the drivers and
    planner it runs (the same for every episode of a dataset)."""

    road: WorldMap
    vehicles: int
    spawn_spacing: float  # m between the first vehicles' places
    noise: MeasurementNoise
    drivers: DriverConfig
    planner: PlannerConfig


def episode_setup(cfg: dict, seed: int, map_size: tuple[int, int]) -> EpisodeSetup:
    """The CPU backend's episode world for ``seed`` (:func:`episode_world`), with ramp
    traffic or without (``cfg["ramp_traffic"]``), as a world of a batch: its map packed at
    ``map_size``."""
    world = episode_world(
        cfg["scene"], cfg["variant"], seed, cfg["density"], cfg["ramp_traffic"],
        Realism.from_dict(cfg["realism"]),
    )  # fmt: skip
    sim = world.sim_config
    vehicles = max(1, int(round(sim.traffic.density * lane_km(world.hd_map))))
    return EpisodeSetup(
        pack_map(world.hd_map, *map_size), vehicles, sim.traffic.spawn_spacing, world.noise,
        sim.drivers, sim.planner,
    )  # fmt: skip


def record_world(
    cfg: dict,
    seed: int,
    frames: dict,
    collisions: int,
    readout_dt: float,
    types: list[str],
    noise: MeasurementNoise | None = None,
) -> EpisodeResult:
    """One world's episode, from its readouts (readouts, vehicles), to records; ``noise``
    is its tracker's (the realistic variant's), and that variant labels lane changes from
    the motion, as the CPU backend's episodes do."""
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
        noise=noise,
        motion_labels=cfg["variant"] == "realistic",
    )


def ready() -> bool:
    """A no-op a process pool runs once per worker, so that its workers start (and import
    this module) before the first readouts arrive."""
    return True
