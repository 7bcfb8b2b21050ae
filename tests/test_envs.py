"""The Gymnasium environments: they pass Gymnasium's own checker, a seed gives the same
episode (a reset reuses the world), the reward can be replaced, leaving the road ends an
episode and the ego's lane is the one under it; they register by name, serialise, and
render in a window."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import maya_mj.bridge.envs  # noqa: F401 - registers the environments

STRAIGHT = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], np.float32)


@pytest.mark.parametrize("env_id", ["maya_mj/Highway-v0", "maya_mj/Urban-v0"])
def test_gymnasium_checker_passes(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", ["maya_mj/Highway-v0", "maya_mj/Urban-v0"])
def test_gymnasium_checker_passes_with_the_camera(env_id):
    """The checker resets twice with one seed and compares the observations: with shadows,
    the town's first frame at the horizon differed by a few pixels from the same state's
    frame after a reset (on Mesa, a shadowed frame depends on the frame drawn before it)."""
    env = gymnasium.make(env_id, observations=("ego", "camera"))
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_sensor_observations_have_their_shapes():
    env = gymnasium.make(
        "maya_mj/Highway-v0", observations=("ego", "lidar", "camera"), lidar_rays=500
    )
    observation, _ = env.reset(seed=0)
    assert observation["lidar"].shape == (500,) and observation["camera"].shape == (96, 128, 3)
    assert env.observation_space.contains(observation)
    env.close()
    with pytest.raises(ValueError, match="choose from"):
        gymnasium.make("maya_mj/Highway-v0", observations=("radar",))


def test_a_seed_gives_the_same_episode():
    runs = []
    for _ in range(2):
        env = gymnasium.make("maya_mj/Highway-v0")
        observation, _ = env.reset(seed=42)
        for _ in range(20):
            observation, reward, *_ = env.step(STRAIGHT)
        runs.append((observation["vehicles"].copy(), reward))
        env.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


def test_the_reward_is_replaceable_and_leaving_the_road_ends_the_episode():
    calls = []

    def reward(env, info):
        calls.append(info)
        return -1.0

    env = gymnasium.make("maya_mj/Highway-v0", reward_fn=reward)
    env.reset(seed=3)
    hard_left = np.array([0.6, 0.0, 0.0, 0.6, 0.0, 0.0], np.float32)
    for _ in range(200):
        _, r, terminated, truncated, info = env.step(hard_left)
        assert r == -1.0
        if terminated or truncated:
            break
    assert terminated and (info["off_road"] or info["collision"] or info["ego_left_map"])
    assert calls and {"progress", "lane_offset", "collision", "off_road"} <= set(calls[-1])
    env.close()


def test_driving_straight_earns_progress():
    env = gymnasium.make("maya_mj/Highway-v0")
    env.reset(seed=5)
    total = sum(env.step(STRAIGHT)[1] for _ in range(30))
    assert total > 5.0
    env.close()


def test_a_step_observes_the_state_it_ended_in():
    """The first step after a reset moves the ego by its speed times the step, as every
    later one does: the observation was a control tick old (the tick senses at its start),
    so the first step showed half its progress."""
    env = gymnasium.make("maya_mj/Highway-v0")
    env.reset(seed=3)
    step = env.unwrapped.step_seconds
    for _ in range(3):
        _, _, _, _, info = env.step(STRAIGHT)
        assert info["progress"] == pytest.approx(info["speed"] * step, rel=0.1)
    env.close()


IDLE = np.zeros(6, np.float32)


@pytest.mark.parametrize("env_id", ["maya_mj/Highway-v0", "maya_mj/Urban-v0"])
def test_the_ego_lane_is_the_lane_under_the_car(env_id):
    """Idle or straight for a few steps, the car keeps its lane: the offset stays within
    half a lane (a lane under the planner's lane change read a whole width, and ended
    10-15 % of episodes as off the road)."""
    env = gymnasium.make(env_id)
    for seed in range(40):
        env.reset(seed=seed)
        ego = env.unwrapped.sim.ego
        x0, y0, yaw0 = ego.x, ego.y, ego.yaw
        for action in (IDLE, IDLE, STRAIGHT, STRAIGHT, STRAIGHT):
            observation, _, terminated, _, info = env.step(action)
            if info["ego_left_map"] or info["collision"]:
                break
            ego = env.unwrapped.sim.ego
            lateral = -np.sin(yaw0) * (ego.x - x0) + np.cos(yaw0) * (ego.y - y0)
            assert abs(lateral) < 0.3, (seed, lateral)  # the car has not moved across
            assert abs(info["lane_offset"]) < info["lane_width"] / 2, (seed, info)
            assert observation["ego"][2] == np.float32(info["lane_offset"])
            assert not terminated, (seed, info)
    env.close()


def test_reset_reuses_the_world_and_a_seed_gives_its_episode_whatever_ran_before():
    env = gymnasium.make("maya_mj/Highway-v0")
    env.reset(seed=1)
    model = env.unwrapped.sim.fleet.model
    for _ in range(15):
        env.step(STRAIGHT)
    observation, _ = env.reset(seed=42)
    assert env.unwrapped.sim.fleet.model is model  # built once
    runs = [observation["vehicles"].copy()]
    fresh = gymnasium.make("maya_mj/Highway-v0")
    runs.append(fresh.reset(seed=42)[0]["vehicles"])
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(env.step(STRAIGHT)[0]["map"], fresh.step(STRAIGHT)[0]["map"])
    env.reset(seed=0, options={"scene_options": {"road_length": 1200.0}})
    assert env.unwrapped.sim.fleet.model is not model  # new options: a new world
    env.close()
    fresh.close()


def test_the_spec_serialises_and_makes_the_same_environment():
    env = gymnasium.make("maya_mj/Urban-v0", num_vehicles=4)
    text = env.spec.to_json()
    again = gymnasium.make(gymnasium.envs.registration.EnvSpec.from_json(text))
    assert again.unwrapped.scene == "urban" and again.unwrapped.num_vehicles == 4
    assert env.unwrapped.metadata["render_modes"] == ["human", "rgb_array"]
    env.close()
    again.close()


def _fresh_python(code: str, **env: str | None) -> subprocess.CompletedProcess:
    """``code`` in a new interpreter, with ``env`` over this one's variables (None: unset)."""
    environ = {k: v for k, v in {**os.environ, **env}.items() if v is not None}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=environ, timeout=300
    )


