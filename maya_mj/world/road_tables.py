"""An HD map's lanes for traffic and their roads' reference lines, as arrays: the MJX backend's map.

Every lane of a road runs parallel to the road's reference line, as the highway and the
town build them (:func:`maya_mj.world.highway.build_highway`,
:func:`maya_mj.world.urban.build_urban`): the carriageways' and streets' lanes at
``Lane.road_offset`` m to its left, over the whole road or, like the acceleration and
deceleration lanes and a street's links between junctions, over a range of its stations;
each ramp, junction connector and U-turn is a road of its own, its lane its reference
line. So a vehicle's place on such a map is its road's Frenet frame: ``s`` the station on
the reference line, which every lane of the road shares, and ``d`` the offset from its
lane's centre; a lane's end hands a vehicle on to one of its successors, on another road.
The junctions' rules come as tables too: each approach's traffic light (:class:`Lights`),
the connectors that cross each connector, the ones a left turn yields to, and which lanes
of a link lead to which turns. The tables are numpy here, so that the processes that
build a batch of episode maps import no JAX; :mod:`maya_mj.backends.mjx.roads` searches
them on the device.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from maya_mj.world.hd_map import HDMap
from maya_mj.world.junctions import connector_conflicts
from maya_mj.world.lanes import LaneKind, Polyline, Turn
from maya_mj.world.traffic_lights import LightState

CURVATURE_STEP = 1.0  # m between entries of the curvature table, as Polyline.curvature_near
TRAFFIC_KINDS = (
    LaneKind.DRIVING, LaneKind.ENTRANCE_RAMP, LaneKind.EXIT_RAMP, LaneKind.CONNECTOR,
    LaneKind.U_TURN,
)  # fmt: skip
# Lanes.kind: the LaneKind of each lane, as a number
DRIVING, ENTRANCE, EXIT, CONNECTOR, U_TURN = range(len(TRAFFIC_KINDS))
# Lanes.turn: the movement a lane makes (Turn, as a number; a link's is STRAIGHT)
TURNS = tuple(Turn)
STRAIGHT, LEFT, RIGHT, U_TURN_MOVE = range(len(TURNS))
FAR = 99  # Lanes.turn_distance where no lane of the link leads to the turn
# Lights.state: each phase's LightState, as a number
LIGHT_STATES = (LightState.GREEN, LightState.YELLOW, LightState.RED)
GREEN, YELLOW, RED = range(len(LIGHT_STATES))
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
    kind: Any  # int: DRIVING, ENTRANCE, EXIT, CONNECTOR or U_TURN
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
    # (L, S) and (L, P): every successor and predecessor (-1 padded); ``successor`` and
    # ``predecessor`` are the first of them
    successors: Any
    predecessors: Any
    turn: Any  # int: the movement the lane makes (TURNS; a connector's, else STRAIGHT)
    # (L, T) bool: the movements that the lane's link (its road's lanes abreast of it) leads
    # to at its end, the choice a driver makes on entering it
    link_turns: Any
    # (L, T) int: lanes between the lane and the nearest lane of its link that leads to
    # each movement (0: it does itself; FAR: none does)
    turn_distance: Any
    light: Any  # int: the traffic light at the lane's end (its stop line; -1: none)
    # (L, C) int: the connectors crossing this one, on which a vehicle keeps it from entering
    conflicts: Any
    # (L, Y) int: the connectors this one yields to (an unprotected left turn: the oncoming
    # straight and right turns)
    yields_to: Any


class Roads(NamedTuple):
    """Each road's reference line (R, P points), with the tables the projection reads."""

    points: Any  # (R, P, 2)
    stations: Any  # (R, P) arc length at each point
    direction: Any  # (R, P-1, 2) unit direction of each segment
    segment_length: Any  # (R, P-1)
    point_heading: Any  # (R, P) rad, unwrapped, as Polyline's
    curvature: Any  # (R, C) 1/m every CURVATURE_STEP m, as Polyline.curvature_near's table


class Lights(NamedTuple):
    """Each traffic light's fixed-time plan (G, K phases; padded with phases of no
    duration), as :class:`maya_mj.world.traffic_lights.TrafficLight` holds it."""

    offset: Any  # (G,) s into the cycle at t = 0
    duration: Any  # (G, K) s
    state: Any  # (G, K) int: GREEN, YELLOW or RED


class WorldMap(NamedTuple):
    lanes: Lanes
    roads: Roads
    lights: Lights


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


