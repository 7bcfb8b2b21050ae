"""The compiled perception of the CPU planner (:mod:`maya_mj.traffic.planner.perception`):
the lights' states as the map's own lights give them, and the lanes' occupants as the
callers that add to them (a spawn) and read them expect. The rules it decides (leaders,
forks, stops, junction gaps) are held against the MJX planner in
``tests/test_planners_agree.py``."""

from __future__ import annotations

import numpy as np

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner.perception import light_state
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.lanes import Turn
from maya_mj.world.road_tables import LIGHT_STATES
from maya_mj.world.traffic_lights import LightState
from maya_mj.world.urban import UrbanConfig, build_urban


def test_every_light_is_in_the_state_its_phases_give_at_any_time():
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(seed=0))
    packed = sim.planner.lanes
    lights = list(sim.map.traffic_lights.values())
    assert len(lights) > 1
    for t in np.concatenate([np.linspace(-30.0, 400.0, 1733), [0.0, 22.0, 25.5, 55.0]]):
        for k, light in enumerate(lights):
            expected = light.phase_at(float(t))[0]
            found = light_state(k, float(t), packed.light_offset, packed.phase_duration,
                                packed.phase_state)  # fmt: skip
            assert LIGHT_STATES[found] == expected, (light.id, t)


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


def test_a_left_turn_waits_for_oncoming_traffic_whose_route_is_chosen_in_the_same_tick():
    """The oncoming car's way on through the junction is chosen in the tick, as the left
    turner's plan is made. The Python planner saw it only where the oncoming car came
    first in the list: a car placed after the turner had no route yet, and the turner
    went, 3.6 s ahead of it with a gap acceptance of 7 s."""
    hd_map = build_urban(UrbanConfig())
    approach, turn, oncoming = next(
        (lane, connector, hd_map.lanes[hd_map.lanes[connector.yields_to[0]].predecessors[0]])
        for lane in hd_map.lanes.values()
        if lane.traffic_light is not None and hd_map.light_state(lane, 0.05)[0] == LightState.GREEN
        for connector in (hd_map.lanes[c] for c in lane.successors)
        if connector.turn == Turn.LEFT and connector.yields_to
        and hd_map.lanes[connector.yields_to[0]].turn == Turn.STRAIGHT
    )  # fmt: skip
    sim = Simulation(hd_map, SimConfig(seed=1, traffic=TrafficConfig(vehicles=2)))
    s = approach.length - 15.0
    turner = sim.place_ego(*approach.position(s), float(approach.heading_at(s)))
    turner.turn = "left"
    other = sim.place_vehicle(oncoming.id, oncoming.length - 45.0, 10.0)
    other.turn = "straight"
    assert not other.route and list(sim.agents.values()).index(other) > 0
    sim.step()
    assert turner.route[0] == turn.id and other.route
    assert turner.intent == Intent.STOP and turner.planned_accel < -3.0
