"""The vehicles' looks: shaped bodies inside the ground-truth box, wheels that steer, spring and
spin in the views, and lamps that light with the controls."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from maya_mj.render.dressing import BLINK_HZ, VehicleDressing
from maya_mj.sensors.ground_truth import body_box
from maya_mj.vehicle.looks import LAMPS, PAINTS, body_frame, clip, lamp_geom, paint, prism
from maya_mj.vehicle.params import VEHICLE_TYPES, load_vehicle
from maya_mj.vehicle.track import track_fleet


def _signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_a_prism_is_closed_and_faces_outwards():
    """The divergence theorem gives the prism's volume only if every face winds outwards."""
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    vertices, faces = prism(square, (0.0, 2.0), (0.0, 1.0), (0.5, 0.5))
    assert _signed_volume(vertices, faces) == pytest.approx(2.0 * 1.0 * 1.0)
    tapered = prism(square, (0.0, 2.0), (0.0, 1.0), (0.5, 0.25))
    assert _signed_volume(*tapered) == pytest.approx(2.0 * 0.75)


def test_clipping_a_convex_profile_keeps_one_side():
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    left = clip(square, 0, 0.25, keep_above=False)
    assert sorted(left) == sorted([(0.0, 0.0), (0.25, 0.0), (0.25, 1.0), (0.0, 1.0)])
    assert clip(square, 1, 2.0, keep_above=True) == []


@pytest.mark.parametrize("kind", [*VEHICLE_TYPES, "truck_empty"])
def test_the_shaped_body_stays_inside_the_ground_truth_box(kind):
    """Meshes, lamps, bumpers and wheels lie inside the collision box (the LIDAR base on the
    roof is the one part above it), so the ground-truth box is still the vehicle's size."""
    p = load_vehicle(kind)
    fleet = track_fleet([("v", p)])
    model, body = fleet.model, int(fleet.body_id[0])
    frame = body_frame(p)
    centre, half = body_box(model, body)
    assert 2 * half[0] == pytest.approx(p.chassis.length, abs=1e-6)
    assert 2 * half[1] == pytest.approx(p.chassis.width, abs=1e-6)
    assert centre[0] - half[0] == pytest.approx(frame.rear, abs=1e-6)
    meshes = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    if p.chassis.style != "box_truck":
        assert len(meshes) >= 4, "the body is shaped, not boxes"
    for g in meshes:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        m = model.geom_dataid[g]
        vertices = model.mesh_vert[
            model.mesh_vertadr[m] : model.mesh_vertadr[m] + model.mesh_vertnum[m]
        ]
        local = vertices @ rot.reshape(3, 3).T + model.geom_pos[g]
        assert np.all(local.min(0) >= [frame.rear, -frame.half_width, frame.floor - 1e-6])
        assert np.all(local.max(0) <= [frame.front, frame.half_width, frame.roof + 1e-6])
    for lamp in LAMPS:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, lamp_geom("v", lamp)) >= 0


def test_paint_follows_the_market_and_keeps_to_its_vehicle():
    colours = [paint(f"car_{i}") for i in range(4000)]
    assert paint("car_7") == paint("car_7")
    white = sum(1 for c in colours if c == PAINTS[0][0]) / len(colours)
    assert white == pytest.approx(PAINTS[0][1] / 100, abs=0.04)
    assert len(set(colours)) == len(PAINTS)


def _scene(fleet) -> mujoco.MjvScene:
    """The scene a view draws, without a GL context: mjv_updateScene alone."""
    model = fleet.model
    scene = mujoco.MjvScene(model, maxgeom=2000)
    camera, option = mujoco.MjvCamera(), mujoco.MjvOption()
    mujoco.mjv_updateScene(model, fleet.data, option, None, camera, mujoco.mjtCatBit.mjCAT_ALL,
                           scene)  # fmt: skip
    return scene


def _scene_geom(scene: mujoco.MjvScene, model: mujoco.MjModel, name: str) -> mujoco.MjvGeom:
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    return next(scene.geoms[i] for i in range(scene.ngeom) if scene.geoms[i].objid == g)


