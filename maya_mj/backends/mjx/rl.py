"""The RL environment on the MJX backend, in the functional style of Brax and MuJoCo
Playground: pure ``reset`` and ``step`` over one environment's state, which ``vmap`` and
``jit`` batch over thousands of them on a device.

    env = DrivingEnv()
    state, obs = env.reset_batch(jax.random.split(key, 4096))
    state, obs, reward, terminated, truncated, info = env.step_batch(state, actions)

Each environment is one highway world of :class:`~maya_mj.backends.mjx.world.World` (the
MJX backend's: the highway with its ramps' traffic, as the CPU environment's, and the
basic planner) whose slot
:data:`~maya_mj.backends.mjx.world.EGO_SLOT` the agent drives. The action, observation,
reward and episode rules are those of ``maya_mj/Highway-v0`` (:mod:`maya_mj.bridge.envs`)
with the ``ego`` and ``vehicles`` observations:

- **action** ``(6,)``: throttle in [-1, 1], brake, hand brake in [0, 1], steering in
  [-1, 1] (positive: left), the signals (not modelled on MJX: ignored); held for
  ``frame_skip`` control ticks. Clipped into those ranges; a jitted step cannot refuse a
  NaN, which makes the world's state NaN: check a policy's actions where it runs (the
  Gymnasium wrapper, :mod:`maya_mj.bridge.vector_env`, refuses them by name);
- **observation** ``ego`` ``(6,)``: speed, the planner's acceleration for the ego's
  situation, lane offset (left of the lane's centre), heading against the lane, lane width,
  the planner's intent; ``vehicles`` ``(num_vehicles, 6)``: the nearest others in the ego
  frame (x, y, relative velocity along x and y, relative yaw, 1 for a present row);
- **reward**: progress along the road over 30 m/s × the step, minus 0.1 × (offset / half
  the lane width)², minus 10 for a collision, minus 5 for leaving the road;
- an episode **terminates** on a collision, on leaving the road or the map, and is
  **truncated** after ``max_steps``. :meth:`DrivingEnv.step_batch` resets the ended ones in
  the same step (the observation returned is the new episode's first).

**Resets come from a pool**, as Brax's and Playground's auto-reset wrappers keep first
states instead of drawing them in the step. In a batch of thousands some episode ends on
nearly every step, so drawing worlds anew (vehicles' types, places and drivers, the bodies
placed on the road) for the ended ones meant drawing for the whole batch nearly every step
(a ``cond`` inside ``vmap`` runs both branches). :meth:`DrivingEnv.reset_batch` draws
``reset_pool`` first states beside the batch (:class:`BatchState`); an ended episode takes
the next one, with a key of its own for the traffic's randomness, so two episodes from one
entry part ways at the traffic's first random event (a driver's new cruise speed, which each
draws about every 45 s, or a vehicle entering the road). On a step where episodes ended, the
first ``pool_refresh`` of the entries just taken are drawn anew. So an entry serves again
before it is redrawn only where more episodes end in a step than ``pool_refresh``, and
serves several in one step where more end than the pool holds: at the first truncation of a
batch reset all at once, every episode ends together. The worlds of a batch respawn on the
batch's clock (:attr:`BatchState.clock`), not each on its own, so that the respawn runs on
its ticks only and not, masked, on every tick of every world.

:meth:`DrivingEnv.step_batch` **consumes its state**: it is jitted with the state donated,
so the device reuses its buffers for the next state, and a :class:`BatchState` passed to it
cannot be passed again. To branch several rollouts from one state, copy it first
(``jax.tree.map(jnp.copy, state)``); :meth:`DrivingEnv.step` of one environment donates
nothing.

**Several devices**: a batch's environments are shared out over every device JAX sees (or
the ``devices`` given), along their first axis, as the rollout shares its worlds
(:meth:`DrivingEnv.batch_devices`: as many devices as divide the batch equally); the same
code steps one GPU or a host of them.

**Single precision** by default (:attr:`EnvConfig.x64`), as RL environments on
accelerators run: the batch methods compute in float32 inside :meth:`DrivingEnv.precision`,
whatever the process's JAX setting (a data backend's World switches it to float64, which it
needs to agree with the CPU backend to the backends' tolerance; an RL environment does not).

The ego keeps to its lane unless the agent steers it over: its driver's lane-change
threshold is infinite, so the planner never decides a change for it, and its lane is the
lane under the car (:meth:`World.tick` with ``ego``).
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from maya_mj.backends.mjx import physics, roads
from maya_mj.backends.mjx.compile_cache import GRAPHED
from maya_mj.backends.mjx.world import RESPAWN_TICKS, World, WorldConfig, WorldState
from maya_mj.io.client import ACTION_HIGH, ACTION_LOW
from maya_mj.sim import EGO_SLOT
from maya_mj.vehicle.dynamics import Controls
from maya_mj.world.hd_map import HDMap

PROGRESS_SPEED = 30.0  # m/s: the progress that earns a reward of 1 a step
POOL_STREAM = 7  # folded into the batch's first key for the pool's draws


def road_station(v) -> Any:
    """The ego's station along the road, run on across a ramp's joint (the progress is
    measured on it, as the CPU environment's ``station_offset``)."""
    return v.s[EGO_SLOT] + v.station_offset[EGO_SLOT]


@dataclass(frozen=True)
class EnvConfig:
    vehicles: int = 20  # per world, the ego included
    num_vehicles: int = 8  # rows of the ``vehicles`` observation
    frame_skip: int = 2  # control ticks per step: 10 Hz
    max_steps: int = 600  # steps before an episode is truncated (60 s, the CPU env's)
    # First states drawn ahead for the ended episodes (see the module's docstring); None:
    # a quarter of the batch, at least 16
    reset_pool: int | None = None
    # Entries redrawn in a step where episodes ended; None: 1/32 of the pool, at least 1;
    # 0: none (the pool stays as drawn: a little faster, fewer distinct first states)
    pool_refresh: int | None = None
    # False: the worlds compute in single precision, as RL environments on accelerators do
    # (Brax's, Playground's): half the bytes, and the GPU's fast float path. True: in double
    # precision, as the data backend computes to agree with the CPU backend.
    x64: bool = False


class EnvState(NamedTuple):
    """One environment: its world, the episode's step count and the ego's last station."""

    world: WorldState
    steps: Any  # env steps in this episode
    station: Any  # m, the ego's station on its road at the last step
    uid: Any  # the ego's uid: a new one in the slot is another vehicle
    key: Any  # for the next episode's world


class BatchState(NamedTuple):
    """A batch of environments (``envs``, batched :class:`EnvState`) and the pool of first
    states that their next episodes start from (``pool`` and its observations
    ``pool_obs``); ``cursor`` is the pool's next entry to take; ``key`` draws the new
    entries; ``clock`` counts the batch's control ticks, which time the worlds' respawns."""

    envs: EnvState
    pool: EnvState
    pool_obs: dict
    cursor: Any
    key: Any
    clock: Any


class BatchFunctions(NamedTuple):
    """A batch size's jitted ``reset`` and ``step``, and for a batch shared over several
    devices the shardings they take (None: JAX's default device): ``per_env`` for what has
    a row an environment (the keys, the actions), ``batch`` for the batch."""

    reset: Any
    step: Any
    per_env: Any
    batch: Any


class DrivingEnv:
    """Pure ``reset(key)`` and ``step(state, action)`` of one environment, and their
    batched, jitted forms with the same-step reset of ended episodes."""

    def __init__(
        self, hd_map: HDMap | None = None, cfg: EnvConfig | None = None, devices: list | None = None
    ) -> None:
        """``devices``: those a batch's environments are shared out over (None: every
        device JAX sees; :meth:`batch_devices` says how many a batch takes)."""
        from maya_mj.world.highway import HighwayConfig, build_highway

        self.cfg = cfg or EnvConfig()
        self.devices = list(jax.devices() if devices is None else devices)
        if not self.devices or len(set(self.devices)) != len(self.devices):
            raise ValueError(f"devices={self.devices}: one device at least, each at most once")
        if self.cfg.vehicles < 1 or self.cfg.frame_skip < 1 or self.cfg.max_steps < 1:
            raise ValueError(f"{self.cfg}: vehicles, frame_skip and max_steps must be >= 1")
        for name, least in (("reset_pool", 1), ("pool_refresh", 0)):
            value = getattr(self.cfg, name)
            # Sizes of arrays: an integer (numpy's too), not a float that happens to be >= 1.
            if value is not None and (not isinstance(value, numbers.Integral) or value < least):
                raise ValueError(f"{name}={value!r}: must be a whole number, at least {least}")
        # Its tables in the environment's precision; the World leaves the process's JAX
        # setting as it is (precision() scopes the environment's, double or single).
        with self.precision():
            self.world = World(
                hd_map or build_highway(HighwayConfig()),
                WorldConfig(vehicles=self.cfg.vehicles, x64=False),
            )
        self.step_seconds = self.cfg.frame_skip * self.world.control_dt
        # A batch on JAX's default device alone (any size): the jitted functions, called
        # inside precision() (under the other precision they refuse to trace).
        self._plain = BatchFunctions(
            jax.jit(self._reset_batch),
            jax.jit(self._step_batch, donate_argnums=0, compiler_options=GRAPHED),
            None,
            None,
        )
        self._functions: dict[int, BatchFunctions] = {}  # by batch size

    # -- precision -------------------------------------------------------------------------
    def precision(self):
        """A context in which JAX computes in this environment's precision (``cfg.x64``),
        whatever the process's setting: the batch methods run in it. Trace the pure
        :meth:`reset` and :meth:`step` inside it too, where a training loop jits them
        itself (they refuse to be traced in the other precision), and edit a state there."""
        return jax.enable_x64(self.cfg.x64)

    def _check_precision(self, name: str) -> None:
        """Refuse to trace ``name`` in the other precision: a state of one precision stepped
        in the other fails deep inside the step's loops, or mixes the two."""
        if jax.config.jax_enable_x64 != self.cfg.x64:
            have = "double" if jax.config.jax_enable_x64 else "single"
            raise RuntimeError(
                f"DrivingEnv.{name} traced in {have} precision, but EnvConfig.x64="
                f"{self.cfg.x64}: call it inside env.precision()"
            )

    @property
    def dtype(self) -> Any:
        """The floating-point type of the environments' state."""
        return jnp.float64 if self.cfg.x64 else jnp.float32

    def reset_batch(self, keys) -> tuple[BatchState, dict]:
        """Every environment of the batch anew, one per key (``jax.random.split``), and the
        pool of first states beside: ``(batch, observations)``."""
        with self.precision():
            run = self.batch_functions(keys.shape[0])
            if run.per_env is not None:
                keys = jax.device_put(keys, run.per_env)
            return run.reset(keys)

    def step_batch(self, batch: BatchState, actions) -> tuple:
        """:meth:`step` of every environment, the ended ones reset in the same step:
        ``(batch, observation, reward, terminated, truncated, info)``. Consumes ``batch``
        (see the module's docstring)."""
        with self.precision():
            run, batch, actions = self._placed(batch, actions)
            return run.step(batch, actions)

    def lower_step(self, batch: BatchState, actions) -> Any:
        """The step :meth:`step_batch` runs for ``batch``, lowered (``.compile()`` gives
        XLA's program: its cost analysis, its HLO), without running it."""
        with self.precision():
            run, batch, actions = self._placed(batch, actions)
            return run.step.lower(batch, actions)

    def _placed(self, batch: BatchState, actions) -> tuple[BatchFunctions, BatchState, Any]:
        """The batch functions of ``batch``'s size, and the batch and actions where their
        step takes them: the actions in the environment's precision (JAX arrays of the
        other would compile the step anew), both on the batch's devices (a no-op for what
        is there already; a batch edited outside would otherwise compile anew or fail)."""
        run = self.batch_functions(batch.envs.steps.shape[0])
        actions = self.actions_for(batch.envs.steps.shape[0], actions)
        if run.batch is not None:
            batch = jax.device_put(batch, run.batch)
        return run, batch, actions

    def actions_for(self, num_envs: int, actions) -> Any:
        """``actions`` as the step of a batch of ``num_envs`` takes them: in the
        environment's precision, on the batch's devices. A loop that reuses them moves
        nothing at each step."""
        with self.precision():
            actions = jnp.asarray(actions, self.dtype)
            per_env = self.batch_functions(num_envs).per_env
            return actions if per_env is None else jax.device_put(actions, per_env)

    # -- several devices -------------------------------------------------------------------
    def batch_devices(self, num_envs: int) -> list:
        """The devices a batch of ``num_envs`` runs on: the most of :attr:`devices` that
        share it out equally (all of them where ``num_envs`` is a multiple of their count),
        each stepping its share of the environments. They exchange only the pool's
        renewal: the first states that ended episodes take, and the batch's counts."""
        count = max(k for k in range(1, len(self.devices) + 1) if num_envs % k == 0)
        return self.devices[:count]

    def batch_functions(self, num_envs: int) -> BatchFunctions:
        """The jitted reset and step of a batch of ``num_envs`` (call them inside
        :meth:`precision`): the plain ones on JAX's default device, else the ones sharded
        over :meth:`batch_devices`, with the shardings they take."""
        if num_envs in self._functions:
            return self._functions[num_envs]
        devices = self.batch_devices(num_envs)
        if len(devices) < len(self.devices):
            warnings.warn(
                f"a batch of {num_envs} environments does not divide among the "
                f"{len(self.devices)} devices: it runs on {len(devices)} (a multiple of "
                f"{len(self.devices)} would use them all)",
                stacklevel=3,
            )
        if devices == jax.devices()[:1] and jax.config.jax_default_device is None:
            run = self._plain
        else:
            run = self._sharded(num_envs, devices)
        self._functions[num_envs] = run
        return run

    def _sharded(self, num_envs: int, devices: list) -> BatchFunctions:
        """The batch functions with the environments split along their first axis over
        ``devices`` (the pool too, where its size divides among them; else a copy on each),
        the batch's counters and key on every device. The shardings are given for the
        outputs as for the inputs, so a step's batch comes back as it went in: no
        resharding, no second compilation."""
        mesh = Mesh(np.array(devices), ("envs",))
        split, whole = (
            NamedSharding(mesh, PartitionSpec("envs")),
            NamedSharding(mesh, PartitionSpec()),
        )
        size, _ = self.pool_sizes(num_envs)
        pooled = split if size % len(devices) == 0 else whole
        batch, obs = jax.eval_shape(
            self._reset_batch, jax.random.split(jax.random.PRNGKey(0), num_envs)
        )

        def every(tree, sharding):
            return jax.tree.map(lambda _: sharding, tree)

        batch_sharding = BatchState(
            every(batch.envs, split), every(batch.pool, pooled), every(batch.pool_obs, pooled),
            whole, whole, whole,
        )  # fmt: skip
        obs_sharding = every(obs, split)
        info = {key: split for key in ("collision", "off_road", "end_of_road", "progress")}
        reset = jax.jit(
            self._reset_batch, in_shardings=split, out_shardings=(batch_sharding, obs_sharding)
        )
        step = jax.jit(
            self._step_batch,
            in_shardings=(batch_sharding, split),
            out_shardings=(
                batch_sharding, obs_sharding, split, split, split,
                {**info, "final_obs": obs_sharding},
            ),
            donate_argnums=0,
            compiler_options=GRAPHED,
        )  # fmt: skip
        return BatchFunctions(reset, step, split, batch_sharding)

    # -- one environment -------------------------------------------------------------------
    def reset(self, key) -> tuple[EnvState, dict]:
        """A new episode: a world drawn from ``key``, the ego in slot EGO_SLOT."""
        self._check_precision("reset")
        k_world, key = jax.random.split(key)
        seed = jax.random.randint(k_world, (), 0, 2**31 - 1)
        m = self.world.map
        world = self.world.init(seed, m, self.cfg.vehicles)
        drivers = world.drivers
        threshold = drivers.lane_change_threshold.at[EGO_SLOT].set(jnp.inf)
        world = world._replace(drivers=drivers._replace(lane_change_threshold=threshold))
        v = world.vehicles
        state = EnvState(world, jnp.zeros((), jnp.int32), road_station(v),
                         v.uid[EGO_SLOT], key)  # fmt: skip
        return state, self.observe(state)

    def step(self, state: EnvState, action) -> tuple[EnvState, dict, Any, Any, Any, dict]:
        """One step of one environment: ``(state, observation, reward, terminated,
        truncated, info)``, ``info`` saying why an episode ended (``collision``,
        ``off_road``, ``end_of_road``) and the ``progress`` along the road (m); an ended
        episode is left as it ended (see :meth:`step_batch`). The world respawns on its own
        clock, every RESPAWN_TICKS of its ticks."""
        return self._step(state, action, state.world.tick)

    def _step(self, state: EnvState, action, clock):
        """:meth:`step`, the respawns timed by ``clock``, the ticks so far of the clock that
        times them. In a batch that clock is the batch's, one number outside ``vmap``: on a
        clock of each world's own, ``vmap`` would run the respawn (masked) on every tick of
        every world. The worlds of a batch then respawn at the same ticks, each still once a
        second."""
        self._check_precision("step")
        a = jnp.clip(jnp.asarray(action, float), ACTION_LOW, ACTION_HIGH)
        ego = Controls(a[0], a[1], a[2], a[3])
        m, world = self.world.map, state.world
        before = world.collisions

        def ran_off_the_end(w):
            """The ego has just been taken off the map past the end of its lane (before a
            respawn gives the slot to another vehicle)."""
            v = w.vehicles
            gone = (v.uid[EGO_SLOT] == state.uid) & ~v.active[EGO_SLOT]
            return gone & (v.s[EGO_SLOT] > m.lanes.length[v.lane[EGO_SLOT]])

        def tick(k, carry):
            w, ended = carry
            w = self.world.tick(m, w, ego)  # its sensing takes a vehicle off the map
            ended = ended | ran_off_the_end(w)
            # A branch a tick: one after the step's ticks ran 6 % slower on an H100.
            due = (clock + k + 1) % RESPAWN_TICKS == 0
            w = jax.lax.cond(due, lambda x: self.world._respawn(m, x), lambda x: x, w)
            return w, ended

        world, end_of_road = jax.lax.fori_loop(
            0, self.cfg.frame_skip, tick, (world, jnp.zeros((), bool))
        )
        # Where the ego ended the step, on the lane under it.
        world = self.world._ego_on_the_lane_under_it(m, self.world._sense(m, world))
        end_of_road = end_of_road | ran_off_the_end(world)
        v, lanes = world.vehicles, m.lanes
        here = v.active[EGO_SLOT] & (v.uid[EGO_SLOT] == state.uid)
        lane = v.lane[EGO_SLOT]
        collided = here & v.colliding[EGO_SLOT] & (world.collisions > before)
        off_road = ~here & ~end_of_road
        station = jnp.where(here, road_station(v), state.station)
        half = jnp.maximum(0.5 * lanes.width[lane], 0.5)
        offset = jnp.where(here, v.d[EGO_SLOT], 0.0)
        progress = station - state.station
        reward = progress / (PROGRESS_SPEED * self.step_seconds)
        reward = reward - 0.1 * (offset / half) ** 2 - 10.0 * collided - 5.0 * off_road
        steps = state.steps + 1
        terminated = ~here | collided
        truncated = (steps >= self.cfg.max_steps) & ~terminated
        state = state._replace(world=world, steps=steps, station=station)
        info = {"collision": collided, "off_road": off_road, "end_of_road": end_of_road,
                "progress": progress}  # fmt: skip
        return state, self.observe(state), reward, terminated, truncated, info

    def observe(self, state: EnvState) -> dict:
        """The ``ego`` and ``vehicles`` observations of :mod:`maya_mj.bridge.envs`."""
        world, m = state.world, self.world.map
        v, lanes = world.vehicles, m.lanes
        lane = v.lane[EGO_SLOT]
        road_heading = roads.heading(m.roads, lanes.road[lane], v.s[EGO_SLOT])
        yaw = v.yaw[EGO_SLOT]
        heading = jnp.remainder(yaw - road_heading + jnp.pi, 2 * jnp.pi) - jnp.pi
        ego = jnp.stack([v.speed[EGO_SLOT], v.planned_accel[EGO_SLOT], v.d[EGO_SLOT], heading,
                         lanes.width[lane], v.intent[EGO_SLOT]])  # fmt: skip
        return {"ego": ego.astype(jnp.float32), "vehicles": self._vehicle_table(world)}

    def _vehicle_table(self, world: WorldState):
        v = world.vehicles
        rows = self.cfg.num_vehicles
        c, s = jnp.cos(v.yaw[EGO_SLOT]), jnp.sin(v.yaw[EGO_SLOT])
        dx, dy = v.x - v.x[EGO_SLOT], v.y - v.y[EGO_SLOT]
        others = v.active & (jnp.arange(v.active.shape[0]) != EGO_SLOT)
        distance = jnp.where(others, dx * dx + dy * dy, jnp.inf)
        nearest = jnp.argsort(distance, stable=True)[:rows]  # ties as the CPU env's sort
        present = jnp.isfinite(distance[nearest])
        ux = v.speed * jnp.cos(v.yaw) - v.speed[EGO_SLOT] * c
        uy = v.speed * jnp.sin(v.yaw) - v.speed[EGO_SLOT] * s
        yaw = jnp.remainder(v.yaw - v.yaw[EGO_SLOT] + jnp.pi, 2 * jnp.pi) - jnp.pi
        table = jnp.stack([c * dx + s * dy, -s * dx + c * dy, c * ux + s * uy,
                           -s * ux + c * uy, yaw, jnp.ones_like(yaw)], axis=-1)  # fmt: skip
        table = jnp.where(present[:, None], table[nearest], 0.0)
        pad = rows - table.shape[0]  # fewer others than rows
        return jnp.pad(table, ((0, max(pad, 0)), (0, 0))).astype(jnp.float32)

    # -- a batch of environments -------------------------------------------------------------
    def pool_sizes(self, num_envs: int) -> tuple[int, int]:
        """``(reset_pool, pool_refresh)`` for a batch of ``num_envs``."""
        size = self.cfg.reset_pool
        size = max(16, num_envs // 4) if size is None else size
        refresh = self.cfg.pool_refresh
        refresh = max(1, size // 32) if refresh is None else refresh
        return size, min(refresh, size)

    def _reset_batch(self, keys) -> tuple[BatchState, dict]:
        """Every environment of the batch anew (one per key), and the pool drawn beside."""
        envs, obs = jax.vmap(self.reset)(keys)
        size, _ = self.pool_sizes(keys.shape[0])
        pool_key, key = jax.random.split(jax.random.fold_in(keys[0], POOL_STREAM))
        pool, pool_obs = jax.vmap(self.reset)(jax.random.split(pool_key, size))
        zero = jnp.zeros((), jnp.int32)
        return BatchState(envs, pool, pool_obs, zero, key, zero), obs

    def _step_batch(self, batch: BatchState, actions):
        """:meth:`step` of every environment, the ended ones reset in the same step: the
        observation is then the new episode's first, and ``info["final_obs"]`` the last
        one of the episode that ended."""
        step = jax.vmap(self._step, in_axes=(0, 0, None))
        state, obs, reward, terminated, truncated, info = step(batch.envs, actions, batch.clock)
        done = terminated | truncated
        size, refresh = self.pool_sizes(done.shape[0])
        k_pool, key = jax.random.split(batch.key)

        def renew(carry):
            """The ended ones take the pool's next entries, each with a key of its own;
            then the first ``refresh`` of the entries taken are drawn anew."""
            state, obs, pool, pool_obs = carry
            entry = (batch.cursor + jnp.cumsum(done) - 1) % size
            fresh, first = jax.tree.map(lambda a: a[entry], (pool, pool_obs))
            k_world, k_next = jax.vmap(jax.random.split, out_axes=1)(state.key)
            fresh = fresh._replace(world=fresh.world._replace(key=k_world), key=k_next)
            state, obs = _where(done, (fresh, first), (state, obs))
            if refresh == 0:
                return state, obs, pool, pool_obs
            taken = (batch.cursor + jnp.arange(refresh)) % size
            drawn = jax.vmap(self.reset)(jax.random.split(k_pool, refresh))
            pool, pool_obs = jax.tree.map(lambda a, b: a.at[taken].set(b), (pool, pool_obs), drawn)
            return state, obs, pool, pool_obs

        # Only on steps where an episode ended: a cond on the batch, outside vmap, skips.
        carry = (state, obs, batch.pool, batch.pool_obs)
        new_state, new_obs, pool, pool_obs = jax.lax.cond(done.any(), renew, lambda c: c, carry)
        cursor = ((batch.cursor + done.sum()) % size).astype(batch.cursor.dtype)
        clock = (batch.clock + self.cfg.frame_skip).astype(batch.clock.dtype)
        batch = BatchState(new_state, pool, pool_obs, cursor, key, clock)
        return batch, new_obs, reward, terminated, truncated, {**info, "final_obs": obs}


def _where(mask, new, old):
    """``new`` where ``mask`` (per environment), else ``old``, over matching pytrees."""

    def pick(a, b):
        return jnp.where(mask.reshape(mask.shape + (1,) * (a.ndim - 1)), a, b)

    return jax.tree.map(pick, new, old)


def kinematics_of_ego(state: EnvState) -> physics.Kinematics:
    """The ego chassis' pose and velocities (for drawing, or a custom reward)."""
    body = jax.tree.map(lambda a: a[EGO_SLOT : EGO_SLOT + 1], state.world.body)
    return physics.kinematics(body)
