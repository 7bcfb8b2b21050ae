"""The highway scene: two carriageways, an entrance and an exit ramp, gentle curves.

The paper's defaults: 3 + 3 lanes of 6.5 m on a 45 m road, 1000 m long, in 31 segments.
The right carriageway (``east``) travels along +x, the left one (``west``) back along -x.
Each carriageway's reference line is the road's centre line in its direction of travel, so
``d`` is negative on both and grows toward the median.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maya_mj.world.hd_map import HDMap, HDMapError, Prop, Road
from maya_mj.world.lanes import Lane, LaneKind, Polyline

SAMPLE_SPACING = 2.0  # m between way points of generated centre lines
RAMP_OFFSET = 20.0  # m a ramp starts or ends outside the road's edge


@dataclass
class HighwayConfig:
    num_lane_left: int = 3
    num_lane_right: int = 3
    lane_width: float = 6.5
    road_width: float = 45.0
    road_length: float = 1000.0
    num_lanes_segments: int = 31
    speed_limit: float = 33.3  # m/s, 120 km/h
    shoulder: float = 1.5  # m outside the outer lanes
    curve_amplitude: float = 0.0  # m of lateral sway of the centre line
    curve_wavelength: float = 1000.0  # m
    entrance_at: float = 200.0  # station where the acceleration lane starts
    entrance_length: float = 180.0  # acceleration lane, m
    exit_at: float = 650.0  # station where the deceleration lane starts
    exit_length: float = 150.0
    ramp_length: float = 160.0  # the curved part of each ramp, m
    ramp_speed_limit: float = 22.2  # m/s, 80 km/h
    tree_spacing: float = 30.0
    post_spacing: float = 50.0

    def check(self) -> None:
        """Reject a layout that cannot be built, naming the offending option."""
        for key in ("num_lane_left", "num_lane_right"):
            value = getattr(self, key)
            if not isinstance(value, int) or value < 1:
                raise HDMapError(f"{key}={value!r} must be a whole number of lanes, at least 1")
        for key in ("lane_width", "road_width", "road_length", "shoulder", "speed_limit"):
            if not getattr(self, key) > 0:
                raise HDMapError(f"{key}={getattr(self, key)!r} must be positive")
        if self.num_lanes_segments < 1:
            raise HDMapError(f"num_lanes_segments={self.num_lanes_segments} must be at least 1")
        lanes = self.num_lane_left + self.num_lane_right
        needed = lanes * self.lane_width + 2 * self.shoulder
        if needed >= self.road_width:
            raise HDMapError(
                f"lane_width={self.lane_width} does not fit: {lanes} lanes and two "
                f"{self.shoulder} m shoulders need {needed:g} m, more than road_width="
                f"{self.road_width}"
            )
        if not 0 < self.entrance_at < self.entrance_at + self.entrance_length < self.exit_at:
            raise HDMapError(
                f"entrance_at={self.entrance_at} + entrance_length={self.entrance_length} must "
                f"lie before exit_at={self.exit_at}"
            )
        if self.exit_at + self.exit_length > self.road_length - 50:
            raise HDMapError(
                f"exit_at={self.exit_at} + exit_length={self.exit_length} must end 50 m before "
                f"road_length={self.road_length}"
            )

    @property
    def median(self) -> float:
        lanes = self.num_lane_left + self.num_lane_right
        return self.road_width - lanes * self.lane_width - 2 * self.shoulder


def centre_line(cfg: HighwayConfig) -> Polyline:
    """The road's centre line along +x, with the configured sway."""
    x = np.linspace(0.0, cfg.road_length, int(cfg.road_length / SAMPLE_SPACING) + 1)
    y = cfg.curve_amplitude * np.sin(2 * math.pi * x / cfg.curve_wavelength)
    return Polyline(np.stack([x, y], axis=1))


def _along(reference: Polyline, s0: float, s1: float, d) -> Polyline:
    """A centre line following ``reference`` from ``s0`` to ``s1`` at offset ``d`` (a number
    or a function of the fraction 0..1 of the way)."""
    n = max(int(math.ceil((s1 - s0) / SAMPLE_SPACING)), 2)
    s = np.linspace(s0, s1, n + 1)
    u = (s - s0) / (s1 - s0)
    offset = d(u) if callable(d) else np.full_like(s, d)
    return Polyline(reference.position(s, offset))


def _smoothstep(u: np.ndarray) -> np.ndarray:
    return u * u * (3 - 2 * u)


