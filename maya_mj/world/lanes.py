"""Lanes: centre lines with Frenet coordinates, and how lanes connect.

A lane answers ``position(s, d)``, ``local_coordinates(xy)`` and ``heading_at(s)``, as in
HighwayEnv; everything that needs Frenet coordinates asks the lane. ``s`` runs along the
centre line from its start, ``d`` is the signed offset across it, positive to the left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numba
import numpy as np


@numba.njit(cache=True)
def _project_near(stations, points, directions, lengths, x, y, s_hint, window):
    """:meth:`Polyline.project_near` on the polyline's arrays."""
    last = len(directions) - 1
    k0 = min(max(np.searchsorted(stations, s_hint - window) - 1, 0), last)
    k1 = max(min(np.searchsorted(stations, s_hint + window), last), k0)
    best_distance, best_s, best_d = math.inf, 0.0, 0.0
    for k in range(k0, k1 + 1):
        ux, uy = directions[k, 0], directions[k, 1]
        rx, ry = x - points[k, 0], y - points[k, 1]
        along = rx * ux + ry * uy
        if along < 0.0 and k > 0:
            along = 0.0
        elif along > lengths[k] and k < last:
            along = lengths[k]
        gx, gy = rx - along * ux, ry - along * uy
        distance = gx * gx + gy * gy
        if distance < best_distance:
            best_distance, best_s, best_d = distance, stations[k] + along, ux * gy - uy * gx
    return best_s, best_d


@numba.njit(cache=True)
def _heading_near(stations, headings, s):
    """:meth:`Polyline.heading_at` of one station, on the polyline's arrays."""
    return np.interp(min(max(s, 0.0), stations[-1]), stations, headings)


