"""PID control that tracks the planner's path and speed: steering, throttle and brake."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class PIDGains:
    kp: float
    ki: float
    kd: float
    integral_limit: float = 1.0


@dataclass
class PID:
    """A PID with a clamped integral (anti wind-up) and the derivative on the error."""

    gains: PIDGains
    integral: float = 0.0
    previous: float | None = None

    def reset(self) -> None:
        self.integral, self.previous = 0.0, None

    def __call__(self, error: float, dt: float, integrate: bool = True) -> float:
        g = self.gains
        limit = g.integral_limit
        if integrate:
            self.integral = min(max(self.integral + error * dt, -limit), limit)
        rate = 0.0 if self.previous is None else (error - self.previous) / dt
        self.previous = error
        return g.kp * error + g.ki * self.integral + g.kd * rate


@dataclass
class ControlConfig:
    """Gains and limits; ``steer`` acts on the cross-track error (m) at the preview point,
    ``speed`` on the speed error (m/s)."""

    steer: PIDGains
    speed: PIDGains
    preview_time: float = 0.5  # s ahead where the cross-track error is measured
    min_preview: float = 4.0  # m
    accel_feedforward: float = 0.12  # pedal per m/s² of planned acceleration
    # s ahead at which the planned path's own curvature (a lane change's S-bend) is fed
    # forward: it covers the lag of the steering rate limit and the yaw response.
    curvature_lead: float = 1.4


def default_control() -> ControlConfig:
    return ControlConfig(
        steer=PIDGains(kp=1.0, ki=0.05, kd=1.0, integral_limit=2.0),
        speed=PIDGains(kp=0.35, ki=0.08, kd=0.0, integral_limit=3.0),
    )


class VehicleController:
    """Steering from the cross-track error at a preview point, pedals from the speed error.

    The steering PID adds to a feed-forward of the path's curvature through the bicycle
    model, so that the PID corrects errors instead of holding the curve.
    """

    def __init__(self, cfg: ControlConfig, wheelbase: float, max_steer: float) -> None:
        self.cfg = cfg
        self.wheelbase = wheelbase
        self.max_steer = max_steer
        self.steer_pid = PID(cfg.steer)
        self.speed_pid = PID(cfg.speed)

    def reset(self) -> None:
        self.steer_pid.reset()
        self.speed_pid.reset()

    def preview_distance(self, speed: float) -> float:
        return max(self.cfg.min_preview, self.cfg.preview_time * abs(speed))

    def steering(
        self,
        cross_track_error: float,
        path_curvature: float,
        speed: float,
        dt: float,
        transient: bool = False,
    ) -> float:
        """Normalised steering in [-1, 1]; ``cross_track_error`` > 0 when the path lies left.

        The PID's output is a curvature: with ``kp = 1`` its proportional term is pure
        pursuit's 2 e / L² for an error ``e`` at preview distance ``L``, which keeps the loop
        gain the same at every speed. The path's own curvature is fed forward. During a
        ``transient`` (a lane change) the integral is held: it is there to trim steady
        biases (crosswind-like drift, understeer), and winding it up on the S-bend's lag
        would throw the vehicle past the new lane's centre.
        """
        preview = self.preview_distance(speed)
        # On a curve, the heading ray misses the path by L²κ/2 even when the vehicle is on it;
        # that part is the feed-forward's job, not an error.
        error = cross_track_error - 0.5 * preview * preview * path_curvature
        correction = self.steer_pid(error, dt, integrate=not transient) * 2.0 / (preview * preview)
        angle = math.atan(self.wheelbase * (path_curvature + correction))
        return min(max(angle / self.max_steer, -1.0), 1.0)

    def pedals(
        self, target_speed: float, speed: float, planned_accel: float, hold: bool, dt: float
    ) -> tuple[float, float]:
        """(throttle, brake) in [0, 1]. ``hold`` keeps a standing vehicle braked."""
        if hold and speed < 0.5:
            self.speed_pid.reset()
            return 0.0, 0.4
        effort = (
            self.speed_pid(target_speed - speed, dt) + self.cfg.accel_feedforward * planned_accel
        )
        if effort >= 0.0:
            return min(effort, 1.0), 0.0
        return 0.0, min(-effort * 1.3, 1.0)
