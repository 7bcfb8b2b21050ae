"""An HD map's lanes for traffic and their roads' reference lines, as arrays: the MJX backend's map.

Every lane of a road runs parallel to the road's reference line, as the highway builds
them (:func:`maya_mj.world.highway.build_highway`): the carriageways' lanes at
``Lane.road_offset`` m to its left, over the whole road or, like the acceleration and
deceleration lanes, over a range of its stations; each ramp is a road of its own, its
lane its reference line. So a vehicle's place on such a map is its road's Frenet frame:
``s`` the station on the reference line, which every lane of the road shares, and ``d``
the offset from its lane's centre; a lane's end hands a vehicle on to its successor, on
another road. The tables are numpy here, so that the processes that build a batch of
episode maps import no JAX; :mod:`maya_mj.backends.mjx.roads` searches them on the device.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import LaneKind, Polyline

CURVATURE_STEP = 1.0  # m between entries of the curvature table, as Polyline.curvature_near
TRAFFIC_KINDS = (LaneKind.DRIVING, LaneKind.ENTRANCE_RAMP, LaneKind.EXIT_RAMP)
# Lanes.kind: the LaneKind of each lane, as a number
DRIVING, ENTRANCE, EXIT = range(len(TRAFFIC_KINDS))
# Lanes.entry: where new vehicles enter the map (the CPU backend's respawn points)
NO_ENTRY, MAIN_ENTRY, RAMP_ENTRY = range(3)


class Lanes(NamedTuple):
    """The lanes of traffic (L,): each on a road (:class:`Roads`), over a range of its
    stations; neighbours, successor and predecessor -1 where none."""

    road: Any  # int, the road whose reference line the lane follows
    start: Any  # m, the road's station where the lane begins (Lane.road_station)
    length: Any  # m, the road's station abreast of the lane's end
    width: Any  # m
    speed_limit: Any  # m/s
    left_lane: Any  # int
    right_lane: Any  # int
    road_offset: Any  # m, the lane centre's d on its road's reference line
    index: Any  # int, the lane's index on its road (0: outermost)
    kind: Any  # int: DRIVING, ENTRANCE or EXIT
    successor: Any  # int, the lane a vehicle drives on onto at the end (a ramp's)
    predecessor: Any  # int
    change_from: Any  # m, road stations between which a change into the lane is allowed
    change_to: Any
    exit_lane: Any  # int, the lane that leads off this lane's road (-1: none)
    entry: Any  # int: NO_ENTRY, MAIN_ENTRY (a carriageway's start) or RAMP_ENTRY
    sink: Any  # bool: its end leaves the map (a carriageway's, the exit ramp's)
    # the lane's length over its stretch of road stations: on a bend a lane beside the
    # reference line is longer or shorter than its stretch (the room a change needs in it
    # is measured along the lane, as on the CPU backend)
    stretch: Any
    # m, the d that the dataset gives the lane's centre (Lane.road_offset): on a ramp, whose
    # reference line is its own centre, the acceleration lane's, so that d runs on
    recorded_offset: Any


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


def traffic_lanes(hd_map: HDMap) -> list:
    """The lanes that the MJX backend drives: the driving lanes, then the ramps' (in the
    map's order, so that the driving lanes keep their indices)."""
    return driving_lanes(hd_map) + [
        lane for lane in hd_map.lanes.values() if lane.kind in TRAFFIC_KINDS[1:]
    ]


def lane_km(hd_map: HDMap) -> float:
    """Kilometres of driving lane: what a traffic density (vehicles a lane-km) counts on."""
    return sum(lane.length for lane in driving_lanes(hd_map)) / 1000.0


