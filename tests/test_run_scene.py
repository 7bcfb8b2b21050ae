"""Running scenes: the MuJoCo model of a scene, the views, and ``python -m maya_mj``."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys

import av
import cv2
import mujoco
import numpy as np
import pytest
from repository import ROOT

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.vehicle.fleet import road_surfaces
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.traffic_lights import LightState
from maya_mj.world.urban import UrbanConfig, build_urban


def maya(*overrides: str, timeout: float = 600) -> subprocess.CompletedProcess:
    # Without MUJOCO_GL: the entry point chooses offscreen GL itself, before MuJoCo loads.
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    return subprocess.run(
        [sys.executable, "-m", "maya_mj", "progress=false", *overrides],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
        env=env,
    )


def test_the_scene_draws_everything_and_steps_the_ground_and_the_boxes_alone():
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(traffic=TrafficConfig(vehicles=4)))
    model, physics = sim.scene.model, sim.fleet.model
    assert physics is sim.scene.physics
    chassis = sim.scene.view_body
    assert model.nbody == 1 + 2 * 4, "drawn: the world, each chassis and its shell"
    assert physics.nbody == 1 + 4, "stepped: the world and each chassis"
    assert (model.body_weldid[1:] == np.repeat(chassis, 2)).all(), "a shell welded to its chassis"
    assert model.nq == physics.nq and (model.jnt_qposadr == physics.jnt_qposadr).all()
    np.testing.assert_array_equal(model.body_subtreemass[chassis], physics.body_mass[1:])
    np.testing.assert_array_equal(model.body_inertia[chassis], physics.body_inertia[1:])
    road = road_surfaces(physics, sim.fleet.data)
    assert road.is_box.shape == (1,), "pavement and paint are visual, the wheels roll on the ground"
    assert model.ngeom > 300, "markers, lights, props and the vehicles' looks are drawn"
    assert physics.ngeom == 1 + 4, "the physics steps the ground and the collision boxes"
    sim.run(2.0)
    view = sim.view_data()  # posed at the physics' qpos now
    now = copy.copy(sim.fleet.data)
    mujoco.mj_kinematics(physics, now)
    bodies = sim.fleet.body_id
    np.testing.assert_allclose(view.xpos[chassis], now.xpos[bodies], rtol=0, atol=1e-12)
    np.testing.assert_allclose(view.xmat[chassis], now.xmat[bodies], rtol=0, atol=1e-12)
    sim.scene.show_lights(0.0)
    rgba = {tuple(model.geom_rgba[g]) for g in sim.scene.light_geoms.values()}
    assert len(rgba) == 2, "crossing approaches show different colours"


def test_lights_in_the_model_follow_the_map():
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(traffic=TrafficConfig(vehicles=1)))
    light_id, geom = next(iter(sim.scene.light_geoms.items()))
    light = sim.map.traffic_lights[light_id]
    for t in (1.0, light.phases[0].duration + 1.0, light.cycle - 1.0):
        sim.scene.show_lights(t)
        red = sim.scene.model.geom_rgba[geom][0] > 0.9 and sim.scene.model.geom_rgba[geom][1] < 0.2
        assert red == (light.state_at(t) == LightState.RED)


def test_start_position_puts_the_ego_vehicle_on_the_lane_there():
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(traffic=TrafficConfig(vehicles=5)))
    x, y = sim.map.lanes["west_1"].position(400.0)
    sim.place_ego(float(x), float(y), np.pi)
    assert sim.ego.lane.id == "west_1"
    sim.run(2.0)
    assert sim.ego.lane.road == "west" and abs(sim.ego.d) < 0.5
    with pytest.raises(ValueError, match="start_position"):
        sim.place_ego(0.0, 300.0, 0.0)


def test_cli_runs_a_scene_and_prints_its_summary_as_json():
    out = maya(
        "scene=urban",
        "duration=5",
        "nographics=true",
        "batchmode=true",
        "control.steer.kp=0.9",
        "planner.max_lateral_speed=2.0",
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["scene"] == "urban" and summary["simulated_s"] == pytest.approx(5.0)
    assert summary["collisions"] == 0 and summary["vehicles"] > 10
    assert sum(summary["readouts_by_intent"].values()) > 0


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("scene=mars", "scene=mars: no such scene (have highway, urban)"),
        ("num_lane_left=-1", "num_lane_left=-1"),
        ("lane_width=9", "lane_width=9"),
        ("start_position=[1,2]", "start_position"),
        ("+planner.foo=1", "planner.foo: not an option"),
        ("+control.gain=2", "control.gain: not an option"),
    ],
)
def test_a_bad_override_is_a_clear_one_line_error(override, message):
    out = maya(override, "duration=1", "nographics=true")
    assert out.returncode != 0
    assert message in out.stderr
    assert "Traceback" not in out.stderr


def test_skeleton_mode_writes_a_video(tmp_path):
    video = tmp_path / "run.mp4"
    out = maya("duration=3", "skeleton=true", f"video={video}", "width=320", "height=180")
    assert out.returncode == 0, out.stderr
    assert video.stat().st_size > 1000
    assert not list(tmp_path.glob(".*partial*")), "no half-written file is left"
    capture = cv2.VideoCapture(str(video))
    frames = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    assert frames == pytest.approx(30, abs=1)  # 10 Hz for 3 s
    with av.open(str(video)) as container:
        assert container.streams.video[0].codec_context.name == "h264", "browsers play it"


def test_a_sigterm_runs_the_runs_cleanup_as_a_ctrl_c_does(tmp_path):
    """A video being written is dropped and a shared-memory port unlinked: a SIGTERM had
    ended the process past every cleanup, leaving the partial file and the segment."""
    import signal
    import time
    import uuid

    video, ring = tmp_path / "term.mp4", f"maya_test_{uuid.uuid4().hex[:10]}"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    run = subprocess.Popen(
        [sys.executable, "-m", "maya_mj", "progress=false", "duration=120", "skeleton=true",
         f"video={video}", "width=160", "height=96", f"log_port=shm://{ring}"],
        cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".*partial*")) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert list(tmp_path.glob(".*partial*")), "the video had begun"
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 128 + signal.SIGTERM, err
    assert "stopped" in err
    assert list(tmp_path.iterdir()) == [] and not os.path.exists(f"/dev/shm/{ring}")


def test_more_vehicles_than_the_map_has_room_for_are_refused_before_the_fleet_is_built(
    monkeypatch,
):
    def built(self) -> None:
        raise AssertionError("the fleet was built first")

    monkeypatch.setattr(Simulation, "_build_fleet", built)
    with pytest.raises(ValueError, match=r"traffic.vehicles=100000 do not fit .* \(room for"):
        Simulation(build_highway(HighwayConfig()), SimConfig(traffic=TrafficConfig(vehicles=10**5)))


def _probe(path) -> tuple[str, str, int, int, int]:
    """Codec, pixel format, width, height and decoded frames, as PyAV reads them."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        context = stream.codec_context
        frames = sum(1 for _ in container.decode(stream))
        return context.name, context.pix_fmt, stream.width, stream.height, frames


