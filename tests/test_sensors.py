"""Sensors on the ego vehicle: LIDAR hits are where the things they name are, camera boxes
cover the pixels of their vehicles, and the dumps come out whole at the paper's rates."""

from __future__ import annotations

import copy
import json

import mujoco
import numpy as np
import pytest

from maya_mj.runner import RunConfigError, run
from maya_mj.sensors import classify_geoms
from maya_mj.sensors.lidar import CAST_GROUPS, EXCLUDED_GROUP, HitKind, LidarConfig, ray_pattern
from maya_mj.sensors.suite import DumpConfig, Dumper, EgoSensors, SensorConfig, map_snapshot
from maya_mj.sim import SimConfig, Simulation
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban


@pytest.fixture(scope="module")
def highway():
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=0))
    for _ in range(160):
        sim.step()
    return sim


@pytest.fixture(scope="module")
def sensors(highway):
    suite = EgoSensors(highway, SensorConfig(camera_width=320, camera_height=240))
    yield suite
    suite.close()


def test_ray_pattern_covers_the_configured_field_of_view():
    cfg = LidarConfig(rays=1000, channels=10, horizontal_fov=90.0, vertical_fov=(-20.0, 10.0))
    rays = ray_pattern(cfg)
    assert rays.shape == (1000, 3)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    elevation = np.degrees(np.arcsin(rays[:, 2]))
    azimuth = np.degrees(np.arctan2(rays[:, 1], rays[:, 0]))
    assert elevation.min() == pytest.approx(-20.0) and elevation.max() == pytest.approx(10.0)
    assert azimuth.min() == pytest.approx(-45.0) and azimuth.max() == pytest.approx(45.0)
    for bad in (
        LidarConfig(rays=0),
        LidarConfig(horizontal_fov=0.0),
        LidarConfig(vertical_fov=(10.0, -10.0)),
        LidarConfig(range=-1.0),
    ):
        with pytest.raises(ValueError, match="lidar"):
            bad.check()


def test_the_broad_phase_changes_no_ray(highway, sensors):
    """The per-sector culling finds exactly what one brute-force mj_multiRay finds."""
    data = highway.view_data()
    scan = sensors.lidar.scan(data)
    model = copy.copy(highway.scene.model)
    kind, _ = classify_geoms(model, list(highway.scene.view_body))
    model.geom_group[kind == HitKind.NONE] = EXCLUDED_GROUP
    ego_root = model.body_rootid[sensors.body]
    model.geom_group[model.body_rootid[model.geom_bodyid] == ego_root] = EXCLUDED_GROUP
    n = len(sensors.lidar.directions)
    geomid, dist = np.zeros(n, np.int32), np.zeros(n)
    world = sensors.lidar.directions @ scan.rotation.T
    mujoco.mj_multiRay(
        model,
        data,
        scan.origin,
        world.reshape(-1),
        CAST_GROUPS,
        True,
        sensors.body,
        geomid,
        dist,
        None,
        n,
        sensors.lidar.cfg.range,
    )
    expected = np.where((geomid >= 0) & (dist <= sensors.lidar.cfg.range), geomid, -1)
    got = np.full(n, -1)
    got[scan.ray] = scan.geom
    assert (got == expected).all()


