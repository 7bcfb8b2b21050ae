"""The urban scene: a grid of signalised intersections on multi-lane two-way streets.

Streets run along x (``h{j}``) and y (``v{i}``) through a grid of ``intersections_x`` ×
``intersections_y`` crossings, ``block_length`` apart, and end in turning bulbs where a
vehicle makes a U-turn. Each direction of a street is a road with ``lanes_per_direction``
lanes, cut into links between the intersection boxes. Through an intersection, connector
lanes lead straight on (from every lane), right (from the rightmost lane) and left (from the
leftmost lane). Left turns have no protected arrow: they yield to the oncoming straight and
right-turning traffic. Each approach has its own light; crossing streets alternate on a
two-phase fixed-time plan with an all-red clearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maya_mj.world.hd_map import HDMap, HDMapError, Prop, Road
from maya_mj.world.lanes import Lane, LaneKind, Polyline, Turn
from maya_mj.world.traffic_lights import TrafficLight, two_way_plan

DIRECTIONS = {"e": (1.0, 0.0), "n": (0.0, 1.0), "w": (-1.0, 0.0), "s": (0.0, -1.0)}
RIGHT_OF = {"e": "s", "s": "w", "w": "n", "n": "e"}
LEFT_OF = {v: k for k, v in RIGHT_OF.items()}
OPPOSITE = {"e": "w", "w": "e", "n": "s", "s": "n"}


@dataclass
class UrbanConfig:
    intersections_x: int = 2
    intersections_y: int = 2
    block_length: float = 160.0  # m between intersection centres
    approach_length: float = 120.0  # m of street beyond the outer intersections
    lanes_per_direction: int = 2
    lane_width: float = 3.5
    speed_limit: float = 13.9  # m/s, 50 km/h
    corner_clearance: float = 8.0  # m from the outer lane's edge to the box edge
    green: float = 22.0  # s
    yellow: float = 3.5
    all_red: float = 2.0
    green_wave: float = 0.0  # s of offset per block along x
    bulb_radius: float = 9.0  # m, the U-turn's path radius
    tree_spacing: float = 20.0

    def check(self) -> None:
        for key in ("intersections_x", "intersections_y", "lanes_per_direction"):
            value = getattr(self, key)
            if not isinstance(value, int) or value < 1:
                raise HDMapError(f"{key}={value!r} must be a whole number, at least 1")
        if self.intersections_x * self.intersections_y < 4:
            raise HDMapError(
                f"intersections_x={self.intersections_x}, intersections_y="
                f"{self.intersections_y}: the urban scene needs at least a 2×2 grid"
            )
        for key in ("block_length", "approach_length", "lane_width", "speed_limit", "green"):
            if not getattr(self, key) > 0:
                raise HDMapError(f"{key}={getattr(self, key)!r} must be positive")
        if self.block_length < 2 * self.box_half + 40:
            raise HDMapError(
                f"block_length={self.block_length} leaves under 40 m of street between "
                f"intersection boxes {2 * self.box_half:g} m wide"
            )
        if self.bulb_radius < self.lanes_per_direction * self.lane_width:
            raise HDMapError(
                f"bulb_radius={self.bulb_radius} must be at least the lanes' width "
                f"({self.lanes_per_direction * self.lane_width:g} m)"
            )

    @property
    def box_half(self) -> float:
        return self.lanes_per_direction * self.lane_width + self.corner_clearance


def _bezier(p0, h0, p3, h3, spacing: float = 1.0) -> Polyline:
    """A cubic Bézier from ``p0`` (heading ``h0``) to ``p3`` (arriving at heading ``h3``)."""
    p0, p3 = np.asarray(p0, float), np.asarray(p3, float)
    chord = float(np.linalg.norm(p3 - p0))
    turn = abs(math.remainder(h3 - h0, 2 * math.pi))
    # Handles of 4/3 tan(turn/4) of the arc's radius make the curve hug a circular arc.
    radius = chord / (2 * math.sin(turn / 2)) if turn > 1e-6 else math.inf
    reach = chord / 3 if turn < 1e-6 else 4 / 3 * math.tan(turn / 4) * radius
    p1 = p0 + reach * np.array([math.cos(h0), math.sin(h0)])
    p2 = p3 - reach * np.array([math.cos(h3), math.sin(h3)])
    n = max(int(chord / spacing) * 2, 8)
    t = np.linspace(0, 1, n + 1)[:, None]
    points = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
    return Polyline(points)


def _u_turn(p0, heading: float, half_gap: float, radius: float, shift: float = 18.0) -> Polyline:
    """A turning bulb: swing right to the circle, go round it to the left, swing back.

    Starts at ``p0`` heading ``heading`` and ends ``2 * half_gap`` to the left, heading back.
    """
    out = radius - half_gap  # how far the path swings out before it circles
    u = np.linspace(0, 1, 19)
    smooth = u * u * (3 - 2 * u)
    entry = np.stack([shift * u, -half_gap - out * smooth], axis=1)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 41)[1:-1]
    arc = np.stack([shift + radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    leave = np.stack([shift * u[::-1], half_gap + out * smooth[::-1]], axis=1)
    local = np.concatenate([entry, arc, leave])
    local[:, 1] += half_gap  # the start at y = 0
    c, s = math.cos(heading), math.sin(heading)
    world = np.asarray(p0, float) + local @ np.array([[c, s], [-s, c]])
    return Polyline(world)


def build_urban(cfg: UrbanConfig) -> HDMap:
    cfg.check()
    n, w, box = cfg.lanes_per_direction, cfg.lane_width, cfg.box_half
    xs = [i * cfg.block_length for i in range(cfg.intersections_x)]
    ys = [j * cfg.block_length for j in range(cfg.intersections_y)]
    margin = cfg.approach_length + box
    lanes: dict[str, Lane] = {}
    roads: dict[str, Road] = {}
    lights: dict[str, TrafficLight] = {}
    phases, half_cycle = two_way_plan(cfg.green, cfg.yellow, cfg.all_red)
    # For each intersection and approach direction: the incoming and outgoing links' lanes.
    incoming: dict[tuple[int, int, str], list[str]] = {}
    outgoing: dict[tuple[int, int, str], list[str]] = {}
    ends: dict[str, tuple[list[str], list[str]]] = {}  # street end -> (arriving, leaving)

    def street(name: str, direction: str, fixed: float, crossings: list[float]) -> None:
        dx, dy = DIRECTIONS[direction]
        lo, hi = crossings[0] - margin, crossings[-1] + margin
        along = [lo, hi] if dx + dy > 0 else [hi, lo]
        if dx:
            points = np.array([[along[0], fixed], [along[1], fixed]])
        else:
            points = np.array([[fixed, along[0]], [fixed, along[1]]])
        road_id = f"{name}_{direction}"
        reference = Polyline(points)
        roads[road_id] = Road(road_id, reference, [])
        stations = sorted(abs(c - along[0]) for c in crossings)
        cuts = [0.0] + [x for s in stations for x in (s - box, s + box)] + [reference.length]
        order = crossings if dx + dy > 0 else crossings[::-1]
        for link in range(len(cuts) // 2):
            s0, s1 = cuts[2 * link], cuts[2 * link + 1]
            ids = []
            for k in range(n):
                offset = -(n - 0.5 - k) * w
                lane_id = f"{road_id}{link}_{k}"
                pts = reference.position(np.linspace(s0, s1, int((s1 - s0) / 2) + 2), offset)
                lanes[lane_id] = Lane(
                    id=lane_id,
                    centre=Polyline(pts),
                    width=w,
                    road=road_id,
                    road_offset=offset,
                    road_station=s0,
                    index=k,
                    speed_limit=cfg.speed_limit,
                    change_from=5.0,
                    change_to=(s1 - s0) - 25.0,
                )
                ids.append(lane_id)
            for k, lane_id in enumerate(ids):
                lanes[lane_id].left = ids[k + 1] if k + 1 < n else None
                lanes[lane_id].right = ids[k - 1] if k > 0 else None
            roads[road_id].lanes.extend(ids)
            if link > 0:
                key = _key(order[link - 1], fixed, dx != 0, xs, ys)
                outgoing[(*key, direction)] = ids
            else:
                ends[f"{road_id}_start"] = ([], ids)
            if link < len(order):
                key = _key(order[link], fixed, dx != 0, xs, ys)
                incoming[(*key, direction)] = ids
            else:
                ends[f"{road_id}_end"] = (ids, [])

    for j, y in enumerate(ys):
        for d in ("e", "w"):
            street(f"h{j}", d, y, xs)
    for i, x in enumerate(xs):
        for d in ("n", "s"):
            street(f"v{i}", d, x, ys)

    def connect(src: str, dst: str, turn: Turn, kind: LaneKind = LaneKind.CONNECTOR) -> str:
        a, b = lanes[src], lanes[dst]
        h0, h3 = float(a.heading_at(a.length)), float(b.heading_at(0.0))
        p0, p3 = a.position(a.length), b.position(0.0)
        if kind == LaneKind.U_TURN:
            gap = float(np.linalg.norm(p3 - p0))
            centre = _u_turn(p0, h0, gap / 2, cfg.bulb_radius)
        elif turn == Turn.STRAIGHT:
            centre = Polyline(np.linspace(p0, p3, max(int(np.linalg.norm(p3 - p0)), 2)))
        else:
            centre = _bezier(p0, h0, p3, h3)
        lane_id = f"{src}>{dst}"
        lanes[lane_id] = Lane(
            id=lane_id,
            centre=centre,
            width=w,
            road=lane_id,
            # Its own road, at the offset of the lane it leaves (which equals the offset of
            # the lane it joins): the recorded d stays continuous through the junction.
            road_offset=a.road_offset,
            kind=kind,
            turn=turn,
            speed_limit=_turn_speed(centre, cfg.speed_limit),
            successors=[dst],
            predecessors=[src],
        )
        roads[lane_id] = Road(lane_id, centre, [lane_id])
        a.successors.append(lane_id)
        b.predecessors.append(lane_id)
        return lane_id

    movements: dict[tuple[int, int, str], dict[str, list[str]]] = {}
    for (i, j, d), arriving in incoming.items():
        moves = {"straight": [], "right": [], "left": []}
        ahead = outgoing[(i, j, d)]
        for k in range(n):
            moves["straight"].append(connect(arriving[k], ahead[k], Turn.STRAIGHT))
        moves["right"].append(connect(arriving[0], outgoing[(i, j, RIGHT_OF[d])][0], Turn.RIGHT))
        moves["left"].append(connect(arriving[-1], outgoing[(i, j, LEFT_OF[d])][-1], Turn.LEFT))
        movements[(i, j, d)] = moves
        horizontal = d in ("e", "w")
        light_id = f"light_{i}_{j}_{d}"
        stop_xy = lanes[arriving[0]].position(lanes[arriving[0]].length, -w)
        lights[light_id] = TrafficLight(
            id=light_id,
            position=(float(stop_xy[0]), float(stop_xy[1])),
            heading=math.atan2(DIRECTIONS[d][1], DIRECTIONS[d][0]),
            phases=phases,
            offset=(0.0 if horizontal else half_cycle) + i * cfg.green_wave,
            lanes=list(arriving),
        )
        for lane_id in arriving:
            lanes[lane_id].traffic_light = light_id
            lanes[lane_id].stop_line = lanes[lane_id].length
    for (i, j, d), moves in movements.items():
        oncoming = movements[(i, j, OPPOSITE[d])]
        for left_turn in moves["left"]:
            lanes[left_turn].yields_to = oncoming["straight"] + oncoming["right"]

    # Dead ends: a U-turn from the rightmost lane into the opposite road's rightmost lane.
    for key, (arriving, _) in ends.items():
        if not key.endswith("_end"):
            continue
        road_id = key[: -len("_end")]
        name, d = road_id.rsplit("_", 1)
        leaving = ends[f"{name}_{OPPOSITE[d]}_start"][1]
        connect(arriving[0], leaving[0], Turn.U_TURN, LaneKind.U_TURN)

    hd_map = HDMap(name="urban", lanes=lanes, roads=roads, traffic_lights=lights)
    hd_map.derive_geometry(segments_per_road=8)
    hd_map.paved_areas = [_square(x, y, box) for x in xs for y in ys] + [
        _bulb(lanes[lane_id].centre, cfg.bulb_radius)
        for lane_id in lanes
        if lanes[lane_id].kind == LaneKind.U_TURN
    ]
    hd_map.dividers = [
        road.reference.points for rid, road in roads.items() if rid.endswith(("_e", "_n"))
    ]
    hd_map.props = _props(cfg, xs, ys, margin)
    return hd_map


TURN_LATERAL_ACCEL = 2.0  # m/s² a comfortable turn at an intersection or a bulb


def _turn_speed(centre: Polyline, limit: float) -> float:
    """The street's limit, or less where the path's tightest curve needs it."""
    curvature = float(np.max(np.abs(centre.curvature_at(centre.stations))))
    if curvature < 1e-4:
        return limit
    return min(limit, math.sqrt(TURN_LATERAL_ACCEL / curvature))


def _key(coordinate: float, fixed: float, horizontal: bool, xs, ys) -> tuple[int, int]:
    if horizontal:
        return xs.index(coordinate), ys.index(fixed)
    return xs.index(fixed), ys.index(coordinate)


def _square(x: float, y: float, half: float) -> np.ndarray:
    return np.array(
        [[x - half, y - half], [x + half, y - half], [x + half, y + half], [x - half, y + half]]
    )


def _bulb(u_turn: Polyline, radius: float) -> np.ndarray:
    """The paved turning circle around a U-turn path (centred on the path's arc)."""
    start, end = u_turn.points[0], u_turn.points[-1]
    heading = float(u_turn.heading_at(0.0))
    forward = np.array([math.cos(heading), math.sin(heading)])
    apex = u_turn.position(u_turn.length / 2)
    centre = 0.5 * (start + end) + forward * (float((apex - start) @ forward) - radius)
    angles = np.linspace(0, 2 * math.pi, 33)[:-1]
    return centre + (radius + 3.0) * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def _props(cfg: UrbanConfig, xs, ys, margin: float) -> list[Prop]:
    """Street trees along the kerbs between intersections, and a signal post at each corner."""
    props = []
    kerb = cfg.lanes_per_direction * cfg.lane_width + 2.5
    box = cfg.box_half
    for y in ys:
        for x0, x1 in zip(
            [xs[0] - margin, *[x + box for x in xs]],
            [*[x - box for x in xs], xs[-1] + margin],
            strict=True,
        ):
            for x in np.arange(x0 + 5, x1 - 5, cfg.tree_spacing):
                props += [
                    Prop("tree", (float(x), y + side * kerb), (0.2, 0.2, 5.0)) for side in (-1, 1)
                ]
    for x in xs:
        for y0, y1 in zip(
            [ys[0] - margin, *[y + box for y in ys]],
            [*[y - box for y in ys], ys[-1] + margin],
            strict=True,
        ):
            for y in np.arange(y0 + 5, y1 - 5, cfg.tree_spacing):
                props += [
                    Prop("tree", (x + side * kerb, float(y)), (0.2, 0.2, 5.0)) for side in (-1, 1)
                ]
    for x in xs:
        for y in ys:
            for sx in (-1, 1):
                for sy in (-1, 1):
                    props.append(
                        Prop("post", (x + sx * (box - 1), y + sy * (box - 1)), (0.12, 0.12, 4.5))
                    )
    return props