def pack_map(
    hd_map: HDMap,
    points: int | None = None,
    curvature: int | None = None,
    crossings: int | None = None,
) -> WorldMap:
    """``hd_map``'s lanes of traffic and their roads as a :class:`WorldMap` of numpy arrays;
    ``points``, ``curvature`` and ``crossings`` pad the reference lines, their curvature
    tables and the connectors' conflicts to a common size, so that maps of one scene stack
    (:func:`map_size` gives a map's). An error names a lane that does not run parallel to
    its road, or a map that needs more room than it is given."""
    chosen = traffic_lanes(hd_map)
    ids = [lane.id for lane in chosen]
    road_ids = list(dict.fromkeys(lane.road for lane in chosen))
    lines = [hd_map.roads[r].reference for r in road_ids]
    offsets = [_offset_on_road(lane, hd_map.roads[lane.road].reference) for lane in chosen]

    def neighbour(name):
        return ids.index(name) if name in ids else -1

    def table(lists, width=None):
        """Lane ids per lane as (L, width) indices (None: the most), -1 padded."""
        most = max(1, max(len(names) for names in lists))
        if width is not None and most > width:
            raise ValueError(
                f"a connector of {hd_map.name!r} crosses {most} others, more than crossings={width}"
            )
        width = width or most
        return np.array([[neighbour(n) for n in names] + [-1] * (width - len(names))
                         for names in lists])  # fmt: skip

    conflicts = connector_conflicts(hd_map)
    links = [hd_map.link(lane) for lane in chosen]
    light_ids = list(hd_map.traffic_lights)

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
        successors=table([lane.successors for lane in chosen]),
        predecessors=table([lane.predecessors for lane in chosen]),
        turn=np.array([TURNS.index(lane.turn) for lane in chosen]),
        link_turns=np.array(
            [[any(_turns_to(hd_map, x, t) for x in link) for t in TURNS] for link in links]
        ),
        turn_distance=np.array(
            [
                [
                    min(
                        (abs(x.index - lane.index) for x in link if _turns_to(hd_map, x, t)),
                        default=FAR,
                    )
                    for t in TURNS
                ]
                for lane, link in zip(chosen, links, strict=True)
            ]
        ),  # fmt: skip
        light=np.array(
            [light_ids.index(lane.traffic_light) if lane.traffic_light else -1 for lane in chosen]
        ),
        conflicts=table([conflicts.get(lane.id, []) for lane in chosen], crossings),
        yields_to=table([lane.yields_to for lane in chosen]),
    )
    p = points or max(len(line.points) for line in lines)
    c = curvature or max(_curvature_size(line) for line in lines)
    if any(len(line.points) > p for line in lines) or any(_curvature_size(x) > c for x in lines):
        raise ValueError(f"a road of {hd_map.name!r} has more than points={p} way points")
    rows = [_road_rows(line, p, c) for line in lines]
    roads = Roads(*(np.stack([row[k] for row in rows]) for k in range(len(Roads._fields))))
    return WorldMap(lanes, roads, pack_lights(hd_map))


def _turns_to(hd_map: HDMap, lane, turn: Turn) -> bool:
    return any(hd_map.lanes[c].turn == turn for c in lane.successors)


def pack_lights(hd_map: HDMap) -> Lights:
    """The map's traffic lights as a :class:`Lights`, in the map's order (one that never
    shows red where the map has none, so that the tables keep their shapes). Both backends'
    planners read them: the MJX one on the device, the CPU one compiled."""
    lights = list(hd_map.traffic_lights.values())
    if not lights:
        return Lights(np.zeros(1), np.ones((1, 1)), np.zeros((1, 1), dtype=np.int64))
    k = max(len(light.phases) for light in lights)

    def padded(light, f, fill):
        return [f(p) for p in light.phases] + [fill] * (k - len(light.phases))

    return Lights(
        offset=np.array([light.offset for light in lights]),
        duration=np.array([padded(light, lambda p: p.duration, 0.0) for light in lights]),
        state=np.array(
            [padded(light, lambda p: LIGHT_STATES.index(p.state), RED) for light in lights]
        ),
    )


def map_size(world_map: WorldMap) -> tuple[int, int, int]:
    """The sizes :func:`pack_map` padded ``world_map`` to: way points a reference line,
    entries of a curvature table, conflicts a connector."""
    return (world_map.roads.points.shape[1], world_map.roads.curvature.shape[1],
            world_map.lanes.conflicts.shape[1])  # fmt: skip


def stack_maps(maps: list[WorldMap]) -> WorldMap:
    """One map per world, stacked on a leading world axis (all of one shape)."""
    return WorldMap(*(
        type(part)(*(np.stack([m[i][k] for m in maps]) for k in range(len(part))))
        for i, part in enumerate(maps[0])
    ))  # fmt: skip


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
            "(the highway's carriageways and ramps, the town's streets and connectors)"
        )
    return offset
