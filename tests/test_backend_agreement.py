"""The CPU and MJX (CPU JAX) backends make the same traffic, on the highway with its ramps'
and in the town with its lights and junctions: speeds, lane changes, headways, the intent
mix, the ramp entries and exits and the turns agree in distribution over two dozen seeds.
Their random streams differ, so single trajectories do not: the bounds are on the traffic's
distributions, which a planner rule changed in one backend alone would move."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

from maya_mj.backends.agreement import cpu_readouts, mjx_readouts, samples  # noqa: E402
from maya_mj.record.schema import INTENT_NAMES  # noqa: E402

# Enough traffic for the rarer parts: with the ramps, a dozen 40 s episodes drew on MJX half
# the CPU's vehicles bound for the exit by chance, and their car following with them.
SEEDS, SECONDS, VEHICLES, WARMUP = list(range(24)), 60.0, 20, 10.0


@pytest.fixture(scope="module")
def both():
    mjx = samples(mjx_readouts(SEEDS, SECONDS, VEHICLES, WARMUP))
    cpu = samples(cpu_readouts(SEEDS, SECONDS, VEHICLES, WARMUP))
    return cpu, mjx


@pytest.fixture(scope="module")
def town():
    """The default town, 24 vehicles (48 seeds of bench/mjx_equivalence.py --scene urban:
    every KS p above 0.05, car following's share 0.129 against 0.119 the lowest, p 0.06)."""
    run = (SEEDS, SECONDS, 24, WARMUP, False, "urban")
    return samples(cpu_readouts(*run), "urban"), samples(mjx_readouts(*run), "urban")


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["both", "town"])
def test_speeds_and_headways_agree(scene, request):
    cpu, mjx = request.getfixturevalue(scene)
    assert len(cpu.mean_speed) > 200 and len(mjx.mean_speed) > 200
    assert abs(np.mean(cpu.mean_speed) - np.mean(mjx.mean_speed)) < 1.0
    assert abs(np.std(cpu.mean_speed) - np.std(mjx.mean_speed)) < 1.0
    for q in (10, 50, 90):
        a, b = np.percentile(cpu.headway_s, q), np.percentile(mjx.headway_s, q)
        assert abs(a - b) < 0.15 * a + 0.1, (q, a, b)


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["both", "town"])
def test_lane_changes_and_the_intent_mix_agree(scene, request):
    cpu, mjx = request.getfixturevalue(scene)
    assert len(cpu.lane_change_s) > 50 and len(mjx.lane_change_s) > 50
    assert abs(np.median(cpu.lane_change_s) - np.median(mjx.lane_change_s)) < 0.4
    rate_cpu, rate_mjx = np.mean(cpu.lane_changes_per_hour), np.mean(mjx.lane_changes_per_hour)
    assert 0.75 < rate_mjx / rate_cpu < 1.33, (rate_cpu, rate_mjx)
    for name in INTENT_NAMES:
        a, b = np.mean(cpu.shares[name]), np.mean(mjx.shares[name])
        assert abs(a - b) < 0.02 + 0.15 * max(a, b), (name, a, b)


@pytest.mark.slow
def test_the_ramps_traffic_agrees(both):
    """As many vehicles come in by the entrance ramp and leave by the exit on either
    backend: shares of some 1,300 vehicles each, within three standard errors of their
    difference. Few leave by the exit (a few in a thousand), since a change into the
    deceleration lane needs room for the longest lane change ahead in it."""
    cpu, mjx = both
    for part in ("by_ramp", "by_exit"):
        a, b = getattr(cpu, part) / cpu.vehicles, getattr(mjx, part) / mjx.vehicles
        pooled = (getattr(cpu, part) + getattr(mjx, part)) / (cpu.vehicles + mjx.vehicles)
        error = np.sqrt(pooled * (1 - pooled) * (1 / cpu.vehicles + 1 / mjx.vehicles))
        assert a > 0 and b > 0 and abs(a - b) < 3 * error, (part, a, b)
    assert cpu.by_ramp / cpu.vehicles > 0.05
    # The merges cross into the carriageway at the same places along the lane (100 seeds
    # of bench/mjx_equivalence.py: medians and means within 1 m, KS p 0.84).
    assert len(cpu.merge_x) > 80 and len(mjx.merge_x) > 80
    assert abs(np.median(cpu.merge_x) - np.median(mjx.merge_x)) < 10.0
    assert abs(np.mean(cpu.merge_x) - np.mean(mjx.merge_x)) < 15.0


@pytest.mark.slow
def test_the_towns_turns_agree(town):
    """As many quarter turns each way a vehicle-hour: the movements drivers pick, the turn
    lanes they reach in time and the U-turns at the streets' ends."""
    cpu, mjx = town
    for side in ("left_turns_per_hour", "right_turns_per_hour"):
        a, b = np.mean(getattr(cpu, side)), np.mean(getattr(mjx, side))
        assert a > 10 and 0.8 < b / a < 1.25, (side, a, b)
