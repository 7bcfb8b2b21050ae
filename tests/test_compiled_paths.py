"""The compiled fast paths of the traffic loop give what the Python and numpy reference
gives, to the bit: the planned paths of every vehicle (lane changes, drift and routes
across lanes included), the lanes' headings, and the steering and pedals of every vehicle's
controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.control import VehicleController
from maya_mj.traffic.planner import PATH_HORIZON, PATH_POINTS, distance_ahead, route_positions
from maya_mj.world.registry import build_scene_map


def _reference_path(sim: Simulation, agent) -> np.ndarray:
    times = np.linspace(0.0, PATH_HORIZON, PATH_POINTS + 1)[1:]
    travelled = distance_ahead(max(agent.speed, 0.0), agent.planned_accel, times)
    offsets = np.array([agent.planned_offset(ahead) for ahead in travelled])
    return route_positions(sim.planner.route_lanes(agent), travelled, offsets)


@pytest.mark.parametrize("scene", ["highway", "urban"])
def test_planned_paths_match_the_numpy_reference(scene):
    sim = Simulation(build_scene_map(scene), SimConfig(seed=1, traffic=TrafficConfig(vehicles=30)))
    changing = crossing = 0
    for _ in range(20):
        sim.run(1.0)  # plans the paths at each readout
        for agent in sim.agents.values():
            np.testing.assert_array_equal(agent.path, _reference_path(sim, agent))
            assert agent.path.shape == (PATH_POINTS, 2)
            changing += agent.lane_change is not None
            crossing += len(sim.planner.route_lanes(agent)) > 1
    assert changing > 10, "some paths were planned during lane changes"
    assert crossing > 10, "some paths ran on across lanes"


def test_the_compiled_heading_matches_the_interpolated_one():
    hd_map = build_scene_map("urban")
    for lane in hd_map.lanes.values():
        stations = np.linspace(-5.0, lane.length + 5.0, 41)  # past both ends too
        expected = lane.heading_at(stations)
        got = np.array([lane.centre.heading_near(s) for s in stations])
        np.testing.assert_array_equal(got, expected)


def _reference_controls(sim: Simulation, agent, memory: np.ndarray, dt: float) -> tuple:
    """One vehicle's controls as ``VehicleController`` computes them in Python, with its
    state in ``memory`` (a copy of its row)."""
    c = VehicleController(sim.cfg.control, agent.params, agent.controller.longitudinal)
    c.memory[:] = memory
    preview = c.preview_distance(agent.speed)
    px = agent.x + preview * math.cos(agent.yaw)
    py = agent.y + preview * math.sin(agent.yaw)
    lane, hint = agent.lane, agent.s + preview
    if hint > lane.length and agent.route:
        lane, hint = sim.map.lanes[agent.route[0]], hint - agent.lane.length
    s_p, d_p = lane.centre.project_near(px, py, hint, 6.0)
    lead = c.cfg.curvature_lead * max(agent.speed, 0.0)
    curvature = lane.centre.curvature_near(s_p) + agent.planned_curvature(lead)
    changing = agent.lane_change is not None
    steer = c.steering(
        agent.planned_offset(preview) - d_p, curvature, agent.speed, dt,
        transient=changing, drift=0.0 if changing else agent.wander,
    )  # fmt: skip
    throttle, brake = c.pedals(agent.planned_accel, agent.speed, agent.hold, dt)
    return (steer, throttle, brake), c.memory


@pytest.mark.parametrize("scene", ["highway", "urban"])
def test_the_compiled_tracking_matches_the_python_controller(scene):
    sim = Simulation(build_scene_map(scene), SimConfig(seed=2, traffic=TrafficConfig(vehicles=30)))
    fleet, dt = sim.fleet, sim.control_dt
    changing = held = 0
    for _ in range(60):
        sim.run(0.5)
        agents = list(sim.agents.values())
        before = sim._memory.copy()
        expected = {a.slot: _reference_controls(sim, a, before[a.slot], dt) for a in agents}
        sim._control(agents, dt)
        for agent in agents:
            (steer, throttle, brake), memory = expected[agent.slot]
            got = (fleet.steering[agent.slot], fleet.throttle[agent.slot], fleet.brake[agent.slot])
            assert got == (steer, throttle, brake), agent.uid
            np.testing.assert_array_equal(sim._memory[agent.slot], memory)
            changing += agent.lane_change is not None
            held += agent.hold
        sim._memory[:] = before  # the tick as the simulation runs it, once
    assert changing > 20, "vehicles changing lanes were tracked"
    if scene == "urban":
        assert held > 20, "vehicles held at a stop were tracked"
