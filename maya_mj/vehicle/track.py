"""Test tracks: a large flat pad, optionally tilted into a uniform slope, with vehicles on it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco

from maya_mj.vehicle.fleet import Fleet
from maya_mj.vehicle.mjcf import ROAD_GROUP, VEHICLE_CONTYPE, add_vehicle
from maya_mj.vehicle.multibody import WHEEL_CONTYPE, add_drivable_vehicle
from maya_mj.vehicle.multibody_fleet import MultibodyFleet
from maya_mj.vehicle.params import DrivingConditions, VehicleParams

PAD_HALF_SIZE = 5000.0
# What touches the pad: MuJoCo's default geoms, the multibody tyres, and the vehicles'
# bodies, so that one rolled over lies on it (the suspension rays carry an upright one; the
# traffic's roads leave the bodies out, four box-road pairs a vehicle the solver skips).
PAD_CONAFFINITY = 1 | WHEEL_CONTYPE | VEHICLE_CONTYPE
# The multibody vehicles step at 2 ms, the step their contacts were tuned at.
MULTIBODY_TIMESTEP = 0.002


def track_spec(
    vehicles: Sequence[tuple[str, VehicleParams]],
    grade: float = 0.0,
    spacing: float = 12.0,
    timestep: float = 0.005,
    bumps: Sequence[tuple[float, float, float]] = (),
) -> mujoco.MjSpec:
    """A pad rising along +x at ``grade`` (rise over run), vehicles side by side facing +x.

    ``bumps`` adds road-surface boxes across the pad, each ``(x, height, length)`` in metres.
    The vehicles are the slip model's or, where their ``model`` is ``mjcf``, the multibody
    ones, whose tyres touch the pad through MuJoCo's contacts.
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
        conaffinity=PAD_CONAFFINITY,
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
            conaffinity=PAD_CONAFFINITY,
        )
    for k, (name, params) in enumerate(vehicles):
        add = add_drivable_vehicle if params.model == "mjcf" else add_vehicle
        body = add(spec, params, name, pos=(0.0, k * spacing, 0.0))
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
    timestep: float | None = None,
    bumps: Sequence[tuple[float, float, float]] = (),
) -> Fleet | MultibodyFleet:
    """Compile a test track and wrap its vehicles in a :class:`Fleet` (the slip model, 5 ms
    steps unless ``timestep`` says otherwise) or, where they are ``model: mjcf``, a
    :class:`MultibodyFleet` (2 ms). One track holds vehicles of one model."""
    models = {p.model for _, p in vehicles}
    if len(models) > 1:
        raise ValueError(f"test track: vehicles of one model at a time, not {sorted(models)}")
    multibody = models == {"mjcf"}
    step = timestep if timestep is not None else (MULTIBODY_TIMESTEP if multibody else 0.005)
    model = track_spec(vehicles, grade=grade, timestep=step, bumps=bumps).compile()
    if multibody:
        return MultibodyFleet(model, vehicles, conditions)
    return Fleet(model, vehicles, conditions)
