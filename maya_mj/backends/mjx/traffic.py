"""The basic planner and the PID controllers on JAX arrays: one world's vehicles at once.

This is :mod:`maya_mj.traffic.planner` and :mod:`maya_mj.traffic.control` for the lanes
that the MJX backend models, lanes parallel to their road's reference line
(:mod:`.roads`), the highway's ramps and the town's junctions included: the IDM behind the
nearest leader on the lane or the ones its route leads onto, MOBIL's discretionary lane
changes with the same gap acceptance, safety limits, keep-right bias and cool-down (and
none behind a standing vehicle too close to steer out from), the route's mandatory ones
(the merge off the acceleration lane, the way to the exit, the lane a junction's turn
leaves from) with their halved gaps, the stop at a lane that ends, the slowing ahead of a
slower ramp or turn, the stop at a red or stoppable yellow light and at a junction that a
crossing vehicle blocks or oncoming traffic leaves no gap in (a left turn's), the
movement each driver picks at a junction, the quintic lane-change profile whose clock
slows at low speed, the changes that drivers give up before the marking and steer back
from, the intent rules with their hysteresis and minimum hold, cruise-speed changes, the
preview steering PID with the lane's and the lane change's curvature fed forward, and the
inverted longitudinal model with its speed PID. Each rule is the CPU planner's, written as
masks over the (V, V) pairs of one world instead of loops over lane occupancy; the CPU
planner's sequential updates within one tick become a snapshot of the tick's start.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from maya_mj.backends.mjx import roads
from maya_mj.traffic.control import ControlConfig, LongitudinalModel
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import FREE_ROAD, MIN_PACE_SPEED, make_traffic_kernels
from maya_mj.traffic.planner import FORK_LENGTH, LOOKAHEAD, STOP_LINE_MARGIN, PlannerConfig
from maya_mj.world.road_tables import (
    DRIVING,
    ENTRANCE,
    EXIT,
    FAR,
    GREEN,
    LEFT,
    RED,
    YELLOW,
    Lanes,
    Lights,
    WorldMap,
)

BIG = FREE_ROAD
K = make_traffic_kernels(jnp)  # the CPU planner's rules, on JAX arrays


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
    gap_acceptance: Any  # s of oncoming time gap an unprotected left turn needs
    improved_idm: Any  # 1.0 where the driver follows by the IIDM, 0.0 by plain IDM


def idm(drivers: Drivers, speed, desired, gap=BIG, leader_speed=0.0):
    """:func:`maya_mj.traffic.idm.idm_acceleration`; ``gap`` >= BIG reads as a free road."""
    return K.idm(speed, desired, gap, leader_speed, *_idm_terms(drivers), drivers.improved_idm)


def _idm_terms(drivers: Drivers) -> tuple:
    """The drivers' IDM parameters in the kernels' order."""
    return drivers.comfort_accel, drivers.comfort_decel, drivers.time_headway, drivers.min_gap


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
    exiting: Any  # bool: its route leaves by the exit ramp
    # m, added to the road's station in the readout, so that s runs on from one road onto
    # the next (a ramp onto its carriageway), as the CPU backend's Agent.station_offset
    station_offset: Any
    turn: Any  # int: the movement the driver means to make at the link's end (-1: any)
    route_draw: Any  # in [0, 1): picks the successor where the turn does not decide it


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
    hold: Any  # bool: standing at a lane's end, held on the brake


class LaneChangeState(NamedTuple):
    active: Any
    source: Any
    direction: Any
    start: Any
    duration: Any
    start_offset: Any
    start_speed: Any
    elapsed: Any
    abort_at: Any  # the progress at which the driver gives it up (NO_ABORT: never)
    returning: Any  # bool: the way back of a change given up


NO_ABORT = 2.0  # an abort_at that progress (at most 1) never reaches
NO_TURN = -1  # Vehicles.turn: no movement chosen (any successor will do)


def next_lane(lanes: Lanes, lane, turn, draw):
    """The successor each vehicle drives onto at its lane's end (-1: none), the CPU
    planner's route: the one that makes its ``turn``, else the one ``draw`` picks."""
    options = lanes.successors[lane]  # (V, S), the -1 padding last
    valid = options >= 0
    count = valid.sum(axis=1)
    makes = valid & (lanes.turn[jnp.maximum(options, 0)] == turn[:, None])
    pick = jnp.clip(jnp.floor(draw * count), 0, jnp.maximum(count - 1, 0)).astype(lane.dtype)
    column = jnp.where(makes.any(axis=1), jnp.argmax(makes, axis=1), pick)
    return jnp.where(count > 0, jnp.take_along_axis(options, column[:, None], 1)[:, 0], -1)


