"""``maya_mj/Highway-v0`` as a Gymnasium vector environment on the MJX backend: every
environment of the batch steps in one jitted call on the device.

    import gymnasium
    envs = gymnasium.make_vec("maya_mj.bridge.envs:maya_mj/Highway-v0", num_envs=4096)
    obs, info = envs.reset(seed=0)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())

``make_vec`` picks this class for Highway-v0 by itself (Gymnasium 1.x names the mode
``vectorization_mode="vector_entry_point"``); ``vectorization_mode="sync"`` or ``"async"``
vectorises the CPU environment instead, with all its observations and the town. The
functional core, for training loops written in JAX, is
:class:`maya_mj.backends.mjx.rl.DrivingEnv`; its docstring gives the action, observations,
reward and episode rules, which are the CPU environment's with the ``ego`` and
``vehicles`` observations.

``info`` has, for every environment, ``collision``, ``off_road`` and ``end_of_road`` (why
an episode ended) and ``progress`` (m along the road this step), each with Gymnasium's
``_key`` mask. Ended episodes are reset in the same step (``metadata["autoreset_mode"]`` is
``SAME_STEP``): the observation returned for them is the new episode's first, and
``info["final_obs"]`` (with the mask ``info["_final_obs"]``) holds the last of the one
that ended, and ``info["final_info"]`` its last step's ``info``, as Gymnasium's same-step
vector environments give them. ``reset(seed=...)`` takes one seed for the batch or one per
environment (for its first episode); actions are checked on the host (shape, NaN), where a
jitted step could not refuse them. The worlds compute in single precision (``x64=True``:
double, as the data backend's), see :class:`maya_mj.backends.mjx.rl.EnvConfig`, shared out
over every device JAX sees (``devices``: those to use), as
:meth:`~maya_mj.backends.mjx.rl.DrivingEnv.batch_devices` says.
"""

from __future__ import annotations

import numbers

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from maya_mj.bridge.envs import observation_space
from maya_mj.io.client import ACTION_HIGH, ACTION_LOW

OBSERVATIONS = ("ego", "vehicles")  # what the MJX worlds observe of the CPU env's list


class MayaVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` highway worlds on the MJX backend (see the module's docstring)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scene: str = "highway",
        observations: tuple[str, ...] = OBSERVATIONS,
        num_vehicles: int = 8,
        frame_skip: int = 2,
        max_steps: int = 600,
        vehicles: int = 20,
        render_mode: str | None = None,
        reset_pool: int | None = None,
        pool_refresh: int | None = None,
        x64: bool = False,
        devices: list | None = None,
    ) -> None:
        if scene != "highway":
            raise ValueError(
                f"scene={scene!r}: the MJX vector environment is the highway's "
                "(maya_mj/Highway-v0); vectorise the CPU environment with "
                "gymnasium.make_vec(..., vectorization_mode='sync')"
            )
        unknown = [o for o in observations if o not in OBSERVATIONS]
        if unknown or not observations:
            raise ValueError(
                f"observations {unknown or '()'}: the MJX worlds observe {list(OBSERVATIONS)}; "
                "for the map, LIDAR or camera use vectorization_mode='sync'"
            )
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: the MJX worlds draw nothing")
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs}: must be a whole number, at least 1")
        from maya_mj.backends.mjx.rl import DrivingEnv, EnvConfig

        cfg = EnvConfig(
            vehicles, num_vehicles, frame_skip, max_steps, reset_pool, pool_refresh, x64
        )
        self.env = DrivingEnv(cfg=cfg, devices=devices)
        self.num_envs = int(num_envs)
        self.observations = tuple(observations)
        self.render_mode = None
        self.single_action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        self.single_observation_space = observation_space(self.observations, num_vehicles)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._state = None

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Every environment anew; the worlds' seeds come from ``seed`` (None: fresh
        entropy), or environment ``i``'s first episode from ``seed[i]`` for a list of
        ``num_envs``. Later episodes start from the batch's pool of first states, which
        the first seed draws (:mod:`maya_mj.backends.mjx.rl`)."""
        import jax
        import jax.numpy as jnp

        if options:
            raise ValueError(f"reset options {sorted(options)}: the MJX worlds take none")
        if isinstance(seed, list | tuple | np.ndarray):
            seeds = list(np.asarray(seed).ravel())
            if len(seeds) != self.num_envs or not all(
                isinstance(x, numbers.Integral) and 0 <= x < 2**31 for x in seeds
            ):
                raise ValueError(
                    f"seed: {len(seeds)} values, expected {self.num_envs} integers in [0, 2**31)"
                )
            super().reset(seed=int(seeds[0]))
            keys = jnp.stack([jax.random.PRNGKey(int(x)) for x in seeds])
        else:
            super().reset(seed=seed)
            base = int(self.np_random.integers(0, 2**31 - 1))
            keys = jax.random.split(jax.random.PRNGKey(base), self.num_envs)
        self._state, obs = self.env.reset_batch(keys)
        return self._numpy(obs), {}

    def step(self, actions):
        if self._state is None:
            raise gym.error.ResetNeeded("call reset before step")
        actions = np.asarray(actions, np.float64)
        if actions.shape != (self.num_envs, 6):
            raise ValueError(f"actions of shape {actions.shape}: expected ({self.num_envs}, 6)")
        if not np.isfinite(actions).all():
            bad = np.flatnonzero(~np.isfinite(actions).all(axis=1))
            raise ValueError(f"actions of environments {bad[:8].tolist()}: NaN or infinite")
        # As numpy: the jitted step takes them in the environment's precision.
        self._state, obs, reward, terminated, truncated, out = self.env.step_batch(
            self._state, actions
        )
        terminated, truncated = np.asarray(terminated), np.asarray(truncated)
        every = np.ones(self.num_envs, bool)
        info = {}
        for key in ("collision", "off_road", "end_of_road", "progress"):
            info[key], info[f"_{key}"] = np.asarray(out[key]), every
        done = terminated | truncated
        if done.any():
            info["final_info"], info["_final_info"] = dict(info), done  # the ended step's
            info["final_obs"], info["_final_obs"] = self._numpy(out["final_obs"]), done
        return self._numpy(obs), np.asarray(reward, np.float64), terminated, truncated, info

    def _numpy(self, obs: dict) -> dict:
        return {k: np.array(obs[k]) for k in self.observations}  # copies, writable
