"""The CPU backend of the vehicle physics: many vehicles in one MjModel, stepped together.

Each physics step is ``mj_step1`` (kinematics and collisions), the shared element kernels
(:func:`maya_mj.vehicle.dynamics.make_vehicle_step` on numba scalar math: wheel rays, tires,
powertrain), looped over vehicles and wheels, reading ``mjData`` and writing the chassis
wrenches as their free joints' generalized forces into ``qfrc_applied``, then
``mj_step2``. The loop over substeps runs in compiled code that calls MuJoCo's C API
directly, so Python is entered once per :meth:`Fleet.step`, not per step.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import llvmlite.binding
import mujoco
import numba
import numpy as np

from maya_mj.numba_cache import cached_by_sources
from maya_mj.typed_call import TypedCall
from maya_mj.vehicle import dynamics, scalar_math
from maya_mj.vehicle.dynamics import (
    GRAVITY,
    MAGIC_FORMULA_FIELDS,
    Conditions,
    Controls,
    DriveState,
    Kinematics,
    RoadSurfaces,
    Telemetry,
    VehicleArrays,
    make_vehicle_step,
    tyre_curve_table,
)
from maya_mj.vehicle.mjcf import ROAD_GROUP
from maya_mj.vehicle.params import DrivingConditions, VehicleParams

# numba checks only a function's own file before reusing its cache: ``run_substeps`` would
# keep an old kernel inlined after an edit of ``dynamics.py`` without a folder per digest.
_physics_cache = functools.partial(
    cached_by_sources, __file__, dynamics.__file__, scalar_math.__file__
)


# How numba compiles the physics. ``error_model="numpy"`` lets a float division by zero give
# inf or nan, as it does in numpy and JAX, instead of a branch per division that raises
# ZeroDivisionError; the fast-math subset lets LLVM fuse multiply-adds and turn divisions
# by one value into multiplications. It leaves out "nnan" and "ninf", so the NaN guards
# still compile. Together they take about 15 % off the force kernels (BENCHMARKS).
_COMPILE = {"cache": True, "error_model": "numpy", "fastmath": {"contract", "arcp", "nsz"}}


def _cached(function):
    """Compile a driver of the kernels: cached, and without numba's reference counting.

    The drivers allocate nothing, but with the runtime on, every read of an array out of
    the parameter tuples is an atomic incref/decref that numba's pruning leaves in the
    branchy kernels: hundreds per vehicle, which made them 15 times slower. ``_nrt=False``
    (numba's switch for code that never allocates) removes them; numba refuses to compile
    a driver that would allocate, so the switch cannot hide a leak.
    """
    with _physics_cache():
        return numba.njit(_nrt=False, **_COMPILE)(function)


with _physics_cache():
    kernels = make_vehicle_step(scalar_math, jit=numba.njit(inline="always", **_COMPILE))
_cast_ray = kernels.cast_ray
_suspension_compression = kernels.suspension_compression
_vehicle_drive = kernels.vehicle_drive
_wheel_angle = kernels.wheel_angle
_wheel_step = kernels.wheel_step
_aero_drag = kernels.aero_drag


def _mujoco_function(name: str) -> numba.types.ExternalFunction:
    """A MuJoCo C entry point taking (const mjModel*, mjData*), callable from numba.

    The library is loaded into the JIT's symbol table and the function is linked by name,
    so compiled callers stay cacheable. Pointers travel as uint64 (the same register on every
    64-bit ABI), so the whole substep loop runs in compiled code.
    """
    library = next(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    llvmlite.binding.load_library_permanently(str(library))
    return numba.types.ExternalFunction(
        name, numba.types.void(numba.types.uint64, numba.types.uint64)
    )


_mj_step1 = _mujoco_function("mj_step1")
_mj_step2 = _mujoco_function("mj_step2")

# MuJoCo's checks of the state in mj_step1 (position, velocity) and mj_step2 (acceleration):
# on a NaN, an inf or a value over 1e10 it warns and resets all of mjData to the model's
# initial pose, every vehicle with it, and steps on.
UNSTABLE_WARNINGS = {
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "position",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "velocity",
    int(mujoco.mjtWarning.mjWARN_BADQACC): "acceleration",
}
_UNSTABLE = tuple(UNSTABLE_WARNINGS)  # their indices in mjData's warnings
_UNSTABLE_INDEX = np.array(_UNSTABLE)

# Control name -> (lowest, highest) accepted value.
CONTROL_RANGES = {
    "throttle": (-1.0, 1.0),
    "brake": (0.0, 1.0),
    "handbrake": (0.0, 1.0),
    "steering": (-1.0, 1.0),
}


@_cached
def _gather_kinematics(xpos, xmat, qvel, body_id, dof_adr, kin):
    """Copy the chassis poses and velocities out of mjData into ``kin`` (preallocated)."""
    for i in range(body_id.shape[0]):
        b, a = body_id[i], dof_adr[i]
        for r in range(3):
            kin.position[i, r] = xpos[b, r]
            kin.velocity[i, r] = qvel[a + r]
            for c in range(3):
                kin.rotation[i, r, c] = xmat[b, 3 * r + c]
        # A free joint's angular velocity is in the body frame; the kernel wants the world's.
        for r in range(3):
            kin.angular_velocity[i, r] = (
                kin.rotation[i, r, 0] * qvel[a + 3]
                + kin.rotation[i, r, 1] * qvel[a + 4]
                + kin.rotation[i, r, 2] * qvel[a + 5]
            )


@_cached
def _apply_wrenches(wrench, xpos, xipos, xmat, body_id, dof_adr, qfrc_applied):
    """Each chassis' wrench (world force and torque at its centre of mass) as the generalized
    force on its free joint: the force on the translational degrees of freedom, and on the
    rotational ones (body axes) the torque about the body's origin. This is what MuJoCo makes
    of ``xfrc_applied`` (``mj_xfrcAccumulate``), without its Jacobian of each body over all
    degrees of freedom: that cost a tenth (9.7 %) of a 20-vehicle traffic tick's
    instructions (``bench/tick_instructions.py``)."""
    for i in range(body_id.shape[0]):
        b, a = body_id[i], dof_adr[i]
        fx, fy, fz = wrench[i, 0], wrench[i, 1], wrench[i, 2]
        rx, ry, rz = xipos[b, 0] - xpos[b, 0], xipos[b, 1] - xpos[b, 1], xipos[b, 2] - xpos[b, 2]
        moment = (
            wrench[i, 3] + (ry * fz - rz * fy),
            wrench[i, 4] + (rz * fx - rx * fz),
            wrench[i, 5] + (rx * fy - ry * fx),
        )
        qfrc_applied[a], qfrc_applied[a + 1], qfrc_applied[a + 2] = fx, fy, fz
        for c in range(3):  # the moment in the body's axes: R^T m
            qfrc_applied[a + 3 + c] = (
                xmat[b, c] * moment[0] + xmat[b, 3 + c] * moment[1] + xmat[b, 6 + c] * moment[2]
            )


def empty_kinematics(n: int) -> Kinematics:
    return Kinematics(np.zeros((n, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 3)))


def empty_telemetry(n: int) -> Telemetry:
    wheels = [np.zeros((n, 4)) for _ in range(8)]
    return Telemetry(
        *wheels[:5],
        np.zeros(n),
        *wheels[5:7],
        np.zeros((n, 4), dtype=np.bool_),
        np.zeros((n, 4), dtype=np.bool_),
    )


@_cached
def vehicle_step(kin, road, state, controls, p, curves, cond, dt, wrench, tel):
    """One step of the force kernels for every vehicle, in place (``curves``: the tyre curve
    table, :func:`pack_tyre_curves`).

    Updates ``state`` and ``tel`` (telemetry) and writes each chassis' force and torque
    about its centre of mass (world frame) into ``wrench`` (V, 6). Vehicle ``v``'s drive
    reads its wheels' speeds before they are stepped, and each wheel its axle partner's
    stroke of before the step (the anti-roll bar), so the order of updates is the pure
    kernels' own.
    """
    for v in range(kin.position.shape[0]):
        steer, left, right, gear, shift_timer, rpm, axle_torque = _vehicle_drive(
            v, kin, state, controls, p, dt
        )
        drag = _aero_drag(v, kin, p, cond)
        for r in range(3):
            wrench[v, r] = drag[r]
            wrench[v, 3 + r] = 0.0
        held_stroke = held_lateral = 0.0
        for w in range(4):
            angle = _wheel_angle(w, left, right)
            out = _wheel_step(
                v, w, kin, road, state, controls, p, curves, cond, dt, angle, axle_torque
            )
            state.wheel_speed[v, w] = out[0]
            state.forward_slip[v, w] = out[1]
            state.sideways_slip[v, w] = out[2]
            # Its axle partner (w ^ 1), next, reads this wheel's stroke and lateral force of
            # before the step: they are written once both have stepped.
            if w % 2 == 0:
                held_stroke, held_lateral = out[3], out[5]
            else:
                state.compression[v, w - 1] = held_stroke
                state.lateral_force[v, w - 1] = held_lateral
                state.compression[v, w] = out[3]
                state.lateral_force[v, w] = out[5]
            tel.wheel_angle[v, w] = state.wheel_angle[v, w]
            state.wheel_angle[v, w] = out[4]
            wrench[v, 0] += out[6]
            wrench[v, 1] += out[7]
            wrench[v, 2] += out[8]
            wrench[v, 3] += out[9]
            wrench[v, 4] += out[10]
            wrench[v, 5] += out[11]
            tel.normal_force[v, w] = out[12]
            tel.forward_force[v, w] = out[13]
            tel.sideways_force[v, w] = out[14]
            tel.drive_torque[v, w] = out[15]
            tel.forward_slip[v, w] = out[16]
            tel.sideways_slip[v, w] = out[17]
            tel.contact[v, w] = out[18]
            tel.skid[v, w] = out[19]
        state.steer[v] = steer
        state.gear[v] = gear
        state.shift_timer[v] = shift_timer
        tel.engine_rpm[v] = rpm


@_cached
def _unstable(warnings):
    """Whether MuJoCo has counted an unstable position, velocity or acceleration."""
    counted = 0
    for w in _UNSTABLE:
        counted += warnings[w]
    return counted > 0


@_cached
def run_substeps(
    substeps,
    model_ptr,
    data_ptr,
    xpos,
    xmat,
    xipos,
    qvel,
    qfrc_applied,
    body_id,
    dof_adr,
    kin,
    road,
    state,
    controls,
    params,
    curves,
    conditions,
    dt,
    wrench,
    telemetry,
    warnings,
):
    """``substeps`` physics steps: mj_step1, the force kernels on mjData's arrays, mj_step2.

    Returns the number of the step in which MuJoCo found the state unstable (and reset it),
    and stops there; -1 if none did. ``warnings`` is mjData's warning counts, the unstable
    ones zero on entry."""
    for k in range(substeps):
        _mj_step1(model_ptr, data_ptr)
        if _unstable(warnings):
            return k
        _gather_kinematics(xpos, xmat, qvel, body_id, dof_adr, kin)
        vehicle_step(kin, road, state, controls, params, curves, conditions, dt, wrench, telemetry)
        _apply_wrenches(wrench, xpos, xipos, xmat, body_id, dof_adr, qfrc_applied)
        _mj_step2(model_ptr, data_ptr)
        if _unstable(warnings):
            return k
    return -1


@_cached
def _pose_compression(kin, road, p, out):
    """Suspension compression of every wheel in the pose ``kin``, clamped to the travel."""
    for v in range(kin.position.shape[0]):
        rot = kin.rotation
        for w in range(4):
            mx, my, mz = p.mount_x[v, w], p.mount_y[v, w], p.mount_z[v]
            distance, _, _, _ = _cast_ray(
                kin.position[v, 0] + rot[v, 0, 0] * mx + rot[v, 0, 1] * my + rot[v, 0, 2] * mz,
                kin.position[v, 1] + rot[v, 1, 0] * mx + rot[v, 1, 1] * my + rot[v, 1, 2] * mz,
                kin.position[v, 2] + rot[v, 2, 0] * mx + rot[v, 2, 1] * my + rot[v, 2, 2] * mz,
                -rot[v, 0, 2],
                -rot[v, 1, 2],
                -rot[v, 2, 2],
                road,
            )
            compression = _suspension_compression(distance, p, v)
            out[v, w] = min(max(compression, 0.0), p.travel[v])


def road_surfaces(model: mujoco.MjModel, data: mujoco.MjData) -> RoadSurfaces:
    """The static planes and boxes of ``ROAD_GROUP``: what the suspension rays can hit."""
    kinds = (int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_BOX))
    ids = [
        g
        for g in range(model.ngeom)
        if model.geom_group[g] == ROAD_GROUP
        and model.geom_type[g] in kinds
        and model.body_weldid[model.geom_bodyid[g]] == 0
    ]
    if not ids:
        raise ValueError(
            f"the model has no road surface: no static plane or box in geom group {ROAD_GROUP}"
        )
    mujoco.mj_kinematics(model, data)
    index = np.asarray(ids)
    is_box = model.geom_type[index] == int(mujoco.mjtGeom.mjGEOM_BOX)
    half = model.geom_size[index].copy()
    half[~is_box, 2] = 0.0
    return RoadSurfaces(
        is_box=is_box,
        position=data.geom_xpos[index].copy(),
        rotation=data.geom_xmat[index].reshape(-1, 3, 3).copy(),
        half_size=half,
    )


def tyre_curve_shapes(
    vehicles: Sequence[VehicleParams],
) -> tuple[list[tuple[float, float]], np.ndarray]:
    """The distinct pure-slip curve shapes ``(C, E)`` of the vehicles' tyres, and each wheel's
    rows among them for its longitudinal and lateral curve, ``(V, 4, 2)``."""
    shapes: dict[tuple[float, float], int] = {}
    rows = np.zeros((len(vehicles), 4, 2), dtype=np.int64)
    for i, p in enumerate(vehicles):
        for w, tyre in enumerate((p.tire.front, p.tire.front, p.tire.rear, p.tire.rear)):
            for d, shape in enumerate(((tyre.p_cx1, tyre.p_ex1), (tyre.p_cy1, tyre.p_ey1))):
                rows[i, w, d] = shapes.setdefault((float(shape[0]), float(shape[1])), len(shapes))
    return list(shapes), rows


def pack_tyre_curves(vehicles: Sequence[VehicleParams]) -> np.ndarray:
    """The tyre curve table that :func:`pack_params`'s ``tyre_curve`` rows index."""
    return tyre_curve_table(tyre_curve_shapes(vehicles)[0])


def pack_params(vehicles: Sequence[VehicleParams]) -> VehicleArrays:
    """Stack the parameters of many vehicles into the kernel's arrays."""

    def row(values) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)

    n_points = max(len(p.powertrain.torque_curve) for p in vehicles)

    def curve_points(p: VehicleParams, axis: int) -> list[float]:
        points = [pt[axis] for pt in p.powertrain.torque_curve]
        # Pad by repeating the last point (+1 rpm) so that all curves share one shape.
        pad = [points[-1] + (k + 1 if axis == 0 else 0) for k in range(n_points - len(points))]
        return points + pad

    def curve(c) -> list[float]:
        return [c.extremum_slip, c.extremum_value, c.asymptote_slip, c.asymptote_value]

    def brakes(p: VehicleParams) -> list[float]:
        b = p.brakes.brake_torque
        return [b, b, b * p.brakes.rear_brake_ratio, b * p.brakes.rear_brake_ratio]

    def per_wheel(front, rear) -> list[float]:
        return [front, front, rear, rear]

    def roll_bars(p: VehicleParams) -> list[float]:
        # A bar of roll stiffness K on an axle of track t pushes each wheel with K / t² per
        # metre of difference between the two wheels' strokes.
        s, g = p.suspension, p.geometry
        return per_wheel(s.roll_stiffness_front / g.track_front**2,
                         s.roll_stiffness_rear / g.track_rear**2)  # fmt: skip

    def roll_transfer(p: VehicleParams) -> list[float]:
        # A lateral force to the left (positive) loads the right wheels (FR, RR).
        s, g = p.suspension, p.geometry
        front, rear = s.roll_centre_front / g.track_front, s.roll_centre_rear / g.track_rear
        return [-front, front, -rear, rear]

    def magic(p: VehicleParams) -> list[list[float]]:
        front = [getattr(p.tire.front, key) for key in MAGIC_FORMULA_FIELDS]
        rear = [getattr(p.tire.rear, key) for key in MAGIC_FORMULA_FIELDS]
        return per_wheel(front, rear)

    mounts = [p.wheel_mounts() for p in vehicles]
    return VehicleArrays(
        mount_x=row([[m[0] for m in ms] for ms in mounts]),
        mount_y=row([[m[1] for m in ms] for ms in mounts]),
        mount_z=row([p.suspension_top() for p in vehicles]),
        radius=row([p.wheels.radius for p in vehicles]),
        spin_inertia=row([p.wheel_spin_inertia for p in vehicles]),
        travel=row([p.suspension.travel for p in vehicles]),
        stiffness=row([p.suspension.stiffness for p in vehicles]),
        damping=row([p.suspension.damping for p in vehicles]),
        bump_stiffness=row([p.suspension.bump_stop_stiffness for p in vehicles]),
        bump_damping=row([p.suspension.bump_stop_damping for p in vehicles]),
        forward_curve=row([curve(p.tire.forward) for p in vehicles]),
        sideways_curve=row([curve(p.tire.sideways) for p in vehicles]),
        relaxation_length=row([p.tire.relaxation_length for p in vehicles]),
        deflection_damping=row([p.tire.deflection_damping for p in vehicles]),
        rolling_resistance=row([p.tire.rolling_resistance for p in vehicles]),
        load_sensitivity=row([p.tire.load_sensitivity for p in vehicles]),
        nominal_load=row([p.chassis.mass * GRAVITY / 4 for p in vehicles]),
        peak_torque=row([p.powertrain.peak_torque for p in vehicles]),
        torque_rpm=row([curve_points(p, 0) for p in vehicles]),
        torque_fraction=row([curve_points(p, 1) for p in vehicles]),
        idle_rpm=row([p.powertrain.idle_rpm for p in vehicles]),
        redline_rpm=row([p.powertrain.redline_rpm for p in vehicles]),
        launch_rpm=row([p.powertrain.launch_rpm for p in vehicles]),
        gear_ratios=row([p.powertrain.gear_ratios for p in vehicles]),
        reverse_ratio=row([p.powertrain.reverse_ratio for p in vehicles]),
        final_drive=row([p.powertrain.final_drive for p in vehicles]),
        efficiency=row([p.powertrain.efficiency for p in vehicles]),
        upshift_rpm=row([p.powertrain.upshift_rpm for p in vehicles]),
        downshift_rpm=row([p.powertrain.downshift_rpm for p in vehicles]),
        shift_time=row([p.powertrain.shift_time for p in vehicles]),
        drive_share=row([p.drive_shares() for p in vehicles]),
        engine_brake_torque=row([p.powertrain.engine_brake_torque for p in vehicles]),
        max_speed=row([p.powertrain.max_speed for p in vehicles]),
        brake_torque=row([brakes(p) for p in vehicles]),
        handbrake_torque=row(
            [[0, 0, p.brakes.handbrake_torque, p.brakes.handbrake_torque] for p in vehicles]
        ),
        steer_max=row([p.steering.max_angle for p in vehicles]),
        steer_rate=row([p.steering.max_rate for p in vehicles]),
        wheelbase=row([p.geometry.wheelbase for p in vehicles]),
        track_front=row([p.geometry.track_front for p in vehicles]),
        drag_area=row([p.chassis.drag_area for p in vehicles]),
        magic_formula=row([float(p.tire.model == "magic_formula") for p in vehicles]),
        magic=row([magic(p) for p in vehicles]),
        tyre_curve=tyre_curve_shapes(vehicles)[1],
        roll_bar=row([roll_bars(p) for p in vehicles]),
        steer_compliance=row([per_wheel(p.steering.compliance, 0.0) for p in vehicles]),
        caster_trail=row([per_wheel(p.steering.caster_trail, 0.0) for p in vehicles]),
        steer_lag=row([p.steering.lag for p in vehicles]),
        roll_transfer=row([roll_transfer(p) for p in vehicles]),
    )


