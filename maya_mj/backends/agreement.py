"""Do the CPU and MJX backends make the same traffic? Samples of both, for comparing
distributions (``bench/mjx_equivalence.py``, ``tests/test_backend_agreement.py``).

Both run the paper's highway with its ramps' traffic (the CPU backend's defaults: a fifth of
the new vehicles by the entrance ramp, ``exit_share`` of those on the exit's carriageway
bound for the exit), or the default town with its lights, junctions and turns, the same
vehicle count and seeds, readouts at 5 Hz after a warm-up. The random streams differ
(numpy's against JAX's), so no trajectory is the other's: what must agree is the traffic
they make. Every sample is taken the same way from both backends' readouts (uid, intent,
speed, lane width and the world pose), and each is one number per independent unit: a
vehicle's mean speed and its median time headway, a lane change's duration, an episode's
share of every intent and its lane changes per vehicle-hour; over all episodes, the share of
vehicles that came in by the ramp and of those that left by the exit; in the town, an
episode's quarter turns to the left and to the right per vehicle-hour (a junction's turn is
one, a U-turn two to the left).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from maya_mj.generation.batched import lane_change_durations
from maya_mj.record.schema import INTENT_NAMES
from maya_mj.traffic.intents import Intent
from maya_mj.world.hd_map import HDMap
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban

READOUT_S = 0.2
FIELDS = ("uid", "intent", "speed", "x", "y", "yaw", "lane_width")  # what is sampled
MAX_HEADWAY_S = 10.0  # a leader further ahead in time is free road, not following
HIGHWAY = HighwayConfig()
# A pose this far right of the outer lane's centre (on the east carriageway, y < 0) is on a
# ramp's curve: before the entrance, the entrance ramp; past the exit, the exit ramp.
RAMP_Y = -(HIGHWAY.median / 2 + HIGHWAY.num_lane_right * HIGHWAY.lane_width + 6.0)
# The marking between the acceleration lane and the outer lane: a merge crosses it.
MERGE_Y = -(HIGHWAY.median / 2 + HIGHWAY.num_lane_right * HIGHWAY.lane_width)
_CHANGES = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))
SCENES = {"highway": lambda: build_highway(HIGHWAY), "urban": lambda: build_urban(UrbanConfig())}


@dataclass
class TrafficSamples:
    """The samples of one backend's episodes."""

    mean_speed: list[float] = field(default_factory=list)  # m/s, one a vehicle
    lane_change_s: list[float] = field(default_factory=list)  # s, one a whole lane change
    headway_s: list[float] = field(default_factory=list)  # s, a vehicle's median
    lane_changes_per_hour: list[float] = field(default_factory=list)  # one an episode
    shares: dict[str, list[float]] = field(default_factory=dict)  # intent: one an episode
    vehicles: int = 0  # seen over all episodes
    by_ramp: int = 0  # of them, came in by the entrance ramp
    by_exit: int = 0  # left by the exit ramp
    merge_x: list[float] = field(default_factory=list)  # m, where each by the ramp merged
    # quarter turns (the heading's compass quarter changing) per vehicle-hour, one an episode
    left_turns_per_hour: list[float] = field(default_factory=list)
    right_turns_per_hour: list[float] = field(default_factory=list)


def time_headways(x, y, yaw, speed, lane_width) -> np.ndarray:
    """Each vehicle's time gap to the nearest vehicle ahead in its lane (centre to centre,
    over its own speed) at one readout: NaN for one without a leader within
    :data:`MAX_HEADWAY_S`, or standing. A leader is within half the follower's lane width of
    its heading line and drives its way (the other carriageway's traffic does not); taken
    from the world poses alone, so that both backends' readouts give it alike."""
    dx, dy = x[None, :] - x[:, None], y[None, :] - y[:, None]
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    ahead, across = c * dx + s * dy, -s * dx + c * dy
    same_way = np.cos(yaw[None, :] - yaw[:, None]) > 0.5
    lane = (ahead > 0) & (np.abs(across) < 0.5 * lane_width[:, None]) & same_way
    distance = np.where(lane, ahead, np.inf).min(axis=1)
    gap = distance / np.maximum(speed, 1.0)
    return np.where((speed > 1.0) & (gap < MAX_HEADWAY_S), gap, np.nan)


