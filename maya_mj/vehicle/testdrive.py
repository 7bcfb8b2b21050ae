"""Test-track manoeuvres that measure a vehicle type's handling and performance.

``python -m maya_mj.vehicle.testdrive vehicle=car maneuver=accel`` runs one manoeuvre and
prints its figures as JSON on the last line of stdout. ``maneuver=all`` runs every one.

Performance and robustness (this module): ``accel`` (0–100 km/h, 0–80 km/h, top speed,
highest gear), ``brake`` (stopping distance from 100 km/h), ``skidpad`` (peak steady lateral
acceleration on a 40 m circle, or the tip-over there), ``limit_step_steer`` (a step to 10 %
of the steering's range at 80 km/h: a response near the grip limit), ``handbrake_turn``
(rear slip angle reached), ``coast`` (speed lost over 10 s), ``park`` (creep on a grade with
the hand brake) and ``endurance`` (a 10-minute drive of changing inputs, checked for
non-finite state). The standard handling tests (:mod:`maya_mj.vehicle.handling`):
``steady_circle`` (ISO 4138), ``step_steer`` (ISO 7401), ``sine_with_dwell`` (FMVSS 126),
``double_lane_change`` (ISO 3888-2) and ``tip_over``.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Callable

import numpy as np

from maya_mj.vehicle import handling
from maya_mj.vehicle.fleet import VehicleReadout
from maya_mj.vehicle.params import DrivingConditions, VehicleParams
from maya_mj.vehicle.track_runs import (
    KMH,
    G,
    Trace,
    circle_steering,
    hold_speed,
    new_run,
    rolling_start,
    wheels_lifted,
)

SKIDPAD_RADIUS = 40.0


def accel(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    run = new_run(p, conditions)
    times: dict[float, float] = {}
    launch_slip: list[float] = []
    start = run.fleet.time
    gears, rpms = [], []
    speeds: list[float] = []
    driven = [k for k, share in enumerate(p.drive_shares()) if share > 0]

    def full_throttle(r: VehicleReadout) -> dict:
        t = run.fleet.time - start
        for mark in (80.0, 100.0):
            if mark not in times and r.speed >= mark * KMH:
                times[mark] = t
        if t < 2.0:
            launch_slip.extend(r.forward_slip[k] for k in driven)
        gears.append(r.gear)
        if r.speed > 2.0:
            rpms.append(r.engine_rpm)
        speeds.append(r.speed)
        return {"throttle": 1.0, "brake": 0.0}

    # Full throttle until the speed stops rising (or two minutes), then a light cruise at
    # 100 km/h so the gearbox shows its part-throttle schedule up to top gear.
    per_step = run.fleet.timestep
    window = int(5.0 / per_step)

    def flat(_: VehicleReadout) -> bool:
        return len(speeds) > window and speeds[-1] - speeds[-window] < 0.5 * KMH

    run.drive(120.0, full_throttle, until=flat)
    top_speed = max(speeds)
    cruise = run.drive(30.0, hold_speed(100 * KMH, gain=0.3))
    gears.append(cruise.gear)
    figures = {
        "t_0_80_kmh_s": times.get(80.0),
        "t_0_100_kmh_s": times.get(100.0),
        "top_speed_kmh": top_speed / KMH,
        "max_gear": max(gears),
        "cruise_100_kmh_gear": cruise.gear,
        "min_rpm_moving": min(rpms),
        "max_rpm": max(rpms),
        "launch_mean_forward_slip": float(np.mean(launch_slip)),
    }
    return figures, run.trace


def brake(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    run = new_run(p, conditions)
    rolling_start(run, 100 * KMH)
    start = np.array(run.state.position)
    t0 = run.fleet.time
    r = run.drive(30.0, lambda _: {"throttle": 0.0, "brake": 1.0}, until=lambda s: s.speed < 0.05)
    distance = float(np.linalg.norm(np.array(r.position) - start))
    duration = run.fleet.time - t0
    figures = {
        "start_speed_kmh": 100.0,
        "stopping_distance_m": distance,
        "stopping_time_s": duration,
        "mean_deceleration_g": (100 * KMH) ** 2 / (2 * distance) / G,
    }
    return figures, run.trace


def skidpad(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    """Circle of 40 m radius at slowly rising speed; the limit is where the line is lost."""
    run = new_run(p, conditions)
    radius = SKIDPAD_RADIUS
    steer = circle_steering(p, (0.0, radius), radius, preview=0.4)
    speed_target = [8.0]
    lateral: list[float] = []
    on_line: list[bool] = []
    lift: list[float] = []

    def policy(r: VehicleReadout) -> dict:
        speed_target[0] += 0.1 * run.fleet.timestep  # 0.1 m/s per second
        controls = hold_speed(speed_target[0], gain=0.8)(r)
        controls["steering"] = steer(r)
        lateral.append(abs(r.speed * r.yaw_rate))
        on_line.append(abs(math.hypot(r.position[0], r.position[1] - radius) - radius) < 1.5)
        if wheels_lifted(r, p) and not lift:
            lift.append(lateral[-1])
        return controls

    def lost(_: VehicleReadout) -> bool:
        return bool(lift) or (len(on_line) > 4000 and not all(on_line[-200:]))

    run.fleet.place(0, 0.0, 0.0, 0.0, speed=8.0)
    run.drive(400.0, policy, until=lost)
    # Peak of the 1-second running mean, while the car held the line; where the inside
    # wheels lifted first, the lateral acceleration there: a tip-over, not grip.
    window = int(1.0 / run.fleet.timestep)
    acc = np.asarray(lateral)
    held = np.asarray(on_line)
    means = np.convolve(acc, np.ones(window) / window, mode="valid")
    held_all = np.convolve(held.astype(float), np.ones(window), mode="valid") >= window
    peak = float(np.max(means[held_all])) if held_all.any() else 0.0
    if lift:
        peak = min(peak, lift[0]) if peak else lift[0]
    figures = {
        "radius_m": radius,
        "peak_lateral_accel_g": peak / G,
        "limit_speed_kmh": math.sqrt(peak * radius) / KMH,
        "limit": "tip_over" if lift else "grip",
    }
    return figures, run.trace


def limit_step_steer(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    """A step at 80 km/h to 10 % of the steering's range, near the grip limit (ISO 7401's
    own step, at 4 m/s², is :func:`maya_mj.vehicle.handling.step_steer`)."""
    run = new_run(p, conditions)
    speed = 80 * KMH
    rolling_start(run, speed)
    yaw_rates: list[float] = []
    hold = hold_speed(speed)

    def policy(r: VehicleReadout) -> dict:
        yaw_rates.append(r.yaw_rate)
        return {**hold(r), "steering": 0.1}

    run.drive(6.0, policy)
    rates = np.asarray(yaw_rates)
    times = np.arange(len(rates)) * run.fleet.timestep
    steady = float(np.mean(rates[times > 4.0]))
    peak = float(np.max(rates))
    rise_10 = times[np.argmax(rates >= 0.1 * steady)]
    rise_90 = times[np.argmax(rates >= 0.9 * steady)]
    road_angle = 0.1 * p.steering.max_angle
    figures = {
        "speed_kmh": speed / KMH,
        "road_wheel_angle_rad": road_angle,
        "steady_yaw_rate_rad_s": steady,
        "yaw_rate_gain_1_s": steady / road_angle,
        "rise_time_s": float(rise_90 - rise_10),
        "overshoot_pct": 100.0 * (peak - steady) / steady,
    }
    return figures, run.trace


def handbrake_turn(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    run = new_run(p, conditions)
    rolling_start(run, 50 * KMH)
    yaw0 = run.state.yaw
    rear_slip: list[float] = []
    t0 = run.fleet.time

    def policy(r: VehicleReadout) -> dict:
        t = run.fleet.time - t0
        rear_slip.append(max(abs(math.degrees(math.atan(s))) for s in r.sideways_slip[2:]))
        return {
            "throttle": 0.0,
            "steering": 0.6,
            "handbrake": 1.0 if t < 1.2 else 0.0,
            "brake": 0.0 if t < 1.2 else 0.5,
        }

    r = run.drive(6.0, policy, until=lambda s: s.speed < 0.5)
    heading = math.degrees(math.atan2(math.sin(r.yaw - yaw0), math.cos(r.yaw - yaw0)))
    figures = {
        "start_speed_kmh": 50.0,
        "max_rear_slip_angle_deg": max(rear_slip),
        "heading_change_deg": abs(heading),
    }
    return figures, run.trace


def coast(p: VehicleParams, conditions: DrivingConditions) -> tuple[dict, Trace]:
    run = new_run(p, conditions)
    rolling_start(run, 100 * KMH)
    v0 = run.state.speed
    r = run.drive(10.0, lambda _: {"throttle": 0.0, "brake": 0.0})
    figures = {
        "start_speed_kmh": v0 / KMH,
        "end_speed_kmh": r.speed / KMH,
        "speed_lost_kmh": (v0 - r.speed) / KMH,
    }
    return figures, run.trace


def park(
    p: VehicleParams, conditions: DrivingConditions, grade: float = 0.05, seconds: float = 60.0
) -> tuple[dict, Trace]:
    """Parked on ``grade`` (rise over run) with the hand brake on and nothing else."""
    run = new_run(p, conditions, grade=grade)
    run.fleet.set_controls(0, handbrake=1.0)
    run.drive(2.0)  # the tires take up the load
    start = np.array(run.state.position)
    r = run.drive(seconds)
    figures = {
        "grade": grade,
        "seconds": seconds,
        "creep_m": float(np.linalg.norm(np.array(r.position) - start)),
    }
    return figures, run.trace


ROLLED_OVER = math.radians(60.0)  # rad of roll past which a vehicle is on its side


def endurance(
    p: VehicleParams, conditions: DrivingConditions, seconds: float = 600.0
) -> tuple[dict, Trace]:
    """Ten minutes of changing throttle, brake, steering and hand brake; all must stay finite.

    The steering swings to half lock at any speed, which rolls a laden truck over (its
    static stability factor is about a third of a car's): ``rolled_over_at_s`` says when,
    and the truck then lies on the pad for the rest of the run."""
    run = new_run(p, conditions)
    fleet = run.fleet
    finite = [True]
    rolled: list[float] = []

    def policy(r: VehicleReadout) -> dict:
        t = fleet.time
        finite[0] &= all(math.isfinite(v) for v in (*r.position, *r.velocity, r.engine_rpm))
        if not rolled and abs(r.roll) > ROLLED_OVER:
            rolled.append(t)
        phase = t % 60.0
        return {
            "throttle": float(np.clip(0.6 + 0.4 * math.sin(0.21 * t), 0, 1)) if phase < 40 else 0,
            "brake": 0.8 if 40 <= phase < 46 else 0.0,
            "handbrake": 1.0 if 52 <= phase < 53 else 0.0,
            "steering": 0.5 * math.sin(0.13 * t) * math.sin(0.047 * t),
        }

    r = run.drive(seconds, policy)
    # The slip model's drive state too; the multibody vehicle's state is all in qpos/qvel.
    drive_state = getattr(fleet, "state", ())
    state_finite = bool(
        np.all(np.isfinite(fleet.data.qpos))
        and np.all(np.isfinite(fleet.data.qvel))
        and all(np.all(np.isfinite(a)) for a in drive_state)
    )
    figures = {
        "seconds": seconds,
        "finite": bool(finite[0] and state_finite),
        "distance_m": float(
            np.sum(np.hypot(np.diff(run.trace.array("x")), np.diff(run.trace.array("y"))))
        ),
        "final_speed_kmh": r.speed / KMH,
        "rolled_over_at_s": rolled[0] if rolled else None,
    }
    return figures, run.trace


MANEUVERS: dict[str, Callable[..., tuple[dict, Trace]]] = {
    "accel": accel,
    "brake": brake,
    "skidpad": skidpad,
    "limit_step_steer": limit_step_steer,
    "handbrake_turn": handbrake_turn,
    "coast": coast,
    "park": park,
    "endurance": endurance,
    "steady_circle": handling.steady_circle,
    "step_steer": handling.step_steer,
    "sine_with_dwell": handling.sine_with_dwell,
    "double_lane_change": handling.double_lane_change,
    "tip_over": handling.tip_over,
}


def run_maneuver(
    name: str, p: VehicleParams, conditions: DrivingConditions | None = None, **kwargs
) -> tuple[dict, Trace]:
    """Run one manoeuvre; returns its figures and the trace of the run."""
    if name not in MANEUVERS:
        raise ValueError(f"unknown maneuver {name!r}; known: {', '.join(MANEUVERS)}")
    figures, trace = MANEUVERS[name](p, conditions or DrivingConditions(), **kwargs)
    return {"vehicle": p.name, "maneuver": name, **figures}, trace


def _to_json(value: object) -> object:
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _to_json(v) for k, v in value.items()}
    return value


def main() -> None:
    import hydra
    from omegaconf import DictConfig

    from maya_mj.paths import CONF_DIR
    from maya_mj.record.cli import checked
    from maya_mj.vehicle.params import vehicle_params

    checked(str(CONF_DIR), "testdrive")  # an unknown option: one line naming the nearest

    @hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="testdrive")
    def _run(cfg: DictConfig) -> None:
        try:
            _drive(cfg)
        except ValueError as error:  # a bad option or vehicle file: one line, exit 2
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            print(f"error: {error}", file=sys.stderr)
            sys.exit(2)

    def _drive(cfg: DictConfig) -> None:
        if cfg.maneuver != "all" and cfg.maneuver not in MANEUVERS:
            raise ValueError(f"maneuver={cfg.maneuver!r} is not one of all, {', '.join(MANEUVERS)}")
        grade = cfg.grade
        if isinstance(grade, bool) or not isinstance(grade, int | float) or not -1 <= grade <= 1:
            raise ValueError(
                f"grade={grade!r}: rise over run, within [-1, 1] (0.05 is 5 %; 1 is 45°)"
            )
        params = vehicle_params(cfg.vehicle, source=f"vehicle={cfg.vehicle.name}")
        conditions = DrivingConditions(
            traction=cfg.traction,
            forward_slip_limit=cfg.forward_slip_limit,
            sideway_slip_limit=cfg.sideway_slip_limit,
            anti_lock_brakes=cfg.anti_lock_brakes,
        )
        names = list(MANEUVERS) if cfg.maneuver == "all" else [cfg.maneuver]
        results = {}
        for name in names:
            kwargs = {"grade": cfg.grade} if name == "park" else {}
            figures, _ = run_maneuver(name, params, conditions, **kwargs)
            results[name] = figures
        out = results[names[0]] if len(names) == 1 else {"vehicle": params.name, **results}
        print(json.dumps(_to_json(out)))

    _run()


if __name__ == "__main__":
    main()
