"""The intent label of a plan: the term that governs it, held ``min_intent_time`` so that
it names a manoeuvre, not a flicker of the car-following term."""

from __future__ import annotations

from maya_mj.traffic.idm import interaction_share
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner.config import PlannerConfig


class IntentLabels:
    """Each agent's intent (a mixin of :class:`Planner`)."""

    cfg: PlannerConfig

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
