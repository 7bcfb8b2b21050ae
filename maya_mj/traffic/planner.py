"""The basic path planner: for every vehicle, an intent, a speed plan and a path.

Layered as in HighwayEnv: the IDM picks the acceleration behind whatever is ahead (a
vehicle, a red light's stop line, the end of a lane), MOBIL picks discretionary lane
changes, and the route (exit ramps, turn lanes, acceleration lanes) forces mandatory ones.
The intent is the term that governs the plan: a lane change while one runs, ``stop`` while
a stop constraint brakes the vehicle or holds it, ``car_follow`` while a leader does,
``accelerate``/``decelerate`` while the vehicle closes on a new target speed, and
``lane_keep`` otherwise. A label is held at least ``min_intent_time`` so that it describes
a manoeuvre, not a flicker of the car-following term.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from maya_mj.traffic.agent import Agent, LaneChange
from maya_mj.traffic.idm import idm_acceleration, interaction_share
from maya_mj.traffic.intents import Intent
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind, Turn
from maya_mj.world.traffic_lights import LightState

LOOKAHEAD = 150.0  # m along the route that the planner looks for leaders and stops
PATH_HORIZON = 3.0  # s of planned path kept as way points
PATH_POINTS = 10
FORK_LENGTH = 15.0  # m over which two branches of a fork still overlap
STOP_LINE_MARGIN = 2.0  # m between a stopped vehicle's front and its lane's end


@dataclass
class PlannerConfig:
    max_lateral_speed: float = 2.2  # m/s during a lane change
    max_lateral_accel: float = 1.3  # m/s²
    min_lane_change_time: float = 3.0  # s
    max_lane_change_time: float = 6.0
    lane_change_cooldown: float = 6.0  # s after a change before the next discretionary one
    accepted_time_gap: float = 1.2  # s to each new neighbour that a lane change needs
    safe_decel: float = 3.0  # m/s² MOBIL's safety limit for the new follower
    keep_right_bias: float = 0.15  # m/s² extra incentive needed to move left
    min_intent_time: float = 1.0  # s
    follow_enter: float = 0.35  # IDM interaction share that starts car following
    follow_exit: float = 0.15
    speed_change_rate: float = 1 / 45  # per s: how often a driver picks a new cruise speed
    exit_share: float = 0.3  # of highway vehicles that take the exit
    max_decel: float = 7.0  # m/s² the planner may ask for in an emergency
    # A speed change is "accelerate"/"decelerate" from this planned acceleration (m/s²) on,
    # until it falls below the exit value: gentler ones are lane keeping. 1.0 rather than
    # 0.5 leaves out IDM's slow creep toward the cruise speed, which the recorded positions
    # can barely show (it took lane keep's precision from 79.5 % to 87.6 % on A at 10 %).
    speed_change_accel: float = 1.0
    speed_change_exit: float = 0.5
    decision_ticks: int = 10  # control ticks between lane-change decisions
    stop_decel: float = 0.6  # m/s²: a stop ahead that needs this much braking is a "stop"
    # When the drivers of a lane see a vehicle changing into it: at its driver's decision
    # (as if they read its mind, or its signal at once: no conflicts arise) or only once
    # its body enters their lane (drivers who miss the signal; the online risk check's
    # stress traffic, where real near-conflicts happen).
    lane_change_notice: str = "decision"
    # The realistic variant's drivers (maya_mj.generation.realism); all off for the plain
    # presets. A driver's duration varies by ± this share from one manoeuvre to the next:
    lane_change_jitter: float = 0.0
    # this share of lane changes is given up before the marking, and the driver steers back:
    lane_change_abort_share: float = 0.0
    wander_time: float = 5.0  # s, how long a lane keeper's drift off the centre lasts
    wander_margin: float = 0.1  # m a drifting car's side keeps from its lane's marking

    def __post_init__(self) -> None:
        if self.lane_change_notice not in ("decision", "body"):
            raise ValueError(
                f"lane_change_notice={self.lane_change_notice!r} must be decision or body"
            )


@dataclass
class Obstacle:
    """Something ahead on the route: its bumper-to-bumper gap and speed."""

    gap: float
    speed: float
    vehicle: Agent | None  # None for a stop line or a lane end


class Planner:
    """Plans every vehicle of a traffic world each control tick."""

    def __init__(self, hd_map: HDMap, cfg: PlannerConfig, rng: np.random.Generator) -> None:
        self.map = hd_map
        self.cfg = cfg
        self.rng = rng
        self._conflicts = _connector_conflicts(hd_map)
        self.completed_lane_changes: list[dict] = []

    # -- perception ----------------------------------------------------------------------
    def occupancy(self, agents: list[Agent]) -> dict[str, list[tuple[float, Agent]]]:
        """Which agents are on which lane, at which station. A vehicle changing lanes is on
        both lanes until its body has left the source lane (and, with
        ``lane_change_notice="body"``, on the target lane only once its body is in it)."""
        lanes: dict[str, list[tuple[float, Agent]]] = defaultdict(list)
        for agent in agents:
            change = agent.lane_change
            if (
                change is None
                or self.cfg.lane_change_notice == "decision"
                or abs(agent.d) < 0.5 * (agent.lane.width + agent.params.chassis.width)
            ):
                lanes[agent.lane.id].append((agent.s, agent))
            if change is not None and abs(agent.d) > 0.5 * agent.params.chassis.width:
                source = self.map.lanes[change.source]
                hint = agent.s + agent.lane.road_station - source.road_station
                s, _ = source.centre.project_near(agent.x, agent.y, hint, 30.0)
                lanes[source.id].append((s, agent))
        for entries in lanes.values():
            entries.sort(key=lambda e: e[0])
        return lanes

    def route_lanes(self, agent: Agent) -> list[tuple[Lane, float]]:
        """The lanes ahead with the distance from the agent to each one's start."""
        lanes = [(agent.lane, -agent.s)]
        offset = agent.lane.length - agent.s
        for lane_id in agent.route:
            if offset > LOOKAHEAD:
                break
            lane = self.map.lanes[lane_id]
            lanes.append((lane, offset))
            offset += lane.length
        return lanes

    def leader(
        self,
        agent: Agent,
        occupancy: dict[str, list[tuple[float, Agent]]],
        lanes: list[tuple[Lane, float]],
    ) -> Obstacle | None:
        """The nearest vehicle ahead along ``lanes``.

        Where the route forks, a vehicle that has just taken another branch is still in the
        way until the branches part (``FORK_LENGTH`` m).
        """
        best = None
        for k, (lane, offset) in enumerate(lanes):
            entries = list(occupancy.get(lane.id, ()))
            if k > 0:
                for sibling in lanes[k - 1][0].successors:
                    if sibling != lane.id:
                        entries += [e for e in occupancy.get(sibling, ()) if e[0] < FORK_LENGTH]
            for s, other in entries:
                if other is agent:
                    continue
                distance = offset + s
                if k == 0 and distance <= 0.0:
                    continue
                gap = distance - 0.5 * (agent.length + other.length)
                if best is None or gap < best.gap:
                    best = Obstacle(gap, other.speed, other)
            if best is not None:
                return best
        return None

    def follower(
        self, agent: Agent, lane: Lane, s: float, occupancy: dict[str, list[tuple[float, Agent]]]
    ) -> Obstacle | None:
        """The nearest vehicle behind station ``s`` of ``lane`` (and on its predecessors).
        One exactly abreast counts, with a negative gap: :meth:`leader` takes only those
        ahead, and a car beside must not be invisible to a lane change's gap check (the
        initial spawn puts cars on adjacent lanes at the same stations)."""
        best = None
        for other_s, other in occupancy.get(lane.id, ()):
            if other is agent or other_s > s:
                continue
            best = Obstacle(s - other_s - 0.5 * (agent.length + other.length), other.speed, other)
        if best is None:
            for previous in lane.predecessors:
                entries = [e for e in occupancy.get(previous, ()) if e[1] is not agent]
                if entries:
                    other_s, other = entries[-1]
                    distance = s + self.map.lanes[previous].length - other_s
                    gap = distance - 0.5 * (agent.length + other.length)
                    if best is None or gap < best.gap:
                        best = Obstacle(gap, other.speed, other)
        return best

    # -- stops ---------------------------------------------------------------------------
    def stop_ahead(
        self, agent: Agent, lanes: list[tuple[Lane, float]], agents_on: dict, t: float
    ) -> Obstacle | None:
        """A stop line the vehicle must not pass (a red or stoppable yellow light, an
        unprotected left turn without a gap, a busy junction) or a lane end it must stop at."""
        speed = max(agent.speed, 0.0)
        for k, (lane, offset) in enumerate(lanes):
            end = offset + lane.length  # distance to this lane's end
            if end < -1.0:
                continue
            following = lanes[k + 1][0] if k + 1 < len(lanes) else None
            if lane.stop_line is not None and following is not None:
                state = self.map.light_state(lane, t)
                must_stop = False
                if state is not None:
                    light, _ = state
                    comfortable = speed * speed / (2.0 * agent.driver.comfort_decel * 1.5)
                    if light == LightState.RED and end > -0.5:
                        must_stop = True
                    elif light == LightState.YELLOW and (
                        end > comfortable or following.turn == Turn.LEFT
                    ):
                        must_stop = end > -0.5
                if not must_stop and end > -0.5 and end < 40.0:
                    must_stop = self._junction_blocked(agent, following, agents_on, t)
                if must_stop:
                    return Obstacle(end - 0.5 * agent.length - STOP_LINE_MARGIN, 0.0, None)
            if following is None and not self._is_sink(lane):
                # A lane that ends (a merge, a dead end without a turn): plan to stop only
                # once it is time to brake comfortably for it; until then a lane change may
                # still come.
                braking = speed * speed / (2.0 * agent.driver.comfort_decel)
                if end < max(30.0, braking + 10.0):
                    return Obstacle(end - 0.5 * agent.length - 2.0, 0.0, None)
                return None
        return None

    def _is_sink(self, lane: Lane) -> bool:
        """Lanes whose end leaves the map (the highway's ends, the exit ramp)."""
        return not lane.successors and lane.kind in (LaneKind.DRIVING, LaneKind.EXIT_RAMP)

    def _junction_blocked(self, agent: Agent, connector: Lane, agents_on: dict, t: float) -> bool:
        """Whether entering ``connector`` now would cross a vehicle with right of way."""
        for other_id in self._conflicts.get(connector.id, ()):
            if agents_on.get(other_id):
                return True
        for other_id in connector.yields_to:
            # Oncoming vehicles on the connector, or headed for it and due within the gap.
            # A vehicle standing at the line counts: it may go the moment it has green.
            if agents_on.get(other_id):
                return True
            approach = self.map.lanes[self.map.lanes[other_id].predecessors[0]]
            for s, other in agents_on.get(approach.id, ()):
                if other.lane is not approach or other.route[:1] != [other_id]:
                    continue
                time_to_junction = (approach.length - s) / max(other.speed, 2.0)
                if time_to_junction < agent.driver.gap_acceptance:
                    return True
        return False

    # -- the plan ------------------------------------------------------------------------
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
            tau = cfg.wander_time
            agent.wander += (driver.lane_position - agent.wander) * dt / tau
            agent.wander += (
                driver.lateral_wander * math.sqrt(2.0 * dt / tau) * float(self.rng.normal())
            )
            # Drifting, a driver still keeps the car inside the markings: past them lie the
            # next lane's traffic, or the oncoming.
            room = max(0.5 * (agent.lane.width - agent.width) - cfg.wander_margin, 0.0)
            agent.wander = min(max(agent.wander, -room), room)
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
        free = idm_acceleration(agent.driver, speed, desired)
        follow = (
            idm_acceleration(agent.driver, speed, desired, leader.gap, leader.speed)
            if leader is not None
            else free
        )
        stopping = (
            idm_acceleration(agent.driver, speed, desired, max(stop.gap, 0.0), 0.0)
            if stop is not None
            else free
        )
        # What the engine can give at this speed: a plan the vehicle cannot follow would
        # carry an ``accelerate`` label that its motion does not show.
        capability = agent.controller.longitudinal.max_accel(speed)
        accel = min(max(min(free, follow, stopping), -cfg.max_decel), capability)
        agent.leader_gap = leader.gap if leader is not None else math.inf
        agent.leader_speed = leader.speed if leader is not None else 0.0
        agent.leader_uid = leader.vehicle.uid if leader is not None and leader.vehicle else None
        agent.hold = stop is not None and stop.gap < 3.0 and speed < 0.5
        if agent.hold:
            accel = min(accel, 0.0)
        agent.planned_accel = accel
        agent.target_speed = desired

        # Lane changes are considered twice a second, staggered over the vehicles.
        decide = int(round(t / dt)) % self.cfg.decision_ticks == agent.uid % self.cfg.decision_ticks
        if agent.lane_change is None and decide:
            self._consider_lane_change(agent, occupancy, leader, follow, t)

        intent = self._intent(agent, leader, stop, free, follow, stopping, desired, speed, t)
        if intent != agent.intent:
            agent.intent = intent
            agent.intent_since = t

    def _intent(self, agent, leader, stop, free, follow, stopping, desired, speed, t) -> Intent:
        cfg = self.cfg
        change = agent.lane_change
        # An attempt given up before the marking, and the way back, are lane keeping to the
        # labels, as to a recording's (which need a crossing).
        if change is not None and not change.returning and change.abort_at is None:
            return Intent.CHANGE_LANE_LEFT if change.direction > 0 else Intent.CHANGE_LANE_RIGHT
        held = t - agent.intent_since < cfg.min_intent_time and agent.intent not in (
            Intent.CHANGE_LANE_LEFT,
            Intent.CHANGE_LANE_RIGHT,
        )
        if stop is not None and (
            agent.hold
            or stopping < min(free, follow) - 0.3
            and speed * speed / (2.0 * max(stop.gap, 0.5)) > cfg.stop_decel
        ):
            return Intent.STOP
        if held and agent.intent != Intent.STOP:
            return agent.intent
        if leader is not None:
            share = interaction_share(agent.driver, speed, leader.gap, leader.speed)
            threshold = cfg.follow_exit if agent.intent == Intent.CAR_FOLLOW else cfg.follow_enter
            if share > threshold and follow <= free:
                return Intent.CAR_FOLLOW
        # A clear change of speed toward a new target, with hysteresis.
        accel = agent.planned_accel
        keep = agent.intent == Intent.ACCELERATE
        if desired - speed > 1.0 and accel > (
            cfg.speed_change_exit if keep else cfg.speed_change_accel
        ):
            return Intent.ACCELERATE
        keep = agent.intent == Intent.DECELERATE
        if speed - desired > 0.5 and accel < -(
            cfg.speed_change_exit if keep else cfg.speed_change_accel
        ):
            return Intent.DECELERATE
        return Intent.LANE_KEEP

    def _maybe_new_cruise_speed(self, agent: Agent, dt: float) -> None:
        if self.rng.random() < self.cfg.speed_change_rate * dt:
            step = self.rng.uniform(0.12, 0.25) * self.rng.choice([-1.0, 1.0])
            agent.cruise = float(np.clip(agent.cruise + step, 0.7, 1.15))

    # -- routes --------------------------------------------------------------------------
    def _update_route(self, agent: Agent) -> None:
        """Keep the route one or two lanes ahead, choosing each junction's movement."""
        lane = agent.lane
        if agent.route and agent.route[0] not in lane.successors:
            agent.route = []
        if not agent.route and lane.successors:
            agent.route = [self._choose_successor(agent, lane)]
        if agent.route:
            nxt = self.map.lanes[agent.route[0]]
            if len(agent.route) < 2 and nxt.successors:
                agent.route.append(
                    nxt.successors[0]
                    if len(nxt.successors) == 1
                    else self._choose_successor(agent, nxt)
                )

    def _choose_successor(self, agent: Agent, lane: Lane) -> str:
        options = [self.map.lanes[s] for s in lane.successors]
        if agent.turn is not None:
            for option in options:
                if option.turn.value == agent.turn:
                    return option.id
        return options[int(self.rng.integers(len(options)))].id

    def exit_lanes(self, road: str) -> list[Lane]:
        """The lanes of ``road`` that lead off it (deceleration lanes of an exit ramp)."""
        return [
            self.map.lanes[i]
            for i in self.map.roads[road].lanes
            if self.map.lanes[i].kind == LaneKind.EXIT_RAMP
        ]

    def wanted_lanes(self, agent: Agent) -> set[str] | None:
        """The lanes of this road from which the route can go on, if the route demands a
        lane change (None: any lane will do)."""
        lane = agent.lane
        if lane.kind == LaneKind.ENTRANCE_RAMP and lane.left and not lane.successors:
            return {lane.left}
        if agent.exiting:
            exits = self.exit_lanes(lane.road)
            if exits:
                if lane in exits:
                    return {lane.id}
                # Into the exit lane from the lane beside it; toward that lane from further.
                beside = {e.id for e in exits if e.left == lane.id}
                return beside or {e.left for e in exits if e.left}
        if agent.turn is None:
            return None
        siblings = [self.map.lanes[i] for i in self.map.roads[lane.road].lanes]
        siblings = [x for x in siblings if abs(x.road_station - lane.road_station) < 1.0]
        able = {
            x.id
            for x in siblings
            if any(self.map.lanes[c].turn.value == agent.turn for c in x.successors)
        }
        return able or None

    def _consider_lane_change(self, agent: Agent, occupancy, leader, current_accel, t) -> None:
        cfg = self.cfg
        lane = agent.lane
        speed = max(agent.speed, 0.0)
        if speed < 3.0 and lane.kind != LaneKind.ENTRANCE_RAMP:
            return
        wanted = self.wanted_lanes(agent)
        mandatory = wanted is not None and lane.id not in wanted
        if not mandatory and t - agent.last_lane_change < cfg.lane_change_cooldown:
            return
        if (
            leader is not None
            and leader.speed < 1.0
            and leader.gap < max(agent.length, 0.5 * speed * agent.driver.lane_change_duration)
        ):
            # Behind a standing vehicle that it would reach before its centre crosses the
            # marking, a car has no room to steer out: starting would leave it across both
            # lanes, a leader to each, and jam them. It queues instead.
            return
        best = None
        for direction, neighbour_id in ((1, lane.left), (-1, lane.right)):
            if neighbour_id is None:
                continue
            target = self.map.lanes[neighbour_id]
            if mandatory and not _toward(self.map, lane, target, wanted):
                continue
            if wanted is not None and not mandatory and target.id not in wanted:
                continue  # a lane the route can go on from, for an overtake; no other
            s_target, d_target = target.centre.project_near(
                agent.x, agent.y, agent.s + lane.road_station - target.road_station, 10.0
            )
            allowed = (
                target.change_from <= s_target <= target.change_to and agent.s >= lane.change_from
            )
            merging = lane.kind == LaneKind.ENTRANCE_RAMP and 0 <= s_target <= target.length
            if not (allowed or merging):
                continue
            if target.length - s_target < speed * cfg.max_lane_change_time and not any(
                self.map.lanes[n].road == target.road for n in target.successors
            ):
                continue  # the target lane would end before the change does
            if target.kind == LaneKind.EXIT_RAMP and not agent.exiting:
                continue
            if target.kind == LaneKind.ENTRANCE_RAMP:
                continue
            # Gaps on the target lane.
            ahead = self._leader_on(agent, target, s_target, occupancy)
            behind = self.follower(agent, target, s_target, occupancy)
            # Gap acceptance in time: a discretionary change leaves a full time gap to both
            # new neighbours; a mandatory one (a merge, an exit) accepts half of it.
            min_gap = agent.driver.min_gap + 1.0
            headway = cfg.accepted_time_gap * (0.5 if mandatory else 1.0)
            if ahead is not None and ahead.gap < min_gap + headway * speed:
                continue
            if behind is not None:
                if behind.gap < min_gap + headway * behind.speed:
                    continue
                after = idm_acceleration(
                    behind.vehicle.driver,
                    behind.speed,
                    behind.vehicle.target_speed,
                    behind.gap,
                    speed,
                )
                if after < -(cfg.safe_decel + (1.0 if mandatory else 0.0)):
                    continue
            else:
                after = 0.0
            desired = agent.target_speed
            new_accel = (
                idm_acceleration(agent.driver, speed, desired, ahead.gap, ahead.speed)
                if ahead is not None
                else idm_acceleration(agent.driver, speed, desired)
            )
            if new_accel < -(cfg.safe_decel + (1.0 if mandatory else 0.0)):
                continue  # it would have to brake hard behind its new leader
            incentive = new_accel - current_accel + agent.driver.politeness * min(after, 0.0)
            bias = cfg.keep_right_bias if direction > 0 else -cfg.keep_right_bias
            if mandatory or incentive > agent.driver.lane_change_threshold + bias:
                score = incentive + (100.0 if mandatory else 0.0)
                if best is None or score > best[0]:
                    best = (score, direction, target, s_target, d_target)
        if best is not None:
            _, direction, target, s_target, d_target = best
            self._start_lane_change(
                agent, direction, target, s_target, d_target, t, abortable=not mandatory
            )

    def finish_lane_change(self, agent: Agent, t: float) -> None:
        """End the agent's lane change (it is done, or its lane ended under it)."""
        change = agent.lane_change
        if change is None:
            return
        self.completed_lane_changes.append(
            {
                "uid": agent.uid,
                "start": change.start_time,
                "end": t,
                "planned": change.duration,
                "source": change.source,
                "target": change.target,
                "direction": change.direction,
                "aborted": change.abort_at is not None,
                "returning": change.returning,
            }
        )
        agent.lane_change = None
        agent.last_lane_change = t
        agent.wander = 0.0  # at the centre of its new lane

    def _abort_lane_change(self, agent: Agent, t: float) -> None:
        """Give the lane change up and steer back to the centre of the lane it left."""
        change = agent.lane_change
        source = self.map.lanes[change.source]
        hint = agent.s + agent.lane.road_station - source.road_station
        s_source, d_source = source.centre.project_near(agent.x, agent.y, hint, 30.0)
        self.finish_lane_change(agent, t)
        self._start_lane_change(
            agent, -change.direction, source, s_source, d_source, t, returning=True
        )

    def _leader_on(self, agent: Agent, lane: Lane, s: float, occupancy) -> Obstacle | None:
        lanes = [(lane, -s)]
        offset = lane.length - s
        for nxt in lane.successors[:1]:
            lanes.append((self.map.lanes[nxt], offset))
        return self.leader(agent, occupancy, lanes)

    def force_lane_change(self, agent: Agent, direction: int, t: float) -> bool:
        """Start a lane change of ``agent`` to its left (``direction`` 1) or right (-1) now,
        whatever its gaps: a scripted manoeuvre (a cut-in). False if there is no lane."""
        neighbour = agent.lane.left if direction > 0 else agent.lane.right
        if agent.lane_change is not None or neighbour is None:
            return False
        target = self.map.lanes[neighbour]
        hint = agent.s + agent.lane.road_station - target.road_station
        s_target, d_target = target.centre.project_near(agent.x, agent.y, hint, 10.0)
        self._start_lane_change(agent, direction, target, s_target, d_target, t)
        agent.intent = Intent.CHANGE_LANE_LEFT if direction > 0 else Intent.CHANGE_LANE_RIGHT
        agent.intent_since = t
        return True

    def _start_lane_change(
        self,
        agent: Agent,
        direction: int,
        target: Lane,
        s: float,
        d: float,
        t: float,
        returning: bool = False,
        abortable: bool = False,
    ) -> None:
        """``abortable``: a discretionary change the driver may give up (merges, exits and
        scripted changes are not)."""
        cfg = self.cfg
        width = abs(d)
        nominal = agent.driver.lane_change_duration
        if cfg.lane_change_jitter > 0:
            nominal *= 1.0 + float(self.rng.uniform(-1.0, 1.0)) * cfg.lane_change_jitter
        abort_at = None
        share = cfg.lane_change_abort_share
        if abortable and share > 0 and self.rng.random() < share:
            abort_at = float(self.rng.uniform(0.2, 0.4))  # before the marking (0.5)
        # A quintic's peak lateral speed is 1.875 w/T and its peak acceleration 5.77 w/T².
        duration = max(
            nominal,
            1.875 * width / cfg.max_lateral_speed,
            math.sqrt(5.77 * width / cfg.max_lateral_accel),
            cfg.min_lane_change_time,
        )
        duration = min(duration, cfg.max_lane_change_time)
        agent.lane_change = LaneChange(
            agent.lane.id,
            target.id,
            direction,
            t,
            duration,
            d,
            max(agent.speed, 0.0),
            abort_at=abort_at,
            returning=returning,
        )
        agent.lane = target
        agent.s, agent.d = s, d
        agent.route = []
        agent.controller.steer_pid.reset()

    # -- path ----------------------------------------------------------------------------
    def plan_paths(self, agents: list[Agent], t: float) -> None:
        """Way points of the next ``PATH_HORIZON`` s for each agent: along its route at the
        planned speed and lateral offset. Only the views and trajectory prediction need
        them, so they are made at the readout rate, not every control tick."""
        times = np.linspace(0.0, PATH_HORIZON, PATH_POINTS + 1)[1:]
        for agent in agents:
            travelled = distance_ahead(max(agent.speed, 0.0), agent.planned_accel, times)
            offsets = np.array([agent.planned_offset(ahead) for ahead in travelled])
            agent.path = route_positions(self.route_lanes(agent), travelled, offsets)


