"""PID control that tracks the planner's path and speed: steering, throttle and brake."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from maya_mj.traffic.kernels import CPU, ENVELOPE_STEP
from maya_mj.vehicle.params import VehicleParams

GRAVITY = 9.81
AIR_DENSITY = 1.225  # kg/m³, as in DrivingConditions


@dataclass
class PIDGains:
    kp: float
    ki: float
    kd: float
    integral_limit: float = 1.0


# A controller's state, one row of floats (:attr:`VehicleController.memory`): the steering
# PID's integral, previous error and whether it has one, the speed PID's three, and the
# reference speed and whether it has one. A traffic world keeps its controllers' rows in
# one array, which :mod:`maya_mj.traffic.tracking` steps in one compiled call.
STEER_STATE, SPEED_STATE, REFERENCE_STATE = slice(0, 3), slice(3, 6), slice(6, 8)
MEMORY = 8


@dataclass
class PID:
    """A PID with a clamped integral (anti wind-up) and the derivative on the error.

    Its state is ``state``, three floats (integral, previous error, whether there is one),
    by default its own; a :class:`VehicleController` gives it a view of its memory.
    """

    gains: PIDGains
    state: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def integral(self) -> float:
        return float(self.state[0])

    @integral.setter
    def integral(self, value: float) -> None:
        self.state[0] = value

    @property
    def previous(self) -> float | None:
        return float(self.state[1]) if self.state[2] else None

    @previous.setter
    def previous(self, value: float | None) -> None:
        self.state[1], self.state[2] = (0.0, 0.0) if value is None else (value, 1.0)

    def reset(self) -> None:
        self.state[:] = 0.0

    def __call__(self, error: float, dt: float, integrate: bool = True) -> float:
        g, state = self.gains, self.state
        out, state[0] = CPU.pid(
            error, state[0], state[1], bool(state[2]), dt,
            g.kp, g.ki, g.kd, g.integral_limit, integrate,
        )  # fmt: skip
        state[1], state[2] = error, 1.0
        return out


@dataclass
class ControlConfig:
    """Gains and limits; ``steer`` acts on the cross-track error (m) at the preview point,
    ``speed`` on the error (m/s) to the reference speed and returns m/s²."""

    steer: PIDGains
    speed: PIDGains
    preview_time: float = 0.5  # s ahead where the cross-track error is measured
    min_preview: float = 4.0  # m
    # The reference speed integrates the planned acceleration; it is kept within this
    # much (m/s) of the actual speed, so that a plan the vehicle cannot follow (a truck
    # on full throttle) does not wind up a debt that it would later repay with a lurch.
    reference_window: float = 1.0
    # s ahead at which the planned path's own curvature (a lane change's S-bend) is fed
    # forward: it covers the lag of the steering rate limit and the yaw response.
    curvature_lead: float = 1.4


def default_control() -> ControlConfig:
    return ControlConfig(
        steer=PIDGains(kp=1.3, ki=0.05, kd=1.0, integral_limit=2.0),
        speed=PIDGains(kp=1.0, ki=0.3, kd=0.0, integral_limit=2.0),
    )


@dataclass(frozen=True)
class LongitudinalModel:
    """The vehicle's pedals-to-acceleration map, inverted: the pedals' feed-forward.

    The planner asks for an acceleration; a speed PID alone would turn a large speed gap
    into full throttle and make the vehicle's motion disagree with the plan (and with the
    intent label the plan carries). Inverting the steady-state force balance instead,
    drive or brake force = m a + air drag + rolling resistance, in the engaged gear, gives
    pedals that realise the planned acceleration; the PID only trims what the model leaves
    out (engine braking, shifts, slopes).

    The shift points depend on the throttle, so a throttle computed for the engaged gear
    would make the gearbox hunt: a downshift lowers the throttle needed, which brings on an
    upshift, which raises it again. The throttle is therefore the one of the gear that the
    shift map settles in for this speed and force, whichever gear is engaged.
    """

    mass: float  # kg, chassis and wheels
    radius: float  # m, wheel
    overall_ratios: tuple[float, ...]  # gear × final drive, first gear first
    peak_drive: float  # N·m at the engine, times the driveline efficiency
    torque_curve: tuple[tuple[float, ...], tuple[float, ...]]  # rpm, fraction of peak
    launch_rpm: float
    redline_rpm: float
    upshift_rpm: tuple[float, float]  # at zero and full throttle, as in the gearbox
    downshift_rpm: tuple[float, float]
    brake_force: float  # N at full pedal, all wheels
    drag_coefficient: float  # N per (m/s)²: ½ ρ Cd A
    rolling_force: float  # N
    max_speed: float  # m/s, the electronic limiter
    # N at full throttle in the best gear, every ENVELOPE_STEP m/s from 0: the planner asks
    # for it once per vehicle and tick, so it is tabulated.
    best_force: tuple[float, ...] = ()

    @classmethod
    def from_params(cls, p: VehicleParams) -> LongitudinalModel:
        pt, b = p.powertrain, p.brakes
        mass = p.chassis.mass + 4.0 * p.wheels.mass
        radius = p.wheels.radius
        model = cls(
            mass=mass,
            radius=radius,
            overall_ratios=tuple(ratio * pt.final_drive for ratio in pt.gear_ratios),
            peak_drive=pt.peak_torque * pt.efficiency,
            torque_curve=(
                tuple(float(point[0]) for point in pt.torque_curve),
                tuple(float(point[1]) for point in pt.torque_curve),
            ),
            launch_rpm=pt.launch_rpm,
            redline_rpm=pt.redline_rpm,
            upshift_rpm=(pt.upshift_rpm[0], pt.upshift_rpm[1]),
            downshift_rpm=(pt.downshift_rpm[0], pt.downshift_rpm[1]),
            brake_force=2.0 * b.brake_torque * (1.0 + b.rear_brake_ratio) / radius,
            drag_coefficient=0.5 * AIR_DENSITY * p.chassis.drag_area,
            rolling_force=p.tire.rolling_resistance * mass * GRAVITY,
            max_speed=pt.max_speed,
        )
        gears = range(1, len(model.overall_ratios) + 1)
        speeds = np.arange(0.0, pt.max_speed + 2 * ENVELOPE_STEP, ENVELOPE_STEP)
        best = tuple(max(model.full_throttle_force(float(v), g) for g in gears) for v in speeds)
        return dataclasses.replace(model, best_force=best)

    @cached_property
    def arrays(self) -> dict[str, np.ndarray]:
        """The tables as arrays, as :mod:`maya_mj.traffic.kernels` takes them."""
        return {
            "ratios": np.asarray(self.overall_ratios, dtype=np.float64),
            "curve_rpm": np.asarray(self.torque_curve[0], dtype=np.float64),
            "curve_fraction": np.asarray(self.torque_curve[1], dtype=np.float64),
            "upshift": np.asarray(self.upshift_rpm, dtype=np.float64),
            "downshift": np.asarray(self.downshift_rpm, dtype=np.float64),
            "best_force": np.asarray(self.best_force, dtype=np.float64),
        }

    def full_throttle_force(self, speed: float, gear: int) -> float:
        """N at the contact patches at full throttle in ``gear`` (0 past the redline)."""
        a = self.arrays
        return CPU.full_throttle_force(
            float(speed), a["ratios"][gear - 1], self.radius, self.peak_drive, a["curve_rpm"],
            a["curve_fraction"], self.launch_rpm, self.redline_rpm,
        )  # fmt: skip

    def max_accel(self, speed: float) -> float:
        """m/s² that full throttle gives at ``speed`` on the level, after the kick-down to
        the best gear (0 near the limiter)."""
        return CPU.max_accel(
            float(speed), self.arrays["best_force"], self.max_speed, self.mass,
            self.drag_coefficient, self.rolling_force,
        )  # fmt: skip

    def pedals(self, accel: float, speed: float) -> tuple[float, float]:
        """(throttle, brake) in [0, 1] that give ``accel`` (m/s²) at ``speed``.

        The throttle is the one that the gear the gearbox settles in needs: the highest
        gear that holds at that throttle (the shift map upshifts early at part throttle).
        """
        a = self.arrays
        return CPU.pedals(
            float(accel), float(speed), self.mass, self.radius, a["ratios"], self.peak_drive,
            a["curve_rpm"], a["curve_fraction"], self.launch_rpm, self.redline_rpm,
            a["upshift"], a["downshift"], self.brake_force, self.drag_coefficient,
            self.rolling_force,
        )  # fmt: skip


class VehicleController:
    """Steering from the cross-track error at a preview point, pedals from the planned
    acceleration.

    The steering PID adds to a feed-forward of the path's curvature through the bicycle
    model, so that the PID corrects errors instead of holding the curve. The pedals come
    from the inverted longitudinal model, and a speed PID keeps the vehicle on a reference
    speed that integrates the planned acceleration.
    """

    def __init__(
        self,
        cfg: ControlConfig,
        params: VehicleParams,
        longitudinal: LongitudinalModel | None = None,
        memory: np.ndarray | None = None,
    ) -> None:
        """``longitudinal``: the vehicle's model if already built (its full-throttle table
        costs a millisecond, and a traffic world respawns into the same bodies). ``memory``:
        where to keep the state (:data:`MEMORY` floats, cleared here), by default its own."""
        self.cfg = cfg
        self.wheelbase = params.geometry.wheelbase
        self.max_steer = params.steering.max_angle
        self.understeer = params.linear_understeer()
        self.longitudinal = longitudinal or LongitudinalModel.from_params(params)
        self.memory = np.zeros(MEMORY) if memory is None else memory
        self.memory[:] = 0.0
        self.steer_pid = PID(cfg.steer, self.memory[STEER_STATE])
        self.speed_pid = PID(cfg.speed, self.memory[SPEED_STATE])

    @property
    def reference_speed(self) -> float | None:
        value, has = self.memory[REFERENCE_STATE]
        return float(value) if has else None

    @reference_speed.setter
    def reference_speed(self, value: float | None) -> None:
        self.memory[REFERENCE_STATE] = (0.0, 0.0) if value is None else (value, 1.0)

    def reset(self) -> None:
        self.memory[:] = 0.0

    def preview_distance(self, speed: float) -> float:
        return max(self.cfg.min_preview, self.cfg.preview_time * abs(speed))

    def steering(
        self,
        cross_track_error: float,
        path_curvature: float,
        speed: float,
        dt: float,
        transient: bool = False,
        drift: float = 0.0,
    ) -> float:
        """Normalised steering in [-1, 1]; ``cross_track_error`` > 0 when the path lies left,
        ``drift`` m of it the lane keeper's own drift (which the derivative leaves out).

        The PID's output is a curvature: with ``kp = 1`` its proportional term is pure
        pursuit's 2 e / L² for an error ``e`` at preview distance ``L``, which keeps the loop
        gain the same at every speed. The path's own curvature is fed forward. During a
        ``transient`` (a lane change) the integral is held: it is there to trim steady
        biases (crosswind-like drift, understeer), and winding it up on the S-bend's lag
        would throw the vehicle past the new lane's centre.
        """
        pid, g = self.steer_pid, self.cfg.steer
        steer, pid.integral, pid.previous = CPU.steering(
            float(cross_track_error), float(drift), float(path_curvature),
            self.preview_distance(speed), pid.integral, pid.previous or 0.0,
            pid.previous is not None, not transient, dt,
            g.kp, g.ki, g.kd, g.integral_limit, self.wheelbase, self.max_steer, self.understeer,
            float(speed),
        )  # fmt: skip
        return steer

    def pedals(
        self, planned_accel: float, speed: float, hold: bool, dt: float
    ) -> tuple[float, float]:
        """(throttle, brake) in [0, 1]. ``hold`` keeps a standing vehicle braked."""
        if hold and speed < 0.5:
            self.speed_pid.reset()
            self.reference_speed = None
            return 0.0, 0.4
        reference = CPU.speed_reference(
            self.reference_speed or 0.0, self.reference_speed is not None, float(planned_accel),
            float(speed), dt, self.cfg.reference_window,
        )  # fmt: skip
        self.reference_speed = reference
        accel = planned_accel + self.speed_pid(reference - speed, dt)
        return self.longitudinal.pedals(accel, speed)
