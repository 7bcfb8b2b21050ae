"""The PPO example: Stable-Baselines3 trains on the MJX batch through the example's
adapter, which hands over the same-step resets as SB3 expects them."""

from __future__ import annotations

import csv

import gymnasium
import numpy as np
import pytest

pytest.importorskip("jax")
pytest.importorskip("stable_baselines3")

from examples.ppo_highway import Sb3VecEnv, train  # noqa: E402

# The batch of tests/test_mjx_rl.py: the same shapes, so its compiled step is reused.
ENVS, MAX_STEPS, VEHICLES = 3, 25, 8


def test_the_adapter_gives_sb3_the_last_observation_and_the_time_limit():
    venv = Sb3VecEnv(
        gymnasium.make_vec(
            "maya_mj/Highway-v0", num_envs=ENVS, max_steps=MAX_STEPS, vehicles=VEHICLES
        )
    )
    venv.seed(5)
    obs = venv.reset()
    assert obs["ego"].shape == (ENVS, 6) and obs["ego"].flags.writeable
    straight = np.tile(np.array([0.3, 0, 0, 0, 0, 0], np.float32), (ENVS, 1))
    for step in range(MAX_STEPS):
        venv.step_async(straight)
        obs, reward, done, infos = venv.step_wait()
        assert reward.dtype == np.float32
        if step < MAX_STEPS - 1:
            assert not done.any() and all("terminal_observation" not in i for i in infos)
    assert done.all()
    for k, info in enumerate(infos):
        assert info["TimeLimit.truncated"], "cut at max_steps, not ended"
        last = info["terminal_observation"]
        assert last["ego"].shape == (6,) and not np.array_equal(last["ego"], obs["ego"][k])
    venv.close()


@pytest.mark.slow
def test_ppo_trains_and_writes_its_curve_and_model(tmp_path):
    rows = train(ENVS, 2 * 128 * ENVS, tmp_path, max_steps=MAX_STEPS, vehicles=VEHICLES)
    assert rows and all(r["episodes"] > 0 for r in rows)
    with (tmp_path / "curve.csv").open() as f:
        assert len(list(csv.DictReader(f))) == len(rows)
    assert (tmp_path / "ppo_highway.zip").stat().st_size > 1000
    assert (tmp_path / "curve.png").stat().st_size > 1000
