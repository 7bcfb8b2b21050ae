"""All lane centre lines of a map in flat arrays, for compiled code that walks routes.

A :class:`~maya_mj.world.lanes.Polyline` is a Python object with its own arrays; numba
cannot take a list of them. :class:`PackedCentres` lays every lane's way points end to end
(lane ``k``'s points are rows ``point_start[k]:point_start[k + 1]``, its segments the same
rows less the last) so that one compiled call can place points along any vehicle's route,
or project every vehicle onto its lane.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numba
import numpy as np

from maya_mj.numba_cache import njit_cached_by_sources
from maya_mj.world import lanes as lanes_module
from maya_mj.world.lanes import Lane, LaneKind, Polyline, Turn, _heading_near, _project_near
from maya_mj.world.road_tables import pack_lights

if TYPE_CHECKING:
    from maya_mj.world.hd_map import HDMap


def starts(counts) -> np.ndarray:
    """Where each of consecutive runs of ``counts`` rows begins, and past the last: run
    ``k`` is rows ``starts[k]:starts[k + 1]``."""
    return np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]).astype(np.int64)


class PackedLines:
    """Polylines laid end to end in flat arrays: line ``k``'s way points are rows
    ``point_start[k]:point_start[k + 1]``, its segments the same rows less the last (a
    segment row per point: the last point's row is never read)."""

    def __init__(self, lines: Sequence[Polyline]) -> None:
        self.point_start = starts([len(line.points) for line in lines])
        self.points = np.concatenate([line.points for line in lines])
        self.stations = np.concatenate([line.stations for line in lines])
        self.direction = np.concatenate(
            [np.vstack([line.direction, line.direction[-1:]]) for line in lines]
        )
        self.segment_length = np.concatenate(
            [np.append(line.segment_length, 0.0) for line in lines]
        )
        self.point_heading = np.concatenate([line._point_heading for line in lines])
        self.line_length = np.array([line.length for line in lines])


class PackedCentres(PackedLines):
    """The centre lines of ``lanes`` in flat arrays; :attr:`index` maps a lane id to its row."""

    def __init__(self, lanes: dict[str, Lane]) -> None:
        super().__init__([lane.centre for lane in lanes.values()])
        self.index = {lane_id: k for k, lane_id in enumerate(lanes)}
        # Each lane's curvature every metre (:meth:`Polyline.curvature_near`'s table).
        tables = [lane.centre.curvature_table() for lane in lanes.values()]
        self.curvature_start = starts([len(t) for t in tables])
        self.curvature = np.concatenate(tables)


@njit_cached_by_sources(__file__, lanes_module.__file__)
def project_on_line(points, stations, direction, segment_length, point_start, line, x, y,
                    hint, window):  # fmt: skip
    """:meth:`Polyline.project_near` of ``(x, y)`` onto line ``line`` of packed lines
    (:class:`PackedLines`' arrays): its ``(s, d)`` near station ``hint``."""
    a, b = point_start[line], point_start[line + 1]
    return _project_near(
        stations[a:b], points[a:b], direction[a : b - 1], segment_length[a : b - 1],
        x, y, hint, window,
    )  # fmt: skip


@njit_cached_by_sources(__file__, lanes_module.__file__)
def project_near_all(points, stations, direction, segment_length, point_start, line, x, y,
                     hint, window, s_out, d_out):  # fmt: skip
    """:func:`project_on_line` of point ``i`` (``x[i]``, ``y[i]``) onto line ``line[i]``
    near station ``hint[i]``, into ``s_out[i]`` and ``d_out[i]``."""
    for i in range(line.shape[0]):
        s_out[i], d_out[i] = project_on_line(
            points, stations, direction, segment_length, point_start, line[i], x[i], y[i],
            hint[i], window,
        )  # fmt: skip


@njit_cached_by_sources(__file__, lanes_module.__file__)
def heading_near_all(stations, point_heading, point_start, line, s, out):
    """:meth:`Polyline.heading_near` of station ``s[i]`` of packed line ``line[i]``, into
    ``out[i]``."""
    for i in range(line.shape[0]):
        a, b = point_start[line[i]], point_start[line[i] + 1]
        out[i] = _heading_near(stations[a:b], point_heading[a:b], s[i])


# The columns of :attr:`PackedLanes.numbers` (floats) and :attr:`PackedLanes.lists` (ints).
LENGTH, SPEED_LIMIT, WIDTH = range(3)
(SINK, STOP_LINE, TURNS_LEFT, LIGHT, APPROACH, SUCCESSORS, PREDECESSORS, CONFLICTS,
 YIELDS_TO) = range(9)  # fmt: skip


def _csr(lists: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """(start, items): list ``k`` is ``items[start[k]:start[k + 1]]``."""
    items = np.array([i for items in lists for i in items], dtype=np.int64)
    return starts([len(items) for items in lists]), items


class PackedLanes:
    """How the lanes of a map connect, their limits and their lights, in flat arrays for
    the compiled planner (:mod:`maya_mj.traffic.planner.perception`); lane ``k`` is row
    ``index[lane.id]``, as in :class:`PackedCentres`.

    ``numbers[k]`` holds lane ``k``'s length, speed limit and width; ``lists[k]`` whether
    its end leaves the map (a sink), whether it has a stop line, whether it turns left, its
    light's row (-1: none) in ``light_offset``, ``phase_duration`` and ``phase_state``
    (:func:`~maya_mj.world.road_tables.pack_lights`, the MJX backend's table of them),
    its first predecessor (-1: none: a yielding left turn's oncoming traffic comes from
    there) and the row in ``starts`` of each of its lists: successors, predecessors, the
    connectors that cross it and those it yields to, each ``items[starts[r]:starts[r + 1]]``.
    """

    def __init__(
        self, hd_map: HDMap, index: dict[str, int], conflicts: dict[str, list[str]]
    ) -> None:
        lanes = sorted(hd_map.lanes.values(), key=lambda lane: index[lane.id])
        light_index = {light_id: k for k, light_id in enumerate(hd_map.traffic_lights)}
        self.numbers = np.array([[lane.length, lane.speed_limit, lane.width] for lane in lanes])
        sinks = (LaneKind.DRIVING, LaneKind.EXIT_RAMP)
        groups: list[list[int]] = []
        rows = []
        for lane in lanes:
            lists = (lane.successors, lane.predecessors, conflicts.get(lane.id, ()), lane.yields_to)
            first = len(groups)
            groups += [[index[i] for i in ids] for ids in lists]
            rows.append([
                not lane.successors and lane.kind in sinks,
                lane.stop_line is not None,
                lane.turn == Turn.LEFT,
                light_index[lane.traffic_light] if lane.traffic_light is not None else -1,
                index[lane.predecessors[0]] if lane.predecessors else -1,
                first, first + 1, first + 2, first + 3,
            ])  # fmt: skip
        self.lists = np.array(rows, dtype=np.int64)
        self.starts, self.items = _csr(groups)
        lights = pack_lights(hd_map)
        self.light_offset = np.asarray(lights.offset, dtype=np.float64)
        self.phase_duration = np.asarray(lights.duration, dtype=np.float64)
        self.phase_state = np.asarray(lights.state, dtype=np.int64)


@numba.njit(cache=True)
def _position(points, stations, direction, first, last, s, d):
    """:meth:`Polyline.position` of one point on the line of rows ``first..last``."""
    lo, hi = first, last  # the segment: the last row at or before s, within the line
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if stations[mid] <= s:
            lo = mid
        else:
            hi = mid
    k = lo
    along = s - stations[k]
    ux, uy = direction[k, 0], direction[k, 1]
    return points[k, 0] + ux * along - uy * d, points[k, 1] + uy * along + ux * d


@numba.njit(cache=True)
def route_points(
    points, stations, direction, point_start, route_lane, route_start, route_count,
    distances, offsets, out,
):  # fmt: skip
    """Way points of every vehicle: ``distances[v, j]`` m ahead along vehicle ``v``'s route
    (its lanes ``route_lane[v, :route_count[v]]``, each with the distance from the vehicle to
    its start in ``route_start``) at lateral ``offsets[v, j]``, into ``out[v, j]``. As
    :func:`maya_mj.traffic.planner.routing.route_positions`: a distance falls on the last lane
    that starts at or before it, and past a lane's ends the line runs on straight."""
    for v in range(distances.shape[0]):
        n = route_count[v]
        for j in range(distances.shape[1]):
            distance = distances[v, j]
            k = 0
            while k + 1 < n and route_start[v, k + 1] <= distance:
                k += 1
            lane = route_lane[v, k]
            first, end = point_start[lane], point_start[lane + 1] - 2  # last segment's row
            x, y = _position(
                points, stations, direction, first, end + 1,
                distance - route_start[v, k], offsets[v, j],
            )  # fmt: skip
            out[v, j, 0], out[v, j, 1] = x, y
    return out
