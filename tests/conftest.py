"""Shared fixtures: vehicle parameter sets and cached manoeuvre results."""

from __future__ import annotations

import functools
import os

# The tests render offscreen (cameras, the chase view), on machines without a display; MuJoCo
# reads the choice when it is first imported, which the imports below do.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import pytest

from maya_mj.vehicle.params import DrivingConditions, VehicleParams, load_vehicle
from maya_mj.vehicle.testdrive import run_maneuver


@functools.cache
def figures(vehicle: str, maneuver: str, traction: float = 0.5) -> dict:
    """A manoeuvre's figures, run once per session for each (vehicle, manoeuvre, traction)."""
    result, _ = run_maneuver(maneuver, load_vehicle(vehicle), DrivingConditions(traction=traction))
    return result


@pytest.fixture(scope="session")
def car() -> VehicleParams:
    return load_vehicle("car")


@pytest.fixture(scope="session")
def data_root(tmp_path_factory) -> str:
    """Where the tiny seer datasets of ``seer_data.tiny_dataset`` go, shared by the session."""
    return str(tmp_path_factory.mktemp("seer_data"))
