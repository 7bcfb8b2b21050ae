"""The plan of every vehicle each control tick, from the planner's layers."""

from __future__ import annotations

import math

import numpy as np

from maya_mj.traffic.agent import Agent
from maya_mj.traffic.kernels import CPU, FREE_ROAD
from maya_mj.traffic.planner.config import PATH_HORIZON, PATH_POINTS, PlannerConfig
from maya_mj.traffic.planner.labels import IntentLabels
from maya_mj.traffic.planner.lane_changes import LaneChangeDecisions
from maya_mj.traffic.planner.perception import Perception
from maya_mj.traffic.planner.routing import Routing, planned_travel
from maya_mj.world.hd_map import HDMap
from maya_mj.world.junctions import connector_conflicts
from maya_mj.world.lanes import Lane
from maya_mj.world.packed import PackedCentres, route_points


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
        self.completed_lane_changes: list[dict] = []

    def desired_speed(self, agent: Agent, lanes: list[tuple[Lane, float]]) -> float:
        """The speed limit scaled by the driver, lowered ahead of slower lanes (turns,
        ramps) so that the vehicle arrives at their limit."""
        own = min(
            agent.lane.speed_limit * agent.driver.speed_factor * agent.cruise,
            agent.controller.longitudinal.max_speed - 1.0,
        )
        desired = own
        for lane, offset in lanes[1:]:
            limit = lane.speed_limit * min(agent.driver.speed_factor * agent.cruise, 1.0)
            if limit < desired:
                reach = max(offset, 0.0)
                desired = min(
                    desired,
                    math.sqrt(limit * limit + 2.0 * agent.driver.comfort_decel * 0.8 * reach),
                )
        return desired

    def plan(self, agents: list[Agent], t: float, dt: float) -> None:
        occupancy = self.occupancy(agents)
        for agent in agents:
            self._plan_one(agent, occupancy, t, dt)

    def _plan_one(self, agent: Agent, occupancy: dict, t: float, dt: float) -> None:
        cfg = self.cfg
        self._maybe_new_cruise_speed(agent, dt)
        self._update_route(agent)
        change = agent.lane_change
        if change is not None:
            change.advance(dt, agent.speed)
            if change.abort_at is not None and change.progress() >= change.abort_at:
                self._abort_lane_change(agent, t)
            elif change.progress() >= 1.0:
                self.finish_lane_change(agent, t)
        driver = agent.driver
        if agent.lane_change is None and (driver.lateral_wander > 0 or driver.lane_position):
            # An Ornstein-Uhlenbeck drift about the driver's line: real drivers hold neither
            # the centre nor any line exactly.
            agent.wander = CPU.wander(
                agent.wander, driver.lane_position, driver.lateral_wander,
                float(self.rng.normal()), dt, cfg.wander_time, agent.lane.width, agent.width,
                cfg.wander_margin,
            )  # fmt: skip
        lanes = self.route_lanes(agent)
        desired = self.desired_speed(agent, lanes)
        leader = self.leader(agent, occupancy, lanes)
        if agent.lane_change is not None and agent.physical_lane()[0] == agent.lane_change.source:
            # Until its centre is over the marking, also keep clear of the source lane's
            # leader; past it, what is left behind in that lane is no longer in the way.
            source = self.map.lanes[agent.lane_change.source]
            hint = agent.s + agent.lane.road_station - source.road_station
            s_source, _ = source.centre.project_near(agent.x, agent.y, hint, 30.0)
            other = self.leader(agent, occupancy, [(source, -s_source)])
            if other is not None and other.gap > 0 and (leader is None or other.gap < leader.gap):
                leader = other
        stop = self.stop_ahead(agent, lanes, occupancy, t)
        speed = max(agent.speed, 0.0)
        has_leader, has_stop = leader is not None, stop is not None
        leader_gap = leader.gap if has_leader else FREE_ROAD
        leader_speed = leader.speed if has_leader else 0.0
        stop_gap = stop.gap if has_stop else FREE_ROAD
        free, follow, stopping, accel, hold = CPU.speed_plan(
            speed, desired, leader_gap, leader_speed, has_stop, stop_gap, *driver.idm_terms,
            cfg.max_decel, agent.controller.longitudinal.max_accel(speed),
        )  # fmt: skip
        agent.leader_gap = leader.gap if has_leader else math.inf
        agent.leader_speed = leader_speed
        agent.leader_uid = leader.vehicle.uid if has_leader and leader.vehicle else None
        agent.hold = hold
        agent.planned_accel = accel
        agent.target_speed = desired

        # Lane changes are considered twice a second, staggered over the vehicles.
        decide = int(round(t / dt)) % self.cfg.decision_ticks == agent.uid % self.cfg.decision_ticks
        if agent.lane_change is None and decide and not agent.driven_from_outside:
            self._consider_lane_change(agent, occupancy, leader, follow, t)

        intent = self._intent(
            agent, leader_gap, leader_speed, has_stop, stop_gap, free, follow, stopping,
            desired, speed, t,
        )  # fmt: skip
        if intent != agent.intent:
            agent.intent = intent
            agent.intent_since = t

    def _maybe_new_cruise_speed(self, agent: Agent, dt: float) -> None:
        if self.rng.random() < self.cfg.speed_change_rate * dt:
            step = self.rng.uniform(0.12, 0.25) * self.rng.choice([-1.0, 1.0])
            agent.cruise = float(np.clip(agent.cruise + step, 0.7, 1.15))

    def plan_paths(self, agents: list[Agent], t: float) -> None:
        """Way points of the next ``PATH_HORIZON`` s for each agent: along its route at the
        planned speed and lateral offset. Only the views and trajectory prediction need
        them, so they are made at the readout rate, not every control tick, in two compiled
        calls for all agents."""
        if not agents:
            return
        times = np.linspace(0.0, PATH_HORIZON, PATH_POINTS + 1)[1:]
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
