"""The CPU and MJX (CPU JAX) backends make the same highway traffic: speeds, lane changes,
headways and the intent mix agree in distribution over a dozen seeds. Their random streams
differ, so single trajectories do not: the bounds are on the traffic's distributions, which
a planner rule changed in one backend alone would move."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

from maya_mj.backends.agreement import cpu_readouts, mjx_readouts, samples  # noqa: E402
from maya_mj.record.schema import INTENT_NAMES  # noqa: E402

SEEDS, SECONDS, VEHICLES, WARMUP = list(range(12)), 40.0, 20, 10.0


@pytest.fixture(scope="module")
def both():
    mjx = samples(mjx_readouts(SEEDS, SECONDS, VEHICLES, WARMUP))
    cpu = samples(cpu_readouts(SEEDS, SECONDS, VEHICLES, WARMUP))
    return cpu, mjx


@pytest.mark.slow
def test_speeds_and_headways_agree(both):
    cpu, mjx = both
    assert len(cpu.mean_speed) > 200 and len(mjx.mean_speed) > 200
    assert abs(np.mean(cpu.mean_speed) - np.mean(mjx.mean_speed)) < 1.0
    assert abs(np.std(cpu.mean_speed) - np.std(mjx.mean_speed)) < 1.0
    for q in (10, 50, 90):
        a, b = np.percentile(cpu.headway_s, q), np.percentile(mjx.headway_s, q)
        assert abs(a - b) < 0.15 * a + 0.1, (q, a, b)


@pytest.mark.slow
def test_lane_changes_and_the_intent_mix_agree(both):
    cpu, mjx = both
    assert len(cpu.lane_change_s) > 50 and len(mjx.lane_change_s) > 50
    assert abs(np.median(cpu.lane_change_s) - np.median(mjx.lane_change_s)) < 0.4
    rate_cpu, rate_mjx = np.mean(cpu.lane_changes_per_hour), np.mean(mjx.lane_changes_per_hour)
    assert 0.75 < rate_mjx / rate_cpu < 1.33, (rate_cpu, rate_mjx)
    for name in INTENT_NAMES:
        a, b = np.mean(cpu.shares[name]), np.mean(mjx.shares[name])
        assert abs(a - b) < 0.02 + 0.15 * max(a, b), (name, a, b)
