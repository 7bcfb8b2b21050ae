"""``Simulation.reset(seed)``: a used world started again runs exactly as a new one built
for that seed, bit for bit, so that an RL environment can reuse the compiled model."""

from __future__ import annotations

import numpy as np
import pytest

from maya_mj.io.client import Controls
from maya_mj.sim import SimConfig, Simulation
from maya_mj.world.registry import build_scene_map

# Everything a used world holds that a reset must renew: the ego's outside controls, its
# hand brake and signals (which the spawn does not clear), lane changes and collisions.
WILD = Controls(
    throttle=1.0, brake=0.0, handbrake=1.0, steering=0.4, signal_left=True, signal_right=False
)
DRIVE = Controls(
    throttle=0.4, brake=0.0, handbrake=0.0, steering=0.02, signal_left=False, signal_right=False
)


@pytest.fixture(scope="module")
def highway():
    return build_scene_map("highway")


def trajectory(sim: Simulation, ticks: int = 120) -> list:
    """What a run shows: every readout, the agents' plans and the physics state."""
    out = []
    for k in range(ticks):
        sim.ego_controls = DRIVE if k >= ticks // 2 else None  # the planner, then outside
        sim.step()
        if sim.at_readout:
            agents = [
                (a.uid, a.lane.id, a.s, a.d, a.intent, a.target_speed, a.wander, a.turn)
                for a in sim.agents.values()
            ]
            out.append((sim.readout(), agents))
    data = sim.fleet.data
    out.append((data.qpos.copy(), data.qvel.copy(), data.qacc.copy(), sim.fleet.state.steer))
    out.append((sim.collisions, sim.completed_lane_changes, sim.vehicles_seen, sim.time))
    return out


def assert_same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a[:-2], b[:-2], strict=True):
        assert x == y  # VehicleFrame and tuples of floats: == is bit for bit
    for x, y in zip(a[-2], b[-2], strict=True):
        np.testing.assert_array_equal(x, y)
    assert a[-1] == b[-1]


def used(hd_map, seed: int) -> Simulation:
    sim = Simulation(hd_map, SimConfig(seed=seed))
    sim.ego_controls = WILD
    for _ in range(80):
        sim.step()
    return sim


def test_reset_to_the_same_fleet_reuses_the_model_and_runs_as_a_new_world(highway):
    sim = used(highway, 3)
    scene = sim.scene
    assert sim.reset(3) is False and sim.scene is scene  # the same types: nothing rebuilt
    assert sim.time == 0.0 and sim.ego_controls is None and not sim.collisions
    assert_same(trajectory(sim), trajectory(Simulation(highway, SimConfig(seed=3))))


def test_reset_to_another_seed_runs_as_a_new_world_for_it(highway):
    sim = used(highway, 3)
    rebuilt = sim.reset(11)
    fresh = Simulation(highway, SimConfig(seed=11))
    assert rebuilt == (fresh.kinds != Simulation(highway, SimConfig(seed=3)).kinds)
    assert sim.kinds == fresh.kinds
    assert_same(trajectory(sim), trajectory(fresh))


def test_keep_fleet_gives_the_same_episode_whatever_ran_before(highway):
    a = used(highway, 3)
    b = Simulation(highway, SimConfig(seed=3))
    scene = a.scene
    assert a.reset(11, keep_fleet=True) is False and a.scene is scene
    b.reset(11, keep_fleet=True)
    assert a.kinds == b.kinds
    assert_same(trajectory(a), trajectory(b))


def test_a_vehicle_on_its_side_is_taken_off_the_map():
    """The roads carry upright vehicles on their suspension rays: one rolled past 60° (a
    crash) is taken off the map, as the MJX backend does, before it falls through."""
    import mujoco

    from maya_mj.sim import SimConfig, Simulation, TrafficConfig
    from maya_mj.world.registry import build_scene_map

    sim = Simulation(
        build_scene_map("highway"), SimConfig(seed=0, traffic=TrafficConfig(vehicles=6))
    )
    sim.run(1.0)
    agent = next(a for a in sim.agents.values() if a.slot != 0)
    fleet = sim.fleet
    q = fleet.model.jnt_qposadr[fleet.model.body_jntadr[fleet.body_id[agent.slot]]]
    fleet.data.qpos[q + 3 : q + 7] = [0.7071068, 0.7071068, 0.0, 0.0]  # 90° of roll
    mujoco.mj_forward(fleet.model, fleet.data)
    sim.sense()
    assert agent.slot not in sim.agents and agent.left == "overturned"
