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
class's typical rate. Two predicted paths that claim the same spot of road at the same
time (their footprints overlap) raise a :class:`RiskZone` (the skeleton view's yellow box).

:class:`OnlineMetrics` scores all three as the run goes: lane-change detection latency and
false alarms, the paths' average and final displacement errors, and the warnings'
precision and recall against real near-conflicts (time to collision under 1.5 s).
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict, deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from maya_mj.traffic.agent import FULL_PACE_SPEED
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import distance_ahead, route_positions

LANE_CHANGES = (int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT))
# Typical realised motion of each class, measured on the CPU backend's data (dataset A):
# median lane-change duration, and the median acceleration of accelerate/decelerate frames.
LANE_CHANGE_SECONDS = 4.5
CLASS_ACCELERATION = {int(Intent.ACCELERATE): 0.9, int(Intent.DECELERATE): -0.9}
NEAR_CONFLICT_TTC = 1.5  # s


@dataclass
class OnlineConfig:
    confirm: int = 2  # readouts an intent must hold before it is shown...
    sure: float = 0.9  # ...unless the net gives it at least this probability
    horizon: float = 3.0  # s of predicted path
    step: float = 0.2  # s between the path's points (the readout period)
    risk_margin: float = 0.5  # m added around each footprint in the conflict test
    risk_range: float = 80.0  # m: pairs farther apart are not tested
    warn_within: float = 2.0  # s: a meeting further ahead than this raises no warning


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


def predict_path(agent, intent: int, sim, cfg: OnlineConfig, accel: float = 0.0) -> np.ndarray:
    """(K, 2) world points every ``step`` s over the horizon, for ``agent`` under
    ``intent``: along its route at its speed and current acceleration ``accel`` (the
    class's typical one for accelerate and decelerate), moving across to the neighbour
    lane for a lane change."""
    times = np.arange(1, int(round(cfg.horizon / cfg.step)) + 1) * cfg.step
    speed = max(agent.speed, 0.0)
    accel = CLASS_ACCELERATION.get(int(intent), float(np.clip(accel, -6.0, 2.0)))
    travelled = distance_ahead(speed, accel, times)
    d = agent.d
    target = d
    if int(intent) in LANE_CHANGES and agent.lane_change is None:
        side = 1.0 if int(intent) == int(Intent.CHANGE_LANE_LEFT) else -1.0
        if (agent.lane.left if side > 0 else agent.lane.right) is not None:
            target = side * agent.lane.width
    elif agent.lane_change is not None:
        target = 0.0  # already on its way: it ends on its (new) lane's centre
    if target != d:
        # Move across over what is left of a typical lane change: the part already done
        # shows as the offset from the lane centre.
        # The planner's lane-change clock slows below 8 m/s: a vehicle waiting at the end
        # of an acceleration lane moves across only as it rolls.
        pace = min(1.0, max(speed, 0.3) / FULL_PACE_SPEED)
        remaining = LANE_CHANGE_SECONDS * max(1.0 - abs(d) / agent.lane.width, 0.25) / pace
        offsets = d + (target - d) * quintic(times / remaining)
    else:
        offsets = np.full_like(times, d) * np.exp(-times / 2.0)  # settles to the centre
    return route_positions(sim.planner.route_lanes(agent), travelled, offsets)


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


def risk_zones(paths: dict, agents: dict, cfg: OnlineConfig) -> list[RiskZone]:
    """Every pair whose predicted paths (including where they stand now) meet."""
    uids = sorted(paths)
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
                (agents[a].length, agents[a].params.chassis.width),
                (agents[b].length, agents[b].params.chassis.width),
                cfg.risk_margin,
            )  # fmt: skip
            within = int(round(cfg.warn_within / cfg.step)) + 1
            if meet[:within].any():
                k = int(np.argmax(meet))
                centre = 0.5 * (pa[k] + pb[k])
                size = (
                    max(agents[a].length, agents[b].length) + abs(pa[k][0] - pb[k][0]),
                    max(agents[a].params.chassis.width, agents[b].params.chassis.width)
                    + abs(pa[k][1] - pb[k][1]),
                )
                zones.append(RiskZone((a, b), (float(centre[0]), float(centre[1])), k * cfg.step,
                                      (float(size[0]), float(size[1])), agents[a].yaw))  # fmt: skip
    return zones


