"""Online prediction in the loop: seer's intents, predicted paths and risk zones, live.

At every readout :class:`OnlinePredictor` feeds each vehicle's frame (the exported model's
features; no signal lights, as in the paper) to a :class:`seer.infer.StreamingPredictor`,
batched over all vehicles. A vehicle's *online intent* is the net's prediction at its
newest frame, which the recurrent net makes from the vehicle's whole window so far; it must
hold for ``confirm`` readouts before it replaces the last one (a debounce against one-frame
flickers). The majority vote over a window labels a stored sequence; in a stream it would
lag by half a window.

From the online intent and the vehicle's kinematics, :func:`predict_path` extends the path
``horizon`` s ahead along the lane (the paper's blue dots): a lane change moves across to
the next lane's centre over a typical duration, acceleration and deceleration take the
class's typical rate, and the vehicle brakes (up to a comfortable limit) for the vehicle
ahead in line with it. The predictor reads only what a perception stack would
(:class:`Perceived`: the vehicles' frames, placed on the map), never the planner's route,
lane or decisions; only the scoring reads the ground truth. Two predicted paths that
claim the same spot of road at the same time (their footprints overlap) raise a
:class:`RiskZone` (the skeleton view's yellow box).

:class:`OnlineMetrics` scores all three as the run goes: lane-change detection latency and
false alarms, the paths' average and final displacement errors, and the warnings'
precision and recall against real near-conflicts (time to collision under 1.5 s), both
counted as events. :class:`StressTraffic` is random traffic where such conflicts happen.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections import defaultdict, deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from maya_mj.traffic.agent import FULL_PACE_SPEED
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import distance_ahead, route_positions
from maya_mj.vehicle.params import load_vehicle
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind, Turn
from seer.infer import StreamingPredictor

LANE_CHANGES = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))
# Typical realised motion of each class, measured on the CPU backend's data (dataset A):
# median lane-change duration, and the median acceleration of accelerate/decelerate frames.
LANE_CHANGE_SECONDS = 4.5
CLASS_ACCELERATION = {int(Intent.ACCELERATE): 0.9, int(Intent.DECELERATE): -0.9}
NEAR_CONFLICT_TTC = 1.5  # s
STANDSTILL_GAP = 1.0  # m a predicted path keeps to the vehicle ahead when it must stop


@dataclass
class OnlineConfig:
    confirm: int = 2  # readouts an intent must hold before it is shown...
    sure: float = 0.9  # ...unless the net gives it at least this probability
    horizon: float = 3.0  # s of predicted path
    step: float = 0.2  # s between the path's points (the readout period)
    risk_margin: float = 0.5  # m added around each footprint in the conflict test
    risk_range: float = 80.0  # m: pairs farther apart are not tested
    # s: a meeting further ahead than this raises no warning. 2.5 s balances precision
    # and recall in stress traffic, a near-conflict warned 1 s ahead (median; docs/RESULTS.md).
    warn_within: float = 2.5
    # m/s²: the hardest a predicted path brakes for the vehicle ahead. A conflict that
    # only harder braking avoids is a risk (a deceleration rate to avoid a crash above
    # 3 m/s², the usual threshold of traffic-conflict studies and MOBIL's safe limit).
    brake: float = 3.0


@dataclass(frozen=True)
class RiskZone:
    """Two vehicles' predicted paths claim the same spot ``time`` s from now."""

    uids: tuple[int, int]
    centre: tuple[float, float]
    time: float
    size: tuple[float, float]  # m, a box around the contested spot
    yaw: float  # rad, the box's heading (the first vehicle's)