def test_the_views_wheels_steer_spring_and_spin():
    fleet = track_fleet([("v", load_vehicle("car"))])
    fleet.step(200)  # settle at rest
    dressing = VehicleDressing(fleet)
    model = fleet.model
    scene = _scene(fleet)
    dressing.dress(scene)
    tyre = _scene_geom(scene, model, "v/wheel_fl")
    rest_z = float(tyre.pos[2])
    # At rest on the flat track the drawn wheel stands on the road: its centre one radius up.
    assert rest_z == pytest.approx(load_vehicle("car").wheels.radius, abs=0.01)
    # The front wheels steer: the tyre's axle (its cylinder axis) turns by the wheel angle.
    fleet.state.wheel_angle[0, 0] = 0.3
    fleet.state.compression[0, 0] += 0.05
    scene = _scene(fleet)
    dressing.dress(scene)
    tyre = _scene_geom(scene, model, "v/wheel_fl")
    chassis = fleet.data.xmat[fleet.body_id[0]].reshape(3, 3)
    axle = chassis.T @ tyre.mat.reshape(3, 3)[:, 2]
    assert math.atan2(axle[0], -axle[1]) == pytest.approx(0.3, abs=1e-6)  # its axis is -y
    assert float(tyre.pos[2]) - rest_z == pytest.approx(0.05, abs=2e-3)
    # It spins by the turns it rolls: a spoke's angle moves by wheel speed × time.
    spoke = _scene_geom(scene, model, "v/wheel_rl/spoke0").mat.reshape(3, 3).copy()
    fleet.state.wheel_speed[0, 2] = 10.0
    fleet.data.time += 0.05
    scene = _scene(fleet)
    dressing.dress(scene)
    turned = _scene_geom(scene, model, "v/wheel_rl/spoke0").mat.reshape(3, 3)
    # Rolling forward turns the wheel about the chassis's +y (its top moves ahead).
    relative = chassis.T @ turned @ spoke.T @ chassis
    assert relative[1, 1] == pytest.approx(1.0, abs=1e-9)
    assert math.atan2(relative[0, 2], relative[0, 0]) == pytest.approx(10.0 * 0.05, abs=1e-6)


def test_the_lamps_light_with_the_brake_and_blink_with_the_signals():
    fleet = track_fleet([("v", load_vehicle("car"))])
    dressing = VehicleDressing(fleet)
    model = fleet.model

    def emission(lamp: str) -> float:
        scene = _scene(fleet)
        dressing.dress(scene)
        return float(_scene_geom(scene, model, lamp_geom("v", lamp)).emission)

    assert emission("brake_left") == 0.0
    fleet.set_controls(0, brake=0.5, signal_left=True)
    assert emission("brake_left") > 0.5
    assert emission("signal_rear_right") == 0.0
    fleet.data.time = 0.1 / BLINK_HZ  # the first half of a blink
    assert emission("signal_rear_left") > 0.5
    assert emission("signal_front_left") > 0.5
    fleet.data.time = 0.6 / BLINK_HZ  # the dark half
    assert emission("signal_rear_left") == 0.0
    assert emission("head_left") > 0.0  # daytime running lights


def test_far_vehicles_keep_the_models_wheels_and_dark_lamps():
    """Beyond the ranges a wheel or a lamp is a few pixels: the scene keeps the model's."""
    from maya_mj.render.dressing import LAMP_RANGE

    fleet = track_fleet([("v", load_vehicle("car"))])
    fleet.set_controls(0, brake=1.0)
    fleet.state.wheel_angle[0, 0] = 0.3
    model = fleet.model
    scene = mujoco.MjvScene(model, maxgeom=2000)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = [LAMP_RANGE + 50.0, 0.0, 0.0]
    camera.distance = 1.0
    mujoco.mjv_updateScene(model, fleet.data, mujoco.MjvOption(), None, camera,
                           mujoco.mjtCatBit.mjCAT_ALL, scene)  # fmt: skip
    before = _scene_geom(scene, model, "v/wheel_fl").mat.copy()
    VehicleDressing(fleet).dress(scene)
    assert np.array_equal(_scene_geom(scene, model, "v/wheel_fl").mat, before)
    assert _scene_geom(scene, model, lamp_geom("v", "brake_left")).emission == 0.0
