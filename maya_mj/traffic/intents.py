"""The driving intents: DESIGN.md's table, shared by the planner, the recorder and seer."""

from __future__ import annotations

from enum import IntEnum


class Intent(IntEnum):
    LANE_KEEP = 0
    CHANGE_LANE_RIGHT = 1
    CHANGE_LANE_LEFT = 2
    DECELERATE = 3
    ACCELERATE = 4
    CAR_FOLLOW = 5
    STOP = 6

    @property
    def label(self) -> str:
        return self.name.lower()


INTENT_NAMES = [intent.label for intent in Intent]
