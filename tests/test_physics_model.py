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


def test_a_chassis_wrench_moves_its_free_joint_as_mujocos_xfrc_applied_would():
    """The fleet writes each chassis' wrench as its free joint's generalized force: the
    same as MuJoCo's Jacobian of the body (``mj_applyFT``, what ``xfrc_applied`` goes
    through), for bodies turned any way and a centre of mass off the body's origin."""
    from maya_mj.vehicle.fleet import _apply_wrenches

    model = mujoco.MjModel.from_xml_string(
        """<mujoco><worldbody>
        <body name="a" pos="1 2 0.5" euler="10 -20 130"><freejoint/>
          <geom size="0.5" mass="1"/></body>
        <body name="b" pos="-3 1 0.4" euler="-5 8 -60"><freejoint/>
          <inertial pos="0.4 -0.2 0.3" mass="1500" diaginertia="500 2000 2200"/></body>
        </worldbody></mujoco>"""
    )
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    data.qvel[:] = rng.normal(size=model.nv)
    mujoco.mj_forward(model, data)
    bodies = np.array([1, 2], dtype=np.int64)
    dofs = np.array([model.jnt_dofadr[model.body_jntadr[b]] for b in bodies], dtype=np.int64)
    assert np.abs(data.xipos[2] - data.xpos[2]).max() > 0.1  # the offset centre of mass
    wrench = rng.normal(size=(2, 6)) * 1000.0
    ours = np.zeros(model.nv)
    _apply_wrenches(wrench, data.xpos, data.xipos, data.xmat, bodies, dofs, ours)
    mujocos = np.zeros(model.nv)
    for i, b in enumerate(bodies):
        mujoco.mj_applyFT(model, data, wrench[i, :3], wrench[i, 3:], data.xipos[b], b, mujocos)
    np.testing.assert_allclose(ours, mujocos, rtol=1e-12, atol=1e-9)
