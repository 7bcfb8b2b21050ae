"""The intent label of a plan: the term that governs it, held ``min_intent_time`` so that
it names a manoeuvre, not a flicker of the car-following term. The rules are one traffic
kernel (:func:`maya_mj.traffic.kernels.make_traffic_kernels`'s ``intent_label``), which the
MJX backend maps over its vehicles."""

from __future__ import annotations

from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import CPU
from maya_mj.traffic.planner.config import PlannerConfig

_INTENTS = tuple(Intent)  # by value


class IntentLabels:
    """Each agent's intent (a mixin of :class:`Planner`)."""

    cfg: PlannerConfig

    def _intent(
        self, agent, leader_gap, leader_speed, stop, stop_gap, free, follow, stopping, desired,
        speed, t,
    ) -> Intent:  # fmt: skip
        """The label of ``agent``'s plan this tick: the speed plan's terms (``free``,
        ``follow``, ``stopping``, from ``CPU.speed_plan`` with these leader and ``stop``
        inputs) and the agent's plan (``planned_accel``, ``hold``) and lane change."""
        cfg = self.cfg
        change = agent.lane_change
        # An attempt given up before the marking, and the way back, are lane keeping to the
        # labels, as to a recording's (which need a crossing).
        changing = change is not None and not change.returning and change.abort_at is None
        left = change is not None and change.direction > 0
        label = CPU.intent_label(
            int(agent.intent), agent.intent_since, t, changing,
            int(Intent.CHANGE_LANE_LEFT if left else Intent.CHANGE_LANE_RIGHT), stop,
            agent.hold, stop_gap, free, follow, stopping, speed, desired, agent.planned_accel,
            leader_gap, leader_speed, *agent.driver.idm_terms, cfg.min_intent_time,
            cfg.stop_decel, cfg.follow_enter, cfg.follow_exit, cfg.speed_change_accel,
            cfg.speed_change_exit,
        )  # fmt: skip
        return _INTENTS[label]
