"""The path and speed tracking of every vehicle of a traffic world in one compiled call.

:class:`~maya_mj.traffic.control.VehicleController` steers and works the pedals of one
vehicle from Python; a traffic world has dozens, every control tick, and the Python glue
around the kernels cost more than the kernels. :func:`track` does what
``Simulation._control`` did for each of them (the preview point on the lane or the next one
on the route, the cross-track error to the planned offset, the lane's and the lane change's
curvature, :func:`~maya_mj.traffic.kernels` ``steering``, ``speed_reference``, ``pid`` and
``pedals``), with the same arithmetic in the same order: the controls are the same to the
bit (``tests/test_compiled_paths.py``). The controllers' state stays in their memory rows
(:data:`~maya_mj.traffic.control.MEMORY`), so a ``VehicleController`` still reads and resets
it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from maya_mj.numba_cache import njit_cached_by_sources
from maya_mj.traffic import kernels
from maya_mj.traffic.control import ControlConfig, LongitudinalModel, VehicleController
from maya_mj.traffic.kernels import CPU, MIN_PACE_SPEED
from maya_mj.vehicle import scalar_math
from maya_mj.world import lanes, packed
from maya_mj.world.packed import PackedCentres, project_on_line

_quintic, _quintic_curvature = CPU.quintic, CPU.quintic_curvature
_steering, _speed_reference, _pid, _pedals = CPU.steering, CPU.speed_reference, CPU.pid, CPU.pedals

# The columns of :func:`track`'s ``agents`` rows, one row a vehicle.
SLOT, X, Y, YAW, SPEED, S, LANE, NEXT_LANE, ACCEL, HOLD = range(10)
CHANGING, START_OFFSET, ELAPSED, DURATION, WANDER, SIGNAL = range(10, 16)
COLUMNS = 16


class VehicleTables:
    """Each slot's controller constants as arrays: the steering's geometry and the inverted
    longitudinal model's numbers and tables (padded to the longest; each row's count kept,
    so the compiled pedals read exactly the model's own tables)."""

    def __init__(self, controllers: Sequence[VehicleController]) -> None:
        models: list[LongitudinalModel] = [c.longitudinal for c in controllers]
        self.geometry = np.array([[c.wheelbase, c.max_steer, c.understeer] for c in controllers])
        self.scalars = np.array(
            [
                [m.mass, m.radius, m.peak_drive, m.launch_rpm, m.redline_rpm, m.brake_force,
                 m.drag_coefficient, m.rolling_force]
                for m in models
            ]
        )  # fmt: skip
        self.gears = np.array([len(m.overall_ratios) for m in models], dtype=np.int64)
        self.curve_points = np.array([len(m.torque_curve[0]) for m in models], dtype=np.int64)
        self.ratios = np.zeros((len(models), int(self.gears.max())))
        self.curve = np.zeros((len(models), 2, int(self.curve_points.max())))
        for k, m in enumerate(models):
            self.ratios[k, : self.gears[k]] = m.overall_ratios
            self.curve[k, 0, : self.curve_points[k]] = m.torque_curve[0]
            self.curve[k, 1, : self.curve_points[k]] = m.torque_curve[1]
        self.shifts = np.array([[*m.upshift_rpm, *m.downshift_rpm] for m in models])


def gains(cfg: ControlConfig) -> np.ndarray:
    """The controllers' shared gains and limits, in :func:`track`'s order."""
    g, v = cfg.steer, cfg.speed
    return np.array(
        [g.kp, g.ki, g.kd, g.integral_limit, v.kp, v.ki, v.kd, v.integral_limit,
         cfg.preview_time, cfg.min_preview, cfg.reference_window, cfg.curvature_lead]
    )  # fmt: skip