def test_the_environments_register_without_importing_the_simulator():
    out = _fresh_python(
        "import sys, gymnasium, maya_mj; "
        "assert 'maya_mj.bridge.envs' not in sys.modules; "
        "env = gymnasium.make('maya_mj/Highway-v0'); print(env.spec.to_json())"
    )
    assert out.returncode == 0, out.stderr
    assert '"entry_point": "maya_mj.bridge.envs:MayaDrivingEnv"' in out.stdout
    out = _fresh_python(  # Gymnasium first, no maya_mj import: the id names the module
        "import gymnasium; env = gymnasium.make('maya_mj.bridge.envs:maya_mj/Urban-v0'); "
        "print(env.unwrapped.scene)"
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "urban"
    out = _fresh_python("import sys, maya_mj; print('gymnasium' in sys.modules)")
    assert out.stdout.split()[-1] == "False", out.stderr  # import maya_mj stays cheap


def test_human_rendering_shows_the_skeleton_view_or_says_why_not():
    pytest.importorskip("pygame")
    out = _fresh_python(
        "import gymnasium, numpy as np, maya_mj.bridge.envs; "
        "env = gymnasium.make('maya_mj/Highway-v0', render_mode='human'); env.reset(seed=0); "
        "env.step(np.zeros(6, np.float32)); "
        "import pygame; print(pygame.display.get_surface().get_size()); env.close()",
        SDL_VIDEODRIVER="dummy",
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1] == "(640, 360)"
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        out = _fresh_python(
            "import gymnasium, maya_mj.bridge.envs; "
            "gymnasium.make('maya_mj/Highway-v0', render_mode='human')",
            SDL_VIDEODRIVER=None,
        )
        assert out.returncode != 0 and 'render_mode="human" found no display' in out.stderr


def test_the_map_shows_a_neighbour_lane_only_where_it_runs_beside_the_ego():
    """The exit's deceleration lane is east_0's right neighbour over 650-800 m only: the map
    observation masks it out before, and shows it from where it begins, a lane to the right
    (it once showed the lane 600 m away, as present)."""
    from types import SimpleNamespace

    from maya_mj.observation import MAP_SPACING, observe
    from maya_mj.world.highway import HighwayConfig, build_highway

    cfg = HighwayConfig()
    hd_map = build_highway(cfg)
    lane = hd_map.lanes["east_0"]

    def right_row(station: float) -> np.ndarray:
        x, y = lane.centre.position(station)
        yaw = lane.centre.heading_near(station)
        ego = SimpleNamespace(x=x, y=y, yaw=yaw, s=station, lane=lane)
        return observe(SimpleNamespace(ego=ego, map=hd_map), observations=("map",))["map"][2]

    assert not right_row(100.0).any()
    ahead = right_row(cfg.exit_at - 2 * MAP_SPACING - 1.0)
    assert not ahead[:3, 2].any() and ahead[3:, 2].all()  # from where the lane begins
    np.testing.assert_allclose(ahead[3:, 1], -lane.width, atol=0.05)
    beside = right_row(cfg.exit_at + 10.0)
    assert beside[0, 2] == 1.0 and abs(beside[0, 0]) < 0.05
    assert beside[0, 1] == pytest.approx(-lane.width, abs=0.05)


def test_bad_arguments_and_actions_are_refused_by_name():
    from maya_mj.bridge.envs import MayaDrivingEnv

    for kwargs, name in (
        ({"frame_skip": 0}, "frame_skip=0"),
        ({"max_steps": -5}, "max_steps=-5"),
        ({"num_vehicles": -1}, "num_vehicles=-1"),
        ({"map_points": 2.5}, "map_points=2.5"),
        ({"fleet_seed": -1}, "fleet_seed=-1"),
        ({"camera_size": (-8, 16)}, "camera_size="),
        ({"reward_fn": 3}, "reward_fn=3"),
        ({"observations": "ego"}, "observations='ego'"),
        ({"scene_options": {"lanez": 2}}, "scene_options ['lanez']"),
    ):
        with pytest.raises(ValueError, match=re.escape(name)):
            MayaDrivingEnv(**kwargs)
    env = MayaDrivingEnv()
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(STRAIGHT)
    env.reset(seed=0)
    for action, why in (
        (0.5, "shape ()"),
        (np.zeros((1, 6)), "shape (1, 6)"),
        (np.array([0.3, np.nan, 0, 0, 0, 0]), "NaN or infinite"),
        (None, "shape ()"),
    ):
        with pytest.raises(ValueError, match=re.escape(why)):
            env.step(action)
    with pytest.raises(ValueError, match=r"reset options \['scene'\]"):
        env.reset(options={"scene": "urban"})
    env.close()
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(STRAIGHT)
    env.reset(seed=0)  # a closed environment builds its world again
    env.step(STRAIGHT)
    env.close()


def test_an_ego_taken_off_the_map_says_why_and_a_crash_is_leaving_the_road():
    """An ego overturned or pushed off its lane leaves the road (-5), as the MJX batch
    scores it; reset and step give the same info keys."""
    import mujoco

    env = gymnasium.make("maya_mj/Highway-v0")
    _, info = env.reset(seed=0)
    assert info["ego_left_map"] is False and info["ego_left"] is None
    sim = env.unwrapped.sim
    fleet = sim.fleet
    q = fleet.model.jnt_qposadr[fleet.model.body_jntadr[fleet.body_id[0]]]
    fleet.data.qpos[q + 3 : q + 7] = [0.7071068, 0.7071068, 0.0, 0.0]  # rolled onto its side
    mujoco.mj_forward(fleet.model, fleet.data)
    _, reward, terminated, _, info = env.step(IDLE)
    assert terminated and info["ego_left"] == "overturned" and info["off_road"]
    assert reward < -4.0
    env.close()
