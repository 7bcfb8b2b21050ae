"""The MJX rollout and the RL batch share their worlds out over every device JAX sees: on
CPU JAX with four virtual devices, the worlds are split among them and step exactly as on
one device."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from repository import ROOT

jax = pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

from maya_mj.backends.mjx.rl import DrivingEnv  # noqa: E402
from maya_mj.backends.mjx.world import _world_groups  # noqa: E402

PROBE = """
import json
import jax
import numpy as np
from maya_mj.backends.mjx.world import World, WorldConfig, rollout, world_sharding
from maya_mj.world.highway import HighwayConfig, build_highway

world = World(build_highway(HighwayConfig()), WorldConfig(vehicles=6))
seeds, capacity = np.array([3, 4, 5, 6, 7]), np.array([6, 4, 6, 5, 6])
placed = jax.device_put(world.init_many(seeds[:4], capacity=capacity[:4]), world_sharding())

def frames(devices):
    chunks = list(rollout(world, seeds, 4.0, 10, capacity=capacity, devices=devices))
    return {k: np.concatenate([c[k] for _, c in chunks]) for k in chunks[0][1]}

one, four = frames(jax.devices()[:1]), frames(None)
print(json.dumps({
    "devices": len(jax.devices()),
    "state_devices": len(placed.vehicles.s.sharding.device_set),
    "shard_rows": sorted({s.data.shape[0] for s in placed.vehicles.s.addressable_shards}),
    "shape": list(four["x"].shape),
    "moved": float(np.nanmax(np.abs(four["x"][-1] - four["x"][0]))),
    "fields_equal": all(np.array_equal(one[k], four[k], equal_nan=True) for k in one),
    "worst_x": float(np.nanmax(np.abs(one["x"] - four["x"]))),
}))
"""


def _four_devices(probe: str) -> dict:
    environ = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_"))}
    environ |= {"JAX_PLATFORMS": "cpu", "XLA_FLAGS": "--xla_force_host_platform_device_count=4"}
    run = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, env=environ,
        capture_output=True, text=True, timeout=1200,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_four_devices_share_the_worlds_and_step_them_as_one_device_does():
    out = _four_devices(PROBE)
    assert out["devices"] == 4
    assert out["state_devices"] == 4 and out["shard_rows"] == [1], "a world on each device"
    # Five worlds on four devices: padded to eight, the three copies left out.
    assert out["shape"][1] == 5 and out["shape"][0] == 20
    assert out["moved"] > 10.0, "the traffic drove"
    assert out["fields_equal"], f"the frames differ from one device's: {out}"


def test_each_call_is_padded_to_a_multiple_of_the_devices():
    groups = _world_groups(5, 4, None)
    assert [(g.tolist(), n) for g, n in groups] == [([0, 1, 2, 3, 4, 4, 4, 4], 5)]
    groups = _world_groups(70, 2, 64)  # CPU JAX: at most 32 worlds a device and call
    assert [len(g) for g, _ in groups] == [36, 36] and [n for _, n in groups] == [35, 35]
    assert sorted(set().union(*(set(g.tolist()) for g, _ in groups))) == list(range(70))
    assert _world_groups(3, 1, None)[0][0].tolist() == [0, 1, 2]


RL_PROBE = """
import json
import jax
import jax.numpy as jnp
import numpy as np
from maya_mj.backends.mjx.rl import DrivingEnv, EnvConfig

cfg = EnvConfig(vehicles=6, max_steps=4)
keys = jax.random.split(jax.random.PRNGKey(0), 8)
actions = np.tile(np.array([0.3, 0, 0, 0.01, 0, 0]), (8, 1))
out = {}
for name, devices in (("one", jax.devices()[:1]), ("four", None)):
    env = DrivingEnv(cfg=cfg, devices=devices)
    batch, obs = env.reset_batch(keys)
    rows = [obs["ego"]]
    for k in range(6):  # past max_steps: ended episodes take the pool's entries
        if k == 2:  # edited outside, as a training loop may: copied, a counter replaced
            batch = jax.tree.map(jnp.copy, batch)._replace(clock=jnp.int32(int(batch.clock)))
        batch, obs, reward, _, _, info = env.step_batch(batch, actions)
        rows += [obs["ego"], reward[:, None], info["final_obs"]["ego"]]
    out[name] = np.concatenate([np.asarray(r).reshape(8, -1) for r in rows], axis=1)
    s, pool = batch.envs.world.vehicles.s, batch.pool.world.vehicles.s
    out[name + "_rows"] = sorted({shard.data.shape[0] for shard in s.addressable_shards})
    out[name + "_pool_rows"] = sorted({shard.data.shape[0] for shard in pool.addressable_shards})
    out[name + "_devices"] = len(s.sharding.device_set)
    out[name + "_whole"] = bool(batch.clock.sharding.is_fully_replicated)
    out[name + "_compiled"] = env.batch_functions(8).step._cache_size()
print(json.dumps({
    "devices": [out["one_devices"], out["four_devices"]],
    "rows": out["four_rows"], "pool_rows": out["four_pool_rows"],
    "counters_whole": out["four_whole"],
    "compiled": [out["one_compiled"], out["four_compiled"]],
    "equal": bool(np.array_equal(out["one"], out["four"])),
    "worst": float(np.abs(out["one"] - out["four"]).max()),
}))
"""


@pytest.mark.slow  # three compilations of the RL step, one of them sharded (minutes here)
def test_four_devices_share_the_rl_batch_and_step_it_as_one_device_does():
    """Eight environments on four devices, two each, through resets, steps and the pool's
    renewal of ended episodes: the observations, rewards and final observations are one
    device's to the bit, the batch stays split over the four, and a batch copied and
    edited outside the step is put back where the step takes it, not compiled for anew."""
    out = _four_devices(RL_PROBE)
    assert out["devices"] == [1, 4]
    # Split, not copied: two environments and four of the pool's 16 entries a device.
    assert out["rows"] == [2] and out["pool_rows"] == [4] and out["counters_whole"], out
    assert out["compiled"] == [1, 1], "a batch edited outside compiled the step anew"
    assert out["equal"], out


def test_a_batch_takes_as_many_devices_as_share_it_equally():
    env = DrivingEnv.__new__(DrivingEnv)  # the rule alone: no world to build
    env.devices = ["a", "b", "c", "d"]
    assert env.batch_devices(8) == ["a", "b", "c", "d"]
    assert env.batch_devices(6) == ["a", "b", "c"]
    assert env.batch_devices(7) == ["a"]
    assert env.batch_devices(4096) == ["a", "b", "c", "d"]


def test_devices_are_one_at_least_each_at_most_once():
    device = jax.devices()[0]
    for devices in ([], [device, device]):
        with pytest.raises(ValueError, match="one device at least, each at most once"):
            DrivingEnv(devices=devices)