def bumper_gap(a, b) -> float:
    """Bumper-to-bumper gap (m) between two vehicles whose footprints overlap sideways
    (with 0.3 m to spare) in ``a``'s frame; infinite for vehicles side by side."""
    c, s = math.cos(a.yaw), math.sin(a.yaw)
    dx, dy = b.x - a.x, b.y - a.y
    across = -dx * s + dy * c
    if abs(across) > 0.5 * (a.params.chassis.width + b.params.chassis.width) + 0.3:
        return math.inf
    return abs(dx * c + dy * s) - 0.5 * (a.length + b.length)


def near_conflicts(agents: dict) -> set[tuple[int, int]]:
    """Pairs with a time to collision under ``NEAR_CONFLICT_TTC``: one closing on the
    other from behind while their footprints overlap sideways (with 0.3 m to spare)."""
    out = set()
    items = sorted(agents.items())
    for i, (a, va) in enumerate(items):
        ca, sa = math.cos(va.yaw), math.sin(va.yaw)
        for b, vb in items[i + 1 :]:
            dx, dy = vb.x - va.x, vb.y - va.y
            along = dx * ca + dy * sa
            across = -dx * sa + dy * ca
            if abs(along) > 60.0:
                continue
            half_w = 0.5 * (va.params.chassis.width + vb.params.chassis.width) + 0.3
            if abs(across) > half_w:
                continue
            gap = abs(along) - 0.5 * (va.length + vb.length)
            ahead, behind = (vb, va) if along > 0 else (va, vb)
            closing = behind.speed - ahead.speed * math.cos(ahead.yaw - behind.yaw)
            if gap <= 0.0 or (closing > 0.0 and gap / closing < NEAR_CONFLICT_TTC):
                out.add((min(a, b), max(a, b)))
    return out


@dataclass
class OnlineMetrics:
    """Running scores of the online predictions (see the module docstring)."""

    readout_dt: float
    horizon_steps: int
    latencies: list[float] = field(default_factory=list)  # s, per detected lane change
    missed: int = 0  # lane changes that ended undetected
    false_alarms: int = 0
    lane_keep_seconds: float = 0.0
    ade: list[float] = field(default_factory=list)
    fde: list[float] = field(default_factory=list)
    warned_pairs: dict = field(default_factory=dict)  # pair -> last warning time
    warnings: int = 0
    warnings_confirmed: int = 0
    conflicts: int = 0
    conflicts_warned: int = 0

    def __post_init__(self) -> None:
        self._open: dict[int, tuple[float, int]] = {}  # uid -> (onset, direction intent)
        self._alarm: dict[int, bool] = {}
        self._paths: dict[int, deque] = defaultdict(deque)  # uid -> [(t, path)]
        self._history: dict[int, dict[int, np.ndarray]] = defaultdict(dict)  # uid -> step -> xy
        self._pending_warnings: list[tuple[float, tuple[int, int]]] = []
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
        # Risk warnings against near-conflicts: a warning is confirmed when its pair has a
        # near-conflict within the horizon; a near-conflict's onset is warned if a warning
        # for its pair came within the horizon before it.
        horizon = self.horizon_steps * dt
        for zone in zones:
            self._pending_warnings.append((t, zone.uids))
            self.warned_pairs[zone.uids] = t
            self.warnings += 1
        now = near_conflicts(agents)
        for pair in now - self._in_conflict:
            self.conflicts += 1
            last = self.warned_pairs.get(pair)
            if last is not None and t - last <= horizon:
                self.conflicts_warned += 1
        self._in_conflict = now
        still = []
        for when, pair in self._pending_warnings:
            if pair in now:
                self.warnings_confirmed += 1
            elif t - when < horizon:
                still.append((when, pair))
        self._pending_warnings = still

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
            "warnings": self.warnings,
            "warning_precision": self.warnings_confirmed / self.warnings if self.warnings else None,
            "near_conflicts": self.conflicts,
            "warning_recall": self.conflicts_warned / self.conflicts if self.conflicts else None,
            "latencies_s": [round(v, 2) for v in self.latencies],
        }


