"""The HD map: lanes and roads, lane markers, road polygons, boundaries, dividers, traffic
lights and roadside objects, with a documented JSON form (``docs/HD_MAP.md``).

A scene builder (:mod:`maya_mj.world.highway`, :mod:`maya_mj.world.urban`) makes the lanes
and lights; the geometry that is only drawn (markers, polygons) is derived from them here,
so that it cannot disagree with the lanes the planner drives on.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from maya_mj.record.files import write_atomic
from maya_mj.world.lanes import Lane, LaneKind, Polyline, Turn
from maya_mj.world.traffic_lights import LightState, TrafficLight

SCHEMA_VERSION = 1
MARKER_WIDTH = 0.15  # m
DASH_LENGTH = 3.0  # m of paint ...
DASH_GAP = 6.0  # ... then m of gap


@dataclass
class Road:
    """A carriageway or one direction of a street: a directed reference line and its lanes.

    The dataset's Frenet ``s`` and ``d`` are taken on ``reference``, ``d`` positive to the
    left of the direction of travel.
    """

    id: str
    reference: Polyline
    lanes: list[str] = field(default_factory=list)  # right to left


@dataclass
class Marker:
    """A painted line: ``line`` is its centre, ``polygons`` the painted pieces."""

    kind: str  # "solid" or "dashed"
    color: str  # "white" or "yellow"
    line: np.ndarray
    polygons: list[np.ndarray]


@dataclass
class Prop:
    """A roadside object the LIDAR can hit: a tree, a post or a barrier."""

    kind: str
    position: tuple[float, float]
    size: tuple[float, float, float]  # half sizes x, y, z (a tree: trunk radius, -, height)
    yaw: float = 0.0


class HDMapError(ValueError):
    """A map is inconsistent or a map file is malformed; the message says where."""


@dataclass
class HDMap:
    name: str
    lanes: dict[str, Lane]
    roads: dict[str, Road]
    traffic_lights: dict[str, TrafficLight] = field(default_factory=dict)
    props: list[Prop] = field(default_factory=list)
    road_polygons: list[np.ndarray] = field(default_factory=list)
    boundaries: list[np.ndarray] = field(default_factory=list)
    dividers: list[np.ndarray] = field(default_factory=list)
    markers: list[Marker] = field(default_factory=list)
    # Paved areas that no lane covers (intersection boxes, turning bulbs), for drawing.
    paved_areas: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.validate()

    # -- queries -------------------------------------------------------------------------
    def lane(self, lane_id: str) -> Lane:
        try:
            return self.lanes[lane_id]
        except KeyError:
            raise KeyError(f"map {self.name!r} has no lane {lane_id!r}") from None

    def link(self, lane: Lane) -> list[Lane]:
        """The lanes of ``lane``'s road abreast of it, itself included: a street's link
        between two junctions, whose lanes together lead to the movements at its end."""
        road = [self.lanes[i] for i in self.roads[lane.road].lanes]
        return [x for x in road if abs(x.road_station - lane.road_station) < 1.0]

    def light_state(self, lane: Lane, t: float) -> tuple[LightState, float] | None:
        """The state of the light that governs ``lane``'s end, and its time left, if any."""
        if lane.traffic_light is None:
            return None
        return self.traffic_lights[lane.traffic_light].phase_at(t)

    def road_frenet(self, lane: Lane, xy) -> tuple[np.ndarray, np.ndarray]:
        """Frenet ``(s, d)`` of ``xy`` on the reference line of ``lane``'s road: the
        dataset's ``s`` and ``d``."""
        return self.roads[lane.road].reference.local_coordinates(xy)

    def nearest_lane(self, xy, heading: float | None = None) -> tuple[Lane, float, float]:
        """The lane whose centre is nearest to ``xy`` (and, if given, runs within 90° of
        ``heading``), with the point's ``(s, d)`` on it."""
        best = None
        for lane in self.lanes.values():
            s, d = lane.local_coordinates(np.asarray(xy, dtype=float))
            s, d = float(s), float(d)
            outside = max(0.0, -s, s - lane.length)
            if heading is not None:
                turn = math.remainder(float(lane.heading_at(s)) - heading, 2 * math.pi)
                if abs(turn) > math.pi / 2:
                    continue
            score = abs(d) + 10.0 * outside
            if best is None or score < best[0]:
                best = (score, lane, s, d)
        if best is None:
            raise HDMapError(f"map {self.name!r}: no lane runs near heading {heading}")
        return best[1], best[2], best[3]

    # -- consistency ---------------------------------------------------------------------
    def validate(self) -> None:
        for lane in self.lanes.values():
            for ref in [lane.left, lane.right, *lane.successors, *lane.predecessors]:
                if ref is not None and ref not in self.lanes:
                    raise HDMapError(f"map {self.name!r}: lane {lane.id!r} names unknown {ref!r}")
            if lane.road not in self.roads:
                raise HDMapError(f"map {self.name!r}: lane {lane.id!r} is on unknown road")
            if lane.traffic_light is not None and lane.traffic_light not in self.traffic_lights:
                raise HDMapError(
                    f"map {self.name!r}: lane {lane.id!r} names unknown light "
                    f"{lane.traffic_light!r}"
                )
            for other in lane.yields_to:
                if other not in self.lanes:
                    raise HDMapError(
                        f"map {self.name!r}: lane {lane.id!r} yields to unknown {other!r}"
                    )

    # -- derived geometry ----------------------------------------------------------------
    def derive_geometry(self, segments_per_road: int = 31) -> None:
        """Fill in markers, road polygons and boundaries from the lanes."""
        self.markers = []
        self.road_polygons = []
        self.boundaries = []
        for road in self.roads.values():
            for lane_id in road.lanes:
                lane = self.lanes[lane_id]
                self.road_polygons.extend(_lane_polygons(lane, segments_per_road))
        painted = [
            lane
            for lane in self.lanes.values()
            if lane.kind not in (LaneKind.CONNECTOR, LaneKind.U_TURN)
        ]
        for lane in painted:
            # Each lane paints its left edge: dashed where a change into its left neighbour
            # is allowed, solid (yellow beside the median) where it has none.
            line = lane.centre.offset(lane.width / 2)
            left = self.lanes.get(lane.left) if lane.left else None
            if left is not None and left.road == lane.road:
                self.markers.extend(_painted(line, lane.change_from, lane.change_to, "white"))
            else:
                color = "yellow" if lane.kind == LaneKind.DRIVING else "white"
                self.markers.append(_marker(line, "solid", color))
                self.boundaries.append(line.points)
            # Its right edge only where no lane lies beside it (that lane paints the line).
            edge = lane.centre.offset(-lane.width / 2)
            beside = sorted(
                tuple(np.sort(lane.local_coordinates(other.centre.points[[0, -1]])[0]))
                for other in painted
                if other.left == lane.id and other.road == lane.road
            )
            start = 0.0
            for a, b in [*beside, (edge.length, edge.length)]:
                if a - start > 1.0:
                    self.markers.append(
                        Marker(
                            "solid",
                            "white",
                            edge.sub(start, a),
                            [strip(edge, start, a, MARKER_WIDTH)],
                        )
                    )
                    self.boundaries.append(edge.sub(start, a))
                start = max(start, b)

    # -- serialisation -------------------------------------------------------------------
    def to_dict(self) -> dict:
        def pts(a: np.ndarray) -> list:
            return np.round(np.asarray(a), 3).tolist()

        return {
            "schema": "maya_mj.hd_map",
            "schema_version": SCHEMA_VERSION,
            "name": self.name,
            "roads": [
                {"id": r.id, "reference": pts(r.reference.points), "lanes": r.lanes}
                for r in self.roads.values()
            ],
            "lanes": [_lane_dict(lane, pts) for lane in self.lanes.values()],
            "traffic_lights": [light.to_dict() for light in self.traffic_lights.values()],
            "markers": [
                {
                    "kind": m.kind,
                    "color": m.color,
                    "line": pts(m.line),
                    "polygons": [pts(p) for p in m.polygons],
                }
                for m in self.markers
            ],
            "road_polygons": [pts(p) for p in self.road_polygons],
            "paved_areas": [pts(p) for p in self.paved_areas],
            "boundaries": [pts(b) for b in self.boundaries],
            "dividers": [pts(b) for b in self.dividers],
            "props": [
                {"kind": p.kind, "position": list(p.position), "size": list(p.size), "yaw": p.yaw}
                for p in self.props
            ],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the JSON form atomically: a reader never sees half a map."""
        return write_atomic(path, self.to_json())

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> HDMap:
        if data.get("schema") != "maya_mj.hd_map":
            raise HDMapError(f"{source}: not an HD map (schema={data.get('schema')!r})")
        if data.get("schema_version") != SCHEMA_VERSION:
            raise HDMapError(
                f"{source}: schema_version={data.get('schema_version')!r}, "
                f"this reader knows {SCHEMA_VERSION}"
            )
        try:
            roads = {
                r["id"]: Road(r["id"], Polyline(np.asarray(r["reference"])), list(r["lanes"]))
                for r in data["roads"]
            }
            lanes = {d["id"]: _lane_from_dict(d) for d in data["lanes"]}
            lights = {d["id"]: TrafficLight.from_dict(d) for d in data["traffic_lights"]}
            hd_map = cls(
                name=data["name"],
                lanes=lanes,
                roads=roads,
                traffic_lights=lights,
                props=[
                    Prop(p["kind"], tuple(p["position"]), tuple(p["size"]), p["yaw"])
                    for p in data["props"]
                ],
                road_polygons=[np.asarray(p) for p in data["road_polygons"]],
                boundaries=[np.asarray(b) for b in data["boundaries"]],
                dividers=[np.asarray(b) for b in data["dividers"]],
                markers=[
                    Marker(
                        m["kind"],
                        m["color"],
                        np.asarray(m["line"]),
                        [np.asarray(p) for p in m["polygons"]],
                    )
                    for m in data["markers"]
                ],
                paved_areas=[np.asarray(p) for p in data.get("paved_areas", [])],
            )
        except (KeyError, TypeError, ValueError) as error:
            if isinstance(error, HDMapError):
                raise
            raise HDMapError(f"{source}: malformed HD map: {error!r}") from error
        return hd_map

    @classmethod
    def load(cls, path: str | os.PathLike) -> HDMap:
        try:
            data = json.loads(Path(path).read_text())
        except json.JSONDecodeError as error:
            raise HDMapError(f"{path}: not JSON: {error}") from error
        return cls.from_dict(data, source=str(path))


def _lane_dict(lane: Lane, pts) -> dict:
    return {
        "id": lane.id,
        "centre": pts(lane.centre.points),
        "width": lane.width,
        "road": lane.road,
        "road_offset": lane.road_offset,
        "road_station": lane.road_station,
        "index": lane.index,
        "kind": lane.kind.value,
        "turn": lane.turn.value,
        "speed_limit": lane.speed_limit,
        "left": lane.left,
        "right": lane.right,
        "successors": lane.successors,
        "predecessors": lane.predecessors,
        "change_from": lane.change_from,
        "change_to": lane.change_to if math.isfinite(lane.change_to) else None,
        "stop_line": lane.stop_line,
        "traffic_light": lane.traffic_light,
        "yields_to": lane.yields_to,
    }


def _lane_from_dict(d: dict) -> Lane:
    return Lane(
        id=d["id"],
        centre=Polyline(np.asarray(d["centre"])),
        width=float(d["width"]),
        road=d["road"],
        road_offset=float(d["road_offset"]),
        road_station=float(d["road_station"]),
        index=int(d["index"]),
        kind=LaneKind(d["kind"]),
        turn=Turn(d["turn"]),
        speed_limit=float(d["speed_limit"]),
        left=d["left"],
        right=d["right"],
        successors=list(d["successors"]),
        predecessors=list(d["predecessors"]),
        change_from=float(d["change_from"]),
        change_to=math.inf if d["change_to"] is None else float(d["change_to"]),
        stop_line=d["stop_line"],
        traffic_light=d["traffic_light"],
        yields_to=list(d["yields_to"]),
    )


def strip(line: Polyline, s0: float, s1: float, width: float) -> np.ndarray:
    """The polygon (N, 2) covering ``line`` from ``s0`` to ``s1``, ``width`` wide."""
    spacing = 2.0
    n = max(int(math.ceil((s1 - s0) / spacing)), 1)
    s = np.linspace(s0, s1, n + 1)
    left = line.position(s, np.full_like(s, width / 2))
    right = line.position(s, np.full_like(s, -width / 2))
    return np.concatenate([right, left[::-1]])


def _marker(line: Polyline, kind: str, color: str) -> Marker:
    return Marker(kind, color, line.points, [strip(line, 0.0, line.length, MARKER_WIDTH)])


def _painted(line: Polyline, change_from: float, change_to: float, color: str) -> list[Marker]:
    """Dashed where a lane change is allowed, solid before and after."""
    lo = max(0.0, change_from)
    hi = min(line.length, change_to)
    markers = []
    if lo > 0.5:
        markers.append(Marker("solid", color, line.sub(0, lo), [strip(line, 0, lo, MARKER_WIDTH)]))
    dashes = [
        strip(line, s, min(s + DASH_LENGTH, hi), MARKER_WIDTH)
        for s in np.arange(lo, hi - 0.5, DASH_LENGTH + DASH_GAP)
    ]
    if dashes:
        markers.append(Marker("dashed", color, line.sub(lo, hi), dashes))
    if hi < line.length - 0.5:
        markers.append(
            Marker(
                "solid",
                color,
                line.sub(hi, line.length),
                [strip(line, hi, line.length, MARKER_WIDTH)],
            )
        )
    return markers


def _lane_polygons(lane: Lane, segments: int) -> list[np.ndarray]:
    """A lane's pavement split into ``segments`` pieces along its length (the paper's
    ``num_lanes_segments``), so that each piece is a simple quad-like polygon."""
    n = max(1, min(segments, int(lane.length // 5) or 1))
    edges = np.linspace(0.0, lane.length, n + 1)
    return [
        strip(lane.centre, a, b, lane.width) for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
