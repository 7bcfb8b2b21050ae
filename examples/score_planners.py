"""Planners for ``python -m maya_mj.bridge.score planner=examples.score_planners:NAME``.

Each is a function ``(observation, info) -> controls`` on the observation of
``maya_mj.bridge.envs`` (``ego``: speed, acceleration, lane offset, heading, lane width, intent).
"""

from __future__ import annotations

import math


def hold_lane(observation: dict, info: dict) -> dict:
    """Pure pursuit on the ego's lane at 20 m/s, blind to other traffic: a lower bound."""
    speed, _, offset, heading, _, _ = (float(v) for v in observation["ego"])
    preview = max(8.0, speed)
    ahead = offset + preview * math.sin(heading)
    steering = math.atan(2.85 * -2.0 * ahead / (preview * preview)) / 0.61
    effort = 0.1 * (20.0 - speed)
    return {
        "steering": max(min(steering, 1.0), -1.0),
        "throttle": max(min(effort, 1.0), 0.0),
        "brake": max(min(-effort, 1.0), 0.0),
    }
