"""PPO (Stable-Baselines3) learns to drive maya_mj/Highway-v0 on the MJX batch.

    pip install stable-baselines3        # or: pip install -e .[ppo]
    python examples/ppo_highway.py [--envs 16] [--steps 60000] [--out outputs/ppo_highway]

The environments are ``gymnasium.make_vec("maya_mj/Highway-v0", num_envs=N)``: N highway
worlds of the MJX backend stepped in one jitted call (:mod:`maya_mj.bridge.vector_env`).
:class:`Sb3VecEnv` hands them to Stable-Baselines3, whose vector API is its own: the
same-step resets of the Gymnasium batch become SB3's ``terminal_observation`` and
``TimeLimit.truncated``. The policy sees the ``ego`` and ``vehicles`` observations and
outputs a pedal and the wheel (:func:`pedals_and_wheel` makes them the six controls);
SB3's ``VecNormalize`` scales observations and rewards. Written under ``--out``:
``curve.csv`` (mean return and length of the episodes that ended, by environment steps),
``curve.png``, the model ``ppo_highway.zip`` and its observation scaling
``vec_normalize.pkl``. docs/ppo_highway.png is its curve, docs/BENCHMARKS.md the run.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import gymnasium
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize

import maya_mj.bridge.envs  # noqa: F401 - registers the environments

# The policy's wheel at +-1 is this share of full lock: 1.8 degrees at the road wheels, up
# to some 10 m/s² of lateral acceleration at 30 m/s. Exploring the whole lock at highway
# speed spins the car in a second, and the policy never sees a lane kept.
WHEEL_RANGE = 0.05


def pedals_and_wheel(action: np.ndarray) -> np.ndarray:
    """(N, 2) actions, [pedal, wheel] in [-1, 1], as the environment's six controls: a
    positive pedal is throttle, a negative one brake; the wheel over ``WHEEL_RANGE`` of
    the lock; no hand brake, no signals. Fewer controls to explore than the six (a Gaussian
    policy brakes half the time on each of brake and hand brake, and stops), as in
    highway-env's continuous mode."""
    pedal, wheel = np.clip(action[:, 0], -1, 1), np.clip(action[:, 1], -1, 1)
    zero = np.zeros_like(pedal)
    steering = WHEEL_RANGE * wheel
    return np.stack([np.maximum(pedal, 0), np.maximum(-pedal, 0), zero, steering, zero, zero], 1)


class Sb3VecEnv(VecEnv):
    """A Gymnasium vector environment with same-step resets as a Stable-Baselines3 VecEnv;
    ``action``: a map from the policy's actions to the environment's (None: as they are),
    whose space is ``action_space``."""

    def __init__(
        self,
        envs: gymnasium.vector.VectorEnv,
        action=None,
        action_space: gymnasium.spaces.Box | None = None,
    ) -> None:
        self.envs = envs  # before VecEnv's constructor, which reads render_mode through it
        self._actions = None
        self._action = action
        space = action_space if action is not None else envs.single_action_space
        super().__init__(envs.num_envs, envs.single_observation_space, space)

    def reset(self):
        seed = self._seeds[0]
        obs, _ = self.envs.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions) -> None:
        actions = np.asarray(actions)
        self._actions = self._action(actions) if self._action is not None else actions

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.envs.step(self._actions)
        done = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = {k: v[i] for k, v in info["final_obs"].items()}
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.envs.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.envs, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.envs, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise NotImplementedError("the MJX batch has no per-environment objects")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


class EpisodeCurve(BaseCallback):
    """The mean return and length of the episodes that ended (as VecMonitor saw them,
    before any normalisation), every ``every`` env steps."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self.rows: list[dict] = []
        self._ended: list[tuple[float, int]] = []
        self._next = every

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self._ended.append((float(info["episode"]["r"]), int(info["episode"]["l"])))
        if self.num_timesteps >= self._next and self._ended:
            returns, lengths = zip(*self._ended, strict=True)
            self.rows.append({
                "env_steps": self.num_timesteps,
                "episodes": len(returns),
                "mean_return": float(np.mean(returns)),
                "mean_length": float(np.mean(lengths)),
            })  # fmt: skip
            print(
                f"{self.num_timesteps:>8} steps: {len(returns):>4} episodes, mean return "
                f"{np.mean(returns):8.1f}, mean length {np.mean(lengths):6.1f} steps",
                flush=True,
            )
            self._ended, self._next = [], self._next + self.every
        return True


def train(
    envs: int, steps: int, out: Path, seed: int = 0, max_steps: int = 300, vehicles: int = 20
) -> list[dict]:
    """PPO for ``steps`` env steps on ``envs`` MJX environments of ``vehicles`` vehicles;
    returns the curve's rows and writes ``curve.csv``, ``curve.png`` and the model under
    ``out``."""
    batch = gymnasium.make_vec(
        "maya_mj/Highway-v0", num_envs=envs, max_steps=max_steps, vehicles=vehicles
    )
    # Episode returns as the environment pays them; then observations and rewards scaled
    # to unit variance as they come, which PPO needs with metres and m/s side by side.
    two = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    venv = VecNormalize(VecMonitor(Sb3VecEnv(batch, pedals_and_wheel, two)), gamma=0.99)
    venv.seed(seed)
    n_steps = 128
    model = PPO(
        "MultiInputPolicy", venv, n_steps=n_steps, batch_size=min(256, n_steps * envs),
        learning_rate=3e-4, gamma=0.99, ent_coef=0.0, seed=seed, verbose=0,
        policy_kwargs={"log_std_init": -1.0},  # start with the wheel at +-0.37, not +-1
    )  # fmt: skip
    curve = EpisodeCurve(every=max(n_steps * envs, steps // 20))
    start = time.perf_counter()
    model.learn(total_timesteps=steps, callback=curve)
    print(f"{steps} env steps in {time.perf_counter() - start:.0f} s")
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "ppo_highway.zip")
    venv.save(str(out / "vec_normalize.pkl"))  # the observation scaling the policy needs
    with (out / "curve.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, ["env_steps", "episodes", "mean_return", "mean_length"])
        writer.writeheader()
        writer.writerows(curve.rows)
    plot(curve.rows, out / "curve.png", envs, max_steps)
    venv.close()
    return curve.rows


def plot(rows: list[dict], path: Path, envs: int, max_steps: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maya_mj.record.files import save_figure

    steps = [r["env_steps"] for r in rows]
    fig, (ret, length) = plt.subplots(1, 2, figsize=(9, 3.4))
    ret.plot(steps, [r["mean_return"] for r in rows], marker="o")
    ret.set(xlabel="env steps", ylabel="mean episode return", title="PPO on Highway-v0 (MJX)")
    length.plot(steps, [r["mean_length"] for r in rows], marker="o", color="tab:green")
    length.axhline(max_steps, color="grey", ls="--", lw=1, label=f"max_steps={max_steps}")
    length.set(xlabel="env steps", ylabel="mean episode length (steps of 0.1 s)")
    length.legend(loc="lower right")
    fig.suptitle(f"{envs} environments, Stable-Baselines3 PPO", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=60_000)
    parser.add_argument("--max-steps", type=int, default=300, help="episode length cap")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("outputs/ppo_highway"))
    args = parser.parse_args()
    train(args.envs, args.steps, args.out, args.seed, args.max_steps)


if __name__ == "__main__":
    main()
