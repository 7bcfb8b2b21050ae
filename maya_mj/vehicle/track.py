"""Test tracks: a large flat pad, optionally tilted into a uniform slope, with vehicles on it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco

from maya_mj.vehicle.fleet import Fleet
from maya_mj.vehicle.mjcf import ROAD_GROUP, add_vehicle
from maya_mj.vehicle.params import DrivingConditions, VehicleParams

PAD_HALF_SIZE = 5000.0


def track_spec(
    vehicles: Sequence[tuple[str, VehicleParams]],
    grade: float = 0.0,
    spacing: float = 12.0,
    timestep: float = 0.005,
    bumps: Sequence[tuple[float, float, float]] = (),
) -> mujoco.MjSpec:
    """A pad rising along +x at ``grade`` (rise over run), vehicles side by side facing +x.

    ``bumps`` adds road-surface boxes across the pad, each ``(x, height, length)`` in metres.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "test_track"
    spec.option.timestep = timestep
    pitch = math.atan(grade)
    spec.worldbody.add_geom(
        name="pad",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[PAD_HALF_SIZE, PAD_HALF_SIZE, 1.0],
        # A rotation about -y lifts +x.
        quat=[math.cos(pitch / 2), 0.0, -math.sin(pitch / 2), 0.0],
        rgba=[0.3, 0.3, 0.32, 1.0],
        group=ROAD_GROUP,
    )
    spec.worldbody.add_light(pos=[0, 0, 50], dir=[0, 0, -1])
    for k, (x, height, length) in enumerate(bumps):
        spec.worldbody.add_geom(
            name=f"bump{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[length / 2, PAD_HALF_SIZE / 10, height / 2],
            pos=[x, 0, height / 2],
            rgba=[0.8, 0.7, 0.1, 1.0],
            group=ROAD_GROUP,
        )
    for k, (name, params) in enumerate(vehicles):
        body = add_vehicle(spec, params, name, pos=(0.0, k * spacing, 0.0))
        if grade:
            # Stand the vehicle on the slope: pitched with it, its centre of mass above it.
            body.quat = [math.cos(pitch / 2), 0.0, -math.sin(pitch / 2), 0.0]
            h = params.chassis.com_height
            body.pos = [-h * math.sin(pitch), k * spacing, h * math.cos(pitch)]
    return spec


def track_fleet(
    vehicles: Sequence[tuple[str, VehicleParams]],
    grade: float = 0.0,
    conditions: DrivingConditions | None = None,
    timestep: float = 0.005,
    bumps: Sequence[tuple[float, float, float]] = (),
) -> Fleet:
    """Compile a test track and wrap its vehicles in a :class:`Fleet`."""
    model = track_spec(vehicles, grade=grade, timestep=timestep, bumps=bumps).compile()
    return Fleet(model, vehicles, conditions)