class Polyline:
    """A planar curve through way points, with arc length and Frenet projection.

    Between way points the curve is straight; headings are interpolated so that steering
    along a finely sampled arc is smooth.
    """

    def __init__(self, points: np.ndarray) -> None:
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError(f"a polyline needs (N>=2, 2) points, got shape {points.shape}")
        step = np.diff(points, axis=0)
        length = np.hypot(step[:, 0], step[:, 1])
        if np.any(length <= 1e-9):
            raise ValueError("a polyline's way points must not repeat")
        self.points = points
        self.segment_length = length
        self.direction = step / length[:, None]
        self.stations = np.concatenate([[0.0], np.cumsum(length)])
        self._curvature: list[float] | None = None
        self.length = float(self.stations[-1])
        heading = np.arctan2(self.direction[:, 1], self.direction[:, 0])
        # Heading at each way point: the mean of the adjacent segments' (unwrapped).
        unwrapped = np.unwrap(heading)
        self._point_heading = np.concatenate(
            [[unwrapped[0]], 0.5 * (unwrapped[:-1] + unwrapped[1:]), [unwrapped[-1]]]
        )

    def _segment(self, s: np.ndarray) -> np.ndarray:
        return np.clip(
            np.searchsorted(self.stations, s, side="right") - 1, 0, len(self.direction) - 1
        )

    def position(self, s, d=0.0) -> np.ndarray:
        """World (x, y) at station ``s`` and offset ``d``; extrapolates straight past the ends."""
        s = np.asarray(s, dtype=np.float64)
        d = np.asarray(d, dtype=np.float64)
        k = self._segment(s)
        along = s - self.stations[k]
        direction = self.direction[k]
        normal = np.stack([-direction[..., 1], direction[..., 0]], axis=-1)
        return self.points[k] + direction * along[..., None] + normal * d[..., None]

    def heading_at(self, s) -> np.ndarray:
        """Tangent heading (rad, counter-clockwise from x) at station ``s``."""
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        return np.interp(s, self.stations, self._point_heading)

    def heading_near(self, s: float) -> float:
        """:meth:`heading_at` for one station, compiled: the readouts' fast path."""
        return _heading_near(self.stations, self._point_heading, float(s))

    def curvature_at(self, s) -> np.ndarray:
        """Signed curvature (1/m, positive turning left) from the heading's rate along s."""
        s = np.asarray(s, dtype=np.float64)
        ds = 2.0
        return (self.heading_at(s + ds) - self.heading_at(s - ds)) / (2 * ds)

    def curvature_table(self) -> np.ndarray:
        """:meth:`curvature_at` every metre from the start: :meth:`curvature_near`'s table."""
        return self.curvature_at(np.arange(0.0, self.length + 1.0, 1.0))

    def curvature_near(self, s: float) -> float:
        """:meth:`curvature_at` for one station, from a table: the controllers' fast path."""
        if self._curvature is None:
            self._curvature = self.curvature_table().tolist()
        values = self._curvature
        k = min(max(int(s), 0), len(values) - 1)
        return values[k]

    def local_coordinates(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """Frenet ``(s, d)`` of world points ``xy`` (..., 2): the nearest point of the curve.

        Past either end, ``s`` continues along the end segment's line (negative before the
        start, beyond ``length`` after the end).
        """
        xy = np.asarray(xy, dtype=np.float64)
        flat = xy.reshape(-1, 2)
        rel = flat[:, None, :] - self.points[None, :-1, :]
        along = np.einsum("nki,ki->nk", rel, self.direction)
        # The end segments extend straight, so that points off the ends project onto them.
        lowest = np.zeros_like(self.segment_length)
        highest = self.segment_length.copy()
        lowest[0], highest[-1] = -np.inf, np.inf
        inner = np.clip(along, lowest, highest)
        foot = self.points[None, :-1, :] + self.direction[None] * inner[..., None]
        gap = flat[:, None, :] - foot
        distance = np.einsum("nki,nki->nk", gap, gap)
        k = np.argmin(distance, axis=1)
        rows = np.arange(len(flat))
        s = self.stations[k] + inner[rows, k]
        direction = self.direction[k]
        g = gap[rows, k]
        d = direction[:, 0] * g[:, 1] - direction[:, 1] * g[:, 0]
        shape = xy.shape[:-1]
        return s.reshape(shape), d.reshape(shape)

    def project_near(
        self, x: float, y: float, s_hint: float, window: float = 12.0
    ) -> tuple[float, float]:
        """Frenet ``(s, d)`` of one point, searching only the segments within ``window`` m of
        ``s_hint``: the per-tick localisation of a vehicle that knows roughly where it is.

        Compiled by numba over a few segments: the planner, the controllers and the
        readouts ask it for every vehicle every tick.
        """
        return _project_near(
            self.stations, self.points, self.direction, self.segment_length,
            float(x), float(y), float(s_hint), float(window),
        )  # fmt: skip

    def offset(self, d: float) -> Polyline:
        """The parallel curve at lateral offset ``d`` (left positive)."""
        normal = np.stack([-np.sin(self._point_heading), np.cos(self._point_heading)], axis=-1)
        # Scale the mitre so that segments stay exactly ``d`` apart at the joints.
        half_turn = np.concatenate(
            [
                [0.0],
                0.5 * np.diff(np.unwrap(np.arctan2(self.direction[:, 1], self.direction[:, 0]))),
                [0.0],
            ]
        )
        return Polyline(self.points + normal * (d / np.cos(half_turn))[:, None])

    def sub(self, s0: float, s1: float, spacing: float = 2.0) -> np.ndarray:
        """Way points from station ``s0`` to ``s1``, about ``spacing`` apart, both ends kept."""
        n = max(int(math.ceil(abs(s1 - s0) / spacing)), 1)
        return self.position(np.linspace(s0, s1, n + 1))


class LaneKind(StrEnum):
    DRIVING = "driving"
    ENTRANCE_RAMP = "entrance_ramp"
    EXIT_RAMP = "exit_ramp"
    CONNECTOR = "connector"  # a path through an intersection
    U_TURN = "u_turn"


class Turn(StrEnum):
    STRAIGHT = "straight"
    LEFT = "left"
    RIGHT = "right"
    U_TURN = "u_turn"


@dataclass
class Lane:
    """One lane: its centre line, width, what it connects to and which light governs it.

    ``left`` and ``right`` name the adjacent lanes in the same direction that a vehicle may
    change into; ``successors`` the lanes it may continue onto at its end. ``road`` names
    the road (carriageway or street direction) whose reference line gives the dataset's
    Frenet ``s`` and ``d``; ``road_offset`` is this lane's centre's ``d`` on it.
    """

    id: str
    centre: Polyline
    width: float
    road: str
    road_offset: float = 0.0
    road_station: float = 0.0  # the road's s at this lane's s = 0
    index: int = 0  # 0 is the rightmost lane of its road
    kind: LaneKind = LaneKind.DRIVING
    turn: Turn = Turn.STRAIGHT
    speed_limit: float = 27.8  # m/s
    left: str | None = None
    right: str | None = None
    successors: list[str] = field(default_factory=list)
    predecessors: list[str] = field(default_factory=list)
    # A lane change into ``left``/``right`` is allowed over this station range (a dashed
    # marker); outside it the marker is solid.
    change_from: float = 0.0
    change_to: float = math.inf
    stop_line: float | None = None  # station of the stop line, if a light governs the end
    traffic_light: str | None = None
    # Connectors that cross this one and have right of way over it (an unprotected left
    # turn yields to oncoming straight and right-turning traffic).
    yields_to: list[str] = field(default_factory=list)

    @property
    def length(self) -> float:
        return self.centre.length

    def position(self, s, d=0.0) -> np.ndarray:
        return self.centre.position(s, d)

    def heading_at(self, s) -> np.ndarray:
        return self.centre.heading_at(s)

    def local_coordinates(self, xy) -> tuple[np.ndarray, np.ndarray]:
        return self.centre.local_coordinates(xy)
