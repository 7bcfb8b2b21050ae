"""bench/chassis_engines.py sets the same body and wrench on each engine: the closed form
and ``mjx.step`` move body 0 alike (MuJoCo Warp runs only where it is installed)."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from repository import ROOT

pytest.importorskip("jax")
_spec = importlib.util.spec_from_file_location(
    "chassis_engines", ROOT / "bench" / "chassis_engines.py"
)
chassis_engines = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(chassis_engines)


def test_the_engines_move_the_body_alike():
    rows = {e: chassis_engines.measure(e, 4, 40, 10) for e in ("diagonal", "sparse")}
    for row in rows.values():
        assert row["steps"] == 50  # the untimed first chunk and four timed ones
        assert row["body_steps_per_s"] > 0
    diagonal, sparse = (np.asarray(rows[e]["qpos_body0"]) for e in ("diagonal", "sparse"))
    # 0.25 s from 20 m/s under a push and a yaw torque: it has moved and turned.
    assert diagonal[0] > 5.0 and abs(diagonal[6]) > 1e-3
    np.testing.assert_allclose(diagonal, sparse, atol=1e-4)