def pack_conditions(conditions: DrivingConditions) -> Conditions:
    return Conditions(
        grip_scale=float(conditions.grip_scale),
        forward_slip_limit=float(conditions.forward_slip_limit),
        sideway_slip_limit=float(conditions.sideway_slip_limit),
        anti_lock_brakes=1.0 if conditions.anti_lock_brakes else 0.0,
        air_density=float(conditions.air_density),
    )


@dataclass(frozen=True)
class VehicleReadout:
    """What a vehicle reports at one instant: the paper's vehicle data, and more."""

    name: str
    position: tuple[float, float, float]  # centre of mass, world frame, m
    yaw: float  # rad, counter-clockwise from world x
    velocity: tuple[float, float, float]  # world frame, m/s
    speed: float  # m/s, along the chassis heading (negative when reversing)
    acceleration: tuple[float, float, float]  # world frame, m/s²
    yaw_rate: float  # rad/s
    roll: float  # rad, the body's lean to the right positive (about its heading)
    steer_angle: float  # rad, the bicycle model's road-wheel angle, positive to the left
    tire_angle: tuple[float, ...]  # road-wheel angles FL, FR, RL, RR, rad
    wheel_speed: tuple[float, ...]  # rad/s
    forward_slip: tuple[float, ...]
    sideways_slip: tuple[float, ...]
    normal_force: tuple[float, ...]  # N
    engine_rpm: float
    gear: int  # -1 reverse, 1..6
    skid: bool
    throttle: float
    brake: float
    handbrake: float
    steering: float
    signal_left: bool
    signal_right: bool


