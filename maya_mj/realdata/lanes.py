"""The lanelet graph of a recording: where a vehicle drives and its Frenet coordinates there.

A vehicle's ``s`` and ``d`` are measured in the Frenet frame of the lanelet it drives in,
and carried on across lanelets so that they stay continuous along its whole track: when it
passes into a successor, ``s`` runs on; when it crosses into a neighbour, ``d`` keeps
counting from the lane it came from, so a lane change to the left shows as ``d`` rising by
a lane width, as in the simulator (where ``d`` is measured from the road's reference line).
Successor lanelets chained this way are the vehicle's reference line.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.path import Path as Polygon

from maya_mj.realdata.scenario import Lanelet

# A point this far (m) outside every lanelet still counts as in the one it was last in:
# the tracked centre of a vehicle at the map's edge, or a lanelet drawn a little narrow.
OFF_MAP_MARGIN = 1.5
# A lanelet counts for a vehicle only if the vehicle heads along it within this angle.
MAX_HEADING_OFFSET = np.pi / 2


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Angles in [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


class Centreline:
    """A polyline with its arc length; projects points to (s, d, tangent angle).

    Points before the first vertex or past the last are projected onto the end segments
    extended, so that coordinates stay smooth where a vehicle passes between lanelets.
    """

    def __init__(self, points: np.ndarray, widths: np.ndarray) -> None:
        keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6]
        self.points = points[keep]
        self.widths = widths[keep]
        if len(self.points) < 2:
            raise ValueError("a centre line needs two distinct points")
        self.segments = np.diff(self.points, axis=0)
        self.lengths = np.linalg.norm(self.segments, axis=1)
        self.stations = np.r_[0.0, np.cumsum(self.lengths)]
        self.angles = np.arctan2(self.segments[:, 1], self.segments[:, 0])

    @property
    def length(self) -> float:
        return float(self.stations[-1])

    def project(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, d, tangent angle)`` of points (N, 2); ``d`` positive to the left."""
        rel = xy[:, None, :] - self.points[None, :-1, :]  # (N, M-1, 2)
        t = np.einsum("nmk,mk->nm", rel, self.segments) / self.lengths**2
        t[:, 1:] = np.maximum(t[:, 1:], 0.0)
        t[:, :-1] = np.minimum(t[:, :-1], 1.0)
        foot = self.points[None, :-1, :] + t[..., None] * self.segments[None]
        distance = np.linalg.norm(xy[:, None, :] - foot, axis=-1)
        k = distance.argmin(axis=1)
        rows = np.arange(len(xy))
        seg = self.segments[k]
        cross = seg[:, 0] * rel[rows, k, 1] - seg[:, 1] * rel[rows, k, 0]
        s = self.stations[k] + t[rows, k] * self.lengths[k]
        d = cross / self.lengths[k]
        return s, d, self.angles[k]

    def width_at(self, s: np.ndarray) -> np.ndarray:
        return np.interp(s, self.stations, self.widths)


@dataclass
class Placement:
    """A track's frames on the lanelet graph (each array (N,))."""

    lanelet: np.ndarray  # lanelet id, -1 where the vehicle is on none
    s: np.ndarray  # continuous along the track
    d: np.ndarray  # continuous across lanelets, positive to the left
    lane_offset: np.ndarray  # from the centre of the lanelet the vehicle is in, to the left
    heading: np.ndarray  # yaw relative to the lanelet's tangent, positive to the left
    lane_index: np.ndarray  # same-direction lanelets to the right (0: the rightmost)
    lane_width: np.ndarray
    side: np.ndarray  # per frame, the lanelet change into it: +1 left, -1 right, 0 none


