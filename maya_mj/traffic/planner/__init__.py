"""The basic path planner: for every vehicle, an intent, a speed plan and a path.

Layered as in HighwayEnv: the IDM picks the acceleration behind whatever is ahead (a
vehicle, a red light's stop line, the end of a lane), MOBIL picks discretionary lane
changes, and the route (exit ramps, turn lanes, acceleration lanes) forces mandatory ones.
The intent is the term that governs the plan: a lane change while one runs, ``stop`` while
a stop constraint brakes the vehicle or holds it, ``car_follow`` while a leader does,
``accelerate``/``decelerate`` while the vehicle closes on a new target speed, and
``lane_keep`` otherwise. A label is held at least ``min_intent_time`` so that it describes
a manoeuvre, not a flicker of the car-following term.

One module a layer: :mod:`~maya_mj.traffic.planner.perception` (vehicles and stops around
each agent), :mod:`~maya_mj.traffic.planner.routing` (routes and positions along them),
:mod:`~maya_mj.traffic.planner.lane_changes` (MOBIL, gap acceptance, mandatory and scripted
changes), :mod:`~maya_mj.traffic.planner.labels` (the intent) and
:mod:`~maya_mj.traffic.planner.plan` (the :class:`Planner` that joins them: speed plan,
drift in the lane, paths); the options in :mod:`~maya_mj.traffic.planner.config`.
"""

from maya_mj.traffic.planner.config import (
    FORK_LENGTH,
    LOOKAHEAD,
    PATH_HORIZON,
    PATH_POINTS,
    STOP_LINE_MARGIN,
    Obstacle,
    PlannerConfig,
)
from maya_mj.traffic.planner.plan import Planner
from maya_mj.traffic.planner.routing import distance_ahead, route_positions

__all__ = [
    "FORK_LENGTH",
    "LOOKAHEAD",
    "PATH_HORIZON",
    "PATH_POINTS",
    "STOP_LINE_MARGIN",
    "Obstacle",
    "Planner",
    "PlannerConfig",
    "distance_ahead",
    "route_positions",
]