def test_a_video_is_h264_in_yuv420p_padded_to_even_and_appears_only_when_closed(tmp_path):
    from maya_mj.render.video import VideoWriter

    path = tmp_path / "clip.mp4"
    frame = np.zeros((91, 161, 3), np.uint8)  # odd both ways: 4:2:0 needs even
    with VideoWriter(path, fps=10.0) as video:
        for i in range(7):
            frame[:, : 20 * i] = (0, 0, 255)
            video.write(frame)
            assert not path.exists(), "under its name only once closed"
    assert video.frames == 7 and video.size == (162, 92)
    assert _probe(path) == ("h264", "yuv420p", 162, 92, 7)
    assert not video.partial.exists()
    with (  # an error inside the block aborts the file
        pytest.raises(ValueError, match="frame of 320×180 in a video of 162×92"),
        VideoWriter(tmp_path / "sizes.mp4", fps=10.0) as video,
    ):
        video.write(frame)
        video.write(np.zeros((180, 320, 3), np.uint8))
    aborted = VideoWriter(tmp_path / "aborted.mp4", fps=10.0)
    aborted.write(frame)
    aborted.abort()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"], "nothing else is left"
    with VideoWriter(tmp_path / "still.avi", fps=5.0) as video:
        video.write(frame[:90, :160])
    assert _probe(tmp_path / "still.avi")[0] == "mjpeg"
    with pytest.raises(ValueError, match=r"video='clip.mkv': the file must end in .mp4 or .avi"):
        VideoWriter("clip.mkv", fps=10.0)


def test_the_3d_view_renders_the_road_from_the_chase_camera(tmp_path):
    frame = tmp_path / "chase.png"
    out = maya("duration=1", f"frame={frame}", "width=320", "height=180")
    assert out.returncode == 0, out.stderr
    image = cv2.imread(str(frame))
    assert image.shape == (180, 320, 3)
    # Sky above, asphalt below: the picture is not blank.
    assert image[:30].mean() > image[-30:].mean() + 40


def test_predict_without_the_bridge_is_refused_before_the_world_is_built():
    """The core runner has no seer in it: ``predict=`` names the bridge, at once (a scene
    that does not exist would be the error if the world were built first)."""
    from maya_mj.runner import RunConfigError, run

    with pytest.raises(RunConfigError, match="^predict=: seer in the loop is maya_mj.bridge"):
        run({"predict": "model.pt", "scene_name": "no-such-scene", "nographics": True})


def test_values_that_spell_numbers_pass_the_checks():
    """numpy's numbers and text that spells one (an ``${oc.env:...}``) ran before the checks
    came; they still do (the world is then built, and its scene is the error here)."""
    from maya_mj.runner import _check_outputs

    _check_outputs({"seed": np.int64(3), "width": "320", "height": 240.0,
                    "pixels_per_metre": np.float32(4.0), "video_frequency": 2.5,
                    "frame": "last"})  # fmt: skip


