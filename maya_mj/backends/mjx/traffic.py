"""The basic planner and the PID controllers on JAX arrays: one world's vehicles at once.

This is :mod:`maya_mj.traffic.planner` and :mod:`maya_mj.traffic.control` for the lanes
that the MJX backend models, straight parallel lanes (:class:`Lanes`): the IDM behind the
nearest leader, MOBIL's discretionary lane changes with the same gap acceptance, safety
limits, keep-right bias and cool-down, the quintic lane-change profile whose clock slows
at low speed, the intent rules with their hysteresis and minimum hold, cruise-speed
changes, the preview steering PID with the lane change's curvature fed forward, and the
inverted longitudinal model with its speed PID. Each rule is the CPU planner's, written
as masks over the (V, V) pairs of one world instead of loops over lane occupancy; the
CPU planner's sequential updates within one tick become a snapshot of the tick's start.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from maya_mj.traffic.control import ControlConfig, LongitudinalModel
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import FREE_ROAD, MIN_PACE_SPEED, make_traffic_kernels
from maya_mj.traffic.planner import PlannerConfig

BIG = FREE_ROAD
K = make_traffic_kernels(jnp)  # the CPU planner's rules, on JAX arrays


class Lanes(NamedTuple):
    """Straight lanes: ``origin + s * direction + d * left``; neighbours -1 where none."""

    origin: Any  # (L, 2)
    direction: Any  # (L, 2)
    left: Any  # (L, 2), the left normal
    length: Any  # (L,)
    width: Any  # (L,)
    speed_limit: Any  # (L,)
    left_lane: Any  # (L,) int
    right_lane: Any  # (L,) int
    road_offset: Any  # (L,) the lane's d on its road's reference line
    index: Any  # (L,) int, the lane's index on its road (0: outermost)


class Longitudinal(NamedTuple):
    """:class:`LongitudinalModel` per vehicle, as arrays (V, ...)."""

    mass: Any
    radius: Any
    ratios: Any  # (V, 6) gear × final drive
    peak_drive: Any
    curve_rpm: Any  # (V, K)
    curve_fraction: Any  # (V, K)
    launch_rpm: Any
    redline_rpm: Any
    upshift: Any  # (V, 2)
    downshift: Any  # (V, 2)
    brake_force: Any
    drag: Any
    rolling: Any
    max_speed: Any
    best_force: Any  # (V, E)


def pack_longitudinal(models: list[LongitudinalModel]) -> Longitudinal:
    k = max(len(m.torque_curve[0]) for m in models)
    e = max(len(m.best_force) for m in models)

    def pad(values, n, step=0.0):
        values = list(values)
        return values + [values[-1] + step * (i + 1) for i in range(n - len(values))]

    def rows(f):
        return np.asarray([f(m) for m in models], dtype=np.float64)

    return Longitudinal(
        mass=rows(lambda m: m.mass),
        radius=rows(lambda m: m.radius),
        ratios=rows(lambda m: m.overall_ratios),
        peak_drive=rows(lambda m: m.peak_drive),
        curve_rpm=rows(lambda m: pad(m.torque_curve[0], k, 1.0)),
        curve_fraction=rows(lambda m: pad(m.torque_curve[1], k)),
        launch_rpm=rows(lambda m: m.launch_rpm),
        redline_rpm=rows(lambda m: m.redline_rpm),
        upshift=rows(lambda m: m.upshift_rpm),
        downshift=rows(lambda m: m.downshift_rpm),
        brake_force=rows(lambda m: m.brake_force),
        drag=rows(lambda m: m.drag_coefficient),
        rolling=rows(lambda m: m.rolling_force),
        max_speed=rows(lambda m: m.max_speed),
        best_force=rows(lambda m: pad(m.best_force, e)),
    )


def max_accel(lon: Longitudinal, speed):
    """:meth:`LongitudinalModel.max_accel` for every vehicle."""
    return jax.vmap(K.max_accel)(
        speed, lon.best_force, lon.max_speed, lon.mass, lon.drag, lon.rolling
    )


def pedals_for(lon: Longitudinal, accel, speed):
    """:meth:`LongitudinalModel.pedals`: (throttle, brake) for ``accel`` at ``speed``."""
    return jax.vmap(K.pedals)(
        accel, speed, lon.mass, lon.radius, lon.ratios, lon.peak_drive, lon.curve_rpm,
        lon.curve_fraction, lon.launch_rpm, lon.redline_rpm, lon.upshift, lon.downshift,
        lon.brake_force, lon.drag, lon.rolling,
    )  # fmt: skip


class Drivers(NamedTuple):
    speed_factor: Any
    politeness: Any
    time_headway: Any
    min_gap: Any
    comfort_accel: Any
    comfort_decel: Any
    lane_change_threshold: Any
    lane_change_duration: Any
    lateral_wander: Any  # m, std of the driver's drift off their line in the lane
    lane_position: Any  # m, the line the driver holds, off the lane's centre (left positive)


def idm(drivers: Drivers, speed, desired, gap=BIG, leader_speed=0.0):
    """:func:`maya_mj.traffic.idm.idm_acceleration`; ``gap`` >= BIG reads as a free road."""
    return K.idm(
        speed, desired, gap, leader_speed, drivers.comfort_accel, drivers.comfort_decel,
        drivers.time_headway, drivers.min_gap,
    )  # fmt: skip


def interaction(drivers: Drivers, speed, gap, leader_speed):
    """:func:`maya_mj.traffic.idm.interaction_share` (0 on a free road)."""
    return K.idm_interaction(
        speed, gap, leader_speed, drivers.comfort_accel, drivers.comfort_decel,
        drivers.time_headway, drivers.min_gap,
    )  # fmt: skip


def drivers_of(drivers: Drivers, index) -> Drivers:
    """The drivers of the vehicles ``index``."""
    return Drivers(*(field[index] for field in drivers))


class Vehicles(NamedTuple):
    """What the planner knows of each slot's vehicle (V,): where it is on its lane and
    what it plans. ``active`` says which slots hold a vehicle on the map."""

    active: Any  # bool
    uid: Any  # int, unique over the episode: a respawned vehicle is a new one
    lane: Any  # int, the planner's lane (the target lane from a change's decision on)
    s: Any  # m along the lane
    d: Any  # m off its centre, left positive
    x: Any  # m, world
    y: Any
    yaw: Any  # rad
    speed: Any  # m/s, forward
    cruise: Any  # the driver's cruise speed over their usual one
    intent: Any  # int, maya_mj.traffic.intents.Intent
    intent_since: Any  # s
    last_change: Any  # s, when the last lane change ended
    target_speed: Any  # m/s
    planned_accel: Any  # m/s²
    colliding: Any  # bool, its footprint overlaps another's
    vehicle_width: Any  # m
    wander: Any  # m, the lane keeper's drift off the lane's centre


class Plan(NamedTuple):
    """What the planner decides for one tick, per vehicle."""

    planned_accel: Any
    target_speed: Any
    intent: Any
    intent_since: Any
    cruise: Any
    lane: Any
    d: Any
    change: Any  # LaneChangeState
    last_change: Any
    steer_reset: Any  # bool: a lane change began, so the steering PID restarts
    wander: Any  # m, the drift off the lane's centre of those keeping their lane


class LaneChangeState(NamedTuple):
    active: Any
    source: Any
    direction: Any
    start: Any
    duration: Any
    start_offset: Any
    start_speed: Any
    elapsed: Any


def planned_offset(change: LaneChangeState, ahead_s, wander):
    """:meth:`maya_mj.traffic.agent.Agent.planned_offset`: the lane change's offset, or
    without one the driver's ``wander``."""
    u = (change.elapsed + ahead_s) / change.duration
    return jnp.where(change.active, change.start_offset * (1.0 - K.quintic(u)), wander)


