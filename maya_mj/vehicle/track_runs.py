"""A vehicle on the test track, driven by a control policy: the runs that every manoeuvre of
:mod:`maya_mj.vehicle.testdrive` and :mod:`maya_mj.vehicle.handling` is made of."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from maya_mj.vehicle.fleet import Fleet, VehicleReadout
from maya_mj.vehicle.multibody_fleet import MultibodyFleet
from maya_mj.vehicle.params import DrivingConditions, VehicleParams
from maya_mj.vehicle.track import track_fleet

KMH = 1.0 / 3.6
G = 9.81
TRACE_PERIOD = 0.05  # s between trace samples


@dataclass
class Trace:
    """Time series of one run, for plots: sampled every ``TRACE_PERIOD``."""

    columns: dict[str, list[float]] = field(default_factory=dict)

    def add(self, time: float, r: VehicleReadout) -> None:
        driven = [abs(s) for s in r.forward_slip]
        row = {
            "time": time,
            "speed_kmh": r.speed / KMH,
            "engine_rpm": r.engine_rpm,
            "gear": float(r.gear),
            "forward_slip": max(driven),
            "sideways_slip": max(abs(s) for s in r.sideways_slip),
            "x": r.position[0],
            "y": r.position[1],
        }
        for key, value in row.items():
            self.columns.setdefault(key, []).append(value)

    def array(self, key: str) -> np.ndarray:
        return np.asarray(self.columns.get(key, []))


@dataclass
class Run:
    """One vehicle on the track, stepped with a control policy, its trace recorded: the slip
    model's (a :class:`Fleet`) or the multibody one (``model: mjcf``)."""

    fleet: Fleet | MultibodyFleet
    trace: Trace = field(default_factory=Trace)
    _next_sample: float = 0.0

    @property
    def state(self) -> VehicleReadout:
        return self.fleet.readout(0)

    def drive(
        self,
        seconds: float,
        policy: Callable[[VehicleReadout], dict] | None = None,
        until: Callable[[VehicleReadout], bool] | None = None,
    ) -> VehicleReadout:
        """Step for up to ``seconds``; ``policy`` sets controls each step, ``until`` stops."""
        fleet = self.fleet
        steps = int(round(seconds / fleet.timestep))
        r = self.state
        for _ in range(steps):
            if policy is not None:
                fleet.set_controls(0, **policy(r))
            fleet.step()
            r = self.state
            if fleet.time >= self._next_sample:
                self.trace.add(fleet.time, r)
                self._next_sample = fleet.time + TRACE_PERIOD
            if until is not None and until(r):
                break
        return r


def new_run(p: VehicleParams, conditions: DrivingConditions, grade: float = 0.0) -> Run:
    run = Run(track_fleet([(p.name, p)], grade=grade, conditions=conditions))
    run.drive(0.5)  # settle on the springs
    return run


def hold_speed(target: float, gain: float = 0.5) -> Callable[[VehicleReadout], dict]:
    """Proportional cruise control: throttle or brake on the speed error (m/s)."""

    def policy(r: VehicleReadout) -> dict:
        u = gain * (target - r.speed)
        return {"throttle": float(np.clip(u, 0.0, 1.0)), "brake": float(np.clip(-u, 0.0, 1.0))}

    return policy


def rolling_start(run: Run, speed: float) -> None:
    run.fleet.place(0, 0.0, 0.0, 0.0, speed=speed)
    run.drive(2.0, hold_speed(speed))


def pure_pursuit(
    p: VehicleParams, r: VehicleReadout, target: tuple[float, float], lookahead: float
) -> float:
    """Pure pursuit's normalised steering towards ``target`` (x, y), ``lookahead`` m ahead."""
    alpha = math.atan2(target[1] - r.position[1], target[0] - r.position[0]) - r.yaw
    alpha = math.atan2(math.sin(alpha), math.cos(alpha))
    delta = math.atan2(2 * p.geometry.wheelbase * math.sin(alpha), lookahead)
    return float(np.clip(delta / p.steering.max_angle, -1, 1))


def circle_steering(
    p: VehicleParams, centre: tuple[float, float], radius: float, preview: float = 0.6
) -> Callable[[VehicleReadout], float]:
    """Pure pursuit on a circle, counter-clockwise, ``preview`` s ahead: the normalised
    steering that keeps the vehicle on it (a little outside it, as pure pursuit holds an
    understeering vehicle)."""
    cx, cy = centre

    def steering(r: VehicleReadout) -> float:
        angle = math.atan2(r.position[1] - cy, r.position[0] - cx)
        lookahead = max(6.0, preview * abs(r.speed))
        ahead = angle + lookahead / radius
        target = (cx + radius * math.cos(ahead), cy + radius * math.sin(ahead))
        return pure_pursuit(p, r, target, lookahead)

    return steering


def wheels_lifted(r: VehicleReadout, p: VehicleParams, share: float = 0.02) -> bool:
    """Whether both wheels of one side carry (almost) nothing: the vehicle is tipping."""
    static = min(p.static_wheel_loads())
    n = r.normal_force
    left = n[0] < share * static and n[2] < share * static
    right = n[1] < share * static and n[3] < share * static
    return left or right
