"""The plan of every vehicle each control tick, from the planner's layers.

A tick has three parts. In Python: the tick's draws (whether each vehicle's driver picks a
new cruise speed, and its drift's noise), then for each vehicle in turn its events (a new
cruise speed, the route's next junction, a lane change's end or abort), in one fixed order
so that a seed gives one world. Then one compiled call (:func:`_plan_all`) for
all vehicles at once: the lanes' occupants, the leader and the stops ahead, the desired
speed, IDM's speed plan, the drift in the lane and the intent label. Then, in Python again,
the lane-change decisions of the vehicles whose turn it is (a tenth of them a tick): MOBIL
with gap acceptance, which may start a lane change and with it a new label.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from maya_mj.numba_cache import njit_cached_by_sources
from maya_mj.traffic import kernels
from maya_mj.traffic.agent import Agent
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import CPU, FREE_ROAD
from maya_mj.traffic.planner import config, perception
from maya_mj.traffic.planner.config import (
    LOOKAHEAD,
    PATH_HORIZON,
    PATH_POINTS,
    Obstacle,
    PlannerConfig,
)
from maya_mj.traffic.planner.labels import IntentLabels
from maya_mj.traffic.planner.lane_changes import LaneChangeDecisions
from maya_mj.traffic.planner.perception import (
    SEEN,
    SEEN_LENGTH,
    SEEN_S_SOURCE,
    SEEN_SPEED,
    SEEN_WIDTH,
    Occupancy,
    Perception,
    leader_along,
    occupancy_entries,
    sort_by_lane,
    stop_ahead,
)
from maya_mj.traffic.planner.routing import Routing, planned_travel
from maya_mj.vehicle import scalar_math
from maya_mj.world import packed as packed_module
from maya_mj.world.hd_map import HDMap
from maya_mj.world.junctions import connector_conflicts
from maya_mj.world.packed import (
    LENGTH,
    SPEED_LIMIT,
    WIDTH,
    PackedCentres,
    PackedLanes,
    route_points,
)

_speed_plan, _max_accel, _wander = CPU.speed_plan, CPU.max_accel, CPU.wander
_intent_label = CPU.intent_label
_LEFT, _RIGHT = float(Intent.CHANGE_LANE_LEFT), float(Intent.CHANGE_LANE_RIGHT)

# The columns of a vehicle's row for :func:`_plan_all`: where it is after this tick's
# events, its lane change, its drift, its label and its driver, and how long its route is.
(LANE, S, D, CRUISE, CHANGING, SOURCE, S_SOURCE, WANDER, DRIFTS, NOISE, INTENT, INTENT_SINCE,
 LABEL_CHANGING, LABEL_CODE, TABLE, ROUTE_COUNT) = range(16)  # fmt: skip
# then the driver's :attr:`~maya_mj.traffic.drivers.DriverProfile.planner_terms`:
(SPEED_FACTOR, COMFORT_DECEL, GAP_ACCEPTANCE, LATERAL_WANDER, LANE_POSITION, IDM_ACCEL,
 IDM_DECEL, IDM_HEADWAY, IDM_MIN_GAP, IDM_IMPROVED) = range(16, 26)  # fmt: skip
PLAN = 26
# The columns of its plan (:func:`_plan_all`'s result).
(LEADER_GAP, LEADER_SPEED, LEADER, DESIRED, HAS_STOP, STOP_GAP, FREE, FOLLOW, STOPPING,
 ACCEL, HOLD, NEW_WANDER, LABEL) = range(13)  # fmt: skip
PLANNED = 13


# It inlines the perception's functions, the traffic kernels and the scalar maths under them,
# and the options' and packed lanes' constants: an edit of any of those files recompiles it.
_compiled = njit_cached_by_sources(
    __file__,
    perception.__file__,
    config.__file__,
    packed_module.__file__,
    kernels.__file__,
    scalar_math.__file__,
)


@_compiled
def _plan_all(
    seen, plans, routes, options, t, dt, vehicle_numbers, best_force, best_count,
    numbers, lists, starts, items, light_offset, phase_duration, phase_state, notice_body,
):  # fmt: skip
    """Every vehicle's speed plan, drift and intent label for one control tick; and the
    lanes' occupants (``seen`` as sensed, :data:`~maya_mj.traffic.planner.perception.SEEN`
    columns) these came from. ``options``: the planner's max_decel, wander_time,
    wander_margin, min_intent_time, stop_decel, follow_enter, follow_exit,
    speed_change_accel and speed_change_exit."""
    n = seen.shape[0]
    length, speed = seen[:, SEEN_LENGTH].copy(), seen[:, SEEN_SPEED].copy()
    lane_e, station_e, vehicle_e = occupancy_entries(seen, numbers[:, WIDTH], notice_body)
    start, station, occupant = sort_by_lane(lane_e, station_e, vehicle_e, numbers.shape[0])
    lane_of = plans[:, LANE].astype(np.int64)
    next_of = np.full(n, -1, dtype=np.int64)
    for v in range(n):
        if plans[v, ROUTE_COUNT] > 0:
            next_of[v] = routes[v, 0]
    out = np.empty((n, PLANNED))
    width = routes.shape[1] + 1
    route, offsets = np.empty(width, dtype=np.int64), np.empty(width)
    source_route, source_offsets = np.empty(1, dtype=np.int64), np.empty(1)
    for v in range(n):
        p = plans[v]
        own = lane_of[v]
        route[0], offsets[0], count = own, -p[S], 1
        offset = numbers[own, LENGTH] - p[S]
        for q in range(int(p[ROUTE_COUNT])):
            if offset > LOOKAHEAD:
                break
            lane = routes[v, q]
            route[count], offsets[count] = lane, offset
            count += 1
            offset += numbers[lane, LENGTH]
        # The desired speed: the limit scaled by the driver, lowered ahead of slower lanes
        # (turns, ramps) so that the vehicle arrives at their limit.
        factor = p[SPEED_FACTOR] * p[CRUISE]
        table = int(p[TABLE])
        desired = min(numbers[own, SPEED_LIMIT] * p[SPEED_FACTOR] * p[CRUISE],
                      vehicle_numbers[table, 0] - 1.0)  # fmt: skip
        for k in range(1, count):
            limit = numbers[route[k], SPEED_LIMIT] * min(factor, 1.0)
            if limit < desired:
                reach = max(offsets[k], 0.0)
                desired = min(
                    desired, math.sqrt(limit * limit + 2.0 * p[COMFORT_DECEL] * 0.8 * reach)
                )
        gap, leader_speed, leader = leader_along(
            v, length[v], route, offsets, count, length, speed, start, station, occupant,
            lists, starts, items,
        )  # fmt: skip
        if p[CHANGING] != 0.0 and abs(p[D]) > 0.5 * numbers[own, WIDTH]:
            # Until its centre is over the marking, also keep clear of the source lane's
            # leader; past it, what is left behind in that lane is no longer in the way.
            source_route[0], source_offsets[0] = int(p[SOURCE]), -p[S_SOURCE]
            other_gap, other_speed, other = leader_along(
                v, length[v], source_route, source_offsets, 1, length, speed, start, station,
                occupant, lists, starts, items,
            )  # fmt: skip
            if other >= 0 and other_gap > 0 and (leader < 0 or other_gap < gap):
                gap, leader_speed, leader = other_gap, other_speed, other
        stop_gap, has_stop = stop_ahead(
            v, route, offsets, count, p[COMFORT_DECEL], p[GAP_ACCEPTANCE], t, lane_of,
            next_of, length, speed, start, station, occupant, numbers, lists, starts, items,
            light_offset, phase_duration, phase_state,
        )  # fmt: skip
        moving = max(speed[v], 0.0)
        vn = vehicle_numbers[table]
        capability = _max_accel(
            moving, best_force[table, : best_count[table]], vn[0], vn[1], vn[2], vn[3]
        )
        leader_gap = gap if leader >= 0 else FREE_ROAD
        stop_gap = stop_gap if has_stop else FREE_ROAD
        free, follow, stopping, accel, hold = _speed_plan(
            moving, desired, leader_gap, leader_speed, has_stop, stop_gap, p[IDM_ACCEL],
            p[IDM_DECEL], p[IDM_HEADWAY], p[IDM_MIN_GAP], p[IDM_IMPROVED], options[0],
            capability,
        )  # fmt: skip
        wander = p[WANDER]
        if p[DRIFTS] != 0.0:
            wander = _wander(
                wander, p[LANE_POSITION], p[LATERAL_WANDER], p[NOISE], dt, options[1],
                numbers[own, WIDTH], seen[v, SEEN_WIDTH], options[2],
            )  # fmt: skip
        label = _intent_label(
            int(p[INTENT]), p[INTENT_SINCE], t, p[LABEL_CHANGING] != 0.0, int(p[LABEL_CODE]),
            has_stop, hold, stop_gap, free, follow, stopping, moving, desired, accel,
            leader_gap, leader_speed, p[IDM_ACCEL], p[IDM_DECEL], p[IDM_HEADWAY],
            p[IDM_MIN_GAP], options[3], options[4], options[5], options[6], options[7],
            options[8],
        )  # fmt: skip
        o = out[v]
        o[LEADER_GAP] = gap if leader >= 0 else math.inf
        o[LEADER_SPEED], o[LEADER], o[DESIRED] = leader_speed, leader, desired
        o[HAS_STOP], o[STOP_GAP], o[FREE], o[FOLLOW] = has_stop, stop_gap, free, follow
        o[STOPPING], o[ACCEL], o[HOLD], o[NEW_WANDER], o[LABEL] = (
            stopping,
            accel,
            hold,
            wander,
            label,
        )
    return out, start, station, occupant


# The way points' times (s ahead): made once, not at every readout.
_PATH_TIMES = np.linspace(0.0, PATH_HORIZON, PATH_POINTS + 1)[1:]


class Planner(Perception, Routing, LaneChangeDecisions, IntentLabels):
    """Plans every vehicle of a traffic world each control tick: perception
    (:class:`Perception`), the route (:class:`Routing`), lane changes
    (:class:`LaneChangeDecisions`) and the intent label (:class:`IntentLabels`) come from
    its layers; the speed plan, the drift in the lane and the paths are its own."""

    def __init__(self, hd_map: HDMap, cfg: PlannerConfig, rng: np.random.Generator) -> None:
        self.map = hd_map
        self.cfg = cfg
        self.rng = rng
        self._conflicts = connector_conflicts(hd_map)
        self.centres = PackedCentres(hd_map.lanes)  # for the compiled paths and tracking
        self.index = self.centres.index
        self.lanes = PackedLanes(hd_map, self.index, self._conflicts)
        self.completed_lane_changes: list[dict] = []
        # The vehicles' longitudinal models, one row each (max speed, mass, drag, rolling
        # resistance, and the full-throttle force table); a model equal to one seen before
        # (a fleet rebuilt by a reset) shares its row.
        self._model_rows: dict[int, int] = {}  # by id, while the model lives
        self._rows_of_models: dict = {}  # by value
        self._vehicle_numbers = np.zeros((0, 4))
        self._best_force = np.zeros((0, 1))
        self._best_count = np.zeros(0, dtype=np.int64)

    def _model_row(self, agent: Agent) -> int:
        model = agent.controller.longitudinal
        row = self._model_rows.get(id(model))
        if row is None:
            row = self._rows_of_models.get(model)
            if row is None:
                row = self._rows_of_models[model] = self._add_model(model)
            self._model_rows[id(model)] = row
            weakref.finalize(model, self._model_rows.pop, id(model), None)  # ids are reused
        return row

    def _add_model(self, model) -> int:
        """A new row of the longitudinal models' tables (padded to the longest force
        table; each row's count kept, so that the compiled tick reads the model's own)."""
        row = len(self._best_count)
        force = np.asarray(model.best_force, dtype=np.float64)
        width = max(self._best_force.shape[1], len(force))
        table = np.zeros((row + 1, width))
        table[:row, : self._best_force.shape[1]] = self._best_force
        table[row, : len(force)] = force
        self._best_force = table
        self._best_count = np.append(self._best_count, len(force))
        numbers = [model.max_speed, model.mass, model.drag_coefficient, model.rolling_force]
        self._vehicle_numbers = np.vstack([self._vehicle_numbers, numbers])
        return row

    def plan(self, agents: list[Agent], t: float, dt: float) -> None:
        if not agents:
            return
        cfg, index = self.cfg, self.index
        rows: list = []  # each vehicle's SEEN columns (as sensed), then its PLAN columns
        routes = []
        # The tick's draws, one of each a vehicle (a draw a call costs more than the row).
        n = len(agents)
        new_cruise = (self.rng.random(n) < cfg.speed_change_rate * dt).tolist()
        noises = self.rng.standard_normal(n).tolist()
        for agent, new_cruise_speed, noise in zip(agents, new_cruise, noises, strict=True):
            seen = self.seen_row(agent)  # before this tick's events
            rows += seen
            sensed_change = agent.lane_change
            if new_cruise_speed:
                self._new_cruise_speed(agent)
            self._update_route(agent)
            change = agent.lane_change
            if change is not None:
                change.advance(dt, agent.speed)
                if change.abort_at is not None and change.progress() >= change.abort_at:
                    self._abort_lane_change(agent, t)
                elif change.progress() >= 1.0:
                    self.finish_lane_change(agent, t)
                change = agent.lane_change
            driver = agent.driver
            # An Ornstein-Uhlenbeck drift about the driver's line: real drivers hold neither
            # the centre nor any line exactly.
            drifts = change is None and (driver.lateral_wander > 0 or driver.lane_position != 0)
            noise = noise if drifts else 0.0
            route = [index[lane_id] for lane_id in agent.route]
            row = [
                index[agent.lane.id], agent.s, agent.d, agent.cruise, 0.0, 0.0, 0.0,
                agent.wander, drifts, noise, agent.intent, agent.intent_since, 0.0, _RIGHT,
                self._model_row(agent), len(route), *driver.planner_terms,
            ]  # fmt: skip
            if change is not None:
                row[CHANGING], row[SOURCE] = 1.0, index[change.source]
                if abs(agent.d) > 0.5 * agent.lane.width:  # its body over the source lane
                    # The station there as sensed (seen_row's), unless an event began
                    # another change since.
                    sensed = change is sensed_change and abs(agent.d) > 0.5 * agent.width
                    row[S_SOURCE] = (
                        seen[SEEN_S_SOURCE]
                        if sensed
                        else agent.frenet_on(self.map.lanes[change.source], 30.0)[0]
                    )
                # An attempt given up before the marking, and the way back, are lane keeping
                # to the labels, as to a recording's (which need a crossing).
                row[LABEL_CHANGING] = not change.returning and change.abort_at is None
                row[LABEL_CODE] = _LEFT if change.direction > 0 else _RIGHT
            rows += row
            routes.append(route)
        # One flat list read at once: a list of rows would cost more than the compiled call.
        table = np.fromiter(rows, np.float64, n * (SEEN + PLAN)).reshape(n, SEEN + PLAN)
        seen, plans = table[:, :SEEN], table[:, SEEN:]
        width = max(1, max(len(route) for route in routes))
        padded = [lane for route in routes for lane in (*route, *[-1] * (width - len(route)))]
        packed = self.lanes
        out, start, station, occupant = _plan_all(
            seen, plans, np.array(padded, dtype=np.int64).reshape(n, width), self._options(), t,
            dt, self._vehicle_numbers, self._best_force, self._best_count, packed.numbers,
            packed.lists, packed.starts, packed.items, packed.light_offset, packed.phase_duration,
            packed.phase_state, cfg.lane_change_notice == "body",
        )  # fmt: skip
        occupancy = Occupancy(agents, seen, start, station, occupant, index)
        # Lane changes are considered twice a second, staggered over the vehicles.
        turn = int(round(t / dt)) % cfg.decision_ticks
        deciding = []
        for agent, planned in zip(agents, out.tolist(), strict=True):
            leader = int(planned[LEADER])
            agent.leader_gap, agent.leader_speed = planned[LEADER_GAP], planned[LEADER_SPEED]
            agent.leader_uid = agents[leader].uid if leader >= 0 else None
            agent.hold = planned[HOLD] != 0.0
            agent.planned_accel, agent.target_speed = planned[ACCEL], planned[DESIRED]
            agent.wander = planned[NEW_WANDER]
            if (
                agent.lane_change is None
                and turn == agent.uid % cfg.decision_ticks
                and not agent.driven_from_outside
            ):
                deciding.append((agent, planned))
            else:
                self._label(agent, int(planned[LABEL]), t)
        for agent, planned in deciding:
            leader = int(planned[LEADER])
            obstacle = None
            if leader >= 0:
                obstacle = Obstacle(planned[LEADER_GAP], planned[LEADER_SPEED], agents[leader])
            self._consider_lane_change(agent, occupancy, obstacle, planned[FOLLOW], t)
            label = int(planned[LABEL])
            if agent.lane_change is not None:  # it began one: the label says so
                leader_gap = planned[LEADER_GAP] if leader >= 0 else FREE_ROAD
                label = int(self._intent(
                    agent, leader_gap, planned[LEADER_SPEED], planned[HAS_STOP] != 0.0,
                    planned[STOP_GAP], planned[FREE], planned[FOLLOW], planned[STOPPING],
                    planned[DESIRED], max(agent.speed, 0.0), t,
                ))  # fmt: skip
            self._label(agent, label, t)

    def _options(self) -> np.ndarray:
        """:func:`_plan_all`'s ``options``, read from the config at each tick (a caller may
        change the config between ticks)."""
        cfg = self.cfg
        return np.array(
            [cfg.max_decel, cfg.wander_time, cfg.wander_margin, cfg.min_intent_time,
             cfg.stop_decel, cfg.follow_enter, cfg.follow_exit, cfg.speed_change_accel,
             cfg.speed_change_exit]
        )  # fmt: skip

    @staticmethod
    def _label(agent: Agent, label: int, t: float) -> None:
        if label != agent.intent:
            agent.intent = Intent(label)
            agent.intent_since = t

    def _new_cruise_speed(self, agent: Agent) -> None:
        """A driver's new cruise speed, 12-25 % faster or slower, within 0.7-1.15 of usual."""
        step = self.rng.uniform(0.12, 0.25) * self.rng.choice([-1.0, 1.0])
        agent.cruise = float(np.clip(agent.cruise + step, 0.7, 1.15))

    def plan_paths(self, agents: list[Agent], t: float) -> None:
        """Way points of the next ``PATH_HORIZON`` s for each agent: along its route at the
        planned speed and lateral offset. Only the views and trajectory prediction need
        them, so they are made at the readout rate, not every control tick, in two compiled
        calls for all agents."""
        if not agents:
            return
        times = _PATH_TIMES
        n = len(agents)
        state = np.zeros((6, n))
        changing = np.zeros(n, dtype=np.bool_)
        routes = [self.route_lanes(agent) for agent in agents]
        width = max(len(route) for route in routes)
        route_lane = np.zeros((n, width), dtype=np.int64)
        route_start = np.zeros((n, width))
        route_count = np.zeros(n, dtype=np.int64)
        index = self.centres.index
        for v, (agent, route) in enumerate(zip(agents, routes, strict=True)):
            change = agent.lane_change
            if change is not None:
                changing[v] = True
                state[2:5, v] = change.start_offset, change.elapsed, change.duration
            state[0, v], state[1, v], state[5, v] = agent.speed, agent.planned_accel, agent.wander
            route_count[v] = len(route)
            for k, (lane, start) in enumerate(route):
                route_lane[v, k], route_start[v, k] = index[lane.id], start
        distances, offsets = planned_travel(
            times, state[0], state[1], changing, state[2], state[3], state[4], state[5]
        )
        packed = self.centres
        points = route_points(
            packed.points, packed.stations, packed.direction, packed.point_start,
            route_lane, route_start, route_count, distances, offsets,
            np.empty((n, len(times), 2)),
        )  # fmt: skip
        for v, agent in enumerate(agents):
            agent.path = points[v]