class OnlinePredictor:
    """seer in the loop of a :class:`maya_mj.sim.Simulation` (call :meth:`update` at every
    readout)."""

    def __init__(self, sim, model: str | Path, cfg: OnlineConfig | None = None,
                 device: str = "cpu") -> None:  # fmt: skip
        import torch

        from seer.infer import StreamingPredictor

        if device == "cpu":
            # The batches are small (one window per vehicle): a second intra-op thread
            # only spins against the simulation for the core (150 ms a call instead of 1).
            torch.set_num_threads(1)
        self.sim, self.cfg = sim, cfg or OnlineConfig()
        self.stream = StreamingPredictor(model, device=device)
        self.features = list(self.stream.predictor.features)
        if any(f.startswith("signal") for f in self.features):
            raise ValueError(
                f"model {model}: its features {self.features} include the signal lights; "
                "online prediction takes none, as in the paper"
            )
        self._classes = [int(Intent[c.upper()]) for c in self.stream.predictor.classes]
        self._candidate: dict[int, tuple[int, int]] = {}  # uid -> (intent, readouts held)
        self.shown: dict[int, int] = {}
        self.paths: dict[int, np.ndarray] = {}
        self.zones: list[RiskZone] = []
        readout_dt = sim.control_dt * sim.ticks_per_readout
        self.metrics = OnlineMetrics(readout_dt, int(round(self.cfg.horizon / self.cfg.step)))

    def update(self) -> None:
        import torch

        sim = self.sim
        frames = sim.readout()
        uids = [f.uid for f in frames]
        x = np.array([[getattr(f, name) for name in self.features] for f in frames], np.float32)
        # Batch sizes and window lengths change every readout: TorchScript's optimiser
        # would re-specialise the graph for each new shape, which costs more than it saves.
        with torch.jit.optimized_execution(False):
            state = self.stream.update(uids, x.reshape(len(uids), len(self.features)))
        newest = {uid: self._classes[k] for uid, k in zip(uids, state.frame_intent, strict=True)}
        sure = dict(zip(uids, state.probabilities.max(axis=1) >= self.cfg.sure, strict=True))
        for uid in [u for u in self._candidate if u not in newest]:
            del self._candidate[uid]
            self.shown.pop(uid, None)
        for uid, intent in newest.items():
            held = self._candidate.get(uid)
            count = held[1] + 1 if held is not None and held[0] == intent else 1
            self._candidate[uid] = (intent, count)
            if count >= self.cfg.confirm or sure[uid] or uid not in self.shown:
                self.shown[uid] = intent
        agents = {a.uid: a for a in sim.agents.values()}
        accel = {f.uid: f.accel for f in frames}
        self.paths = {
            uid: predict_path(agents[uid], self.shown[uid], sim, self.cfg, accel[uid])
            for uid in uids
            if uid in agents
        }
        self.zones = risk_zones(self.paths, agents, self.cfg)
        truth = {f.uid: f.intent for f in frames}
        self.metrics.update(sim.time, sim.tick // sim.ticks_per_readout, agents, truth,
                            self.shown, self.paths, self.zones)  # fmt: skip

    def drawn_vehicles(self) -> list:
        """The simulation's vehicles with their online intents and predicted paths."""
        return [
            dataclasses.replace(
                v, predicted=self.shown.get(v.uid), path=self.paths.get(v.uid, v.path)
            )
            for v in self.sim.drawn_vehicles()
        ]


# -- evaluation: python -m maya_mj.online model=... --------------------------------------
SCRIPTED = ("cut_in", "merge", "unprotected_left")


def run_episode(model: str | Path, scene: str, seed: int, seconds: float,
                cfg: OnlineConfig | None = None) -> dict:  # fmt: skip
    """One seeded episode of random traffic with seer in the loop; its metrics."""
    from maya_mj.runner import build_map
    from maya_mj.sim import SimConfig, Simulation

    sim = Simulation(build_map({"scene_name": scene}), SimConfig(seed=seed))
    online = OnlinePredictor(sim, model, cfg)
    for _ in range(int(round(seconds / sim.control_dt))):
        sim.step()
        if sim.tick % sim.ticks_per_readout == 0:
            online.update()
    return online.metrics.summary()