def test_lidar_hits_are_what_they_say(highway, sensors):
    scan = sensors.scan()
    assert len(scan.points) > 5000, "most of 10,000 rays hit the road or something on it"
    assert np.all(scan.distance <= 100.0 + 1e-6)
    np.testing.assert_allclose(np.linalg.norm(scan.points, axis=1), scan.distance, rtol=1e-5)
    world = scan.origin + scan.points.astype(np.float64) @ scan.rotation.T
    road = scan.kind == HitKind.ROAD
    assert road.sum() > 1000 and np.abs(world[road, 2]).max() < 1e-6, "road hits lie on the ground"
    ego_uid = highway.ego.uid
    vehicles = scan.kind == HitKind.VEHICLE
    assert vehicles.any() and ego_uid not in set(scan.vehicle[vehicles].tolist())
    assert set(scan.vehicle[~vehicles].tolist()) == {-1}
    # Every vehicle hit lies inside (or on) that vehicle's box.
    truths = {t.uid: t for t in sensors.ground_truth()}
    for uid in np.unique(scan.vehicle[vehicles]):
        t = truths[int(uid)]
        c, s = np.cos(t.yaw), np.sin(t.yaw)
        rel = scan.points[scan.vehicle == uid] - t.centre
        local = np.stack(
            [c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1], rel[:, 2]], 1
        )
        assert (np.abs(local) <= t.size / 2 + 0.05).all(), uid


def test_camera_boxes_cover_their_vehicles_pixels(highway, sensors):
    """Against MuJoCo's own segmentation: each visible box holds its vehicle's pixels, and
    a vehicle with many pixels in view is marked visible."""
    data, model = highway.view_data(), highway.scene.model
    rig = sensors.cameras
    poses = rig.poses(data, sensors.body)
    truths = sensors.ground_truth(poses)
    slot_of_uid = {a.uid: slot for slot, a in highway.agents.items()}
    root = model.body_rootid[model.geom_bodyid]
    checked = 0
    for config in rig.configs:
        renderer = mujoco.Renderer(model, config.height, config.width)
        renderer.enable_segmentation_rendering()
        camera = rig._camera
        pose = poses[config.name]
        forward = -pose.rotation[:, 2]
        camera.distance = 1.0
        camera.lookat[:] = pose.position + forward
        camera.azimuth = np.degrees(np.arctan2(forward[1], forward[0]))
        camera.elevation = np.degrees(np.arcsin(forward[2]))
        model.vis.global_.fovy = config.fovy
        renderer.update_scene(data, camera=camera)
        segments = renderer.render()
        renderer.close()
        geom = segments[..., 0]
        obj_type = segments[..., 1]
        for t in truths:
            body = highway.scene.view_body[slot_of_uid[t.uid]]
            mine = (obj_type == mujoco.mjtObj.mjOBJ_GEOM) & (geom >= 0)
            mine &= root[np.maximum(geom, 0)] == model.body_rootid[body]
            pixels = int(mine.sum())
            box = t.images[config.name]
            if pixels >= 30:
                assert box.visible, (config.name, t.uid, pixels)
                ys, xs = np.nonzero(mine)
                x0, y0, x1, y1 = box.box
                inside = (xs >= x0 - 2) & (xs <= x1 + 2) & (ys >= y0 - 2) & (ys <= y1 + 2)
                assert inside.mean() > 0.97, (config.name, t.uid)
                checked += 1
            elif box.visible:
                assert pixels > 0, "a visible box has at least some of its vehicle in view"
    assert checked >= 1, "the scene puts at least one vehicle in front of a camera"


def test_images_and_truth(highway, sensors):
    images, truths = sensors.images()
    assert set(images) == {"dash", "left", "right"}
    assert all(img.shape == (240, 320, 3) and img.dtype == np.uint8 for img in images.values())
    t = truths[0].to_json()
    assert set(t["controls"]) == {
        "throttle",
        "brake",
        "handbrake",
        "steering",
        "signal_left",
        "signal_right",
    }
    assert len(t["corners"]) == 8 and set(t["images"]) == {"dash", "left", "right"}


def test_map_snapshot_carries_the_lights_states():
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(seed=0))
    for _ in range(40):
        sim.step()
    snapshot = map_snapshot(sim)
    assert snapshot["time"] == pytest.approx(sim.time)
    for light_id, state in snapshot["traffic_light_states"].items():
        assert state["state"] == str(sim.map.traffic_lights[light_id].state_at(sim.time))
    assert snapshot["road_polygons"] and snapshot["markers"] and snapshot["lanes"]