def planned_lateral_accel(change: LaneChangeState, ahead_s):
    """:meth:`maya_mj.traffic.agent.LaneChange.lateral_acceleration` (0 without one)."""
    u = (change.elapsed + ahead_s) / change.duration
    value = -change.start_offset * K.quintic_curvature(u) / change.duration**2
    return jnp.where(change.active, value, 0.0)


def advance_lane_change(change: LaneChangeState, speed, dt, t):
    """The profile's clock (slower below walking pace); a finished change ends."""
    pace = K.lane_change_pace(speed, change.start_speed)
    elapsed = change.elapsed + jnp.where(change.active, dt * pace, 0.0)
    done = change.active & (elapsed / change.duration >= 1.0)
    return change._replace(elapsed=elapsed, active=change.active & ~done), done


def _nearest(mask, gap):
    """The smallest ``gap`` where ``mask`` (V, V), and its column (-1 where none)."""
    masked = jnp.where(mask, gap, BIG)
    j = jnp.argmin(masked, axis=1)
    best = jnp.take_along_axis(masked, j[:, None], axis=1)[:, 0]
    return best, jnp.where(best < BIG, j, -1)


def plan(
    cfg: PlannerConfig,
    lanes: Lanes,
    drivers: Drivers,
    lon: Longitudinal,
    length,
    v: Vehicles,
    change: LaneChangeState,
    t,
    tick,
    dt,
    key,
) -> Plan:
    """One tick of the basic planner for one world's vehicles ``v`` and their lane
    changes."""
    active, lane, s, d, speed = v.active, v.lane, v.s, v.d, jnp.maximum(v.speed, 0)
    change, done = advance_lane_change(change, v.speed, dt, t)
    last_change = jnp.where(done, t, v.last_change)
    n = s.shape[0]

    # Cruise speed: now and then a driver picks a new one.
    k1, k2, k3 = jax.random.split(key, 3)
    pick = jax.random.uniform(k1, (n,)) < cfg.speed_change_rate * dt
    step = jax.random.uniform(k2, (n,), minval=0.12, maxval=0.25) * jnp.where(
        jax.random.uniform(k3, (n,)) < 0.5, -1.0, 1.0
    )
    cruise = jnp.where(pick, jnp.clip(v.cruise + step, 0.7, 1.15), v.cruise)

    # The lane keepers' drift about their own line (none where the drivers have none); a
    # finished change leaves the vehicle at its new lane's centre.
    k_wander, k_jitter = jax.random.split(jax.random.fold_in(key, 1))
    held = jnp.where(done, 0.0, v.wander)  # a change that ended this tick starts it afresh
    drifting = ~change.active & ((drivers.lateral_wander > 0) | (drivers.lane_position != 0))
    drifted = K.wander(
        held, drivers.lane_position, drivers.lateral_wander,
        jax.random.normal(k_wander, (n,)), dt, cfg.wander_time, lanes.width[lane],
        v.vehicle_width, cfg.wander_margin,
    )  # fmt: skip
    wander = jnp.where(drifting, drifted, held)

    # Occupancy: a vehicle is on its lane, and on its source lane until its body has left it.
    on_source = change.active & (jnp.abs(d) > 0.5 * v.vehicle_width)
    other = active[None, :] & ~jnp.eye(n, dtype=bool)

    def on(lane_of_row):  # (V, V): vehicle j occupies lane_of_row[i]
        return other & (
            (lane[None, :] == lane_of_row[:, None])
            | (on_source[None, :] & (change.source[None, :] == lane_of_row[:, None]))
        )

    ahead = s[None, :] - s[:, None]
    half = 0.5 * (length[:, None] + length[None, :])
    gap_ahead, behind_gap = ahead - half, -ahead - half

    def leader_on(lane_of_row):
        return _nearest(on(lane_of_row) & (ahead > 0.0), gap_ahead)

    def follower_on(lane_of_row):
        return _nearest(on(lane_of_row) & (ahead < 0.0), behind_gap)

    desired = jnp.minimum(
        lanes.speed_limit[lane] * drivers.speed_factor * cruise, lon.max_speed - 1.0
    )
    gap, leader = leader_on(lane)
    source_gap, source_leader = leader_on(jnp.where(change.active, change.source, lane))
    use_source = change.active & (source_gap < gap)
    gap = jnp.where(use_source, source_gap, gap)
    leader = jnp.where(use_source, source_leader, leader)
    leader_speed = jnp.where(leader >= 0, v.speed[jnp.maximum(leader, 0)], 0.0)
    free = idm(drivers, speed, desired)
    follow = idm(drivers, speed, desired, gap, leader_speed)
    accel = jnp.minimum(
        jnp.maximum(jnp.minimum(free, follow), -cfg.max_decel), max_accel(lon, speed)
    )

    # Lane changes, considered twice a second, staggered over the vehicles.
    uid = v.uid
    decide = (
        active
        & ~change.active
        & (tick % cfg.decision_ticks == uid % cfg.decision_ticks)
        & (speed >= 3.0)
        & (t - last_change >= cfg.lane_change_cooldown)
    )
    best_score = jnp.full(n, -BIG)
    best_target = lane
    best_direction = jnp.zeros(n, dtype=lane.dtype)
    best_d = d
    min_gap = drivers.min_gap + 1.0
    for direction, neighbours in ((1, lanes.left_lane), (-1, lanes.right_lane)):
        target = neighbours[lane]
        exists = target >= 0
        target = jnp.maximum(target, 0)
        p = jnp.stack([v.x, v.y], -1) - lanes.origin[target]
        d_target = jnp.sum(p * lanes.left[target], -1)
        room = lanes.length[target] - s >= speed * cfg.max_lane_change_time
        ahead_gap, ahead_j = leader_on(target)
        behind, behind_j = follower_on(target)
        ahead_speed = jnp.where(ahead_j >= 0, v.speed[jnp.maximum(ahead_j, 0)], 0.0)
        behind_speed = jnp.where(behind_j >= 0, v.speed[jnp.maximum(behind_j, 0)], 0.0)
        headway = cfg.accepted_time_gap
        gaps_ok = K.gap_accepted(ahead_gap, min_gap, headway, speed) & K.gap_accepted(
            behind, min_gap, headway, behind_speed
        )
        jb = jnp.maximum(behind_j, 0)
        follower_drivers = drivers_of(drivers, jb)
        after = idm(follower_drivers, behind_speed, v.target_speed[jb], behind, speed)
        after = jnp.where(behind_j >= 0, after, 0.0)
        new_accel = idm(drivers, speed, v.target_speed, ahead_gap, ahead_speed)
        safe = (after >= -cfg.safe_decel) & (new_accel >= -cfg.safe_decel)
        incentive = K.mobil_incentive(new_accel, follow, drivers.politeness, after)
        bias = cfg.keep_right_bias if direction > 0 else -cfg.keep_right_bias
        wanted = incentive > drivers.lane_change_threshold + bias
        ok = decide & exists & room & gaps_ok & safe & wanted & (incentive > best_score)
        best_score = jnp.where(ok, incentive, best_score)
        best_target = jnp.where(ok, target, best_target)
        best_direction = jnp.where(ok, direction, best_direction)
        best_d = jnp.where(ok, d_target, best_d)
    start = best_direction != 0
    w = jnp.abs(best_d)
    nominal = drivers.lane_change_duration
    if cfg.lane_change_jitter > 0:
        draw = jax.random.uniform(k_jitter, (n,), minval=-1.0, maxval=1.0)
        nominal = K.lane_change_nominal(nominal, draw, cfg.lane_change_jitter)
    duration = K.lane_change_duration(
        nominal, w, cfg.max_lateral_speed, cfg.max_lateral_accel,
        cfg.min_lane_change_time, cfg.max_lane_change_time,
    )  # fmt: skip
    change = LaneChangeState(
        active=change.active | start,
        source=jnp.where(start, lane, change.source),
        direction=jnp.where(start, best_direction, change.direction),
        start=jnp.where(start, t, change.start),
        duration=jnp.where(start, duration, change.duration),
        start_offset=jnp.where(start, best_d, change.start_offset),
        start_speed=jnp.where(start, speed, change.start_speed),
        elapsed=jnp.where(start, 0.0, change.elapsed),
    )
    new_lane = jnp.where(start, best_target, lane)
    new_d = jnp.where(start, best_d, d)

    # The intent: the term that governs the plan, held at least min_intent_time.
    intent = v.intent
    changing = jnp.where(
        change.direction > 0, int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)
    )
    was_change = (intent == int(Intent.CHANGE_LANE_LEFT)) | (
        intent == int(Intent.CHANGE_LANE_RIGHT)
    )
    held = (t - v.intent_since < cfg.min_intent_time) & ~was_change
    share = interaction(drivers, speed, gap, leader_speed)
    threshold = jnp.where(intent == int(Intent.CAR_FOLLOW), cfg.follow_exit, cfg.follow_enter)
    following = (leader >= 0) & (share > threshold) & (follow <= free)
    keep_accel = intent == int(Intent.ACCELERATE)
    accelerating = (desired - speed > 1.0) & (
        accel > jnp.where(keep_accel, cfg.speed_change_exit, cfg.speed_change_accel)
    )
    keep_decel = intent == int(Intent.DECELERATE)
    decelerating = (speed - desired > 0.5) & (
        accel < -jnp.where(keep_decel, cfg.speed_change_exit, cfg.speed_change_accel)
    )
    rule = jnp.where(
        following,
        int(Intent.CAR_FOLLOW),
        jnp.where(
            accelerating,
            int(Intent.ACCELERATE),
            jnp.where(decelerating, int(Intent.DECELERATE), int(Intent.LANE_KEEP)),
        ),
    )
    new_intent = jnp.where(change.active, changing, jnp.where(held, intent, rule))
    since = jnp.where(new_intent != intent, t, v.intent_since)
    return Plan(
        planned_accel=accel,
        target_speed=desired,
        intent=new_intent,
        intent_since=since,
        cruise=cruise,
        lane=new_lane,
        d=new_d,
        change=change,
        last_change=last_change,
        steer_reset=start,
        wander=wander,
    )


