"""The MJX rollout shares its worlds out over every device JAX sees: on CPU JAX with four
virtual devices, the worlds are split among them and step exactly as on one device."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from repository import ROOT

pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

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


@pytest.mark.slow
def test_four_devices_share_the_worlds_and_step_them_as_one_device_does():
    environ = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "XLA_"))}
    environ |= {"JAX_PLATFORMS": "cpu", "XLA_FLAGS": "--xla_force_host_platform_device_count=4"}
    run = subprocess.run(
        [sys.executable, "-c", PROBE], cwd=ROOT, env=environ,
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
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
