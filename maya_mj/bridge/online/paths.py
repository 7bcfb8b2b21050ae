"""Predicted paths: each vehicle as perception places it on the map, extended ``horizon`` s
ahead from its online intent (:func:`predict_path`), braking for the vehicle ahead in line
with it (:func:`leaders`, :func:`travel_behind`)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from maya_mj.bridge.online.config import OnlineConfig
from maya_mj.traffic.agent import quintic
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.kernels import FULL_PACE_SPEED
from maya_mj.traffic.planner import distance_ahead, route_positions
from maya_mj.vehicle.params import load_vehicle
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind, Turn

LANE_CHANGES = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))
# Typical realised motion of each class, measured on the CPU backend's data (dataset A):
# median lane-change duration, and the median acceleration of accelerate/decelerate frames.
LANE_CHANGE_SECONDS = 4.5
CLASS_ACCELERATION = {int(Intent.ACCELERATE): 0.9, int(Intent.DECELERATE): -0.9}
STANDSTILL_GAP = 1.0  # m a predicted path keeps to the vehicle ahead when it must stop


@dataclass(frozen=True)
class Leader:
    """The vehicle ahead of a follower, as seen from the follower."""

    gap: float  # m, bumper to bumper
    speed: float  # m/s along the follower's heading
    accel: float  # m/s²


@dataclass(frozen=True)
class Perceived:
    """One vehicle as perception gives it: its recorded frame (pose, speed, the lane its
    centre is in and the offset from that lane's centre) placed on the map, and its box.
    Online prediction reads nothing else: not the planner's route, lane or decisions."""

    uid: int
    x: float
    y: float
    yaw: float
    speed: float
    length: float
    width: float
    lane: Lane  # the lane its centre is in
    s: float  # m along that lane's centre line
    offset: float  # m left of it


def perceive(frames, hd_map: HDMap) -> dict[int, Perceived]:
    """The vehicles of a readout (:class:`maya_mj.sim.VehicleFrame`) as :class:`Perceived`."""
    out = {}
    for f in frames:
        lane, s, offset = _placed(hd_map, hd_map.lanes[f.lane_id], f)
        length, width = _box(f.kind)
        out[f.uid] = Perceived(f.uid, f.x, f.y, f.yaw, f.speed, length, width, lane, s, offset)
    return out


def _placed(hd_map: HDMap, lane: Lane, frame) -> tuple[Lane, float, float]:
    """``(lane, s, offset)`` of a frame. Inside a junction the connectors from one lane
    overlap, and which one a driver takes is their plan, not something seen: there the
    vehicle is placed by geometry, on the connector it is inside whose direction best
    matches its heading (within 0.1 rad, straight on first)."""
    xy = np.array([frame.x, frame.y])
    s, _ = lane.local_coordinates(xy)
    if lane.kind != LaneKind.CONNECTOR:
        return lane, float(s), frame.lane_offset
    siblings = sorted({k for p in lane.predecessors for k in hd_map.lanes[p].successors})
    best = None
    for candidate in (hd_map.lanes[k] for k in siblings):
        s_c, d_c = candidate.local_coordinates(xy)
        if abs(d_c) > 0.5 * candidate.width:
            continue
        turn = abs(math.remainder(frame.yaw - float(candidate.heading_at(s_c)), 2 * math.pi))
        key = (round(turn / 0.1), candidate.turn != Turn.STRAIGHT, candidate.id)
        if best is None or key < best[0]:
            best = (key, candidate, float(s_c), float(d_c))
    if best is None:
        return lane, float(s), frame.lane_offset
    return best[1], best[2], best[3]


@functools.cache
def _box(kind: str) -> tuple[float, float]:
    chassis = load_vehicle(kind).chassis
    return float(chassis.length), float(chassis.width)


def map_route(hd_map: HDMap, lane: Lane, s: float, reach: float) -> list[tuple[Lane, float]]:
    """The lanes ahead of a vehicle ``s`` m along ``lane``, each with the distance to its
    start, as far as ``reach``: on along the map, straight on where lanes fork (the
    driver's route is not something perception sees)."""
    lanes, ahead = [(lane, -s)], lane.length - s
    while ahead < reach and lane.successors:
        nexts = [hd_map.lanes[k] for k in lane.successors]
        lane = next((n for n in nexts if n.turn == Turn.STRAIGHT), nexts[0])
        lanes.append((lane, ahead))
        ahead += lane.length
    return lanes


def lateral_target(
    vehicle: Perceived, intent: int, hd_map: HDMap, origin: str | None = None
) -> float:
    """Where the vehicle heads across the lane it is in (m left of its centre) under
    ``intent``: the centre of the lane beside ``origin`` (default: the lane it is in) for a
    lane change, else the centre of the lane it is in."""
    if int(intent) not in LANE_CHANGES:
        return 0.0
    start = hd_map.lanes[origin or vehicle.lane.id]
    goal = start.left if int(intent) == int(Intent.CHANGE_LANE_LEFT) else start.right
    width, lane = vehicle.lane.width, vehicle.lane
    beside = {lane.id: 0.0, lane.left: width, lane.right: -width}
    return beside.get(goal, 0.0) if goal is not None else 0.0


def predict_path(
    vehicle: Perceived,
    intent: int,
    hd_map: HDMap,
    cfg: OnlineConfig,
    accel: float = 0.0,
    leader: Leader | None = None,
    origin: str | None = None,
) -> np.ndarray:
    """(K, 2) world points every ``step`` s over the horizon, for ``vehicle`` under
    ``intent``: along the map (:func:`map_route`) at its speed and current acceleration
    ``accel`` (the class's typical one for accelerate and decelerate), braking for ``leader``, never
    harder than ``cfg.brake``; across, to the lane beside ``origin`` (the lane where the
    shown lane change began; by default the one it is in) for a lane change, else to the
    centre of the lane it is in."""
    times = np.arange(1, int(round(cfg.horizon / cfg.step)) + 1) * cfg.step
    speed = max(vehicle.speed, 0.0)
    # Braking harder than ``brake`` (an emergency stop now) is not assumed to go on: the
    # conflict it is avoiding is the risk to flag.
    accel = CLASS_ACCELERATION.get(int(intent), float(np.clip(accel, -cfg.brake, 2.0)))
    travelled = travel_behind(speed, accel, times, leader, cfg.brake)
    width, d = vehicle.lane.width, vehicle.offset
    target = lateral_target(vehicle, intent, hd_map, origin)
    if int(intent) in LANE_CHANGES:
        # Move across over what is left of a typical lane change, on the planner's
        # lane-change clock, which slows below 8 m/s: a vehicle braking at the end of an
        # acceleration lane moves across only as it rolls.
        speeds = np.diff(travelled, prepend=0.0) / cfg.step
        clock = np.cumsum(np.minimum(1.0, np.maximum(speeds, 0.3) / FULL_PACE_SPEED)) * cfg.step
        left = float(np.clip(abs(target - d) / width, 0.05, 1.0))
        progress = clock / (LANE_CHANGE_SECONDS * left)
        offsets = d + (target - d) * np.array([quintic(float(u)) for u in progress])
    else:
        offsets = target + (d - target) * np.exp(-times / 2.0)  # settles to the centre
    route = map_route(hd_map, vehicle.lane, vehicle.s, float(travelled[-1]) + 1.0)
    return route_positions(route, travelled, offsets)


def travel_behind(speed: float, accel: float, times: np.ndarray, leader: Leader | None,
                  brake: float, substep: float = 0.05) -> np.ndarray:  # fmt: skip
    """Metres travelled after ``times`` s at ``accel``, but no faster than stopping short
    (``STANDSTILL_GAP``) of ``leader`` allows: closing at ``dv`` with ``gap`` left takes
    ``dv² / 2 gap`` of braking, of which the follower gives at most ``brake``. The leader
    goes on at its own constant acceleration."""
    if leader is None:
        return distance_ahead(speed, accel, times)
    n = int(round(times[-1] / substep))
    fine = np.arange(1, n + 1) * substep
    lead_accel = float(np.clip(leader.accel, -6.0, 2.0))
    lead_s = leader.gap + distance_ahead(max(leader.speed, 0.0), lead_accel, fine)
    lead_v = np.maximum(leader.speed + lead_accel * fine, 0.0)
    s, v = 0.0, speed
    out = np.empty(n)
    for i in range(n):
        ahead = (lead_s[i - 1] if i else leader.gap) - s - STANDSTILL_GAP
        closing = v - (lead_v[i - 1] if i else max(leader.speed, 0.0))
        a, stops_short = accel, ahead < 0.5
        if closing > 0.0:
            needed = closing * closing / (2.0 * max(ahead, 0.1))
            a = max(min(accel, -needed), -brake)
            stops_short = needed <= brake
        if ahead < 0.5:
            a = min(a, 0.0)  # stopped short of it: no creeping on until it moves away
        v_next = max(v + a * substep, 0.0)
        s += 0.5 * (v + v_next) * substep
        v = v_next
        if stops_short and s > lead_s[i] - STANDSTILL_GAP:
            # Braking it can give stops it at the standstill gap (the explicit step
            # would creep on behind a stopped car).
            s, v = max(lead_s[i] - STANDSTILL_GAP, out[i - 1] if i else 0.0), min(v, lead_v[i])
        out[i] = s
    index = np.clip(np.round(times / substep).astype(int) - 1, 0, n - 1)
    return out[index]


def _in_line(va, vb, reach: float = 60.0, lateral: float = 0.0) -> tuple[float, float] | None:
    """(along, gap) of ``vb`` in ``va``'s frame when it is within ``reach`` ahead
    (along > 0) or behind and their footprints overlap sideways (with 0.3 m to spare;
    ``va``'s footprint widened by ``lateral`` m to the left, or right if negative);
    ``gap`` is bumper to bumper. None for vehicles beside each other or far away."""
    ca, sa = math.cos(va.yaw), math.sin(va.yaw)
    dx, dy = vb.x - va.x, vb.y - va.y
    along = dx * ca + dy * sa
    across = -dx * sa + dy * ca
    if abs(along) > reach:
        return None
    half = 0.5 * (va.width + vb.width) + 0.3
    if not min(0.0, lateral) - half <= across <= max(0.0, lateral) + half:
        return None
    return along, abs(along) - 0.5 * (va.length + vb.length)


def leaders(agents: dict, accel: dict, shifts: dict | None = None) -> dict[int, Leader]:
    """Each vehicle's nearest vehicle ahead in line with it, from where the vehicles are
    (what a perception stack sees). A vehicle moving ``shifts[uid]`` m across (a
    predicted lane change, + to the left) also keeps clear of those in the lane it moves
    to: its line is the corridor it sweeps."""
    out: dict[int, Leader] = {}
    for a, va in agents.items():
        shift = (shifts or {}).get(a, 0.0)
        for b, vb in agents.items():
            hit = None if a == b else _in_line(va, vb, lateral=shift)
            if hit is None or hit[0] <= 0.0:
                continue
            if a not in out or hit[1] < out[a].gap:
                speed = vb.speed * math.cos(vb.yaw - va.yaw)
                out[a] = Leader(hit[1], speed, accel.get(b, 0.0))
    return out
