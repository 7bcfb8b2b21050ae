"""The standard handling tests, run on the test track as their standards lay them out.

Each returns its figures (a dict that the test-drive CLI prints as JSON) and the trace of
its last run:

* :func:`steady_circle`: ISO 4138 steady-state circular driving, constant speed (100 km/h):
  the understeer gradient, the characteristic speed, the roll gradient, the limit;
* :func:`step_steer`: ISO 7401 step steer at 80 km/h to 4 m/s² steady lateral acceleration:
  yaw-rate response and peak times, overshoot, yaw-rate gain;
* :func:`sine_with_dwell`: FMVSS 126's lateral stability and responsiveness test;
* :func:`double_lane_change`: ISO 3888-2's obstacle avoidance (the "moose test"): the
  highest entry speed at which no cone is touched;
* :func:`tip_over`: a slow ramp steer at constant speed to the limit, which tells a vehicle
  that slides from one whose inner wheels lift first.

Where a test prescribes a driver (a steering robot), the steering is a programme; where a
path must be followed (the circle, the lane change), a pure-pursuit driver follows it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from maya_mj.vehicle.fleet import VehicleReadout
from maya_mj.vehicle.params import DrivingConditions, VehicleParams
from maya_mj.vehicle.track_runs import (
    KMH,
    G,
    Run,
    Trace,
    hold_speed,
    new_run,
    pure_pursuit,
    rolling_start,
    wheels_lifted,
)

CIRCLE_SPEED = 100 * KMH  # ISO 4138's constant-speed method
CIRCLE_STEER_RATE = 0.25  # °/s at the road wheels: slow enough to be steady at every instant
LINEAR_RANGE = 4.0  # m/s²: up to here the understeer gradient is fitted (ISO 4138)
STEP_SPEED = 80 * KMH  # ISO 7401, FMVSS 126
STEP_LATERAL = 4.0  # m/s², ISO 7401's steady-state level
STEP_WHEEL_RATE = 400.0  # °/s at the steering wheel: ISO 7401's step is 200-500 °/s
SWD_FREQUENCY = 0.7  # Hz, FMVSS 126
SWD_DWELL = 0.5  # s at the second peak
SWD_GVWR_LIMIT = 4536.0  # kg: FMVSS 126 applies to vehicles up to this gross weight
LANE_CHANGE_START = 30 * KMH


def _lateral_velocity(r: VehicleReadout) -> float:
    vx, vy = r.velocity[0], r.velocity[1]
    return -vx * math.sin(r.yaw) + vy * math.cos(r.yaw)


def _lateral_accel(r: VehicleReadout) -> float:
    """The accelerometer's lateral reading (m/s²), to the left positive."""
    ax, ay = r.acceleration[0], r.acceleration[1]
    return -ax * math.sin(r.yaw) + ay * math.cos(r.yaw)


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(x, y, 1)[0])


# -- ISO 4138 ------------------------------------------------------------------------------
def _ramp_steer(
    p: VehicleParams,
    conditions: DrivingConditions,
    speed: float,
    rate_deg: float,
    sample: Callable[[VehicleReadout], object],
) -> tuple[list, float | None, Trace]:
    """At a constant ``speed``, the road wheels turned from straight ahead at ``rate_deg``
    °/s until the lateral acceleration has not risen for 2 s (the tyres' limit) or both
    inside wheels lift. Returns ``sample`` of every physics step, the lateral acceleration
    where the wheels lifted (None: they did not), and the trace."""
    run = new_run(p, conditions)
    rolling_start(run, speed)
    hold = hold_speed(speed, gain=0.8)
    rate = math.radians(rate_deg)
    t0 = run.fleet.time
    rows: list = []
    lift: list[float] = []
    peak = {"value": -math.inf, "at": 0}

    def policy(r: VehicleReadout) -> dict:
        lateral = r.speed * r.yaw_rate
        rows.append(sample(r))
        if lateral > peak["value"]:
            peak["value"], peak["at"] = lateral, len(rows)
        if not lift and wheels_lifted(r, p):
            lift.append(lateral)
        target = rate * (run.fleet.time - t0)
        return {**hold(r), "steering": min(target / p.steering.max_angle, 1.0)}

    window = int(2.0 / run.fleet.timestep)

    def done(_: VehicleReadout) -> bool:
        return bool(lift) or len(rows) - peak["at"] > window

    run.drive(p.steering.max_angle / rate, policy, until=done)
    return rows, (lift[0] if lift else None), run.trace