def test_dumps_come_at_their_rates_and_whole(tmp_path):
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=1))
    suite = EgoSensors(sim, SensorConfig(camera_width=160, camera_height=120))
    cfg = DumpConfig(
        out=str(tmp_path),
        dump_png=True,
        dump_lidar=True,
        dump_hd_map=True,
        dump_png_frequency=100,
        dump_lidar_frequency=50,
        dump_hd_map_frequency=5000,
    )
    dumper = Dumper(suite, cfg)
    while sim.time < 3.0 - 1e-9:
        sim.step()
        dumper.update()
    suite.close()
    assert len(list((tmp_path / "images").glob("*_dash.png"))) == 3  # at 0.05, 1.05, 2.05 s
    scans = sorted((tmp_path / "lidar").glob("*.npz"))
    assert len(scans) == 6
    assert len(list((tmp_path / "hd_map").glob("*.json"))) == 1
    assert not list(tmp_path.rglob("*.tmp")), "no half-written file is left"
    with np.load(scans[0]) as scan:
        assert scan["points"].shape[1] == 3 and len(scan["kind"]) == len(scan["points"])
    truth = json.loads(next((tmp_path / "images").glob("*_ground_truth.json")).read_text())
    assert truth["vehicles"]


def test_runner_dump_options(tmp_path):
    summary = run(
        {
            "scene_name": "highway",
            "duration": 2.0,
            "nographics": True,
            "progress": False,
            "dump_lidar": True,
            "dump_lidar_frequency": 100,
            "dump_dir": str(tmp_path),
            "lidar": {"rays": 2000, "channels": 10},
        }
    )
    assert summary["dumped_files"] == 2
    with pytest.raises(RunConfigError, match="lidar.beams"):
        run(
            {
                "scene_name": "highway",
                "duration": 1.0,
                "nographics": True,
                "dump_lidar": True,
                "lidar": {"beams": 3},
                "progress": False,
            }
        )


def test_the_broad_phase_keeps_a_barrier_below_the_lidar_in_every_sector_it_spans():
    """A long barrier beside and below a roof LIDAR spans wider azimuths than its bounding
    sphere's angle from the LIDAR: the culling must keep it wherever one brute-force
    ``mj_multiRay`` finds it, for the LIDAR at every spot along it."""
    from maya_mj.sensors.lidar import Lidar

    model = mujoco.MjModel.from_xml_string(
        """<mujoco><worldbody>
        <geom name="barrier" type="box" pos="0 -3 0.3" size="2.4 0.2 0.3"/>
        <body name="car" pos="0 0 3.3"><freejoint/><geom size="0.2" mass="1"/>
          <site name="lidar"/></body>
        </worldbody></mujoco>"""
    )
    data = mujoco.MjData(model)
    kinds = np.full(model.ngeom, HitKind.ROADSIDE)
    lidar = Lidar(model, 0, 1, kinds, np.full(model.ngeom, -1),
                  LidarConfig(rays=3600, channels=10, vertical_fov=(-60.0, 0.0)))  # fmt: skip
    n = len(lidar.directions)
    for x in np.linspace(-4.0, 4.0, 17):
        data.qpos[:3] = x, 0.0, 3.3
        mujoco.mj_kinematics(model, data)
        scan = lidar.scan(data)
        geomid, dist = np.zeros(n, np.int32), np.zeros(n)
        world = lidar.directions @ scan.rotation.T
        mujoco.mj_multiRay(model, data, scan.origin, world.reshape(-1), CAST_GROUPS, True, 1,
                           geomid, dist, None, n, lidar.cfg.range)  # fmt: skip
        got = np.full(n, -1)
        got[scan.ray] = scan.geom
        assert (got == geomid).all(), f"LIDAR at x={x}: {np.sum(got != geomid)} rays differ"
        assert (geomid == 0).sum() > 20  # the barrier is in view
