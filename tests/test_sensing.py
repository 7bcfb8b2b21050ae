"""The traffic's sensing in one compiled call reads what the physics and the lanes say, one
vehicle at a time."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic import sensing
from maya_mj.world.registry import build_scene_map


@pytest.mark.parametrize("scene", ["highway", "urban"])
def test_each_vehicle_is_sensed_as_its_body_and_its_lane_say(scene):
    config = SimConfig(seed=3, traffic=TrafficConfig(vehicles=12))
    sim = Simulation(build_scene_map(scene), config)
    sim.run(6.0)
    agents = list(sim.agents.values())
    assert len(agents) >= 8
    data, fleet, centres = sim.fleet.data, sim.fleet, sim.planner.centres
    dt = 0.05
    rows = np.array([[a.slot, centres.index[a.lane.id], a.s] for a in agents], dtype=float)
    sensed = sensing.sense(rows, dt, data.xpos, data.xmat, data.qvel, fleet.body_id,
                           fleet.dof_adr, centres)  # fmt: skip
    for agent, row in zip(agents, sensed, strict=True):
        body, dof = fleet.body_id[agent.slot], fleet.dof_adr[agent.slot]
        x, y = data.xpos[body, :2]
        rot = data.xmat[body].reshape(3, 3)
        speed = data.qvel[dof] * rot[0, 0] + data.qvel[dof + 1] * rot[1, 0]
        s, d = agent.lane.centre.project_near(x, y, agent.s + speed * dt, sensing.WINDOW)
        expected = (x, y, math.atan2(rot[1, 0], rot[0, 0]), speed, s, d, rot[2, 2])
        assert row.tolist() == pytest.approx(expected, abs=1e-12)
        assert abs(row[sensing.D]) < agent.lane.width  # on its own lane, not another's


def test_a_tick_leaves_every_vehicle_where_sensing_put_it():
    """The simulation's tick senses through the compiled call: an agent's fields after
    sensing are the rows it returns, and a vehicle's heading matches its body's."""
    config = SimConfig(seed=1, traffic=TrafficConfig(vehicles=10))
    sim = Simulation(build_scene_map("highway"), config)
    sim.run(4.0)
    sim.sense()
    data, fleet = sim.fleet.data, sim.fleet
    for agent in sim.agents.values():
        body = fleet.body_id[agent.slot]
        assert (agent.x, agent.y) == (data.xpos[body, 0], data.xpos[body, 1])
        assert agent.yaw == pytest.approx(math.atan2(data.xmat[body, 3], data.xmat[body, 0]))
        s, d = agent.lane.centre.project_near(agent.x, agent.y, agent.s, 1.0)
        assert (agent.s, agent.d) == pytest.approx((s, d), abs=1e-9)