def steady_circle(
    p: VehicleParams, conditions: DrivingConditions, speed: float = CIRCLE_SPEED
) -> tuple[dict, Trace]:
    """ISO 4138 steady-state circular driving by its constant-speed method: at 100 km/h the
    steering is turned so slowly (0.25° a second at the road wheels) that every instant is
    a steady circle, the radius tightening, until the lateral acceleration stops rising or
    the inside wheels lift. No driver is needed, so the figures are the vehicle's alone.

    The understeer gradient is the slope of the road-wheel angle less the Ackermann angle
    ``L / R = L a / v²`` over the lateral acceleration, fitted up to 4 m/s² (positive:
    understeer), the roll and sideslip gradients likewise.
    """

    def sample(r: VehicleReadout) -> tuple[float, float, float, float]:
        sideslip = math.atan2(_lateral_velocity(r), r.speed)
        return r.speed * r.yaw_rate, r.steer_angle, r.roll, sideslip

    rows, lift, trace = _ramp_steer(p, conditions, speed, CIRCLE_STEER_RATE, sample)
    lateral, steer, roll, sideslip = (np.asarray(c) for c in zip(*rows, strict=True))
    figures = circle_figures(p, speed, lateral, steer, roll, sideslip, lift)
    return figures, trace


def circle_figures(
    p: VehicleParams,
    speed: float,
    lateral: np.ndarray,
    steer: np.ndarray,
    roll: np.ndarray,
    sideslip: np.ndarray,
    lift: float | None,
) -> dict:
    """ISO 4138's figures from a constant-speed ramp's time series: the lateral
    acceleration (m/s²), the road-wheel angle, the roll and the sideslip (rad) of every
    step, and the lateral acceleration where the inside wheels lifted (None: they did not).
    """
    linear = (lateral > 0.5) & (lateral <= LINEAR_RANGE)
    a_g = lateral[linear] / G
    ackermann = p.geometry.wheelbase * lateral[linear] / speed**2
    gradient = _slope(a_g, np.degrees(steer[linear] - ackermann))  # deg/g
    per_accel = math.radians(gradient) / G  # rad per m/s²
    wheelbase = p.geometry.wheelbase
    return {
        "speed_kmh": speed / KMH,
        "understeer_gradient_deg_per_g": gradient,
        "characteristic_speed_kmh": math.sqrt(wheelbase / per_accel) / KMH
        if per_accel > 0
        else None,
        "critical_speed_kmh": math.sqrt(-wheelbase / per_accel) / KMH if per_accel < 0 else None,
        "roll_gradient_deg_per_g": _slope(a_g, np.degrees(roll[linear])),
        "sideslip_gradient_deg_per_g": _slope(a_g, np.degrees(sideslip[linear])),
        "max_lateral_accel_g": (float(lateral.max()) if lift is None else lift) / G,
        "limit": "grip" if lift is None else "tip_over",
        # Every 0.05 g: the curve that the gradient is the slope of.
        "points": [
            {
                "lateral_accel_g": float(lateral[k] / G),
                "steer_angle_deg": float(np.degrees(steer[k])),
                "roll_deg": float(np.degrees(roll[k])),
                "sideslip_deg": float(np.degrees(sideslip[k])),
            }
            for k in np.searchsorted(np.maximum.accumulate(lateral), np.arange(0.05, 2.0, 0.05) * G)
            if k < len(lateral)
        ],
    }


# -- ISO 7401 ------------------------------------------------------------------------------
def step_response(
    p: VehicleParams, conditions: DrivingConditions, speed: float, angle: float
) -> tuple[dict, Trace, np.ndarray, np.ndarray]:
    """One step to the road-wheel ``angle`` at ``speed``, the steering wheel turned at
    ``STEP_WHEEL_RATE``: its figures (times from the steering's 50 %), its trace, and the
    time (s from that instant) and yaw rate (rad/s) of every physics step."""
    run = new_run(p, conditions)
    rolling_start(run, speed)
    hold = hold_speed(speed)
    rows: list[tuple[float, float, float, float]] = []
    t0 = run.fleet.time
    rate = math.radians(STEP_WHEEL_RATE) / p.steering.ratio

    def policy(r: VehicleReadout) -> dict:
        t = run.fleet.time - t0
        rows.append((t, r.steer_angle, r.yaw_rate, _lateral_accel(r)))
        return {**hold(r), "steering": min(rate * t, angle) / p.steering.max_angle}

    run.drive(5.0, policy)
    t, steer, yaw, lateral = (np.asarray(c) for c in zip(*rows, strict=True))
    figures, t50 = step_figures(t, steer, yaw, lateral, angle)
    return figures, run.trace, t - t50, yaw