def quintic(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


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
        offsets = d + (target - d) * quintic(clock / (LANE_CHANGE_SECONDS * left))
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


def _footprints_meet(a: np.ndarray, b: np.ndarray, ha, hb, size_a, size_b, margin) -> np.ndarray:
    """(K,) whether two footprints overlap at each point: separating axes on boxes of
    ``size`` (length, width) plus ``margin`` at positions ``a``, ``b`` with headings."""
    meet = np.ones(len(a), dtype=bool)
    delta = b - a
    for axes_of in (ha, hb):
        for k in range(2):
            angle = axes_of + k * math.pi / 2
            u = np.stack([np.cos(angle), np.sin(angle)], -1)
            dist = np.abs(np.sum(delta * u, -1))
            reach = np.zeros(len(a))
            for heading, (length, width) in ((ha, size_a), (hb, size_b)):
                c = np.abs(np.cos(heading - angle))
                s = np.abs(np.sin(heading - angle))
                reach += 0.5 * (length + margin) * c + 0.5 * (width + margin) * s
            meet &= dist <= reach
    return meet


def _headings(points: np.ndarray, yaw: float) -> np.ndarray:
    step = np.diff(np.vstack([points[:1], points]), axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    still = np.hypot(step[:, 0], step[:, 1]) < 1e-3
    heading[still] = yaw
    return heading


def risk_zones(paths: dict, agents: dict, cfg: OnlineConfig,
               within: float | None = None) -> list[RiskZone]:  # fmt: skip
    """Every pair whose predicted paths (including where they stand now) meet within
    ``within`` s (default ``cfg.warn_within``)."""
    uids = sorted(paths)
    steps = int(round((cfg.warn_within if within is None else within) / cfg.step)) + 1
    zones = []
    for i, a in enumerate(uids):
        pa = np.vstack([[agents[a].x, agents[a].y], paths[a]])
        for b in uids[i + 1 :]:
            pb = np.vstack([[agents[b].x, agents[b].y], paths[b]])
            if np.hypot(*(pa[0] - pb[0])) > cfg.risk_range:
                continue
            meet = _footprints_meet(
                pa, pb,
                _headings(pa, agents[a].yaw), _headings(pb, agents[b].yaw),
                (agents[a].length, agents[a].width),
                (agents[b].length, agents[b].width),
                cfg.risk_margin,
            )  # fmt: skip
            if meet[:steps].any():
                k = int(np.argmax(meet))
                centre = 0.5 * (pa[k] + pb[k])
                size = (
                    max(agents[a].length, agents[b].length) + abs(pa[k][0] - pb[k][0]),
                    max(agents[a].width, agents[b].width) + abs(pa[k][1] - pb[k][1]),
                )
                zones.append(RiskZone((a, b), (float(centre[0]), float(centre[1])), k * cfg.step,
                                      (float(size[0]), float(size[1])), agents[a].yaw))  # fmt: skip
    return zones


def _overlap_times(offset: float, rate: float, reach: float) -> tuple[float, float]:
    """When ``|offset + rate t| <= reach``: an interval of t (empty when start > end)."""
    if abs(rate) < 1e-9:
        return (-math.inf, math.inf) if abs(offset) <= reach else (math.inf, -math.inf)
    t1, t2 = (-reach - offset) / rate, (reach - offset) / rate
    return min(t1, t2), max(t1, t2)


def time_to_collision(va, vb) -> float:
    """Seconds until the footprints of ``va`` and ``vb`` (0.3 m to spare sideways) first
    overlap if both hold their velocities, in ``va``'s frame: the later of the times they
    come level along and across, while both overlaps last (0 if they overlap now,
    infinite if never). Across counts: a car cutting in closes sideways as well."""
    ca, sa = math.cos(va.yaw), math.sin(va.yaw)
    dx, dy = vb.x - va.x, vb.y - va.y
    ux = vb.speed * math.cos(vb.yaw) - va.speed * ca
    uy = vb.speed * math.sin(vb.yaw) - va.speed * sa
    along = _overlap_times(dx * ca + dy * sa, ux * ca + uy * sa, 0.5 * (va.length + vb.length))
    across = _overlap_times(
        -dx * sa + dy * ca,
        -ux * sa + uy * ca,
        0.5 * (va.width + vb.width) + 0.3,
    )
    start, end = max(along[0], across[0], 0.0), min(along[1], across[1])
    return start if start <= end else math.inf


def near_conflicts(agents: dict, reach: float = 60.0) -> set[tuple[int, int]]:
    """Pairs whose time to collision is under ``NEAR_CONFLICT_TTC``, seen from each of
    the two (a vehicle turned across its lane, a lane change stalled in a queue, does not
    line up with the traffic beside it in its own frame)."""
    out = set()
    items = sorted(agents.items())
    for i, (a, va) in enumerate(items):
        for b, vb in items[i + 1 :]:
            if math.hypot(vb.x - va.x, vb.y - va.y) > reach:
                continue
            if max(time_to_collision(va, vb), time_to_collision(vb, va)) < NEAR_CONFLICT_TTC:
                out.add((a, b))
    return out


@dataclass
class RiskScore:
    """Risk warnings against near-conflicts, both counted as events, for the warnings of
    one horizon (``within`` s: zones whose paths meet later are left out).

    A warning event opens when a pair is warned with no warning for it in the last
    ``window`` s, and lasts until ``window`` s have passed since its last warning; it is
    confirmed if the pair comes into near-conflict meanwhile. A near-conflict's onset is
    warned if it falls in a warning event of its pair; its lead is the time since that
    event opened.
    """

    within: float  # s
    window: float  # s
    warnings: int = 0
    warnings_confirmed: int = 0
    conflicts: int = 0  # near-conflict onsets
    conflicts_warned: int = 0
    leads: list[float] = field(default_factory=list)  # s, warned conflicts

    def __post_init__(self) -> None:
        self._open: dict[tuple[int, int], list] = {}  # pair -> [onset, last, confirmed]

    def update(self, t: float, zones: list[RiskZone], now: set, before: set) -> None:
        """One readout: its zones, and the pairs in near-conflict ``now`` and ``before``."""
        for pair in {z.uids for z in zones if z.time <= self.within + 1e-9}:
            event = self._open.get(pair)
            if event is None or t - event[1] > self.window:
                self._close(pair)
                self._open[pair] = [t, t, False]
                self.warnings += 1
            else:
                event[1] = t
        for pair in now:
            event = self._open.get(pair)
            if event is not None and t - event[1] <= self.window:
                event[2] = True
                if pair not in before:
                    self.conflicts_warned += 1
                    self.leads.append(t - event[0])
        self.conflicts += len(now - before)
        for pair in [p for p, e in self._open.items() if t - e[1] > self.window]:
            self._close(pair)

    def _close(self, pair: tuple[int, int]) -> None:
        event = self._open.pop(pair, None)
        if event is not None and event[2]:
            self.warnings_confirmed += 1

    def summary(self) -> dict:
        # Events still open count as what they are so far (confirmed or not).
        confirmed = self.warnings_confirmed + sum(e[2] for e in self._open.values())
        return {
            "warnings": self.warnings,
            "warnings_confirmed": confirmed,
            "warning_precision": confirmed / self.warnings if self.warnings else None,
            "near_conflicts": self.conflicts,
            "near_conflicts_warned": self.conflicts_warned,
            "warning_recall": self.conflicts_warned / self.conflicts if self.conflicts else None,
            "warning_leads_s": [round(v, 2) for v in self.leads],
        }


WARNING_HORIZONS = (1.0, 1.5, 2.0, 2.5, 3.0)  # s, scored side by side


@dataclass
class OnlineMetrics:
    """Running scores of the online predictions (see the module docstring)."""

    readout_dt: float
    horizon_steps: int
    warn_within: float = 2.5  # s: the warnings scored in the main figures
    latencies: list[float] = field(default_factory=list)  # s, per detected lane change
    missed: int = 0  # lane changes that ended undetected
    false_alarms: int = 0
    lane_keep_seconds: float = 0.0
    ade: list[float] = field(default_factory=list)
    fde: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        window = self.horizon_steps * self.readout_dt
        horizons = sorted({*WARNING_HORIZONS, self.warn_within})
        self.risk = {
            w: RiskScore(w, window) for w in horizons if w <= window + 1e-9 or w == self.warn_within
        }
        self._open: dict[int, tuple[float, int]] = {}  # uid -> (onset, direction intent)
        self._alarm: dict[int, bool] = {}
        self._paths: dict[int, deque] = defaultdict(deque)  # uid -> [(t, path)]
        self._history: dict[int, dict[int, np.ndarray]] = defaultdict(dict)  # uid -> step -> xy
        self._in_conflict: set[tuple[int, int]] = set()

    def update(self, t: float, step: int, agents: dict, truth: dict, shown: dict, paths: dict,
               zones: list[RiskZone]) -> None:  # fmt: skip
        """One readout: ``truth`` and ``shown`` map uids to the label and the online intent."""
        dt = self.readout_dt
        # Detection latency: from the onset of a lane change to the first readout whose
        # online intent shows that change.
        for uid, label in truth.items():
            guess = shown.get(uid)
            if label in LANE_CHANGES:
                if uid not in self._open:
                    change = agents[uid].lane_change if uid in agents else None
                    self._open[uid] = (change.start_time if change is not None else t, label)
                onset, direction = self._open[uid]
                if onset is not None and guess == direction:
                    self.latencies.append(t - onset)
                    self._open[uid] = (None, direction)
            else:
                if uid in self._open:
                    if self._open[uid][0] is not None:
                        self.missed += 1
                    del self._open[uid]
                if label == int(Intent.LANE_KEEP):
                    self.lane_keep_seconds += dt
                    alarm = guess in LANE_CHANGES
                    if alarm and not self._alarm.get(uid, False):
                        self.false_alarms += 1
                    self._alarm[uid] = alarm
                    continue
            self._alarm[uid] = guess in LANE_CHANGES
        for uid in [u for u in self._open if u not in truth]:
            del self._open[uid]
        # Displacement errors: each path against where its vehicle then was.
        for uid, agent in agents.items():
            self._history[uid][step] = np.array([agent.x, agent.y])
        for uid, path in paths.items():
            self._paths[uid].append((step, path))
        for uid, queue in self._paths.items():
            while queue and queue[0][0] + self.horizon_steps <= step:
                start, path = queue.popleft()
                seen = self._history[uid]
                actual = [seen.get(start + k + 1) for k in range(self.horizon_steps)]
                if all(a is not None for a in actual):
                    error = np.hypot(*(np.array(actual) - path[: self.horizon_steps]).T)
                    self.ade.append(float(error.mean()))
                    self.fde.append(float(error[-1]))
        # Risk warnings against near-conflicts (see RiskScore), for each warning horizon.
        now = near_conflicts(agents)
        for score in self.risk.values():
            score.update(t, zones, now, self._in_conflict)
        self._in_conflict = now

    def summary(self) -> dict:
        lat = np.array(self.latencies)
        hours = self.lane_keep_seconds / 3600.0
        return {
            "lane_changes_detected": len(self.latencies),
            "lane_changes_missed": self.missed,
            "latency_median_s": float(np.median(lat)) if len(lat) else None,
            "latency_p90_s": float(np.percentile(lat, 90)) if len(lat) else None,
            "false_alarms": self.false_alarms,
            "lane_keep_hours": round(hours, 3),
            "false_alarms_per_vehicle_hour": self.false_alarms / hours if hours else None,
            "ade_m": float(np.mean(self.ade)) if self.ade else None,
            "fde_m": float(np.mean(self.fde)) if self.fde else None,
            "paths_scored": len(self.ade),
            **self.risk[self.warn_within].summary(),
            "risk_by_horizon": {str(w): r.summary() for w, r in self.risk.items()},
            "latencies_s": [round(v, 2) for v in self.latencies],
        }


class OnlinePredictor:
    """seer in the loop of a :class:`maya_mj.sim.Simulation` (call :meth:`update` at every
    readout)."""

    def __init__(self, sim, model: str | Path, cfg: OnlineConfig | None = None,
                 device: str = "cpu") -> None:  # fmt: skip
        # The batches are small (one window per vehicle): a second intra-op thread only
        # spins against the simulation for the core (150 ms a call instead of 1). Batch sizes
        # and window lengths change every readout: TorchScript's optimiser would
        # re-specialise the graph for each new shape, which costs more than it saves.
        self.sim, self.cfg = sim, cfg or OnlineConfig()
        self.stream = StreamingPredictor(
            model, device=device, threads=1 if device == "cpu" else None, specialise=False
        )
        self.features = list(self.stream.predictor.features)
        if any(f.startswith("signal") for f in self.features):
            raise ValueError(
                f"model {model}: its features {self.features} include the signal lights; "
                "online prediction takes none, as in the paper"
            )
        self._classes = [int(Intent[c.upper()]) for c in self.stream.predictor.classes]
        self._candidate: dict[int, tuple[int, int]] = {}  # uid -> (intent, readouts held)
        self._origin: dict[int, tuple[int, str]] = {}  # uid -> (shown change, lane it began)
        self.shown: dict[int, int] = {}
        self.paths: dict[int, np.ndarray] = {}
        self.zones: list[RiskZone] = []
        readout_dt = sim.control_dt * sim.ticks_per_readout
        self.metrics = OnlineMetrics(
            readout_dt,
            int(round(self.cfg.horizon / self.cfg.step)),
            warn_within=self.cfg.warn_within,
        )

    def update(self) -> None:
        sim = self.sim
        frames = sim.readout()
        uids = [f.uid for f in frames]
        x = np.array([[getattr(f, name) for name in self.features] for f in frames], np.float32)
        state = self.stream.update(uids, x.reshape(len(uids), len(self.features)))
        newest = {uid: self._classes[k] for uid, k in zip(uids, state.frame_intent, strict=True)}
        sure = dict(zip(uids, state.probabilities.max(axis=1) >= self.cfg.sure, strict=True))
        for uid in [u for u in self._candidate if u not in newest]:
            del self._candidate[uid]
            self.shown.pop(uid, None)
            self._origin.pop(uid, None)
        for uid, intent in newest.items():
            held = self._candidate.get(uid)
            count = held[1] + 1 if held is not None and held[0] == intent else 1
            self._candidate[uid] = (intent, count)
            if count >= self.cfg.confirm or sure[uid] or uid not in self.shown:
                self.shown[uid] = intent
        seen = perceive(frames, sim.map)  # what prediction reads: frames and the map
        accel = {f.uid: f.accel for f in frames}
        # Where each shown lane change began: its target stays the lane beside that one
        # after the vehicle has crossed the line.
        for uid in uids:
            if self.shown[uid] not in LANE_CHANGES:
                self._origin.pop(uid, None)
            elif self._origin.get(uid, (None, None))[0] != self.shown[uid]:
                self._origin[uid] = (self.shown[uid], seen[uid].lane.id)
        origin = {uid: lane for uid, (_, lane) in self._origin.items()}
        shifts = {
            uid: lateral_target(seen[uid], self.shown[uid], sim.map, origin.get(uid))
            - seen[uid].offset
            for uid in origin
        }
        ahead = leaders(seen, accel, shifts)
        self.paths = {
            uid: predict_path(
                seen[uid],
                self.shown[uid],
                sim.map,
                self.cfg,
                accel[uid],
                ahead.get(uid),
                origin.get(uid),
            )
            for uid in uids
        }
        # Meetings over the whole horizon are scored (each warning horizon apart); those
        # within warn_within are the warnings shown.
        every = risk_zones(self.paths, seen, self.cfg, within=self.cfg.horizon)
        self.zones = [z for z in every if z.time <= self.cfg.warn_within + 1e-9]
        # Scoring against the ground truth (labels, the planner's lane-change onsets) is
        # the one place the simulation's own state is read.
        truth = {f.uid: f.intent for f in frames}
        agents = {a.uid: a for a in sim.agents.values()}
        self.metrics.update(sim.time, sim.readout_index, agents, truth,
                            self.shown, self.paths, every)  # fmt: skip

    def drawn_vehicles(self) -> list:
        """The simulation's vehicles with their online intents and predicted paths."""
        return [
            dataclasses.replace(
                v, predicted=self.shown.get(v.uid), path=self.paths.get(v.uid, v.path)
            )
            for v in self.sim.drawn_vehicles()
        ]


# -- evaluation: python -m maya_mj.bridge.online model=... --------------------------------------
def from_config(cfg):
    """The runner's ``online`` argument for ``predict=model.pt`` (None without one)."""
    from maya_mj.runner import RunConfigError

    model = cfg.get("predict")
    if not model:
        return None

    def make(sim):
        try:
            return OnlinePredictor(sim, model, device=str(cfg.get("predict_device", "cpu")))
        except (OSError, RuntimeError) as error:
            raise RunConfigError(f"predict={model}: {error}") from error

    return make


def run(cfg) -> dict:
    """:func:`maya_mj.runner.run` with seer in the loop if ``predict`` is set."""
    from maya_mj.runner import run as run_scene

    return run_scene(cfg, from_config(cfg))


SCRIPTED = ("cut_in", "merge", "unprotected_left")


@dataclass(frozen=True)
class StressTraffic:
    """Random traffic where real near-conflicts happen, to score the risk warnings on.

    In plain traffic the drivers behind a lane change react at its driver's decision, so
    conflicts hardly ever arise. Here they notice a changing vehicle only once its body
    is in their lane (``PlannerConfig.lane_change_notice="body"``), and at random times an
    inattentive driver changes lanes whatever the gap: in front of a faster vehicle
    ``gap`` m behind it in the next lane, closing at ``closing`` m/s or more.
    """

    cut_ins_per_minute: float = 6.0
    gap: tuple[float, float] = (3.0, 15.0)  # m, bumper to bumper
    closing: float = 3.0  # m/s


def _inattentive_cut_in(sim, stress: StressTraffic, rng: np.random.Generator) -> bool:
    """Start one inattentive lane change (see :class:`StressTraffic`), if any vehicle has
    such a vehicle behind it in the next lane."""
    from maya_mj.world.lanes import LaneKind

    occupancy = sim.planner.occupancy(list(sim.agents.values()))
    candidates = []
    for agent in sim.agents.values():
        if agent.lane_change is not None or agent.lane.kind != LaneKind.DRIVING:
            continue
        for direction, neighbour in ((1, agent.lane.left), (-1, agent.lane.right)):
            if neighbour is None or sim.map.lanes[neighbour].kind != LaneKind.DRIVING:
                continue
            lane = sim.map.lanes[neighbour]
            hint = agent.s + agent.lane.road_station - lane.road_station
            s_lane, _ = lane.centre.project_near(agent.x, agent.y, hint, 10.0)
            behind = sim.planner.follower(agent, lane, s_lane, occupancy)
            if (
                behind is not None
                and stress.gap[0] < behind.gap < stress.gap[1]
                and behind.speed > agent.speed + stress.closing
            ):
                candidates.append((agent, direction))
    if not candidates:
        return False
    agent, direction = candidates[rng.integers(len(candidates))]
    return sim.planner.force_lane_change(agent, direction, sim.time)


def run_episode(model: str | Path, scene: str, seed: int, seconds: float,
                cfg: OnlineConfig | None = None,
                stress: StressTraffic | None = None) -> dict:  # fmt: skip
    """One seeded episode of random traffic (``stress``: of stress traffic) with seer in
    the loop; its metrics."""
    from maya_mj.sim import SimConfig, Simulation
    from maya_mj.traffic.planner import PlannerConfig
    from maya_mj.world.registry import build_scene_map

    notice = "body" if stress is not None else "decision"
    sim_cfg = SimConfig(seed=seed, planner=PlannerConfig(lane_change_notice=notice))
    sim = Simulation(build_scene_map(scene), sim_cfg)
    online = OnlinePredictor(sim, model, cfg)
    rng = np.random.default_rng([seed, 1])
    cut_ins = 0

    def maybe_cut_in() -> None:
        nonlocal cut_ins
        if stress is not None and rng.random() < stress.cut_ins_per_minute * sim.control_dt / 60:
            cut_ins += _inattentive_cut_in(sim, stress, rng)

    for at_readout in sim.steps(seconds, maybe_cut_in):
        if at_readout:
            online.update()
    return {**online.metrics.summary(), "cut_ins": cut_ins}


def _place_merge_partner(sim, state: dict) -> None:
    """Once the ego is on the acceleration lane, a car on the lane beside it, 40 m back and
    6 m/s faster, comes up from behind; 2 s before it would reach the ego, the ego merges
    in front of it (a forced lane change: the basic planner alone would wait for the
    gap)."""
    ego = sim.ego
    if ego is None:
        return
    if "partner" not in state and ego.lane.id == "east_accel":
        station = ego.s + ego.lane.road_station
        partner = sim.place_vehicle("east_0", station - 40.0, ego.speed + 6.0)
        partner.last_lane_change = sim.time + 1e6  # it keeps its lane (no MOBIL move away)
        state["partner"] = partner
    partner = state.get("partner")
    if partner is not None and not state.get("merged") and ego.lane.id == "east_accel":
        behind = (ego.s + ego.lane.road_station) - (partner.s + partner.lane.road_station)
        gap = behind - 0.5 * (ego.length + partner.length)
        if gap < 2.0 * max(partner.speed - ego.speed, 0.1):
            state["merged"] = sim.planner.force_lane_change(ego, 1, sim.time)


def _place_oncoming(sim, state: dict) -> None:
    """As the ego starts its left turn across the junction, an oncoming car enters the
    junction going straight on (placed at the start of its connector, so neither had a
    chance to yield to the other): their paths cross."""
    ego = sim.ego
    if "partner" in state or ego is None or ego.lane.id != "h0_e1_1>v1_n1_1":
        return
    state["partner"] = sim.place_vehicle("h0_w0_1>h0_w1_1", 0.0, 10.0)


def _close_cut_in(sim, state: dict) -> None:
    """The ego keeps its lane. At 2 s a car 12 m ahead in the lane to its left, at its
    speed, pulls in at once and slows to 8 m/s under the ego's speed: closer than the
    scoring suite's cut-in."""
    ego = sim.ego
    if ego is None or not ego.lane.left:
        return
    ego.last_lane_change = sim.time + 1e6  # no overtaking out of the way
    if "partner" not in state and sim.time >= 2.0 and ego.lane_change is None:
        left = sim.map.lanes[ego.lane.left]
        s_left, _ = left.centre.project_near(ego.x, ego.y, ego.s + ego.lane.road_station, 20.0)
        cutter = sim.place_vehicle(left.id, s_left + 12.0, ego.speed)
        cutter.cruise = max(ego.speed - 8.0, 5.0) / (left.speed_limit * cutter.driver.speed_factor)
        state["partner"] = cutter
        state["cut"] = sim.planner.force_lane_change(cutter, -1, sim.time)


SCRIPTS = {
    "cut_in": _close_cut_in,
    "merge": _place_merge_partner,
    "unprotected_left": _place_oncoming,
}


def build_scripted(name: str):
    """The scoring suite's scenario ``name`` and its simulation, ready for its script
    (``SCRIPTS[name]``). The drivers react to what they see, not to another driver's
    decision (with which a conflict would hardly arise): see :class:`StressTraffic`."""
    from maya_mj.bridge.score import SUITE, build_scenario

    scenario = next(s for s in SUITE if s.name == name)
    sim = build_scenario(scenario)
    sim.planner.cfg = dataclasses.replace(sim.planner.cfg, lane_change_notice="body")
    return scenario, sim


def scripted_warning(model: str | Path, name: str, cfg: OnlineConfig | None = None) -> dict:
    """Does a scripted conflict raise the warning before it? The scoring suite's scene and
    ego with a conflict partner placed for it (a car cutting in close; a car coming up
    beside the merge; an oncoming car timed to the left turn); the conflict is the ego's
    closest approach to the partner, and a risk zone naming the pair must come before.
    Drivers notice a lane change once the changer's body is in their lane."""
    from maya_mj.sim import EGO_SLOT

    scenario, sim = build_scripted(name)
    online = OnlinePredictor(sim, model, cfg)
    ego_uid = sim.ego.uid
    state: dict = {}
    closest = (math.inf, None)  # centre distance, time
    warnings: list[float] = []
    start = sim.time
    for at_readout in sim.steps(scenario.duration, lambda: SCRIPTS[name](sim, state)):
        ego = sim.agents.get(EGO_SLOT)
        if ego is None or ego.uid != ego_uid:
            break
        partner = state.get("partner")
        if partner is None or partner.slot not in sim.agents:
            continue
        distance = math.hypot(partner.x - ego.x, partner.y - ego.y)
        if distance < closest[0]:
            closest = (distance, sim.time)
        if at_readout:
            online.update()
            pair = tuple(sorted((ego_uid, partner.uid)))
            warnings += [sim.time for zone in online.zones if zone.uids == pair]
    distance, when = closest
    ahead = [when - t for t in warnings if when is not None and t <= when]
    return {
        "scenario": name,
        "closest_distance_m": round(distance, 2) if when is not None else None,
        "conflict_time_s": round(when - start, 2) if when is not None else None,
        "warned": bool(ahead),
        "warning_lead_s": round(max(ahead), 2) if ahead else None,
    }


RISK_KEYS = ("warnings", "warnings_confirmed", "near_conflicts", "near_conflicts_warned")


def _risk_totals(runs: list[dict], by_horizon: bool = True) -> dict:
    """The risk warnings' counts, precision and recall over ``runs`` (and per warning
    horizon)."""
    total = {key: sum(r[key] for r in runs) for key in RISK_KEYS}
    out = {
        **total,
        "warning_precision": total["warnings_confirmed"] / total["warnings"]
        if total["warnings"]
        else None,
        "warning_recall": total["near_conflicts_warned"] / total["near_conflicts"]
        if total["near_conflicts"]
        else None,
        "warning_leads_s": [v for r in runs for v in r["warning_leads_s"]],
    }
    if by_horizon and runs:
        out["risk_by_horizon"] = {
            h: _risk_totals([r["risk_by_horizon"][h] for r in runs], by_horizon=False)
            for h in runs[0]["risk_by_horizon"]
        }
    return out


def evaluate(model: str | Path, episodes: int = 10, seconds: float = 120.0,
             scene: str = "highway", cfg: OnlineConfig | None = None,
             stress: StressTraffic | None = StressTraffic()) -> dict:  # fmt: skip
    """Random traffic over ``episodes`` seeds, as many of stress traffic (its risk
    figures under ``"stress"``; ``stress=None`` skips it), and the scripted scenarios."""
    from tqdm import tqdm

    runs = [run_episode(model, scene, seed, seconds, cfg)
            for seed in tqdm(range(episodes), desc="online episodes")]  # fmt: skip
    latencies = [v for r in runs for v in r["latencies_s"]]
    hours = sum(r["lane_keep_hours"] for r in runs)

    def total(key):
        return sum(r[key] or 0 for r in runs)

    def weighted(key, weight):
        w = total(weight)
        return sum((r[key] or 0) * r[weight] for r in runs) / w if w else None

    cfg = cfg or OnlineConfig()
    result = {
        "model": str(model),
        "scene": scene,
        "episodes": episodes,
        "seconds": seconds,
        "confirm": cfg.confirm,
        "sure": cfg.sure,
        "brake": cfg.brake,
        "warn_within": cfg.warn_within,
        "lane_changes_detected": len(latencies),
        "lane_changes_missed": total("lane_changes_missed"),
        "latency_median_s": float(np.median(latencies)) if latencies else None,
        "latency_p90_s": float(np.percentile(latencies, 90)) if latencies else None,
        "latencies_s": latencies,
        "false_alarms": total("false_alarms"),
        "lane_keep_hours": hours,
        "false_alarms_per_vehicle_hour": total("false_alarms") / hours if hours else None,
        "ade_m": weighted("ade_m", "paths_scored"),
        "fde_m": weighted("fde_m", "paths_scored"),
        "paths_scored": total("paths_scored"),
        **_risk_totals(runs),
        "scripted": [scripted_warning(model, name, cfg) for name in SCRIPTED],
    }
    if stress is not None:
        stressed = [run_episode(model, scene, seed, seconds, cfg, stress)
                    for seed in tqdm(range(episodes), desc="stress episodes")]  # fmt: skip
        result["stress"] = {
            **dataclasses.asdict(stress),
            "cut_ins": sum(r["cut_ins"] for r in stressed),
            **_risk_totals(stressed),
        }
    return result


def main(argv: list[str] | None = None) -> int:
    """``python -m maya_mj.bridge.online model=M.pt [episodes=10] [seconds=120] [confirm=2]
    [cut_ins=6] [out=outputs/online/highway.json]``; ``cut_ins=0`` skips the stress
    traffic (its inattentive lane changes per minute)."""
    import json
    import sys

    from maya_mj.record.cli import options
    from maya_mj.record.files import write_atomic

    known = ("model", "episodes", "seconds", "confirm", "cut_ins", "scene", "out")
    args = options(argv, known, "usage: " + (main.__doc__ or "").split(";")[0].strip("`"))
    if args is None:
        raise SystemExit(2)
    if "model" not in args:
        print("error: model=PATH (an exported seer model) is needed", file=sys.stderr)
        return 2

    def number(key: str, kind: type, default, least: float):
        try:
            value = kind(args.get(key, default))
        except ValueError:
            value = None
        if value is None or value < least:
            print(f"error: {key}={args[key]!r} must be a number >= {least:g}", file=sys.stderr)
            raise SystemExit(2)
        return value

    cfg = OnlineConfig(confirm=number("confirm", int, 2, 1))
    rate = number("cut_ins", float, StressTraffic.cut_ins_per_minute, 0)
    try:
        result = evaluate(
            args["model"],
            number("episodes", int, 10, 1),
            number("seconds", float, 120.0, 1),
            args.get("scene", "highway"),
            cfg,
            StressTraffic(cut_ins_per_minute=rate) if rate > 0 else None,
        )
    except (OSError, ValueError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.get("out", "outputs/online/highway.json")
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, json.dumps(result, indent=1))
    shown = {k: v for k, v in result.items() if k != "latencies_s"}
    print(json.dumps(shown, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