def distance_ahead(speed: float, accel: float, times: np.ndarray) -> np.ndarray:
    """Metres travelled after ``times`` s from ``speed`` at a constant ``accel``; when
    braking, the distance stops growing where the vehicle would stop."""
    travelled = speed * times + 0.5 * accel * times * times
    if accel < 0.0:
        stop_time = speed / -accel
        travelled = np.where(times > stop_time, speed * stop_time / 2, travelled)
    return np.maximum(travelled, 0.0)


def route_positions(
    lanes: list[tuple[Lane, float]], distances: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """Points ``distances`` m ahead along route ``lanes`` (each paired with the distance
    from the vehicle to its start), at lateral ``offsets``."""
    starts = np.array([start for _, start in lanes])
    which = np.clip(np.searchsorted(starts, distances, side="right") - 1, 0, len(lanes) - 1)
    points = np.empty((len(distances), 2))
    for k in np.unique(which):
        lane, start = lanes[k]
        mask = which == k
        points[mask] = lane.position(distances[mask] - start, offsets[mask])
    return points


def _toward(hd_map: HDMap, lane: Lane, target: Lane, wanted: set[str]) -> bool:
    """Whether moving from ``lane`` into ``target`` gets closer to a ``wanted`` lane."""
    if target.id in wanted:
        return True
    indices = [hd_map.lanes[w].index for w in wanted]
    return min(abs(target.index - i) for i in indices) < min(abs(lane.index - i) for i in indices)


def _connector_conflicts(hd_map: HDMap) -> dict[str, list[str]]:
    """Connectors whose paths cross, other than a left turn and the oncoming traffic it
    yields to (handled by gap acceptance): a vehicle may not enter while another is on one."""
    connectors = [lane for lane in hd_map.lanes.values() if lane.kind == LaneKind.CONNECTOR]
    conflicts: dict[str, list[str]] = defaultdict(list)
    for i, a in enumerate(connectors):
        for b in connectors[i + 1 :]:
            if a.predecessors == b.predecessors or a.successors == b.successors:
                continue
            if b.id in a.yields_to or a.id in b.yields_to:
                continue
            pa, pb = a.centre.points, b.centre.points
            if np.linalg.norm(pa.mean(0) - pb.mean(0)) > 60:
                continue
            gaps = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=-1)
            if gaps.min() < 2.5:
                conflicts[a.id].append(b.id)
                conflicts[b.id].append(a.id)
    return dict(conflicts)