def step_figures(
    t: np.ndarray, steer: np.ndarray, yaw: np.ndarray, lateral: np.ndarray, angle: float
) -> tuple[dict, float]:
    """ISO 7401's figures of a step to ``angle`` from its time series (the steady state is
    the last second's mean), and the instant the steering passed half its angle."""
    late = t > t[-1] - 1.0
    steady_yaw, steady_lateral = float(yaw[late].mean()), float(lateral[late].mean())
    t50 = float(t[np.argmax(steer >= 0.5 * angle)])
    peak = int(np.argmax(yaw))
    return {
        "steady_yaw_rate_rad_s": steady_yaw,
        "steady_lateral_accel": steady_lateral,
        "yaw_rate_response_time_s": float(t[np.argmax(yaw >= 0.9 * steady_yaw)] - t50),
        "yaw_rate_peak_time_s": float(t[peak] - t50),
        "overshoot_pct": 100.0 * (float(yaw[peak]) - steady_yaw) / steady_yaw,
        "lateral_accel_response_time_s": float(t[np.argmax(lateral >= 0.9 * steady_lateral)] - t50),
        "yaw_rate_gain_1_s": steady_yaw / angle,
    }, t50


def step_steer(
    p: VehicleParams,
    conditions: DrivingConditions,
    speed: float = STEP_SPEED,
    lateral: float = STEP_LATERAL,
) -> tuple[dict, Trace]:
    """ISO 7401 step steer: at 80 km/h, the steering wheel turned at 400 °/s to the angle
    that gives 4 m/s² in the steady state (found by three trial steps), the speed held."""
    angle = p.geometry.wheelbase * lateral / speed**2  # neutral steer's angle, to start
    for _ in range(3):
        trial, _, _, _ = step_response(p, conditions, speed, angle)
        angle *= lateral / trial["steady_lateral_accel"]
    figures, trace, _, _ = step_response(p, conditions, speed, angle)
    return {
        "speed_kmh": speed / KMH,
        "road_wheel_angle_deg": math.degrees(angle),
        "steady_lateral_accel_ms2": figures.pop("steady_lateral_accel"),
        **figures,
    }, trace


# -- FMVSS 126 -----------------------------------------------------------------------------
def _angle_at_03g(p: VehicleParams, conditions: DrivingConditions) -> float:
    """FMVSS 126's slowly increasing steer: the road-wheel angle that gives 0.3 g, from the
    line fitted between 0.1 and 0.375 g, the steering wheel turning at 13.5 °/s."""
    run = new_run(p, conditions)
    rolling_start(run, STEP_SPEED)
    hold = hold_speed(STEP_SPEED)
    rate = math.radians(13.5) / p.steering.ratio
    rows: list[tuple[float, float]] = []
    t0 = run.fleet.time

    def policy(r: VehicleReadout) -> dict:
        rows.append((r.steer_angle, r.speed * r.yaw_rate / G))
        target = rate * (run.fleet.time - t0)
        return {**hold(r), "steering": min(target / p.steering.max_angle, 1.0)}

    run.drive(30.0, policy, until=lambda r: r.speed * r.yaw_rate > 0.45 * G)
    angle, lateral = (np.asarray(c) for c in zip(*rows, strict=True))
    band = (lateral >= 0.1) & (lateral <= 0.375)
    slope, intercept = np.polyfit(lateral[band], angle[band], 1)
    return float(slope * 0.3 + intercept)