class ControlError(ValueError):
    """A control input is NaN, infinite or out of its range; the message names it."""


class PhysicsDiverged(FloatingPointError):
    """MuJoCo found a vehicle's state NaN, infinite or huge and reset the whole model: every
    figure after it would be of vehicles teleported back to their initial poses."""


class DrivenVehicles:
    """The driving interface that the slip model's :class:`Fleet` and the multibody vehicles'
    (:class:`maya_mj.vehicle.multibody_fleet.MultibodyFleet`) share: the vehicles by name
    or index, and their normalised controls, checked as they are set."""

    def _init_vehicles(
        self, vehicles: Sequence[tuple[str, VehicleParams]], conditions: DrivingConditions | None
    ) -> None:
        """Name the vehicles, keep their parameters and conditions, and zero their controls."""
        self.names = [name for name, _ in vehicles]
        self.params = [p for _, p in vehicles]
        self.conditions = conditions or DrivingConditions()
        self._index = {name: i for i, name in enumerate(self.names)}
        if len(self._index) != len(self.names):
            raise ValueError(f"vehicle names repeat: {self.names}")
        n = len(self.names)
        self.throttle = np.zeros(n)
        self.brake = np.zeros(n)
        self.handbrake = np.zeros(n)
        self.steering = np.zeros(n)
        self.signal_left = np.zeros(n, dtype=bool)
        self.signal_right = np.zeros(n, dtype=bool)

    def index(self, vehicle: int | str) -> int:
        if isinstance(vehicle, str):
            if vehicle not in self._index:
                raise KeyError(f"no vehicle named {vehicle!r}; have {self.names}")
            return self._index[vehicle]
        if not 0 <= vehicle < len(self.names):
            raise IndexError(f"vehicle index {vehicle} out of range 0..{len(self.names) - 1}")
        return vehicle

    # -- controls ------------------------------------------------------------------------
    def set_controls(
        self,
        vehicle: int | str,
        *,
        throttle: float | None = None,
        brake: float | None = None,
        handbrake: float | None = None,
        steering: float | None = None,
        signal_left: bool | None = None,
        signal_right: bool | None = None,
    ) -> None:
        """Set some of a vehicle's controls; the others keep their values.

        Raises :class:`ControlError` naming the vehicle, control and value for NaN, inf or
        out-of-range input, and then changes nothing.
        """
        i = self.index(vehicle)
        given = {"throttle": throttle, "brake": brake, "handbrake": handbrake, "steering": steering}
        checked = {}
        for key, value in given.items():
            if value is None:
                continue
            lo, hi = CONTROL_RANGES[key]
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = math.nan
            if not math.isfinite(number) or not lo <= number <= hi:
                raise ControlError(
                    f"vehicle {self.names[i]!r}: {key}={value!r} must be a finite number "
                    f"in [{lo:g}, {hi:g}]"
                )
            checked[key] = number
        for key, number in checked.items():
            getattr(self, key)[i] = number
        if signal_left is not None:
            self.signal_left[i] = bool(signal_left)
        if signal_right is not None:
            self.signal_right[i] = bool(signal_right)

    def controls(self) -> Controls:
        return Controls(self.throttle, self.brake, self.handbrake, self.steering)


