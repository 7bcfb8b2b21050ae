"""Lane changes: MOBIL's discretionary choice with gap acceptance, the route's mandatory
ones, their start (duration within the kinematic limits, a chance of giving up), end and
abort, and scripted ones."""

from __future__ import annotations

import numpy as np

from maya_mj.traffic.agent import Agent, LaneChange
from maya_mj.traffic.idm import idm_acceleration
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import CPU
from maya_mj.traffic.planner.config import PlannerConfig
from maya_mj.traffic.planner.routing import moves_toward
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind


class LaneChangeDecisions:
    """Starting, ending and giving up lane changes (a mixin of :class:`Planner`)."""

    map: HDMap
    cfg: PlannerConfig
    rng: np.random.Generator
    completed_lane_changes: list[dict]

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
            if mandatory and not moves_toward(self.map, lane, target, wanted):
                continue
            if wanted is not None and not mandatory and target.id not in wanted:
                continue  # a lane the route can go on from, for an overtake; no other
            s_target, d_target = agent.frenet_on(target, 10.0)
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
            ahead = self.leader_on(agent, target, s_target, occupancy)
            behind = self.follower(agent, target, s_target, occupancy)
            # Gap acceptance in time: a discretionary change leaves a full time gap to both
            # new neighbours; a mandatory one (a merge, an exit) accepts half of it.
            min_gap = agent.driver.min_gap + 1.0
            headway = cfg.accepted_time_gap * (0.5 if mandatory else 1.0)
            if ahead is not None and not CPU.gap_accepted(ahead.gap, min_gap, headway, speed):
                continue
            if behind is not None:
                if not CPU.gap_accepted(behind.gap, min_gap, headway, behind.speed):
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
            incentive = CPU.mobil_incentive(
                new_accel, current_accel, agent.driver.politeness, after
            )
            bias = CPU.keep_right_bias(direction, speed, cfg.keep_right_bias, cfg.keep_right_speed)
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
        s_source, d_source = agent.frenet_on(source, 30.0)
        self.finish_lane_change(agent, t)
        self._start_lane_change(
            agent, -change.direction, source, s_source, d_source, t, returning=True
        )

    def force_lane_change(self, agent: Agent, direction: int, t: float) -> bool:
        """Start a lane change of ``agent`` to its left (``direction`` 1) or right (-1) now,
        whatever its gaps: a scripted manoeuvre (a cut-in). False if there is no lane."""
        neighbour = agent.lane.left if direction > 0 else agent.lane.right
        if agent.lane_change is not None or neighbour is None:
            return False
        target = self.map.lanes[neighbour]
        s_target, d_target = agent.frenet_on(target, 10.0)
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
            draw = float(self.rng.uniform(-1.0, 1.0))
            nominal = CPU.lane_change_nominal(nominal, draw, cfg.lane_change_jitter)
        abort_at = None
        share = cfg.lane_change_abort_share
        if abortable and share > 0 and self.rng.random() < share:
            abort_at = float(self.rng.uniform(0.2, 0.4))  # before the marking (0.5)
        duration = CPU.lane_change_duration(
            nominal, width, cfg.max_lateral_speed, cfg.max_lateral_accel,
            cfg.min_lane_change_time, cfg.max_lane_change_time,
        )  # fmt: skip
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