def _sine_with_dwell_run(
    p: VehicleParams, conditions: DrivingConditions, amplitude: float, direction: float
) -> tuple[dict, Trace]:
    run = new_run(p, conditions)
    rolling_start(run, STEP_SPEED + 1 * KMH)
    omega = 2 * math.pi * SWD_FREQUENCY
    quarter = 0.25 / SWD_FREQUENCY
    end = 4 * quarter + SWD_DWELL  # completion of steer
    start = run.state
    x0, y0, yaw0 = start.position[0], start.position[1], start.yaw
    t0 = run.fleet.time
    rows: list[tuple[float, float, float]] = []

    def programme(t: float) -> float:
        if t < 3 * quarter:
            return math.sin(omega * t)
        if t < 3 * quarter + SWD_DWELL:
            return -1.0
        if t < end:
            return math.sin(omega * (t - SWD_DWELL))
        return 0.0

    def policy(r: VehicleReadout) -> dict:
        t = run.fleet.time - t0
        dx, dy = r.position[0] - x0, r.position[1] - y0
        offset = -dx * math.sin(yaw0) + dy * math.cos(yaw0)
        rows.append((t, direction * r.yaw_rate, direction * offset))
        angle = direction * amplitude * programme(t)
        return {"throttle": 0.0, "brake": 0.0, "steering": angle / p.steering.max_angle}

    run.drive(end + 2.0, policy)
    t, yaw, offset = (np.asarray(c) for c in zip(*rows, strict=True))
    # The first yaw-rate peak after the steering changes sign (between its two peaks).
    reversed_ = (t > 2 * quarter) & (t < end)
    peak = float(np.max(-yaw[reversed_]))
    figures = {
        "ratio_1_0_s": float(-np.interp(end + 1.0, t, yaw)) / peak,
        "ratio_1_75_s": float(-np.interp(end + 1.75, t, yaw)) / peak,
        "lateral_displacement_m": float(np.interp(1.07, t, offset)),
    }
    return figures, run.trace