class ControllerState(NamedTuple):
    steer_integral: Any
    steer_previous: Any
    steer_has_previous: Any
    speed_integral: Any
    speed_previous: Any  # the speed PID's last error (valid with has_reference)
    reference: Any
    has_reference: Any


def control(
    cfg: ControlConfig,
    lanes: Lanes,
    lon: Longitudinal,
    wheelbase,
    max_steer,
    v: Vehicles,
    change: LaneChangeState,
    planned_accel,
    state: ControllerState,
    dt,
):
    """Steering, throttle and brake (:class:`maya_mj.traffic.control.VehicleController`)."""
    speed, lane = v.speed, v.lane
    preview = jnp.maximum(cfg.min_preview, cfg.preview_time * jnp.abs(speed))
    px = v.x + preview * jnp.cos(v.yaw) - lanes.origin[lane, 0]
    py = v.y + preview * jnp.sin(v.yaw) - lanes.origin[lane, 1]
    d_preview = px * lanes.left[lane, 0] + py * lanes.left[lane, 1]
    pace = jnp.maximum(speed, MIN_PACE_SPEED)
    cross_track = planned_offset(change, preview / pace, v.wander) - d_preview
    lead = cfg.curvature_lead * jnp.maximum(speed, 0.0)
    curvature = planned_lateral_accel(change, lead / pace) / (pace * pace)

    g = cfg.steer
    steering, integral, error = K.steering(
        cross_track, curvature, preview, state.steer_integral, state.steer_previous,
        state.steer_has_previous, ~change.active, dt, g.kp, g.ki, g.kd, g.integral_limit,
        wheelbase, max_steer,
    )  # fmt: skip
    reference = K.speed_reference(
        state.reference, state.has_reference, planned_accel, speed, dt, cfg.reference_window
    )
    gs = cfg.speed
    trim, speed_integral = K.pid(
        reference - speed, state.speed_integral, state.speed_previous, state.has_reference, dt,
        gs.kp, gs.ki, gs.kd, gs.integral_limit, True,
    )  # fmt: skip
    command = planned_accel + trim
    throttle, brake = pedals_for(lon, command, speed)
    new_state = ControllerState(
        steer_integral=integral,
        steer_previous=error,
        steer_has_previous=jnp.ones_like(state.steer_has_previous),
        speed_integral=speed_integral,
        speed_previous=reference - speed,
        reference=reference,
        has_reference=jnp.ones_like(state.has_reference),
    )
    return steering, throttle, brake, new_state