def build_highway(cfg: HighwayConfig) -> HDMap:
    cfg.check()
    w = cfg.lane_width
    centre = centre_line(cfg)
    references = {"east": centre, "west": Polyline(centre.points[::-1].copy())}
    counts = {"east": cfg.num_lane_right, "west": cfg.num_lane_left}
    lanes: dict[str, Lane] = {}
    roads: dict[str, Road] = {}
    for road_id, reference in references.items():
        n = counts[road_id]
        ids = [f"{road_id}_{k}" for k in range(n)]
        roads[road_id] = Road(road_id, reference, ids)
        for k, lane_id in enumerate(ids):
            offset = -(cfg.median / 2 + (n - 0.5 - k) * w)
            lanes[lane_id] = Lane(
                id=lane_id,
                centre=_along(reference, 0.0, reference.length, offset),
                width=w,
                road=road_id,
                road_offset=offset,
                index=k,
                speed_limit=cfg.speed_limit,
                left=ids[k + 1] if k + 1 < n else None,
                right=ids[k - 1] if k > 0 else None,
            )

    # Entrance: a ramp curving in from outside, then an acceleration lane right of east_0.
    outer = lanes["east_0"].road_offset - w
    a0, a1 = cfg.entrance_at, cfg.entrance_at + cfg.entrance_length
    ramp_in = Lane(
        id="ramp_in",
        centre=_along(
            centre, a0 - cfg.ramp_length, a0, lambda u: outer - RAMP_OFFSET * (1 - _smoothstep(u))
        ),
        width=w,
        road="ramp_in",
        road_offset=outer,  # continuous d onto the acceleration lane
        kind=LaneKind.ENTRANCE_RAMP,
        speed_limit=cfg.ramp_speed_limit,
        successors=["east_accel"],
    )
    accel = Lane(
        id="east_accel",
        centre=_along(centre, a0, a1, outer),
        width=w,
        road="east",
        road_offset=outer,
        road_station=a0,
        index=-1,
        kind=LaneKind.ENTRANCE_RAMP,
        speed_limit=cfg.speed_limit,
        left="east_0",
        predecessors=["ramp_in"],
        change_from=10.0,
        change_to=cfg.entrance_length,
    )
    # Exit: a deceleration lane right of east_0, then a ramp curving away.
    e0, e1 = cfg.exit_at, cfg.exit_at + cfg.exit_length
    decel = Lane(
        id="east_decel",
        centre=_along(centre, e0, e1, outer),
        width=w,
        road="east",
        road_offset=outer,
        road_station=e0,
        index=-1,
        kind=LaneKind.EXIT_RAMP,
        speed_limit=cfg.speed_limit,
        left="east_0",
        successors=["ramp_out"],
        change_from=0.0,
        change_to=cfg.exit_length - 40.0,
    )
    ramp_out = Lane(
        id="ramp_out",
        centre=_along(
            centre, e1, e1 + cfg.ramp_length, lambda u: outer - RAMP_OFFSET * _smoothstep(u)
        ),
        width=w,
        road="ramp_out",
        road_offset=outer,
        kind=LaneKind.EXIT_RAMP,
        speed_limit=cfg.ramp_speed_limit,
        predecessors=["east_decel"],
    )
    lanes["east_0"].right = "east_decel"
    for lane in (ramp_in, accel, decel, ramp_out):
        lanes[lane.id] = lane
    roads["ramp_in"] = Road("ramp_in", ramp_in.centre, ["ramp_in"])
    roads["ramp_out"] = Road("ramp_out", ramp_out.centre, ["ramp_out"])
    roads["east"].lanes[:0] = ["east_accel", "east_decel"]  # right of east_0, one after the other

    hd_map = HDMap(name="highway", lanes=lanes, roads=roads)
    hd_map.derive_geometry(cfg.num_lanes_segments)
    half = cfg.road_width / 2
    hd_map.paved_areas = [
        _band(centre, -half, half, 0.0, centre.length),
    ]
    hd_map.dividers = [centre.points]
    hd_map.boundaries += [
        centre.position(centre.stations, np.full(len(centre.stations), e)) for e in (-half, half)
    ]
    hd_map.props = _roadside_props(cfg, centre)
    return hd_map


def _band(reference: Polyline, d0: float, d1: float, s0: float, s1: float) -> np.ndarray:
    s = np.linspace(s0, s1, max(int((s1 - s0) / 10), 1) + 1)
    right = reference.position(s, np.full_like(s, d0))
    left = reference.position(s, np.full_like(s, d1))
    return np.concatenate([right, left[::-1]])


def _roadside_props(cfg: HighwayConfig, centre: Polyline) -> list[Prop]:
    """Trees beyond both edges, lamp posts and a barrier along the median."""
    props = []
    rng = np.random.default_rng(7)  # a fixed landscape: the same map for every seed
    half = cfg.road_width / 2
    for s in np.arange(10.0, centre.length - 10.0, cfg.tree_spacing):
        for side in (-1, 1):
            d = side * (half + 6.0 + 4.0 * rng.random())
            x, y = centre.position(s + 5.0 * rng.random(), d)
            props.append(Prop("tree", (float(x), float(y)), (0.25, 0.25, 4.0 + 2.0 * rng.random())))
    for s in np.arange(25.0, centre.length - 10.0, cfg.post_spacing):
        x, y = centre.position(s, 0.0)
        props.append(Prop("post", (float(x), float(y)), (0.1, 0.1, 4.0)))
    barrier = 20.0
    for s in np.arange(0.0, centre.length - barrier + 1e-6, barrier):
        x, y = centre.position(s + barrier / 2, 0.6)
        yaw = float(centre.heading_at(s + barrier / 2))
        props.append(Prop("barrier", (float(x), float(y)), (barrier / 2, 0.15, 0.4), yaw))
    return props