class LaneGraph:
    """Lanelets with their polygons, centre lines and neighbourhoods."""

    def __init__(self, lanelets: dict[int, Lanelet]) -> None:
        self.lanelets = lanelets
        self.centres: dict[int, Centreline] = {}
        self.polygons: dict[int, Polygon] = {}
        self.boxes: dict[int, np.ndarray] = {}
        for lid, lanelet in lanelets.items():
            widths = np.linalg.norm(lanelet.left_bound - lanelet.right_bound, axis=1)
            if len(widths) != len(lanelet.centre):
                widths = np.full(len(lanelet.centre), float(np.median(widths)))
            self.centres[lid] = Centreline(lanelet.centre, widths)
            outline = np.vstack([lanelet.left_bound, lanelet.right_bound[::-1]])
            self.polygons[lid] = Polygon(outline)
            self.boxes[lid] = np.r_[
                outline.min(0) - OFF_MAP_MARGIN, outline.max(0) + OFF_MAP_MARGIN
            ]
        self._lane_index = {lid: self._count_right(lid) for lid in lanelets}

    def _count_right(self, lid: int) -> int:
        count, seen = 0, {lid}
        while (right := self.lanelets[lid].right) is not None and right not in seen:
            seen.add(right)
            count, lid = count + 1, right
        return count

    def lane_index(self, lid: int) -> int:
        return self._lane_index[lid]

    def side_of(self, source: int, target: int) -> int | None:
        """How ``target`` lies from ``source``: 0 along the lane (the same lanelet, a
        successor or a predecessor), +1 a left neighbour, -1 a right one, also where the
        switch happens at a lanelet's end (the neighbour's successor, the successor's
        neighbour); None if unrelated (a jump across an intersection, say). A neighbour
        counts whichever of the two names the other: maps that contradict themselves (1
        names 2 its left, 2 names 3 its right) still give the change from 2 into 1."""
        a, b = self.lanelets[source], self.lanelets[target]
        if source == target or target in a.successors or target in a.predecessors:
            return 0
        along = [a, *(self.lanelets[k] for k in (*a.successors, *a.predecessors))]
        for direction, attribute in ((1, "left"), (-1, "right")):
            beside = {getattr(x, attribute) for x in along} - {None}
            reach = set(beside)
            for k in beside:
                reach |= set(self.lanelets[k].successors) | set(self.lanelets[k].predecessors)
            if b.id in reach:
                return direction
        ids = {x.id for x in along}
        for direction, attribute in ((1, "right"), (-1, "left")):  # the target names the source
            if getattr(b, attribute) in ids:
                return direction
        return None

    def _containing(self, xy: np.ndarray) -> dict[int, np.ndarray]:
        """For each lanelet near the track, which of its points lie inside it."""
        inside = {}
        low, high = xy.min(0), xy.max(0)
        for lid, box in self.boxes.items():
            if np.any(high < box[:2]) or np.any(low > box[2:]):
                continue
            mask = self.polygons[lid].contains_points(xy)
            if mask.any():
                inside[lid] = mask
        return inside

    def place(self, xy: np.ndarray, yaw: np.ndarray) -> Placement:
        """Place a track on the graph and give it continuous Frenet coordinates.

        At each frame the vehicle is in a lanelet that contains its centre and that it heads
        along: the one it was in, else one it could have moved to (along or beside), else
        the one whose centre line is nearest. Off every lanelet it stays in the last one
        while within ``OFF_MAP_MARGIN`` of it; beyond that its frames are unplaced (-1).
        """
        n = len(xy)
        inside = self._containing(xy)
        # Each nearby lanelet's coordinates of every point, computed once.
        frenet = {lid: self.centres[lid].project(xy) for lid in inside}
        aligned = {
            lid: np.abs(wrap_angle(yaw - angle)) < MAX_HEADING_OFFSET
            for lid, (_, _, angle) in frenet.items()
        }
        lanelet = np.full(n, -1)
        previous = None
        for k in range(n):
            candidates = [lid for lid, mask in inside.items() if mask[k] and aligned[lid][k]]
            if previous is not None and previous in candidates:
                chosen = previous
            elif candidates:
                related = [
                    c
                    for c in candidates
                    if previous is None or self.side_of(previous, c) is not None
                ]
                chosen = min(related or candidates, key=lambda c: abs(frenet[c][1][k]))
            elif previous is not None:
                centre = self.centres[previous]
                limit = 0.5 * float(np.median(centre.widths)) + OFF_MAP_MARGIN
                s_k, d_k = frenet[previous][0][k], frenet[previous][1][k]
                beside = abs(d_k) <= limit
                along = -OFF_MAP_MARGIN <= s_k <= centre.length + OFF_MAP_MARGIN
                chosen = previous if beside and along else None
            else:
                chosen = None
            if chosen is not None:
                lanelet[k], previous = chosen, chosen
        s, d, heading = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        width, offset = np.full(n, np.nan), np.full(n, np.nan)
        side = np.zeros(n, dtype=np.int64)
        lane_index = np.zeros(n, dtype=np.int64)
        offset_s = offset_d = 0.0
        for k in range(n):
            lid = int(lanelet[k])
            if lid < 0:
                continue
            s_here, d_here, angle = frenet[lid]
            if k > 0 and lanelet[k - 1] >= 0 and lanelet[k - 1] != lid:
                # Carry the coordinates over: the previous point, seen from the new lanelet.
                offset_s, offset_d = s[k - 1] - s_here[k - 1], d[k - 1] - d_here[k - 1]
                side[k] = self.side_of(int(lanelet[k - 1]), lid) or 0
            elif k == 0 or lanelet[k - 1] < 0:
                offset_s = offset_d = 0.0
            s[k], d[k] = s_here[k] + offset_s, d_here[k] + offset_d
            offset[k] = d_here[k]
            heading[k] = wrap_angle(yaw[k] - angle[k])
            width[k] = self.centres[lid].width_at(s_here[k])
            lane_index[k] = self.lane_index(lid)
        return Placement(lanelet, s, d, offset, heading, lane_index, width, side)
