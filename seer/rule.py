"""A kinematic lane-change rule: the reference that a learnt predictor must beat.

A frame votes for a lane change where the vehicle is more than ``offset`` m from the centre
of its lane and moving further out at more than ``lateral_speed`` m/s. It needs only what a
tracker on a map gives (``d`` and ``lane_offset``), it knows nothing of the simulator, and
it is causal: the lateral speed is a backward difference over ``span`` frames. Its votes
go through the same decisions (hold, threshold) and event scores as a model's
(:class:`seer.tracks.TrackPredictions`), so it shows what the recordings allow.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from seer.events import LEFT, RIGHT
from seer.tracks import TrackPredictions, read_tracks

INTENTS = np.array([0, RIGHT, LEFT])  # the rule's classes: lane keep, right, left


@dataclass(frozen=True)
class LaneOffsetRule:
    offset: float = 0.9  # m from the lane's centre line
    lateral_speed: float = 0.3  # m/s towards the marking
    span: int = 3  # frames of the backward difference

    def describe(self) -> str:
        return f"{self.offset:g} m off the lane's centre, moving out at {self.lateral_speed:g} m/s"

    def votes(self, d: np.ndarray, lane_offset: np.ndarray, rate_hz: float) -> np.ndarray:
        """One-hot class "probabilities" (N, 3) over :data:`INTENTS`, frame by frame."""
        d = np.asarray(d, dtype=float)
        offset = np.asarray(lane_offset, dtype=float)
        if d.ndim != 1 or d.shape != offset.shape:
            raise ValueError(
                f"d and lane_offset must be 1-D of one length, got {d.shape}, {offset.shape}"
            )
        speed = np.zeros_like(d)  # a frame without ``span`` frames behind it does not vote
        if self.span > 0 and len(d) > self.span:
            speed[self.span :] = (d[self.span :] - d[: -self.span]) * rate_hz / self.span
        out = np.zeros((len(d), len(INTENTS)), np.float32)
        left = (offset > self.offset) & (speed > self.lateral_speed)
        right = (offset < -self.offset) & (speed < -self.lateral_speed)
        out[:, 0] = ~(left | right)
        out[:, 1], out[:, 2] = right, left
        return out

    def predict_tracks(self, folder: str | Path, split: str) -> TrackPredictions:
        """The rule's votes on every track of a split (``all``: every split)."""
        tracks, rate = read_tracks(folder, split, ["d", "lane_offset"])
        votes = [self.votes(t.frames["d"], t.frames["lane_offset"], rate) for t in tracks]
        return TrackPredictions(tracks, votes, INTENTS, rate)
