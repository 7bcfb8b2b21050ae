"""Traffic lights: fixed-time phase plans, and the light state at any time."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum


class LightState(StrEnum):
    GREEN = "green"
    YELLOW = "yellow"
    RED = "red"


@dataclass(frozen=True)
class Phase:
    state: LightState
    duration: float  # s


@dataclass
class TrafficLight:
    """One signal head: its cycle of phases, shifted by ``offset``, and the lanes it governs.

    An intersection's heads share one cycle length; the offsets set who goes first, and an
    all-red interval between conflicting greens clears the junction.
    """

    id: str
    position: tuple[float, float]
    heading: float  # the direction the governed traffic travels, rad
    phases: list[Phase]
    offset: float = 0.0  # s into the cycle at t = 0
    lanes: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.phases or any(p.duration <= 0 for p in self.phases):
            raise ValueError(f"traffic light {self.id!r}: phases need positive durations")

    @property
    def cycle(self) -> float:
        return sum(p.duration for p in self.phases)

    def state_at(self, t: float) -> LightState:
        return self.phase_at(t)[0]

    def phase_at(self, t: float) -> tuple[LightState, float]:
        """The state at time ``t`` and the seconds it has left."""
        into = (t + self.offset) % self.cycle
        for phase in self.phases:
            if into < phase.duration:
                return phase.state, phase.duration - into
            into -= phase.duration
        return self.phases[-1].state, 0.0

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "position": list(self.position),
            "heading": self.heading,
            "phases": [{"state": p.state.value, "duration": p.duration} for p in self.phases],
            "offset": self.offset,
            "lanes": list(self.lanes),
        }

    @classmethod
    def from_dict(cls, data: dict) -> TrafficLight:
        return cls(
            id=data["id"],
            position=tuple(data["position"]),
            heading=float(data["heading"]),
            phases=[Phase(LightState(p["state"]), float(p["duration"])) for p in data["phases"]],
            offset=float(data["offset"]),
            lanes=list(data["lanes"]),
        )


def two_way_plan(green: float, yellow: float, all_red: float) -> tuple[list[Phase], float]:
    """A fixed-time plan for a crossing of two streets.

    Returns the phases of every head (green, yellow, then red through the other street's
    green and both all-red intervals) and the offset that puts the crossing street's heads
    half a cycle later, so that each green starts ``all_red`` after the other's yellow ends.
    """
    phases = [
        Phase(LightState.GREEN, green),
        Phase(LightState.YELLOW, yellow),
        Phase(LightState.RED, green + yellow + 2 * all_red),
    ]
    return phases, green + yellow + all_red