def light_state(lights: Lights, light, t):
    """The state (GREEN, YELLOW or RED) of each ``light`` at time ``t``
    (:meth:`maya_mj.world.traffic_lights.TrafficLight.phase_at`); GREEN where -1."""
    g = jnp.maximum(light, 0)
    duration = lights.duration[g]  # (V, K)
    into = jnp.remainder(t + lights.offset[g], duration.sum(axis=1))
    phase = jnp.sum(jnp.cumsum(duration, axis=1) <= into[:, None], axis=1)
    phase = jnp.minimum(phase, duration.shape[1] - 1)
    state = jnp.take_along_axis(lights.state[g], phase[:, None], 1)[:, 0]
    return jnp.where(light >= 0, state, GREEN)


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


def advance_lane_change(change: LaneChangeState, speed, dt):
    """The profile's clock (slower below walking pace); a change the driver gives up now
    (``aborting``) and one that is finished (``done``) end, as the CPU planner's do."""
    pace = K.lane_change_pace(speed, change.start_speed)
    elapsed = change.elapsed + jnp.where(change.active, dt * pace, 0.0)
    progress = elapsed / change.duration
    aborting = change.active & (progress >= change.abort_at)
    done = change.active & ~aborting & (progress >= 1.0)
    going = change.active & ~aborting & ~done
    return change._replace(elapsed=elapsed, active=going), done, aborting


def occupancy(v: Vehicles, change: LaneChangeState, lane_of_row):
    """(R, V): whether vehicle j is on lane ``lane_of_row[i]``, as the CPU planner's
    occupancy has it: on its lane, and on its change's source lane too until its body has
    left it."""
    leaving = change.active & (jnp.abs(v.d) > 0.5 * v.vehicle_width)
    row = lane_of_row[:, None]
    return v.active[None, :] & (
        (v.lane[None, :] == row) | (leaving[None, :] & (change.source[None, :] == row))
    )


def by_slot(mask, new, old):
    """``new`` in the slots of ``mask`` and ``old`` in the others, leaf by leaf of two
    pytrees whose leaves are (V, ...) arrays."""
    return jax.tree.map(
        lambda a, b: jnp.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b), new, old
    )