@pytest.mark.parametrize(
    ("options", "complaint"),
    [
        ({"frame": "shot.bmpx"}, r"^frame=shot.bmpx: OpenCV writes no .bmpx images"),
        ({"video": "clip.mkv"}, r"^video=clip.mkv: the file must end in .mp4 or .avi"),
        ({"video": "/proc/no/clip.mp4"}, r"^video=/proc/no/clip.mp4: cannot make its folder"),
        ({"nographics": True, "frame": "a.png"}, "nographics=true draws nothing"),
        ({"video_frequency": 0}, "^video_frequency=0: must be a positive number"),
        ({"duration": float("inf")}, "^duration=inf must be a positive number"),
        ({"seed": 1.5}, r"^seed=1.5: must be a whole number"),
        ({"seed": -1}, r"^seed=-1: must be a whole number"),
        ({"width": 0}, r"^width=0: must be a whole number of pixels"),
        ({"pixels_per_metre": 0.0}, r"^pixels_per_metre=0.0: must be a positive number"),
    ],
)
def test_outputs_a_run_could_not_write_are_refused_before_it(options, complaint):
    """Checked before the world is built (a scene that does not exist would be the error
    otherwise), not after the run's work: a bad frame path failed once the run was done."""
    from maya_mj.runner import RunConfigError, run

    with pytest.raises(RunConfigError, match=complaint):
        run({"scene_name": "no-such-scene", "duration": 1.0, **options})


@pytest.mark.parametrize(
    ("traffic", "complaint"),
    [
        ({"density": -5.0}, r"traffic.density=-5.0 must be in \(0, 1000\)"),
        ({"vehicles": 0}, "traffic.vehicles=0 must be at least 1"),
        ({"mix": {"car": 0.0}}, "traffic.mix=.* must be shares >= 0, not all zero"),
        ({"ramp_share": 1.5}, r"traffic.ramp_share=1.5 must be in \[0, 1\]"),
    ],
)
def test_traffic_options_out_of_range_are_refused_not_clamped(traffic, complaint):
    with pytest.raises(ValueError, match=complaint):
        Simulation(build_highway(HighwayConfig()), SimConfig(traffic=TrafficConfig(**traffic)))


@pytest.mark.parametrize("seed", range(6))
def test_an_ego_driven_from_outside_is_on_the_lane_under_it(seed):
    """The planner starts no lane change for a car it does not drive: an outside driver
    holding its lane keeps it, and one that changes lanes takes the ego's lane along."""
    from examples.lane_keeping_client import LaneKeeper
    from maya_mj.io.client import Controls
    from maya_mj.io.streams import vehicles_message

    traffic = TrafficConfig(vehicles=6)  # others about, none for this driver to hit
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=seed, traffic=traffic))
    lane = sim.ego.lane
    x, y = lane.position(100.0)  # the road's length ahead
    sim.place_ego(float(x), float(y), float(lane.heading_at(100.0)))
    start, keeper = sim.ego.lane, LaneKeeper(target_speed=20.0)
    side = 1.0 if start.left else -1.0

    def drive(seconds: float, aim: float = 0.0) -> None:
        """The example client's lane keeper, aiming ``aim`` m left of its lane's centre."""
        for at_readout in sim.steps(seconds):
            message = vehicles_message(sim)
            message.arrays = {**message.arrays, "lane_offset": message.arrays["lane_offset"] - aim}
            sim.ego_controls = Controls(**keeper.controls(message))
            ego = sim.ego
            assert ego is not None and ego.lane_change is None, sim.time
            if at_readout and aim == 0.0:
                assert abs(ego.d) <= 0.5 * ego.lane.width, (sim.time, ego.lane.id, ego.d)

    sim.ego_controls = Controls()  # from the first step on
    drive(8.0)
    assert sim.ego.lane is start
    for _ in range(100):  # aim past the marking until the car is over it
        drive(0.1, aim=side * 0.7 * start.width)
        if sim.ego.lane is not start:
            break
    assert sim.ego.lane.id == (start.left if side > 0 else start.right), "the lane followed"
    drive(5.0)
    ego = sim.ego
    under, _, _ = sim.map.nearest_lane((ego.x, ego.y), heading=ego.yaw)
    assert under is ego.lane and under is not start


def test_a_frame_without_a_video_is_drawn_once_at_the_end(tmp_path, monkeypatch):
    """frame= keeps the last view: drawing one every 0.1 s to keep the last cost 10x the run."""
    from maya_mj.render.chase import ChaseCamera
    from maya_mj.runner import run

    calls = []
    draw = ChaseCamera.render
    monkeypatch.setattr(
        ChaseCamera, "render", lambda self, *a, **k: calls.append(a) or draw(self, *a, **k)
    )
    frame = tmp_path / "last.png"
    options = {"scene_name": "highway", "duration": 3.0, "progress": False, "frame": str(frame)}
    run({**options, "width": 320, "height": 180})
    assert len(calls) == 1 and frame.stat().st_size > 1000
