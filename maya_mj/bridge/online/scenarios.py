"""Stress traffic and scripted conflicts to score the warnings on, and the evaluation over
episodes that ``python -m maya_mj.bridge.online`` runs."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maya_mj.bridge.online.config import OnlineConfig
from maya_mj.bridge.online.predictor import OnlinePredictor
from maya_mj.world.lanes import LaneKind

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

    occupancy = sim.planner.occupancy(list(sim.agents.values()))
    candidates = []
    for agent in sim.agents.values():
        if agent.lane_change is not None or agent.lane.kind != LaneKind.DRIVING:
            continue
        for direction, neighbour in ((1, agent.lane.left), (-1, agent.lane.right)):
            if neighbour is None or sim.map.lanes[neighbour].kind != LaneKind.DRIVING:
                continue
            lane = sim.map.lanes[neighbour]
            s_lane, _ = agent.frenet_on(lane, 10.0)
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
