"""What the planner knows about one vehicle: where it is on its lane, its plan, its label."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from maya_mj.traffic.control import VehicleController
from maya_mj.traffic.drivers import DriverProfile
from maya_mj.traffic.intents import Intent
from maya_mj.vehicle.params import VehicleParams
from maya_mj.world.lanes import Lane


def quintic(progress: float) -> float:
    """0 → 1 with zero slope and curvature at both ends: the lateral lane-change profile."""
    u = min(max(progress, 0.0), 1.0)
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


@dataclass
class LaneChange:
    source: str
    target: str
    direction: int  # +1 to the left, -1 to the right
    start_time: float
    duration: float
    start_offset: float  # the vehicle's d on the target lane when the change began

    def offset(self, t: float) -> float:
        """Planned d on the target lane at time ``t``."""
        return self.start_offset * (1.0 - quintic((t - self.start_time) / self.duration))

    def progress(self, t: float) -> float:
        return (t - self.start_time) / self.duration


@dataclass
class Agent:
    uid: int  # unique over the episode: a respawned vehicle is a new one
    slot: int  # its body in the fleet
    name: str
    kind: str
    params: VehicleParams
    driver: DriverProfile
    controller: VehicleController
    lane: Lane
    s: float = 0.0
    d: float = 0.0
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    speed: float = 0.0
    route: list[str] = field(default_factory=list)  # the lanes after ``lane``
    turn: str | None = None  # the movement wanted at the end of this link
    exiting: bool = False  # a highway vehicle heading for the exit ramp
    cruise: float = 1.0  # the driver's current cruise speed over their usual one
    intent: Intent = Intent.LANE_KEEP
    intent_since: float = 0.0
    lane_change: LaneChange | None = None
    last_lane_change: float = -math.inf
    target_speed: float = 0.0
    planned_accel: float = 0.0
    hold: bool = False
    leader_gap: float = math.inf
    leader_speed: float = 0.0
    leader_uid: int | None = None
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    spawned_at: float = 0.0

    @property
    def length(self) -> float:
        return self.params.chassis.length

    def planned_offset(self, t: float) -> float:
        return 0.0 if self.lane_change is None else self.lane_change.offset(t)