def _place_merge_partner(sim, state: dict) -> None:
    """Once the ego is on the acceleration lane, a car on the lane beside it, 20 m back and
    3 m/s faster, comes up alongside; as it draws level the ego merges into it (a forced
    lane change: the basic planner alone would wait for the gap)."""
    ego = sim.ego
    if ego is None:
        return
    if "partner" not in state and ego.lane.id == "east_accel":
        station = ego.s + ego.lane.road_station
        partner = sim.place_vehicle("east_0", station - 20.0, ego.speed + 3.0)
        partner.last_lane_change = sim.time + 1e6  # it keeps its lane (no MOBIL move away)
        state["partner"] = partner
    partner = state.get("partner")
    if partner is not None and not state.get("merged") and ego.lane.id == "east_accel":
        behind = (ego.s + ego.lane.road_station) - (partner.s + partner.lane.road_station)
        if behind < 8.0:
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
    """At 2 s a car 12 m ahead in the lane to the ego's left, 3 m/s slower and slowing
    to 8 m/s under the ego's speed, pulls in at once: closer than the scoring suite's."""
    ego = sim.ego
    if ego is None or not ego.lane.left:
        return
    if "partner" not in state and sim.time >= 2.0:
        left = sim.map.lanes[ego.lane.left]
        s_left, _ = left.centre.project_near(ego.x, ego.y, ego.s + ego.lane.road_station, 20.0)
        cutter = sim.place_vehicle(left.id, s_left + 12.0, max(ego.speed - 3.0, 5.0))
        cutter.cruise = max(ego.speed - 8.0, 5.0) / (left.speed_limit * cutter.driver.speed_factor)
        state["partner"] = cutter
    cutter = state.get("partner")
    if cutter is not None and not state.get("cut") and sim.time >= 2.5:
        state["cut"] = sim.planner.force_lane_change(cutter, -1, sim.time)


SCRIPTS = {
    "cut_in": _close_cut_in,
    "merge": _place_merge_partner,
    "unprotected_left": _place_oncoming,
}


def scripted_warning(model: str | Path, name: str, cfg: OnlineConfig | None = None) -> dict:
    """Does a scripted conflict raise the warning before it? The scoring suite's scene and
    ego with a conflict partner placed for it (a car cutting in close; a car coming up
    beside the merge; an oncoming car timed to the left turn); the conflict is the ego's
    closest approach to the partner, and a risk zone naming the pair must come before."""
    from maya_mj.score import SUITE, _build
    from maya_mj.sim import EGO_SLOT

    scenario = next(s for s in SUITE if s.name == name)
    sim = _build(scenario)
    online = OnlinePredictor(sim, model, cfg)
    ego_uid = sim.ego.uid
    state: dict = {}
    closest = (math.inf, None)  # centre distance, time
    warnings: list[float] = []
    start = sim.time
    while sim.time - start < scenario.duration - 1e-9:
        SCRIPTS[name](sim, state)
        sim.step()
        ego = sim.agents.get(EGO_SLOT)
        if ego is None or ego.uid != ego_uid:
            break
        partner = state.get("partner")
        if partner is None or partner.slot not in sim.agents:
            continue
        distance = math.hypot(partner.x - ego.x, partner.y - ego.y)
        if distance < closest[0]:
            closest = (distance, sim.time)
        if sim.tick % sim.ticks_per_readout == 0:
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


def evaluate(model: str | Path, episodes: int = 10, seconds: float = 120.0,
             scene: str = "highway", cfg: OnlineConfig | None = None) -> dict:  # fmt: skip
    """Random traffic over ``episodes`` seeds and the scripted scenarios."""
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

    warnings, conflicts = total("warnings"), total("near_conflicts")
    confirmed = sum((r["warning_precision"] or 0) * r["warnings"] for r in runs)
    warned = sum((r["warning_recall"] or 0) * r["near_conflicts"] for r in runs)
    return {
        "model": str(model),
        "scene": scene,
        "episodes": episodes,
        "seconds": seconds,
        "confirm": (cfg or OnlineConfig()).confirm,
        "sure": (cfg or OnlineConfig()).sure,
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
        "warnings": warnings,
        "warning_precision": confirmed / warnings if warnings else None,
        "near_conflicts": conflicts,
        "warning_recall": warned / conflicts if conflicts else None,
        "scripted": [scripted_warning(model, name, cfg) for name in SCRIPTED],
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m maya_mj.online model=M.pt [episodes=10] [seconds=120] [confirm=2]
    [out=outputs/online/highway.json]``"""
    import json
    import sys

    from maya_mj.files import write_atomic

    args = dict(a.split("=", 1) for a in (argv if argv is not None else sys.argv[1:]) if "=" in a)
    if "model" not in args:
        print("error: model=PATH (an exported seer model) is needed", file=sys.stderr)
        return 2
    cfg = OnlineConfig(confirm=int(args.get("confirm", 2)))
    try:
        result = evaluate(
            args["model"],
            int(args.get("episodes", 10)),
            float(args.get("seconds", 120.0)),
            args.get("scene", "highway"),
            cfg,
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