# It inlines the traffic kernels, the scalar maths under them and the lanes' projection.
@njit_cached_by_sources(
    __file__, kernels.__file__, scalar_math.__file__, packed.__file__, lanes.__file__
)
def _track(
    agents, points, stations, direction, segment_length, point_start, lane_length,
    curvature, curvature_start, memory, geometry, scalars, gears, curve_points, ratios, curve,
    shifts, gain, dt, steering, throttle, brake, signal_left, signal_right,
):  # fmt: skip
    for i in range(agents.shape[0]):
        row = agents[i]
        v = int(row[SLOT])
        speed = row[SPEED]
        preview = max(gain[9], gain[8] * abs(speed))
        px = row[X] + preview * math.cos(row[YAW])
        py = row[Y] + preview * math.sin(row[YAW])
        lane, hint = int(row[LANE]), row[S] + preview
        if hint > lane_length[lane] and row[NEXT_LANE] >= 0:
            lane, hint = int(row[NEXT_LANE]), hint - lane_length[lane]
        s_p, d_p = project_on_line(
            points, stations, direction, segment_length, point_start, lane, px, py, hint, 6.0
        )
        changing = row[CHANGING] != 0.0
        if changing:
            u = (row[ELAPSED] + preview / max(speed, MIN_PACE_SPEED)) / row[DURATION]
            offset, drift = row[START_OFFSET] * (1.0 - _quintic(u)), 0.0
        else:
            offset = drift = row[WANDER]
        cross_track = offset - d_p
        lead = gain[11] * max(speed, 0.0)
        c0 = curvature_start[lane]
        k = min(max(int(s_p), 0), curvature_start[lane + 1] - c0 - 1)
        path_curvature = 0.0
        if changing:
            pace = max(speed, MIN_PACE_SPEED)
            u = (row[ELAPSED] + lead / pace) / row[DURATION]
            lateral = -row[START_OFFSET] * _quintic_curvature(u) / row[DURATION] ** 2
            path_curvature = lateral / (pace * pace)
        bend = curvature[c0 + k] + path_curvature
        m = memory[v]
        steering[v], m[0], m[1] = _steering(
            cross_track, drift, bend, preview, m[0], m[1], m[2] != 0.0, not changing, dt,
            gain[0], gain[1], gain[2], gain[3], geometry[v, 0], geometry[v, 1], geometry[v, 2],
            speed,
        )  # fmt: skip
        m[2] = 1.0
        if row[HOLD] != 0.0 and speed < 0.5:
            m[3:8] = 0.0  # the speed PID reset and no reference: held on the brake
            throttle[v], brake[v] = 0.0, 0.4
        else:
            reference = _speed_reference(m[6], m[7] != 0.0, row[ACCEL], speed, dt, gain[10])
            m[6], m[7] = reference, 1.0
            error = reference - speed
            trim, m[3] = _pid(
                error, m[3], m[4], m[5] != 0.0, dt, gain[4], gain[5], gain[6], gain[7], True
            )
            m[4], m[5] = error, 1.0
            n, c, q = gears[v], curve_points[v], scalars[v]
            throttle[v], brake[v] = _pedals(
                row[ACCEL] + trim, speed, q[0], q[1], ratios[v, :n], q[2], curve[v, 0, :c],
                curve[v, 1, :c], q[3], q[4], shifts[v, 0:2], shifts[v, 2:4], q[5], q[6], q[7],
            )  # fmt: skip
        signal_left[v] = row[SIGNAL] > 0.0
        signal_right[v] = row[SIGNAL] < 0.0


def track(
    agents: np.ndarray,
    centres: PackedCentres,
    memory: np.ndarray,
    tables: VehicleTables,
    gain: np.ndarray,
    dt: float,
    fleet,
) -> None:
    """Steer and work the pedals of every vehicle of ``agents`` (rows of :data:`COLUMNS`,
    their lanes rows of ``centres``) for one control tick of ``dt`` s, into ``fleet``'s
    control and signal arrays, stepping the controllers' ``memory`` rows."""
    _track(
        agents, centres.points, centres.stations, centres.direction, centres.segment_length,
        centres.point_start, centres.line_length, centres.curvature, centres.curvature_start,
        memory, tables.geometry, tables.scalars, tables.gears, tables.curve_points,
        tables.ratios, tables.curve, tables.shifts, gain, dt, fleet.steering, fleet.throttle,
        fleet.brake, fleet.signal_left, fleet.signal_right,
    )  # fmt: skip