def samples(
    readouts: Iterable[tuple[int, dict[str, np.ndarray]]], scene: str = "highway"
) -> TrafficSamples:
    """The samples of ``(episode, readout)`` pairs in time order, each readout a dict of
    arrays over the vehicles on the map, :data:`FIELDS`; the ramps' (by the ramp, by the
    exit, where the merges cross) on the highway only, whose poses they read."""
    ramps = scene == "highway"
    tracks: dict[tuple[int, int], tuple[list, list, list, list]] = {}
    out = TrafficSamples()
    for episode, frame in readouts:
        headways = time_headways(*(frame[k] for k in ("x", "y", "yaw", "speed", "lane_width")))
        for uid, intent, speed, headway, x, y, yaw in zip(
            frame["uid"], frame["intent"], frame["speed"], headways, frame["x"], frame["y"],
            frame["yaw"], strict=True,
        ):  # fmt: skip
            intents, speeds, gaps, poses = tracks.setdefault((episode, int(uid)), ([], [], [], []))
            intents.append(int(intent))
            speeds.append(float(speed))
            gaps.append(float(headway))
            poses.append((float(x), float(y), float(yaw)))
    per_episode: dict[int, list[np.ndarray]] = {}
    turns: dict[int, np.ndarray] = {}  # episode: quarter turns left, right
    for (episode, _), (intents, speeds, gaps, poses) in tracks.items():
        intents = np.asarray(intents)
        x, y, yaw = np.asarray(poses).T
        quarter = np.diff(np.round(yaw / (np.pi / 2)).astype(int) % 4) % 4
        turns[episode] = turns.get(episode, 0) + np.array(
            [np.sum(quarter == 1), np.sum(quarter == 3)]
        )
        out.vehicles += 1
        if ramps:
            on_ramp = y < RAMP_Y
            by_ramp = bool((on_ramp & (x < HIGHWAY.entrance_at)).any())
            out.by_ramp += by_ramp
            crossed = y > MERGE_Y
            if by_ramp and crossed.any():
                out.merge_x.append(float(x[np.argmax(crossed)]))
            out.by_exit += bool((on_ramp & (x > HIGHWAY.exit_at)).any())
        out.mean_speed.append(float(np.mean(speeds)))
        if np.isfinite(gaps).sum() >= 5:  # a vehicle that followed for a second at least
            out.headway_s.append(float(np.nanmedian(gaps)))
        per_episode.setdefault(episode, []).append(intents)
        out.lane_change_s += lane_change_durations(intents, READOUT_S)  # whole changes only
    for name_id, name in enumerate(INTENT_NAMES):
        out.shares[name] = [
            float(np.mean(np.concatenate(v) == name_id)) for v in per_episode.values()
        ]
    for episode, vehicles in per_episode.items():
        starts = sum(_change_starts(v) for v in vehicles)
        hours = sum(len(v) for v in vehicles) * READOUT_S / 3600.0
        out.lane_changes_per_hour.append(starts / hours)
        out.left_turns_per_hour.append(float(turns[episode][0]) / hours)
        out.right_turns_per_hour.append(float(turns[episode][1]) / hours)
    return out


def _change_starts(intents: np.ndarray) -> int:
    changing = np.isin(intents, _CHANGES)
    return int(np.sum(changing[1:] & ~changing[:-1]))


def scene_map(scene: str) -> HDMap:
    """The map both backends run: the paper's highway, or the default town."""
    if scene not in SCENES:
        raise ValueError(f"scene={scene!r}: one of {sorted(SCENES)}")
    return SCENES[scene]()


def cpu_readouts(
    seeds, seconds: float, vehicles: int, warmup: float, progress: bool = False,
    scene: str = "highway",
):  # fmt: skip
    """``(seed, readout)`` of the CPU backend's episodes, after ``warmup`` s."""
    from maya_mj.sim import SimConfig, Simulation, TrafficConfig

    hd_map = scene_map(scene)
    for seed in tqdm(seeds, desc="CPU backend episodes", disable=not progress):
        cfg = SimConfig(seed=int(seed), traffic=TrafficConfig(vehicles=vehicles))
        sim = Simulation(hd_map, cfg)
        for at_readout in sim.steps(warmup + seconds):
            if at_readout and sim.time > warmup + 1e-9:
                frames = sim.readout()
                yield (
                    int(seed),
                    {
                        name: np.array([getattr(f, name) for f in frames], dtype=float)
                        for name in FIELDS
                    },
                )


def mjx_readouts(
    seeds, seconds: float, vehicles: int, warmup: float, progress: bool = False,
    scene: str = "highway",
):  # fmt: skip
    """``(seed, readout)`` of the MJX backend's worlds, after ``warmup`` s."""
    from maya_mj.backends.mjx.world import World, WorldConfig, rollout

    world = World(scene_map(scene), WorldConfig(vehicles=vehicles))
    first = int(round(warmup / world.readout_dt))
    end = int(round((warmup + seconds) / world.readout_dt))  # chunks are whole: cut at it
    chunks = rollout(world, np.asarray(seeds), warmup + seconds)
    for start, frames in tqdm(chunks, desc="MJX backend chunks", disable=not progress):
        for r in range(frames["active"].shape[0]):
            if not first <= start + r < end:
                continue
            for w, seed in enumerate(seeds):
                on = frames["active"][r, w]
                yield (
                    int(seed),
                    {name: frames[name][r, w][on].astype(float) for name in FIELDS},
                )
