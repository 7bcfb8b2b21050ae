"""The traffic's physics model skips MuJoCo's passive stages only where nothing in it makes
a passive force, and skipping them changes no bit of the motion."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.world.registry import build_scene_map
from maya_mj.world.scene import unused_passive_stages

FLAGS = mujoco.mjtDisableBit
PASSIVE = FLAGS.mjDSBL_SPRING | FLAGS.mjDSBL_DAMPER | FLAGS.mjDSBL_FRICTIONLOSS


def _model(body: str = "", option: str = "", tendon: str = "") -> mujoco.MjModel:
    """Two bodies, one free and one on a hinge, with ``body``'s attributes on the second."""
    return mujoco.MjModel.from_xml_string(
        f"""<mujoco><option {option}/><worldbody>
        <body name="a"><freejoint/><geom size="0.5" mass="1"/><site name="sa"/></body>
        <body name="b" pos="2 0 0" {body}><joint type="hinge"/><geom size="0.5" mass="1"/>
          <site name="sb"/></body>
        </worldbody>{tendon}</mujoco>"""
    )


@pytest.fixture(scope="module")
def traffic():
    sim = Simulation(
        build_scene_map("highway"), SimConfig(seed=0, traffic=TrafficConfig(vehicles=8))
    )
    sim.run(5.0)
    return sim


def test_the_traffics_physics_model_skips_the_passive_stages(traffic):
    assert traffic.fleet.model.opt.disableflags & PASSIVE == PASSIVE


@pytest.mark.parametrize(
    ("option", "body"),
    [
        ('density="1.2"', ""),  # fluid forces live in mj_passive
        ('viscosity="0.1"', ""),
        ('wind="1 0 0"', ""),
        ("", 'gravcomp="1"'),
    ],
    ids=["density", "viscosity", "wind", "gravcomp"],
)
def test_a_model_with_fluid_or_gravity_compensation_keeps_them(option, body):
    assert unused_passive_stages(_model(body=body, option=option)) == 0


def test_a_joint_with_a_spring_a_damper_or_friction_loss_keeps_them():
    for attribute in ("jnt_stiffness", "dof_damping", "dof_frictionloss"):
        model = _model()
        assert unused_passive_stages(model) == PASSIVE
        getattr(model, attribute)[-1] = 0.5
        assert unused_passive_stages(model) == 0, attribute


def test_a_model_with_a_tendon_keeps_them():
    tendon = '<tendon><spatial><site site="sa"/><site site="sb"/></spatial></tendon>'
    assert unused_passive_stages(_model(tendon=tendon)) == 0


def test_skipping_them_leaves_every_bit_of_the_motion(traffic):
    model, start = traffic.fleet.model, traffic.fleet.data
    runs = []
    for flags in (model.opt.disableflags & ~PASSIVE, model.opt.disableflags):
        model.opt.disableflags = flags
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:], data.time = start.qpos, start.qvel, start.time
        data.xfrc_applied[:] = np.random.default_rng(0).normal(0.0, 500.0, data.xfrc_applied.shape)
        for _ in range(200):
            mujoco.mj_step(model, data)
        runs.append((data.qpos.copy(), data.qvel.copy(), data.qacc.copy()))
    model.opt.disableflags |= PASSIVE
    for without, with_ in zip(*runs, strict=True):
        np.testing.assert_array_equal(without, with_)