def _lane_change_duration(cfg: PlannerConfig, drivers: Drivers, width, key):
    """A new change's planned duration: the driver's, jittered per manoeuvre, within the
    kinematic limits (:meth:`LaneChangeDecisions._start_lane_change`)."""
    nominal = drivers.lane_change_duration
    if cfg.lane_change_jitter > 0:
        draw = jax.random.uniform(key, width.shape, minval=-1.0, maxval=1.0)
        nominal = K.lane_change_nominal(nominal, draw, cfg.lane_change_jitter)
    return K.lane_change_duration(
        nominal, width, cfg.max_lateral_speed, cfg.max_lateral_accel,
        cfg.min_lane_change_time, cfg.max_lane_change_time,
    )  # fmt: skip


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
    lights: Lights | None = None,
) -> Plan:
    """One tick of the basic planner for one world's vehicles ``v`` and their lane
    changes. ``lights``: the map's traffic lights, for a map with junctions (their rules
    cost nothing on one without: None)."""
    junctions = lights is not None
    active, lane, s, d, speed = v.active, v.lane, v.s, v.d, jnp.maximum(v.speed, 0)
    change, done, aborting = advance_lane_change(change, v.speed, dt)
    last_change = jnp.where(done | aborting, t, v.last_change)
    n = s.shape[0]
    k1, k2, k3, k_wander, k_jitter, k_back, k_abort = jax.random.split(key, 7)

    # A change given up steers back to the centre of the lane it left, on a profile of its
    # own (the CPU planner's _abort_lane_change), which is not given up again.
    back = change.source
    d_back = d + lanes.road_offset[lane] - lanes.road_offset[back]
    duration_back = _lane_change_duration(cfg, drivers, jnp.abs(d_back), k_back)
    change = by_slot(
        aborting,
        LaneChangeState(
            active=jnp.ones(n, bool), source=lane, direction=-change.direction,
            start=jnp.full(n, t), duration=duration_back, start_offset=d_back,
            start_speed=speed, elapsed=jnp.zeros(n), abort_at=jnp.full(n, NO_ABORT),
            returning=jnp.ones(n, bool),
        ),
        change,
    )  # fmt: skip
    lane = jnp.where(aborting, back, lane)
    d = jnp.where(aborting, d_back, d)

    # Cruise speed: now and then a driver picks a new one.
    pick = jax.random.uniform(k1, (n,)) < cfg.speed_change_rate * dt
    step = jax.random.uniform(k2, (n,), minval=0.12, maxval=0.25) * jnp.where(
        jax.random.uniform(k3, (n,)) < 0.5, -1.0, 1.0
    )
    cruise = jnp.where(pick, jnp.clip(v.cruise + step, 0.7, 1.15), v.cruise)

    # The lane keepers' drift about their own line (none where the drivers have none); a
    # finished change leaves the vehicle at its new lane's centre.
    held = jnp.where(done | aborting, 0.0, v.wander)  # a change that ended starts it afresh
    drifting = ~change.active & ((drivers.lateral_wander > 0) | (drivers.lane_position != 0))
    drifted = K.wander(
        held, drivers.lane_position, drivers.lateral_wander,
        jax.random.normal(k_wander, (n,)), dt, cfg.wander_time, lanes.width[lane],
        v.vehicle_width, cfg.wander_margin,
    )  # fmt: skip
    wander = jnp.where(drifting, drifted, held)

    # Occupancy: a vehicle is on its lane, and on its source lane until its body has left it.
    now = v._replace(lane=lane, d=d)
    other = ~jnp.eye(n, dtype=bool)
    half = 0.5 * (length[:, None] + length[None, :])

    def along(lane_of_row, next_of_row, reach, after_of_row=None):
        """(V, V): how far vehicle j is ahead of vehicle i's station on lane
        ``lane_of_row[i]`` (negative: behind), where j is on that lane; on
        ``next_of_row[i]``, the lane it leads onto, if that starts within ``reach`` m (or on
        one of the lane's other successors, within FORK_LENGTH m of their start: until the
        branches part, one that has just taken another is still in the way); on the lane
        after that, ``after_of_row[i]``, likewise; or on one of its predecessors; NaN
        elsewhere (the first of these that holds)."""
        to_end = (lanes.length[lane_of_row] - s)[:, None]
        result = jnp.where(other & occupancy(now, change, lane_of_row), s[None, :] - s[:, None],
                           jnp.nan)  # fmt: skip

        def also(lane_k, within, distance):
            nonlocal result
            on = other & occupancy(now, change, lane_k) & ((lane_k >= 0)[:, None] & within)
            result = jnp.where(jnp.isnan(result) & on, distance, result)

        def past(offset, lane_k):
            """m from vehicle i to vehicle j on lane_k, which starts ``offset`` m ahead."""
            return offset + s[None, :] - lanes.start[lane_k][:, None]

        in_reach = to_end <= reach
        also(next_of_row, in_reach, past(to_end, next_of_row))
        if junctions:
            for k in range(lanes.successors.shape[-1]):
                sibling = lanes.successors[lane_of_row, k]
                sibling = jnp.where(sibling == next_of_row, -1, sibling)
                into = s[None, :] - lanes.start[sibling][:, None]  # m along the sibling
                also(sibling, in_reach & (into < FORK_LENGTH), past(to_end, sibling))
        if after_of_row is not None:
            onto = jnp.maximum(next_of_row, 0)
            to_after = to_end + (lanes.length[onto] - lanes.start[onto])[:, None]
            after = jnp.where(next_of_row >= 0, after_of_row, -1)
            also(after, to_after <= reach, past(to_after, after))
            for k in range(lanes.successors.shape[-1]):  # the fork at the next lane's end
                sibling = jnp.where(next_of_row >= 0, lanes.successors[onto, k], -1)
                sibling = jnp.where(sibling == after, -1, sibling)
                into = s[None, :] - lanes.start[sibling][:, None]
                also(sibling, (to_after <= reach) & (into < FORK_LENGTH), past(to_after, sibling))
        for k in range(lanes.predecessors.shape[-1]):
            prev = lanes.predecessors[lane_of_row, k]
            before_start = (lanes.start[lane_of_row] - s)[:, None] - (
                lanes.length[prev][:, None] - s[None, :]
            )
            also(prev, True, before_start)
        return result

    def leader_on(lane_of_row, next_of_row, reach=BIG, after_of_row=None):
        """The nearest vehicle ahead on a lane and, within ``reach``, the next ones."""
        ahead = along(lane_of_row, next_of_row, reach, after_of_row)
        return _nearest(ahead > 0.0, ahead - half)

    def follower_on(lane_of_row):
        """The nearest vehicle behind (one exactly abreast counts, with a negative gap: a
        car beside must not be invisible to a lane change's gap check, as on the CPU)."""
        ahead = along(lane_of_row, lanes.successor[lane_of_row], -BIG)
        return _nearest(ahead <= 0.0, -ahead - half)

    # The route ahead: the lane, the one it leads onto (the driver's choice at a junction)
    # once that starts within LOOKAHEAD m, and in a town the one after.
    nxt = next_lane(lanes, lane, v.turn, v.route_draw)
    after = next_lane(lanes, jnp.maximum(nxt, 0), v.turn, v.route_draw) if junctions else None
    to_end = lanes.length[lane] - s
    next_in_view = (nxt >= 0) & (to_end <= LOOKAHEAD)
    own = jnp.minimum(lanes.speed_limit[lane] * drivers.speed_factor * cruise, lon.max_speed - 1.0)
    # Slower ahead (the exit ramp): arrive at its limit.
    next_limit = lanes.speed_limit[nxt] * jnp.minimum(drivers.speed_factor * cruise, 1.0)
    slowing = next_in_view & (next_limit < own)
    reach = jnp.maximum(to_end, 0.0)
    arrive = jnp.sqrt(next_limit * next_limit + 2.0 * drivers.comfort_decel * 0.8 * reach)
    desired = jnp.where(slowing, jnp.minimum(own, arrive), own)
    gap, leader = leader_on(lane, nxt, LOOKAHEAD, after)
    source = jnp.where(change.active, change.source, lane)
    source_gap, source_leader = leader_on(source, lanes.successor[source], -BIG)
    # Until its centre is over the marking, a changing vehicle also keeps clear of the
    # source lane's leader (the CPU planner's rule); past it, what is left behind there is
    # no longer in the way, and on the way back of a change given up it never is.
    over_source = change.active & (jnp.abs(d) > 0.5 * lanes.width[lane])
    use_source = over_source & (source_gap > 0) & (source_gap < gap)
    gap = jnp.where(use_source, source_gap, gap)
    leader = jnp.where(use_source, source_leader, leader)
    leader_speed = jnp.where(leader >= 0, v.speed[jnp.maximum(leader, 0)], 0.0)
    # A lane that ends without leading on (the acceleration lane): plan to stop at its end
    # once it is time to brake comfortably for it; until then the merge may still come.
    ends = (nxt < 0) & ~lanes.sink[lane]
    next_ends = next_in_view & (lanes.successor[nxt] < 0) & ~lanes.sink[nxt]
    end = jnp.where(ends, to_end, to_end + lanes.length[nxt] - lanes.start[nxt])
    braking = speed * speed / (2.0 * drivers.comfort_decel)
    stop = (ends | next_ends) & (end < jnp.maximum(30.0, braking + 10.0))
    stop_gap = jnp.where(stop, end - 0.5 * length - STOP_LINE_MARGIN, BIG)
    if junctions:
        # A stop line (the lane's end, or the next lane's within LOOKAHEAD m) that the light
        # or the junction closes: the nearer holds.
        occupied = occupancy(now, change, jnp.arange(lanes.road.shape[0])).any(axis=1)
        crossing = _junction_blocked(lanes, occupied, now, nxt, drivers.gap_acceptance)
        onto = jnp.maximum(nxt, 0)
        to_next_end = to_end + lanes.length[onto] - lanes.start[onto]
        # A light counts where the lane after its line is in view (starts within
        # LOOKAHEAD m), as the CPU planner's route has it.
        for here, following, distance, seen in (
            (lane, nxt, to_end, next_in_view),
            (onto, after, to_next_end, next_in_view & (to_next_end <= LOOKAHEAD)),
        ):
            closed = seen & _stop_line_closed(
                lanes, lights, here, following, distance, speed, drivers.comfort_decel, t
            )
            closed = closed | (
                seen & (lanes.light[here] >= 0) & (following >= 0) & (distance > -0.5)
                & (distance < 40.0) & crossing(following)
            )  # fmt: skip
            line_gap = distance - 0.5 * length - STOP_LINE_MARGIN
            stop_gap = jnp.where(closed, jnp.minimum(stop_gap, line_gap), stop_gap)
            stop = stop | closed
    free, follow, stopping, accel, hold = K.speed_plan(
        speed, desired, gap, leader_speed, stop, stop_gap, *_idm_terms(drivers),
        drivers.improved_idm, cfg.max_decel, max_accel(lon, speed),
    )  # fmt: skip

    # Lane changes, considered twice a second, staggered over the vehicles. The route's
    # own (mandatory: a merge off the acceleration lane, toward the exit for those who
    # leave) need half the time gap and brake 1 m/s² harder, and no incentive.
    kind = lanes.kind[lane]
    exit_lane = lanes.exit_lane[lane]
    toward_exit = v.exiting & (exit_lane >= 0)
    merge = (kind == ENTRANCE) & (lanes.left_lane[lane] >= 0) & (nxt < 0)
    beside_exit = lanes.left_lane[exit_lane] == lane
    wanted = jnp.where(
        merge,
        lanes.left_lane[lane],
        jnp.where(toward_exit, jnp.where(beside_exit, exit_lane, lanes.left_lane[exit_lane]), -1),
    )
    # A driver who means to turn at the junction ahead wants the lanes of the link that
    # lead to that turn: into them (the nearer first) is mandatory, and from one of them
    # only into another.
    turn = jnp.maximum(v.turn, 0)
    turn_here = jnp.where(v.turn >= 0, lanes.turn_distance[lane, turn], FAR)
    by_turn = turn_here < FAR
    mandatory = (wanted >= 0) | (by_turn & (turn_here > 0))
    keep_to_exit = v.exiting & (kind == EXIT)  # in the lane its route goes on from
    uid = v.uid
    # Behind a standing vehicle that it would reach before its centre crosses the marking,
    # a car has no room to steer out: it queues instead (the CPU planner's rule).
    boxed_in = (
        (leader >= 0)
        & (leader_speed < 1.0)
        & (gap < jnp.maximum(length, 0.5 * speed * drivers.lane_change_duration))
    )
    decide = (
        active
        & ~change.active
        & (tick % cfg.decision_ticks == uid % cfg.decision_ticks)
        & ((speed >= 3.0) | (kind == ENTRANCE))
        & (mandatory | (t - last_change >= cfg.lane_change_cooldown))
        & ~boxed_in
        & ~keep_to_exit
    )
    best_score = jnp.full(n, -BIG)
    best_target = lane
    best_direction = jnp.zeros(n, dtype=lane.dtype)
    best_d = d
    min_gap = drivers.min_gap + 1.0
    headway = cfg.accepted_time_gap * jnp.where(mandatory, 0.5, 1.0)
    limit = cfg.safe_decel + jnp.where(mandatory, 1.0, 0.0)
    index = lanes.index
    for direction, neighbours in ((1, lanes.left_lane), (-1, lanes.right_lane)):
        target = neighbours[lane]
        exists = target >= 0
        target = jnp.maximum(target, 0)
        toward = (target == wanted) | (
            jnp.abs(index[target] - index[wanted]) < jnp.abs(index[lane] - index[wanted])
        )
        turn_there = lanes.turn_distance[target, turn]
        toward_turn = ~by_turn | jnp.where(turn_here > 0, turn_there < turn_here, turn_there == 0)
        toward = jnp.where(wanted >= 0, toward, toward_turn)
        d_target = d + lanes.road_offset[lane] - lanes.road_offset[target]  # one road's frame
        allowed = (
            (lanes.change_from[target] <= s)
            & (s <= lanes.change_to[target])
            & (s >= lanes.change_from[lane])
        )
        merging = (kind == ENTRANCE) & (lanes.start[target] <= s) & (s <= lanes.length[target])
        goes_on = lanes.successor[target]  # the first successor (the CPU planner's)
        on_road = (goes_on >= 0) & (lanes.road[goes_on] == lanes.road[target])
        left_in_lane = (lanes.length[target] - s) * lanes.stretch[target]  # m along it
        room = (left_in_lane >= speed * cfg.max_lane_change_time) | on_road
        open_to = (lanes.kind[target] == DRIVING) | ((lanes.kind[target] == EXIT) & v.exiting)
        ahead_gap, ahead_j = leader_on(target, lanes.successor[target])
        behind, behind_j = follower_on(target)
        ahead_speed = jnp.where(ahead_j >= 0, v.speed[jnp.maximum(ahead_j, 0)], 0.0)
        behind_speed = jnp.where(behind_j >= 0, v.speed[jnp.maximum(behind_j, 0)], 0.0)
        gaps_ok = K.gap_accepted(ahead_gap, min_gap, headway, speed) & K.gap_accepted(
            behind, min_gap, headway, behind_speed
        )
        jb = jnp.maximum(behind_j, 0)
        follower_drivers = drivers_of(drivers, jb)
        after = idm(follower_drivers, behind_speed, v.target_speed[jb], behind, speed)
        after = jnp.where(behind_j >= 0, after, 0.0)
        new_accel = idm(drivers, speed, v.target_speed, ahead_gap, ahead_speed)
        safe = (after >= -limit) & (new_accel >= -limit)
        incentive = K.mobil_incentive(new_accel, follow, drivers.politeness, after)
        bias = K.keep_right_bias(direction, speed, cfg.keep_right_bias, cfg.keep_right_speed)
        wanted_here = toward & (mandatory | (incentive > drivers.lane_change_threshold + bias))
        score = incentive + jnp.where(mandatory, 100.0, 0.0)
        ok = (
            decide & exists & (allowed | merging) & room & open_to & gaps_ok & safe
            & wanted_here & (score > best_score)
        )  # fmt: skip
        best_score = jnp.where(ok, score, best_score)
        best_target = jnp.where(ok, target, best_target)
        best_direction = jnp.where(ok, direction, best_direction)
        best_d = jnp.where(ok, d_target, best_d)
    start = best_direction != 0
    duration = _lane_change_duration(cfg, drivers, jnp.abs(best_d), k_jitter)
    # Some drivers give a discretionary change up before the marking (progress 0.5).
    k_give_up, k_when = jax.random.split(k_abort)
    gives_up = (jax.random.uniform(k_give_up, (n,)) < cfg.lane_change_abort_share) & ~mandatory
    abort_at = jnp.where(
        gives_up, jax.random.uniform(k_when, (n,), minval=0.2, maxval=0.4), NO_ABORT
    )
    change = by_slot(
        start,
        LaneChangeState(
            active=jnp.ones(n, bool), source=lane, direction=best_direction,
            start=jnp.full(n, t), duration=duration, start_offset=best_d, start_speed=speed,
            elapsed=jnp.zeros(n), abort_at=abort_at, returning=jnp.zeros(n, bool),
        ),
        change,
    )  # fmt: skip
    new_lane = jnp.where(start, best_target, lane)
    new_d = jnp.where(start, best_d, d)

    # The intent: the term that governs the plan, held at least min_intent_time. A change
    # to be given up, and the way back, are lane keeping to the labels.
    intent = v.intent
    changing = jnp.where(
        change.direction > 0, int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)
    )
    labelled = change.active & ~change.returning & (change.abort_at == NO_ABORT)
    new_intent = K.intent_label(
        intent, v.intent_since, t, labelled, changing, stop, hold, stop_gap, free, follow,
        stopping, speed, desired, accel, gap, leader_speed, *_idm_terms(drivers),
        cfg.min_intent_time, cfg.stop_decel, cfg.follow_enter, cfg.follow_exit,
        cfg.speed_change_accel, cfg.speed_change_exit,
    )  # fmt: skip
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
        steer_reset=start | aborting,
        wander=wander,
        hold=hold,
    )


