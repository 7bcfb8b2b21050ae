"""An HD map's driving lanes and their roads' reference lines, as arrays: the MJX backend's map.

Every lane of a road runs parallel to the road's reference line (``Lane.road_offset`` m to
its left), as the highway builds them (:func:`maya_mj.world.highway.build_highway`). So a
vehicle's place on such a map is its road's Frenet frame: ``s`` the station on the
reference line, which every lane of the road shares, and ``d`` the offset from its lane's
centre. The tables are numpy here, so that the processes that build a batch of episode maps
import no JAX; :mod:`maya_mj.backends.mjx.roads` searches them on the device.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import LaneKind, Polyline

CURVATURE_STEP = 1.0  # m between entries of the curvature table, as Polyline.curvature_near


class Lanes(NamedTuple):
    """The driving lanes (L,): each on a road (:class:`Roads`), neighbours -1 where none."""

    road: Any  # int, the road whose reference line the lane follows
    length: Any  # m, its road's length: the stations where the lane ends
    width: Any  # m
    speed_limit: Any  # m/s
    left_lane: Any  # int
    right_lane: Any  # int
    road_offset: Any  # m, the lane centre's d on its road's reference line
    index: Any  # int, the lane's index on its road (0: outermost)


class Roads(NamedTuple):
    """Each road's reference line (R, P points), with the tables the projection reads."""

    points: Any  # (R, P, 2)
    stations: Any  # (R, P) arc length at each point
    direction: Any  # (R, P-1, 2) unit direction of each segment
    segment_length: Any  # (R, P-1)
    point_heading: Any  # (R, P) rad, unwrapped, as Polyline's
    curvature: Any  # (R, C) 1/m every CURVATURE_STEP m, as Polyline.curvature_near's table


class WorldMap(NamedTuple):
    lanes: Lanes
    roads: Roads


def shortest_segment(world_map: WorldMap) -> float:
    """m, the shortest segment of the map's reference lines (their padding included): it
    bounds how many segments a search window spans."""
    return float(np.min(world_map.roads.segment_length))


def driving_lanes(hd_map: HDMap) -> list:
    return [lane for lane in hd_map.lanes.values() if lane.kind == LaneKind.DRIVING]


def lane_km(hd_map: HDMap) -> float:
    """Kilometres of driving lane: what a traffic density (vehicles a lane-km) counts on."""
    return sum(lane.length for lane in driving_lanes(hd_map)) / 1000.0


def pack_map(hd_map: HDMap, points: int | None = None, curvature: int | None = None) -> WorldMap:
    """``hd_map``'s driving lanes and their roads as a :class:`WorldMap` of numpy arrays;
    ``points`` and ``curvature`` pad the reference lines and tables to a common size so that
    maps of one scene stack. An error names a lane that does not run parallel to its road."""
    chosen = driving_lanes(hd_map)
    ids = [lane.id for lane in chosen]
    road_ids = list(dict.fromkeys(lane.road for lane in chosen))
    lines = [hd_map.roads[r].reference for r in road_ids]
    for lane in chosen:
        _check_parallel(lane, hd_map.roads[lane.road].reference)

    def neighbour(name):
        return ids.index(name) if name in ids else -1

    lanes = Lanes(
        road=np.array([road_ids.index(lane.road) for lane in chosen]),
        length=np.array([hd_map.roads[lane.road].reference.length for lane in chosen]),
        width=np.array([lane.width for lane in chosen]),
        speed_limit=np.array([lane.speed_limit for lane in chosen]),
        left_lane=np.array([neighbour(lane.left) for lane in chosen]),
        right_lane=np.array([neighbour(lane.right) for lane in chosen]),
        road_offset=np.array([lane.road_offset for lane in chosen]),
        index=np.array([lane.index for lane in chosen]),
    )
    p = points or max(len(line.points) for line in lines)
    c = curvature or max(_curvature_size(line) for line in lines)
    if any(len(line.points) > p for line in lines) or any(_curvature_size(x) > c for x in lines):
        raise ValueError(f"a road of {hd_map.name!r} has more than points={p} way points")
    rows = [_road_rows(line, p, c) for line in lines]
    roads = Roads(*(np.stack([row[k] for row in rows]) for k in range(len(Roads._fields))))
    return WorldMap(lanes, roads)


def stack_maps(maps: list[WorldMap]) -> WorldMap:
    """One map per world, stacked on a leading world axis (all of one shape)."""
    return WorldMap(
        Lanes(*(np.stack([m.lanes[k] for m in maps]) for k in range(len(Lanes._fields)))),
        Roads(*(np.stack([m.roads[k] for m in maps]) for k in range(len(Roads._fields)))),
    )


def _curvature_size(line: Polyline) -> int:
    return len(np.arange(0.0, line.length + 1.0, CURVATURE_STEP))


def _road_rows(line: Polyline, p: int, c: int) -> tuple:
    """One road's rows, padded to ``p`` points (straight on past the end, as far apart as
    its shortest segment, so that the padding leaves :func:`shortest_segment` as it was)
    and a curvature table of ``c`` entries (the last repeated)."""
    extra = p - len(line.points)
    end, last = line.points[-1], line.direction[-1]
    step = float(line.segment_length.min())
    points = np.concatenate([line.points, end + last * step * np.arange(1, extra + 1)[:, None]])
    padded = Polyline(points)
    table = line.curvature_at(np.arange(0.0, line.length + 1.0, CURVATURE_STEP))
    table = np.concatenate([table, np.full(c - len(table), table[-1])])
    heading = np.concatenate([line._point_heading, np.full(extra, line._point_heading[-1])])
    return (padded.points, padded.stations, padded.direction, padded.segment_length,
            heading, table)  # fmt: skip


def _check_parallel(lane, reference: Polyline) -> None:
    """A lane the backend would misplace is refused by name: its centre must lie
    ``road_offset`` m left of the road's reference line all along."""
    sample = lane.centre.points[:: max(1, len(lane.centre.points) // 50)]
    _, d = reference.local_coordinates(sample)
    off = float(np.abs(d - lane.road_offset).max())
    if off > 0.05:
        raise ValueError(
            f"lane {lane.id!r} strays {off:.2f} m from its road's reference line at "
            f"road_offset={lane.road_offset}: the MJX backend models lanes parallel to their "
            "road (the highway's carriageways, not its ramps or the town's junctions)"
        )
