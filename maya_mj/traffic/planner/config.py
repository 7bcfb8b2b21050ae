"""The planner's options and what it finds ahead."""

from __future__ import annotations

from dataclasses import dataclass

from maya_mj.traffic.agent import Agent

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
    # m/s: below it a driver's MOBIL is symmetric, as congested traffic overtakes on either
    # side (German StVO §7(2)); 0: keep right at every speed (the plain presets)
    keep_right_speed: float = 0.0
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