def sine_with_dwell(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    """FMVSS 126: from 80 km/h, throttle released, a 0.7 Hz sine of the steering held 0.5 s
    at its second peak, at 1.5, 2, ... 6.5 times the angle of 0.3 g (at most 270° at the
    steering wheel), both ways. It passes where the yaw rate 1.0 s and 1.75 s after the
    steering ends is within 35 % and 20 % of its peak, and where, from 5 times the angle,
    the vehicle has moved 1.83 m sideways (1.52 m above 3,500 kg) 1.07 s after it starts.
    Our vehicles have no stability control: the standard assumes one."""
    base = _angle_at_03g(p, conditions)
    cap = min(math.radians(270.0) / p.steering.ratio, p.steering.max_angle)
    heavy = p.chassis.mass > 3500.0
    needed = 1.52 if heavy else 1.83
    runs = []
    trace = Trace()
    for multiple in np.arange(1.5, 6.75, 0.5):
        amplitude = min(multiple * base, cap)
        for direction in (1.0, -1.0):
            figures, trace = _sine_with_dwell_run(p, conditions, amplitude, direction)
            runs.append({"multiple": float(multiple), "direction": direction, **figures})
        if amplitude >= cap:
            break
    worst_1_0 = max(r["ratio_1_0_s"] for r in runs)
    worst_1_75 = max(r["ratio_1_75_s"] for r in runs)
    responsive = [r["lateral_displacement_m"] for r in runs if r["multiple"] >= 5.0]
    least = min(responsive) if responsive else None
    passed = worst_1_0 <= 0.35 and worst_1_75 <= 0.20 and (least is None or least >= needed)
    return {
        "angle_at_0_3_g_deg": math.degrees(base),
        "steering_wheel_angle_at_0_3_g_deg": math.degrees(base) * p.steering.ratio,
        "max_yaw_rate_ratio_1_0_s": worst_1_0,
        "max_yaw_rate_ratio_1_75_s": worst_1_75,
        "min_lateral_displacement_m": least,
        "required_lateral_displacement_m": needed,
        "applies": p.chassis.mass <= SWD_GVWR_LIMIT,
        "passed": bool(passed),
        "runs": runs,
    }, trace


# -- ISO 3888-2 ----------------------------------------------------------------------------
def lane_change_course(width: float) -> list[tuple[float, float, float, float]]:
    """ISO 3888-2's cone lanes for a vehicle ``width`` m wide: ``(x start, x end, y right,
    y left)`` of the entry, the side and the exit lane; the entry lane is centred on y = 0."""
    entry = (1.1 * width + 0.25) / 2
    side_right = entry + 1.0
    exit_width = max(1.3 * width + 0.25, 3.0)
    return [
        (0.0, 12.0, -entry, entry),
        (25.5, 36.5, side_right, side_right + width + 1.0),
        (49.0, 61.0, -entry, -entry + exit_width),
    ]


def _course_path(course: list[tuple[float, float, float, float]]) -> Callable[[float], float]:
    """The lanes' centre line, joined by half cosines across the gaps between them."""
    centres = [(x0, x1, (lo + hi) / 2) for x0, x1, lo, hi in course]

    def y(x: float) -> float:
        for (_, a_end, a), (b_start, _, b) in zip(centres, centres[1:], strict=False):
            if x < a_end:
                return a
            if x < b_start:
                u = (x - a_end) / (b_start - a_end)
                return a + (b - a) * (1 - math.cos(math.pi * u)) / 2
        return centres[-1][2]

    return y


def _lane_change_run(
    p: VehicleParams, conditions: DrivingConditions, speed: float, preview: float
) -> tuple[bool, Trace]:
    """One pass at ``speed``: whether no corner of the body left its lane."""
    course = lane_change_course(p.chassis.width)
    path = _course_path(course)
    run: Run = new_run(p, conditions)
    run.fleet.place(0, -40.0, 0.0, 0.0, speed=speed)
    hold = hold_speed(speed)
    half_length, half_width = p.chassis.length / 2, p.chassis.width / 2
    clean = [True]

    def policy(r: VehicleReadout) -> dict:
        x, y = r.position[0], r.position[1]
        cos_y, sin_y = math.cos(r.yaw), math.sin(r.yaw)
        for sx in (-half_length, half_length):
            for sy in (-half_width, half_width):
                cx, cy = x + sx * cos_y - sy * sin_y, y + sx * sin_y + sy * cos_y
                for x0, x1, lo, hi in course:
                    if x0 <= cx <= x1 and not lo <= cy <= hi:
                        clean[0] = False
        lookahead = max(4.0, preview * abs(r.speed))
        controls = hold(r) if x < 0.0 else {"throttle": 0.0, "brake": 0.0}
        steering = pure_pursuit(p, r, (x + lookahead, path(x + lookahead)), lookahead)
        return {**controls, "steering": steering}

    run.drive(12.0, policy, until=lambda r: r.position[0] > 61.0 + p.chassis.length)
    return clean[0], run.trace


def double_lane_change(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    """ISO 3888-2: the highest entry speed, in steps of 2 km/h, at which the vehicle runs
    the course without touching a cone, the throttle released at the entry. The driver is a
    pure-pursuit path follower on the lanes' centre line; of three preview times, the one
    that gets through fastest is the driver's skill."""
    best, best_preview, trace = None, None, Trace()
    for preview in (0.35, 0.5, 0.7):
        failures = 0
        speed_kmh = LANE_CHANGE_START / KMH
        while failures < 2 and speed_kmh <= 140.0:
            clean, run_trace = _lane_change_run(p, conditions, speed_kmh * KMH, preview)
            if clean and (best is None or speed_kmh > best):
                best, best_preview, trace = speed_kmh, preview, run_trace
            failures = 0 if clean else failures + 1
            speed_kmh += 2.0
    return {
        "vehicle_width_m": p.chassis.width,
        "max_entry_speed_kmh": best,
        "driver_preview_s": best_preview,
    }, trace


# -- tip-over ------------------------------------------------------------------------------
def tip_over(
    p: VehicleParams, conditions: DrivingConditions, speed: float = 60 * KMH
) -> tuple[dict, Trace]:
    """A ramp steer at constant speed, 1° a second at the road wheels, to the limit: either
    both wheels of the inside lift (tip-over: the lateral acceleration there is the
    threshold) or the lateral acceleration stops rising (the tyres slide first)."""
    rows, lift, trace = _ramp_steer(p, conditions, speed, 1.0, lambda r: r.speed * r.yaw_rate)
    track = (p.geometry.track_front + p.geometry.track_rear) / 2
    return {
        "speed_kmh": speed / KMH,
        "outcome": "slide" if lift is None else "tip_over",
        "lift_lateral_accel_g": None if lift is None else lift / G,
        "peak_lateral_accel_g": max(rows) / G,
        "static_stability_factor": track / (2 * p.chassis.com_height),
    }, trace
