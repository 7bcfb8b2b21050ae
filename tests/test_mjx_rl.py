"""The vectorised RL environment on the MJX backend (CPU JAX): Gymnasium's make_vec gives
it for Highway-v0, its episodes follow the CPU environment's rules, and the functional core
is pure."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

import maya_mj.bridge.envs  # noqa: E402, F401 - registers the environments
from maya_mj.bridge.vector_env import MayaVectorEnv  # noqa: E402

STRAIGHT = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], np.float32)
NUM_ENVS, MAX_STEPS = 3, 25


@pytest.fixture(scope="module")
def envs():
    """One batch for the module: each new one compiles its step (about a minute here)."""
    envs = gymnasium.make_vec(
        "maya_mj/Highway-v0", num_envs=NUM_ENVS, vehicles=8, max_steps=MAX_STEPS
    )
    yield envs
    envs.close()


def test_make_vec_gives_the_mjx_batch_with_the_cpu_envs_spaces(envs):
    assert isinstance(envs.unwrapped, MayaVectorEnv)
    assert envs.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.SAME_STEP
    cpu = gymnasium.make("maya_mj/Highway-v0", observations=("ego", "vehicles"))
    assert envs.single_action_space == cpu.action_space
    assert envs.single_observation_space == cpu.observation_space
    obs, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)
    assert obs["ego"].shape == (NUM_ENVS, 6) and obs["vehicles"].shape == (NUM_ENVS, 8, 6)
    speed, _, offset, heading, width, _ = obs["ego"].T
    assert (speed > 15).all() and (np.abs(offset) < 0.5).all() and (width > 3).all()
    present = obs["vehicles"][:, :, 5]
    assert (present[:, :7] == 1).all() and (obs["vehicles"][:, 7] == 0).all(), "7 others"


def test_an_episode_pays_progress_and_ends_in_the_same_step_reset(envs):
    obs, _ = envs.reset(seed=1)
    first = obs
    rewards = []
    for step in range(MAX_STEPS):
        obs, reward, terminated, truncated, info = envs.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
        rewards.append(reward)
        assert not terminated.any()
        assert not (info["collision"] | info["off_road"] | info["end_of_road"]).any()
        if step < MAX_STEPS - 1:
            assert not truncated.any() and "final_obs" not in info
            np.testing.assert_allclose(info["progress"], obs["ego"][:, 0] * 0.1, rtol=0.1)
    assert truncated.all(), "truncated after max_steps"
    assert info["_final_obs"].all() and info["final_obs"]["ego"].shape == (NUM_ENVS, 6)
    assert info["_final_info"].all() and set(info["final_info"]) >= {"collision", "progress"}
    assert not np.array_equal(info["final_obs"]["ego"], obs["ego"]), "a new episode's start"
    # On the lane's centre, the reward is the progress: speed × step over 30 m/s × step.
    speed = info["final_obs"]["ego"][:, 0]
    np.testing.assert_allclose(rewards[-1], speed / 30.0, rtol=0.05)
    # The same seed gives the same episodes.
    again, _ = envs.reset(seed=1)
    np.testing.assert_array_equal(again["ego"], first["ego"])


def test_the_ego_steered_over_the_marking_is_on_the_lane_under_it(envs):
    from maya_mj.sim import EGO_SLOT

    obs, _ = envs.reset(seed=2)
    world = envs.unwrapped._state.envs.world  # noqa: SLF001
    lanes = envs.unwrapped.env.world.map.lanes
    # Egos with a lane to their left (the leftmost one's marking has none beyond it).
    has_left = np.asarray(lanes.left_lane)[np.asarray(world.vehicles.lane[:, EGO_SLOT])] >= 0
    assert has_left.any(), "no ego of this seed has a lane to its left"
    left = np.tile(np.array([0.3, 0, 0, 0.02, 0, 0], np.float32), (NUM_ENVS, 1))
    offsets = []
    for _ in range(MAX_STEPS - 1):
        obs, _, terminated, truncated, _ = envs.step(left)
        offsets.append(obs["ego"][:, 2])
    offsets = np.array(offsets)[:, has_left]
    width = obs["ego"][has_left, 4]
    # The offset never reads more than half a lane: past the marking it is the next lane's.
    assert (np.abs(offsets) <= 0.5 * width + 0.2).all(), offsets
    crossed = (np.diff(offsets, axis=0) < -0.5 * width).any(axis=0)
    assert crossed.any(), f"steering left took no ego over a marking: {offsets.T}"


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="scene='urban'"):
        MayaVectorEnv(2, scene="urban")
    with pytest.raises(ValueError, match=r"observations \['map'\]"):
        MayaVectorEnv(2, observations=("ego", "map"))
    with pytest.raises(ValueError, match="num_envs=0"):
        MayaVectorEnv(np.int64(0))
    with pytest.raises(ValueError, match="reset_pool=0: must be a whole number, at least 1"):
        MayaVectorEnv(2, reset_pool=0)
    with pytest.raises(ValueError, match="pool_refresh=2.5: must be a whole number"):
        MayaVectorEnv(2, pool_refresh=2.5)
    with pytest.raises(ValueError, match="pool_refresh=-1: must be a whole number, at least 0"):
        MayaVectorEnv(2, pool_refresh=-1)


def test_a_nan_action_is_refused_and_each_environment_may_have_its_seed(envs):
    envs.reset(seed=4)
    actions = np.tile(STRAIGHT, (NUM_ENVS, 1))
    actions[1, 3] = np.nan
    with pytest.raises(ValueError, match=r"actions of environments \[1\]: NaN or infinite"):
        envs.step(actions)
    first, _ = envs.reset(seed=[7, 8, 9])
    again, _ = envs.reset(seed=np.array([7, 8, 9]))
    np.testing.assert_array_equal(first["ego"], again["ego"])
    other, _ = envs.reset(seed=[7, 8, 10])  # an environment's episode is its own seed's
    np.testing.assert_array_equal(other["ego"][:2], first["ego"][:2])
    assert not np.array_equal(other["ego"][2], first["ego"][2])
    with pytest.raises(ValueError, match="seed: 2 values, expected 3"):
        envs.reset(seed=[1, 2])


def test_every_ended_episode_says_why_and_driving_straight_runs_off_the_end(envs):
    """Straight on, an ego leaves the map only at the road's end: end_of_road, never
    off_road (a respawn into the slot in the same step once read as leaving the road)."""
    batch = envs.unwrapped
    batch.reset(seed=3)
    ends = {"collision": 0, "off_road": 0, "end_of_road": 0}
    for _ in range(400):  # 40 s: the whole road, from wherever an ego starts
        state = batch._state  # noqa: SLF001 - held short of max_steps, to reach the end
        held = state.envs._replace(steps=state.envs.steps * 0)
        batch._state = state._replace(envs=held)  # noqa: SLF001
        _, reward, terminated, _, info = batch.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
        reasons = np.stack([info[k] for k in ends])
        assert (reasons.sum(axis=0) == terminated).all(), "one reason for each ended episode"
        for k in ends:
            ends[k] += int(info[k].sum())
        assert (reward[info["end_of_road"]] >= 0).all(), "no penalty for reaching the end"
    assert ends["off_road"] == 0 and ends["end_of_road"] >= NUM_ENVS, ends


def test_ended_episodes_start_from_the_pool_with_keys_of_their_own(envs):
    """The same-step reset gives the ended environments (here the first and the last, not
    the middle one) the pool's next entries in order, each a key of its own; the entries
    taken are drawn anew."""
    env = envs.unwrapped.env
    assert env.pool_sizes(NUM_ENVS) == (16, 1)
    envs.reset(seed=3)
    envs.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
    compiled = env.batch_functions(NUM_ENVS).step._cache_size()
    for _ in range(2):
        envs.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
    step = env.batch_functions(NUM_ENVS).step
    assert step._cache_size() == compiled, "the batch's types are stable: no retrace"
    state = envs.unwrapped._state  # noqa: SLF001
    ending = np.array([True, False, True])
    steps = np.where(ending, MAX_STEPS - 1, 3).astype(np.int32)
    envs.unwrapped._state = state._replace(envs=state.envs._replace(steps=steps))  # noqa: SLF001
    before = jax.tree.map(np.asarray, envs.unwrapped._state)  # noqa: SLF001
    obs, _, _, truncated, _ = envs.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
    after = envs.unwrapped._state  # noqa: SLF001
    np.testing.assert_array_equal(truncated, ending)
    taken = (before.cursor + np.arange(2)) % 16
    np.testing.assert_array_equal(obs["ego"][ending], before.pool_obs["ego"][taken])
    np.testing.assert_array_equal(after.envs.steps, [0, 4, 0])
    x = np.asarray(after.envs.world.vehicles.x)
    np.testing.assert_array_equal(x[ending], before.pool.world.vehicles.x[taken])
    assert not np.array_equal(x[1], before.pool.world.vehicles.x[taken[0]])
    keys = np.asarray(after.envs.world.key)[ending]
    assert not (keys == before.pool.world.key[taken]).all(axis=1).any(), "keys of their own"
    assert not (keys[0] == keys[1]).all()
    assert int(after.cursor) == (before.cursor + 2) % 16
    assert int(after.clock) == before.clock + 2, "the batch's clock, which times respawns"
    # The first entry taken was drawn anew (pool_refresh 1), the others kept.
    pool_x = np.asarray(after.pool.world.vehicles.x)
    changed = ~np.all(pool_x == before.pool.world.vehicles.x, axis=1)
    np.testing.assert_array_equal(np.flatnonzero(changed), [before.cursor])


def _float_types(tree) -> set[str]:
    return {str(a.dtype) for a in jax.tree.leaves(tree) if np.issubdtype(a.dtype, np.floating)}


def test_the_batch_computes_in_single_precision_whatever_the_process_set(envs):
    """As RL environments on accelerators do (half the bytes, the GPU's fast path): the
    batch's state is float32 though a data backend's World switched this process's JAX to
    double precision (configure_jax); actions in JAX's float64 do not compile the step
    anew; the pure step traced outside the environment's precision is refused by name; with
    ``x64=True`` the environment is float64, as the data backend is."""
    import jax.numpy as jnp

    from maya_mj.backends.mjx import configure_jax
    from maya_mj.backends.mjx.rl import DrivingEnv, EnvConfig

    configure_jax()  # what a data World does
    assert jax.config.jax_enable_x64
    env = envs.unwrapped.env
    assert env.dtype == jnp.float32
    envs.reset(seed=0)
    envs.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
    assert _float_types(envs.unwrapped._state) == {"float32"}  # noqa: SLF001
    compiled = env.batch_functions(NUM_ENVS).step._cache_size()
    double_actions = jnp.asarray(np.tile(STRAIGHT, (NUM_ENVS, 1)), jnp.float64)
    state, *_ = env.step_batch(envs.unwrapped._state, double_actions)  # noqa: SLF001
    step = env.batch_functions(NUM_ENVS).step
    assert step._cache_size() == compiled, "float64 actions compiled anew"
    assert _float_types(state) == {"float32"}
    envs.unwrapped._state = state  # noqa: SLF001
    one = jax.tree.map(lambda a: a[0], state.envs)
    with pytest.raises(RuntimeError, match=r"env\.precision\(\)"):
        jax.make_jaxpr(env.step)(one, STRAIGHT)
    double = DrivingEnv(cfg=EnvConfig(vehicles=8, x64=True))
    assert double.dtype == jnp.float64
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    with double.precision():
        shapes = jax.eval_shape(double._reset_batch, keys)  # noqa: SLF001
    assert _float_types(shapes[0].envs.world) == {"float64"}


@pytest.mark.slow  # its own batch: its step compiles anew (about a minute here)
def test_with_pool_refresh_0_ended_episodes_take_entries_and_the_pool_stays_as_drawn():
    envs = MayaVectorEnv(3, vehicles=8, max_steps=MAX_STEPS, pool_refresh=0)
    envs.reset(seed=2)
    state = envs._state  # noqa: SLF001
    ending = np.array([True, True, False])
    steps = np.where(ending, MAX_STEPS - 1, 3).astype(np.int32)
    envs._state = state._replace(envs=state.envs._replace(steps=steps))  # noqa: SLF001
    before = jax.tree.map(np.asarray, envs._state)  # noqa: SLF001
    obs, _, _, truncated, _ = envs.step(np.tile(STRAIGHT, (3, 1)))
    after = jax.tree.map(np.asarray, envs._state)  # noqa: SLF001
    np.testing.assert_array_equal(truncated, ending)
    taken = (before.cursor + np.arange(2)) % 16
    np.testing.assert_array_equal(obs["ego"][ending], before.pool_obs["ego"][taken])
    for drawn, kept in zip(jax.tree.leaves(before.pool), jax.tree.leaves(after.pool), strict=True):
        np.testing.assert_array_equal(drawn, kept)
    assert int(after.cursor) == (before.cursor + 2) % 16
    envs.close()


@pytest.mark.slow  # 33 s here with a cold compilation cache (placing the egos compiles)
def test_progress_runs_on_across_the_joint_onto_the_exit_ramp(envs):
    """An ego on the deceleration lane drives on onto the exit ramp, a road of its own whose
    stations start again at 0: its progress is measured on the station that runs on across
    the joint, as the CPU environment's, not the jump back (it read -798 m, a reward of -266)."""
    import jax.numpy as jnp

    from maya_mj.sim import EGO_SLOT

    batch = envs.unwrapped
    envs.reset(seed=5)
    world = batch.env.world
    m, decel = world.map, world.lane_ids.index("east_decel")

    def onto_the_exit(ws):
        n = ws.vehicles.active.shape[0]
        lane = ws.vehicles.lane.at[EGO_SLOT].set(decel)
        s = ws.vehicles.s.at[EGO_SLOT].set(790.0)
        speed = ws.vehicles.speed.at[EGO_SLOT].set(20.0)
        body, drive, (x, y, yaw) = world._place(m, ws, jnp.arange(n) == EGO_SLOT, lane, s, speed)
        v = ws.vehicles._replace(lane=lane, s=s, speed=speed, x=x, y=y, yaw=yaw,
                                 d=ws.vehicles.d.at[EGO_SLOT].set(0.0))  # fmt: skip
        return ws._replace(body=body, drive=drive, vehicles=v)

    envs_now = batch._state.envs
    with batch.env.precision():  # the state in the environment's precision
        placed = envs_now._replace(
            world=jax.vmap(onto_the_exit)(envs_now.world), station=jnp.full(NUM_ENVS, 790.0)
        )
    batch._state = batch._state._replace(envs=placed)
    progress, lanes = [], []
    for _ in range(8):
        _, _, _, _, info = envs.step(np.tile(STRAIGHT, (NUM_ENVS, 1)))
        progress.append(info["progress"])
        lanes.append(np.asarray(batch._state.envs.world.vehicles.lane[:, EGO_SLOT]))
    assert (np.array(lanes) == world.lane_ids.index("ramp_out")).any(), "no ego reached the ramp"
    assert (np.array(progress) > -1.0).all(), progress