def pack_map(hd_map: HDMap, points: int | None = None, curvature: int | None = None) -> WorldMap:
    """``hd_map``'s lanes of traffic and their roads as a :class:`WorldMap` of numpy arrays;
    ``points`` and ``curvature`` pad the reference lines and tables to a common size so that
    maps of one scene stack. An error names a lane that does not run parallel to its road,
    or one that forks."""
    chosen = traffic_lanes(hd_map)
    ids = [lane.id for lane in chosen]
    road_ids = list(dict.fromkeys(lane.road for lane in chosen))
    lines = [hd_map.roads[r].reference for r in road_ids]
    offsets = [_offset_on_road(lane, hd_map.roads[lane.road].reference) for lane in chosen]
    for lane in chosen:
        if len(lane.successors) > 1 or len(lane.predecessors) > 1:
            raise ValueError(
                f"lane {lane.id!r} forks: {len(lane.successors)} successors "
                f"{lane.successors} and {len(lane.predecessors)} predecessors; the MJX "
                "backend models lanes of one of each at most (the highway's; the town's "
                "junctions are the CPU backend's)"
            )

    def neighbour(name):
        return ids.index(name) if name in ids else -1

    def exit_lane(lane):
        road = hd_map.roads[lane.road].lanes
        exits = [i for i in road if hd_map.lanes[i].kind == LaneKind.EXIT_RAMP]
        return neighbour(exits[0]) if exits and lane.kind != LaneKind.EXIT_RAMP else -1

    def entry(lane):
        if lane.predecessors:
            return NO_ENTRY
        return {LaneKind.DRIVING: MAIN_ENTRY, LaneKind.ENTRANCE_RAMP: RAMP_ENTRY}.get(
            lane.kind, NO_ENTRY
        )

    start = np.array([lane.road_station for lane in chosen])

    # Stations along a lane (its end, its change window) as the road's: on a straight road
    # its start plus them, but a lane beside the reference line on a bend is shorter or
    # longer than its stretch of it.
    def on_road(lane, along: float) -> float:
        return _road_station_of(lane, hd_map.roads[lane.road].reference, along)

    end = np.array([on_road(lane, lane.length) for lane in chosen])
    lanes = Lanes(
        road=np.array([road_ids.index(lane.road) for lane in chosen]),
        start=start,
        length=end,
        width=np.array([lane.width for lane in chosen]),
        speed_limit=np.array([lane.speed_limit for lane in chosen]),
        left_lane=np.array([neighbour(lane.left) for lane in chosen]),
        right_lane=np.array([neighbour(lane.right) for lane in chosen]),
        road_offset=np.array(offsets),
        index=np.array([lane.index for lane in chosen]),
        kind=np.array([TRAFFIC_KINDS.index(lane.kind) for lane in chosen]),
        successor=np.array([neighbour(next(iter(lane.successors), None)) for lane in chosen]),
        predecessor=np.array([neighbour(next(iter(lane.predecessors), None)) for lane in chosen]),
        change_from=np.array([on_road(lane, lane.change_from) for lane in chosen]),
        change_to=np.array(
            [
                on_road(lane, lane.change_to) if math.isfinite(lane.change_to) else 1e9
                for lane in chosen
            ]
        ),
        exit_lane=np.array([exit_lane(lane) for lane in chosen]),
        entry=np.array([entry(lane) for lane in chosen]),
        sink=np.array(
            [not lane.successors and lane.kind != LaneKind.ENTRANCE_RAMP for lane in chosen]
        ),
        recorded_offset=np.array([lane.road_offset for lane in chosen]),
        stretch=np.array([lane.length for lane in chosen]) / np.maximum(end - start, 1e-9),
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


def _is_reference(lane, reference: Polyline) -> bool:
    """Whether the lane's centre is its road's reference line (a ramp's), by geometry: a
    map saved and loaded again holds two equal lines, not one."""
    points = lane.centre.points
    return points.shape == reference.points.shape and np.allclose(points, reference.points)


def _road_station_of(lane, reference: Polyline, along: float) -> float:
    """The station on ``reference`` abreast of the point ``along`` m down the lane (at most
    the line's length)."""
    if _is_reference(lane, reference):
        return float(min(along, reference.length))
    s, _ = reference.local_coordinates(lane.centre.position(along))
    return float(min(s, reference.length))


def _offset_on_road(lane, reference: Polyline) -> float:
    """The lane centre's ``d`` on its road's reference line: ``road_offset``, or 0 for the
    lane that is the line (a ramp, whose ``road_offset`` is the acceleration lane's). A
    lane the backend would misplace is refused by name: its centre must lie at that offset
    all along."""
    sample = lane.centre.points[:: max(1, len(lane.centre.points) // 50)]
    _, d = reference.local_coordinates(sample)
    offset = 0.0 if _is_reference(lane, reference) else lane.road_offset
    off = float(np.abs(d - offset).max())
    if off > 0.05:
        raise ValueError(
            f"lane {lane.id!r} strays {off:.2f} m from its road's reference line at "
            f"road_offset={offset}: the MJX backend models lanes parallel to their road "
            "(the highway's carriageways and ramps, not the town's junctions)"
        )
    return offset
