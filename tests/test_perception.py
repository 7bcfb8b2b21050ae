"""The compiled perception of the CPU planner (:mod:`maya_mj.traffic.planner.perception`):
the lights' states as the map's own lights give them, and the lanes' occupants as the
callers that add to them (a spawn) and read them expect. The rules it decides (leaders,
forks, stops, junction gaps) are held against the MJX planner in
``tests/test_planners_agree.py``."""

from __future__ import annotations

import numpy as np

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.planner.perception import light_state
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.packed import LIGHT_GREEN, LIGHT_RED, LIGHT_YELLOW
from maya_mj.world.traffic_lights import LightState
from maya_mj.world.urban import UrbanConfig, build_urban

CODES = {LightState.GREEN: LIGHT_GREEN, LightState.YELLOW: LIGHT_YELLOW,
         LightState.RED: LIGHT_RED}  # fmt: skip


def test_every_light_is_in_the_state_its_phases_give_at_any_time():
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(seed=0))
    packed = sim.planner.lanes
    lights = list(sim.map.traffic_lights.values())
    assert len(lights) > 1
    for t in np.concatenate([np.linspace(-30.0, 400.0, 1733), [0.0, 22.0, 25.5, 55.0]]):
        for k, light in enumerate(lights):
            expected = CODES[light.phase_at(float(t))[0]]
            found = light_state(k, float(t), packed.phases, packed.phase_start,
                                packed.light_offset, packed.light_cycle)  # fmt: skip
            assert found == expected, (light.id, t)


def test_the_occupants_of_a_lane_read_and_grow_as_a_dict_of_lists():
    hd_map = build_highway(HighwayConfig())
    sim = Simulation(hd_map, SimConfig(seed=1, traffic=TrafficConfig(vehicles=2)))
    ahead = sim.place_ego(*hd_map.lanes["east_1"].position(320.0), 0.0)
    behind = sim.place_vehicle("east_1", 300.0, 20.0)
    occupancy = sim.planner.occupancy(list(sim.agents.values()))
    stations = [round(s, 6) for s, agent in occupancy.get("east_1") if agent in (ahead, behind)]
    assert stations == sorted(stations) and len(stations) == 2
    assert occupancy.get("no such lane", ()) == ()
    empty = next(lane for lane in hd_map.lanes if not occupancy.get(lane))
    occupancy[empty].append((5.0, ahead))  # a spawn's, as Simulation._respawn adds it
    assert occupancy.get(empty) == [(5.0, ahead)]
    found = sim.planner.follower(ahead, hd_map.lanes["east_1"], ahead.s, occupancy)
    assert found is not None and found.vehicle is behind
    assert found.gap == np.float64(ahead.s - behind.s - 0.5 * (ahead.length + behind.length))
