"""Recorded traffic episodes, simulated once per test session and shared by the tests."""

from __future__ import annotations

import functools
from collections import defaultdict
from dataclasses import dataclass, field

from maya_mj.sim import SimConfig, Simulation
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban

EPISODE_SECONDS = 600.0  # the 10 simulated minutes


@dataclass
class Episode:
    sim: Simulation
    # Per vehicle, at the control rate: (time, lane id, d on the lane, speed, intent,
    # leader gap, leader uid).
    tracks: dict[int, list[tuple]] = field(default_factory=lambda: defaultdict(list))
    intents: set[int] = field(default_factory=set)


def build_map(scene: str):
    return build_highway(HighwayConfig()) if scene == "highway" else build_urban(UrbanConfig())


@functools.cache
def episode(scene: str, seed: int, seconds: float = EPISODE_SECONDS) -> Episode:
    sim = Simulation(build_map(scene), SimConfig(seed=seed))
    record = Episode(sim)
    while sim.time < seconds - 1e-9:
        sim.step()
        for a in sim.agents.values():
            record.tracks[a.uid].append(
                (sim.time, a.lane.id, a.d, a.speed, int(a.intent), a.leader_gap, a.leader_uid)
            )
            record.intents.add(int(a.intent))
    return record
