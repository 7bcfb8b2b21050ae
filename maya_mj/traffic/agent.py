"""What the planner knows about one vehicle: where it is on its lane, its plan, its label."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from maya_mj.traffic.control import VehicleController
from maya_mj.traffic.drivers import DriverProfile
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import CPU, MIN_PACE_SPEED
from maya_mj.vehicle.params import VehicleParams
from maya_mj.world.lanes import Lane


def quintic(progress: float) -> float:
    """0 → 1 with zero slope and curvature at both ends: the lateral lane-change profile."""
    return CPU.quintic(float(progress))


@dataclass
class LaneChange:
    """A lateral move onto ``target`` along a quintic profile over ``duration`` seconds.

    The profile's clock runs in real time while the vehicle moves at 8 m/s or more (or at
    the speed the change began at, if slower), and proportionally slower below. A merge
    begun from a standstill (at the end of an acceleration lane) therefore moves across as
    the vehicle rolls, instead of finishing on the spot.
    """

    source: str
    target: str
    direction: int  # +1 to the left, -1 to the right
    start_time: float
    duration: float  # s planned
    start_offset: float  # the vehicle's d on the target lane when the change began
    start_speed: float
    elapsed: float = 0.0  # s of profile run so far
    abort_at: float | None = None  # the progress at which the driver gives it up, if they do
    returning: bool = False  # the way back of an aborted change

    def advance(self, dt: float, speed: float) -> None:
        self.elapsed += dt * CPU.lane_change_pace(float(speed), self.start_speed)

    def progress(self) -> float:
        return self.elapsed / self.duration

    def offset(self, ahead: float = 0.0) -> float:
        """Planned d on the target lane ``ahead`` s of profile from now."""
        return self.start_offset * (1.0 - CPU.quintic((self.elapsed + ahead) / self.duration))

    def lateral_acceleration(self, ahead: float = 0.0) -> float:
        """Second time derivative of :meth:`offset`."""
        u = (self.elapsed + ahead) / self.duration
        return -self.start_offset * CPU.quintic_curvature(u) / self.duration**2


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
    # Added to the road station so that the recorded s runs on continuously when the route
    # passes from one road to the next (junctions, ramps).
    station_offset: float = 0.0
    wander: float = 0.0  # m, the driver's current drift off the lane's centre (lane keeping)
    # An outside driver (the control port, a scoring planner, an RL agent) steers it: the
    # planner starts no lane change for it, and its lane is the one under it.
    driven_from_outside: bool = False
    # Why it was taken off the map (Simulation._despawn): "end_of_road", "off_road",
    # "overturned" or "replaced"; None while it is on the map.
    left: str | None = None

    @property
    def length(self) -> float:
        return self.params.chassis.length

    @property
    def width(self) -> float:
        return self.params.chassis.width

    def frenet_on(self, lane: Lane, window: float) -> tuple[float, float]:
        """Its ``(s, d)`` on ``lane``, another lane of the road it is on, searched within
        ``window`` m of where it is abreast (the road's stations line the lanes up)."""
        hint = self.s + self.lane.road_station - lane.road_station
        return lane.centre.project_near(self.x, self.y, hint, window)

    def physical_lane(self) -> tuple[str, float]:
        """The lane the vehicle is in by where it is (its nearest lane centre), with that
        centre's offset from the planner's lane. The planner moves a vehicle onto its
        target lane the moment it decides to change; what a perception stack records, and
        a predictor reads, must not show the decision so."""
        width = self.lane.width
        if self.lane_change is None or abs(self.d) <= 0.5 * width:
            return self.lane.id, 0.0
        return self.lane_change.source, math.copysign(width, self.d)

    def planned_offset(self, ahead: float = 0.0) -> float:
        """Planned d on the current lane ``ahead`` m down the road."""
        change = self.lane_change
        if change is None:
            return self.wander
        return change.offset(ahead / max(self.speed, MIN_PACE_SPEED))

    def planned_curvature(self, ahead: float = 0.0) -> float:
        """Curvature of the planned path relative to the lane (a lane change's S-bend)."""
        change = self.lane_change
        if change is None:
            return 0.0
        speed = max(self.speed, MIN_PACE_SPEED)
        return change.lateral_acceleration(ahead / speed) / (speed * speed)
