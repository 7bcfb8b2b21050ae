"""The Gymnasium environments: they pass Gymnasium's own checker, a seed gives the same
episode, the reward can be replaced, and leaving the road ends an episode."""

from __future__ import annotations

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