def _stop_line_closed(lanes: Lanes, lights: Lights, lane, following, end, speed, decel, t):
    """Whether the light at ``lane``'s end (``end`` m ahead) tells a vehicle bound for
    ``following`` to stop: red, or yellow with room to stop comfortably or before a left
    turn (the CPU planner's ``stop_ahead``)."""
    state = light_state(lights, lanes.light[lane], t)
    comfortable = speed * speed / (2.0 * decel * 1.5)
    left = lanes.turn[jnp.maximum(following, 0)] == LEFT
    governed = (lanes.light[lane] >= 0) & (following >= 0) & (end > -0.5)
    return governed & ((state == RED) | ((state == YELLOW) & ((end > comfortable) | left)))


def _junction_blocked(lanes: Lanes, occupied, v: Vehicles, nxt, gap_acceptance):
    """``crossing(connector) -> (V,) bool``: whether entering each vehicle's ``connector``
    now would cross a vehicle with right of way (the CPU planner's ``junction_blocked``):
    one on a connector that crosses it, or, for a left turn, one on the oncoming
    connectors or on their approach, bound for them and due within the driver's
    ``gap_acceptance``. ``occupied`` (L,) says which lanes hold a vehicle; ``nxt`` (V,) is
    where each vehicle goes on at its lane's end."""
    due = (lanes.length[v.lane] - v.s) / jnp.maximum(v.speed, 2.0)  # (V,) s to its lane's end

    def crossing(connector):
        c = jnp.maximum(connector, 0)
        conflicts, yields = lanes.conflicts[c], lanes.yields_to[c]  # (V, C), (V, Y)
        busy = ((conflicts >= 0) & occupied[jnp.maximum(conflicts, 0)]).any(axis=1)
        busy = busy | ((yields >= 0) & occupied[jnp.maximum(yields, 0)]).any(axis=1)
        approach = lanes.predecessors[jnp.maximum(yields, 0), 0]  # (V, Y)
        coming = (
            (yields >= 0)[:, :, None]
            & v.active[None, None, :]
            & (v.lane[None, None, :] == approach[:, :, None])
            & (nxt[None, None, :] == yields[:, :, None])
            & (due[None, None, :] < gap_acceptance[:, None, None])
        )
        return busy | coming.any(axis=(1, 2))

    return crossing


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
    world_map: WorldMap,
    segments: int,
    lon: Longitudinal,
    wheelbase,
    max_steer,
    understeer,
    v: Vehicles,
    change: LaneChangeState,
    planned_accel,
    hold,
    state: ControllerState,
    dt,
):
    """Steering, throttle and brake (:class:`maya_mj.traffic.control.VehicleController`);
    ``hold`` keeps a standing vehicle braked. A preview point past the lane's end is
    taken on the lane it leads onto, as the CPU's tracking does."""
    speed = v.speed
    lanes, road_lines = world_map.lanes, world_map.roads
    preview = jnp.maximum(cfg.min_preview, cfg.preview_time * jnp.abs(speed))
    hint = v.s + preview
    onto = next_lane(lanes, v.lane, v.turn, v.route_draw)
    beyond = (hint > lanes.length[v.lane]) & (onto >= 0)
    lane = jnp.where(beyond, onto, v.lane)
    hint = jnp.where(beyond, hint - lanes.length[v.lane] + lanes.start[onto], hint)
    road, offset = lanes.road[lane], lanes.road_offset[lane]
    px = v.x + preview * jnp.cos(v.yaw)
    py = v.y + preview * jnp.sin(v.yaw)
    s_preview, e_preview = jax.vmap(
        lambda r, x, y, at: roads.project_near(road_lines, r, x, y, at, 6.0, segments)
    )(road, px, py, hint)
    pace = jnp.maximum(speed, MIN_PACE_SPEED)
    cross_track = planned_offset(change, preview / pace, v.wander) - (e_preview - offset)
    # The lane's curvature at the preview point, and the lane change's a little further
    # ahead, to cover the lag of the steering and yaw response.
    lead = cfg.curvature_lead * jnp.maximum(speed, 0.0)
    bend = jax.vmap(lambda r, at, o: roads.curvature(road_lines, r, at, o))(road, s_preview, offset)
    curvature = bend + planned_lateral_accel(change, lead / pace) / (pace * pace)

    g = cfg.steer
    drift = jnp.where(change.active, 0.0, v.wander)  # the lane keeper's own, in cross_track
    steering, integral, error = K.steering(
        cross_track, drift, curvature, preview, state.steer_integral, state.steer_previous,
        state.steer_has_previous, ~change.active, dt, g.kp, g.ki, g.kd, g.integral_limit,
        wheelbase, max_steer, understeer, speed,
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
    held = hold & (speed < 0.5)  # the speed PID reset and no reference: on the brake
    throttle, brake = jnp.where(held, 0.0, throttle), jnp.where(held, 0.4, brake)
    new_state = ControllerState(
        steer_integral=integral,
        steer_previous=error,
        steer_has_previous=jnp.ones_like(state.steer_has_previous),
        speed_integral=jnp.where(held, 0.0, speed_integral),
        speed_previous=jnp.where(held, 0.0, reference - speed),
        reference=jnp.where(held, 0.0, reference),
        has_reference=~held,
    )
    return steering, throttle, brake, new_state