class Fleet(DrivenVehicles):
    """Vehicles of any types in one compiled MuJoCo model, with their drive state.

    ``vehicles`` pairs each vehicle body's name in ``model`` with its parameters (the body
    must have been built by :func:`maya_mj.vehicle.mjcf.add_vehicle`).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        vehicles: Sequence[tuple[str, VehicleParams]],
        conditions: DrivingConditions | None = None,
    ) -> None:
        if not vehicles:
            raise ValueError("a fleet needs at least one vehicle")
        if model.opt.integrator not in (
            mujoco.mjtIntegrator.mjINT_EULER,
            mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        ):
            raise ValueError("the fleet steps with mj_step1/mj_step2, which RK4 does not allow")
        self.model = model
        self.data = mujoco.MjData(model)
        self._warnings = self.data.warning.number  # a view of mjData's warning counts
        multibody = [name for name, p in vehicles if p.model != "slip"]
        if multibody:
            raise ValueError(
                f"vehicles {multibody} are model=mjcf: the multibody vehicles run on the test "
                "track (maya_mj.vehicle.track.track_fleet, testdrive vehicle.model=mjcf); "
                "this fleet and the traffic run the slip model"
            )
        self._init_vehicles(vehicles, conditions)

        self.body_id = np.array([self._body(name) for name in self.names], dtype=np.int64)
        self.dof_adr = np.array(
            [model.jnt_dofadr[model.body_jntadr[b]] for b in self.body_id], dtype=np.int64
        )
        for name, b in zip(self.names, self.body_id, strict=True):
            # The wrenches go onto the chassis' free joint (_apply_wrenches).
            joint = model.body_jntadr[b]
            if model.body_jntnum[b] != 1 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
                raise ValueError(
                    f"vehicle body {name!r} must have one free joint, and only that: build it "
                    "with maya_mj.vehicle.mjcf.add_vehicle"
                )
        self.arrays = pack_params(self.params)
        self.tyre_curves = pack_tyre_curves(self.params)
        self.packed_conditions = pack_conditions(self.conditions)
        # The physics driver without numba's typing of its 80 arrays at every call (13.5
        # against 3.8 µs a call: maya_mj.typed_call), this fleet's own buffers remembered.
        self._run_substeps = TypedCall(run_substeps)
        self.reset()

    # -- set-up --------------------------------------------------------------------------
    def _body(self, name: str) -> int:
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            raise KeyError(f"vehicle body {name!r} is not in the model")
        return body

    def reset(self) -> None:
        """Back to the model's initial pose: wheels still, first gear, springs at their sag."""
        mujoco.mj_resetData(self.model, self.data)
        self.road = road_surfaces(self.model, self.data)
        self._reset_drive_state()

    def _reset_drive_state(self) -> None:
        n = len(self.names)
        self._kinematics = empty_kinematics(n)
        self._wrench = np.zeros((n, 6))
        self._telemetry = empty_telemetry(n)
        mujoco.mj_forward(self.model, self.data)
        compression = self._compression()
        self.state = DriveState(
            wheel_speed=np.zeros((n, 4)),
            forward_slip=np.zeros((n, 4)),
            sideways_slip=np.zeros((n, 4)),
            compression=compression,
            steer=np.zeros(n),
            gear=np.ones(n, dtype=np.int64),
            shift_timer=np.zeros(n),
            wheel_angle=np.zeros((n, 4)),
            lateral_force=np.zeros((n, 4)),
        )
        self.telemetry: Telemetry | None = None

    def place(
        self,
        vehicle: int | str,
        x: float,
        y: float,
        yaw: float,
        speed: float = 0.0,
        z: float | None = None,
    ) -> None:
        """Put a vehicle at (x, y) with heading ``yaw``, rolling at ``speed`` m/s."""
        i = self.index(vehicle)
        p = self.params[i]
        qadr = self.model.jnt_qposadr[self.model.body_jntadr[self.body_id[i]]]
        dadr = self.dof_adr[i]
        height = p.chassis.com_height if z is None else z
        self.data.qpos[qadr : qadr + 7] = [x, y, height, math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
        self.data.qvel[dadr : dadr + 6] = [speed * math.cos(yaw), speed * math.sin(yaw), 0, 0, 0, 0]
        self.state.wheel_speed[i] = speed / p.wheels.radius
        self.state.forward_slip[i] = 0.0
        self.state.sideways_slip[i] = 0.0
        self.state.wheel_angle[i] = 0.0
        self.state.lateral_force[i] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.state.compression[i] = self._compression()[i]

    def _compression(self) -> np.ndarray:
        """Suspension compression of every wheel in the current pose, clamped to the travel."""
        d = self.data
        _gather_kinematics(d.xpos, d.xmat, d.qvel, self.body_id, self.dof_adr, self._kinematics)
        compression = np.zeros((len(self.names), 4))
        _pose_compression(self._kinematics, self.road, self.arrays, compression)
        return compression

    # -- stepping ------------------------------------------------------------------------
    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def step(self, substeps: int = 1) -> None:
        """Advance ``substeps`` physics steps with the current controls."""
        if substeps < 1:
            return
        d = self.data
        start, warnings = d.time, self._warnings
        warnings[_UNSTABLE_INDEX] = 0
        unstable_at = self._run_substeps(
            substeps,
            self.model._address,
            d._address,
            d.xpos,
            d.xmat,
            d.xipos,
            d.qvel,
            d.qfrc_applied,
            self.body_id,
            self.dof_adr,
            self._kinematics,
            self.road,
            self.state,
            self.controls(),
            self.arrays,
            self.tyre_curves,
            self.packed_conditions,
            self.timestep,
            self._wrench,
            self._telemetry,
            warnings,
        )
        self.telemetry = self._telemetry
        if unstable_at >= 0:
            self._diverged(start + unstable_at * self.timestep)

    def _diverged(self, time: float) -> None:
        """Raise :class:`PhysicsDiverged`, naming what went bad and the vehicle it was in."""
        d = self.data
        kind = next(w for w in UNSTABLE_WARNINGS if d.warning[w].number)
        dof = int(d.warning[kind].lastinfo)
        owner = [i for i, a in enumerate(self.dof_adr) if a <= dof < a + 6]
        where = f"vehicle {self.names[owner[0]]!r}" if owner else f"degree of freedom {dof}"
        raise PhysicsDiverged(
            f"physics diverged at t={time:.3f} s: {where} reached a NaN, infinite or huge "
            f"{UNSTABLE_WARNINGS[kind]}, and MuJoCo reset every vehicle to its initial pose; "
            "reset the fleet before stepping it again"
        )

    # -- readout -------------------------------------------------------------------------
    def readout(self, vehicle: int | str) -> VehicleReadout:
        i = self.index(vehicle)
        d, b, a = self.data, self.body_id[i], self.dof_adr[i]
        xmat = d.xmat[b].reshape(3, 3)
        velocity = d.qvel[a : a + 3]
        tel = self.telemetry
        s = self.state

        def wheels(values: np.ndarray) -> tuple[float, ...]:
            return tuple(float(v) for v in values[i])

        yaw_rate = float((xmat @ d.qvel[a + 3 : a + 6])[2])
        return VehicleReadout(
            name=self.names[i],
            position=tuple(float(v) for v in d.xpos[b]),
            yaw=math.atan2(xmat[1, 0], xmat[0, 0]),
            velocity=tuple(float(v) for v in velocity),
            speed=float(velocity @ xmat[:, 0]),
            acceleration=tuple(float(v) for v in d.qacc[a : a + 3]),
            yaw_rate=yaw_rate,
            roll=math.atan2(xmat[2, 1], xmat[2, 2]),
            steer_angle=float(s.steer[i]),
            tire_angle=wheels(tel.wheel_angle) if tel else (0.0,) * 4,
            wheel_speed=wheels(s.wheel_speed),
            forward_slip=wheels(tel.forward_slip) if tel else (0.0,) * 4,
            sideways_slip=wheels(tel.sideways_slip) if tel else (0.0,) * 4,
            normal_force=wheels(tel.normal_force) if tel else (0.0,) * 4,
            engine_rpm=float(tel.engine_rpm[i]) if tel else self.params[i].powertrain.idle_rpm,
            gear=int(s.gear[i]),
            skid=bool(tel.skid[i].any()) if tel else False,
            throttle=float(self.throttle[i]),
            brake=float(self.brake[i]),
            handbrake=float(self.handbrake[i]),
            steering=float(self.steering[i]),
            signal_left=bool(self.signal_left[i]),
            signal_right=bool(self.signal_right[i]),
        )
