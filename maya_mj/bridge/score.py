"""``python -m maya_mj.bridge.score [planner=basic|module:function|port] [scenarios=...]
[out=score.json]``

A fixed, seeded suite of scenarios for scoring ego planners, after the paper's aim of a
standard testing and scoring system:

- **cut_in**: on the highway, a slower car in the next lane pulls in 25 m ahead of the ego;
- **merge**: the ego joins the highway from the entrance ramp;
- **unprotected_left**: in town, the ego turns left across oncoming traffic;
- **red_light**: in town, the ego comes up to a signal that is red when it gets there;
- **dense_highway**: the highway at three times the default density.

The planner under test drives the ego through its controls; the rest of the traffic is the
basic planner's. ``planner=basic`` scores the basic planner itself (the baseline row).
``planner=module:function`` names a Python callable ``function(observation, info) ->
dict(throttle=, brake=, handbrake=, steering=, signal_left=, signal_right=)``, called every
control tick with the observation of ``maya_mj.bridge.envs`` (``ego``, ``vehicles``, ``map``);
``info`` holds ``time``, ``scenario`` and ``sim`` (the live simulation, to read only).
``planner=port log_port=tcp://... control_port=tcp://...`` scores an outside process, a
client of the vehicle stream and the control port (``maya_mj.io.client``), in lockstep: the
simulation waits at every tick for its answer (:mod:`maya_mj.io.lockstep`), so the score
does not depend on how fast it is.

Each scenario reports collisions, red-light violations, lane violations (seconds more than
0.3 m beyond the lane's edge line while not signalling), time off the road (seconds more
than a lane width off any lane), progress (m driven) and comfort (RMS longitudinal jerk,
m/s³), and whether the ego completed the scenario's route.
"""

from __future__ import annotations

import importlib
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from maya_mj.io.client import checked_controls
from maya_mj.io.lockstep import LockstepPlanner, RemotePlannerError
from maya_mj.io.protocol import ProtocolError
from maya_mj.observation import observe
from maya_mj.paths import TOOLS_DIR
from maya_mj.record.cli import run_tool
from maya_mj.record.files import check_writable, write_atomic
from maya_mj.sim import EGO_SLOT, SimConfig, Simulation, TrafficConfig

COMFORT_STEP = 0.25  # s between the speed samples that the jerk is taken from


@dataclass(frozen=True)
class Scenario:
    name: str
    scene: str
    seed: int
    duration: float  # s
    ego_lane: str
    ego_station: float  # m along ego_lane
    ego_speed: float  # m/s at the start
    goal_lanes: tuple[str, ...]  # completed once the ego is on a lane whose id starts so,
    goal_progress: float = 0.0  # m: with at least this much progress (on a road that goes on)
    density: float = 6.0  # vehicles per km of lane
    route: tuple[str, ...] = ()  # lanes the ego is to take (the basic planner follows them)
    script: Callable[[Simulation, dict], None] | None = field(default=None, compare=False)
    red_on_arrival: bool = False  # start when the ego's light will be red as it gets there


def _cut_in(sim: Simulation, state: dict) -> None:
    """At 2 s, put a car 25 m ahead in the lane to the ego's left, at its speed and slowing
    to 5 m/s under the ego's speed; at 3 s it pulls in front of the ego whatever the gap."""
    ego = sim.ego
    if ego is None:
        return
    if "cutter" not in state and sim.time >= 2.0 and ego.lane.left:
        hint = ego.s + ego.lane.road_station
        left = sim.map.lanes[ego.lane.left]
        s_left, _ = left.centre.project_near(ego.x, ego.y, hint - left.road_station, 20.0)
        cutter = sim.place_vehicle(left.id, s_left + 25.0, ego.speed)
        # It slows to 6 m/s under the ego's speed: a planner that does not brake hits it.
        cutter.cruise = max(ego.speed - 6.0, 5.0) / (left.speed_limit * cutter.driver.speed_factor)
        state["cutter"] = cutter
    cutter = state.get("cutter")
    if cutter is not None and not state.get("cut") and sim.time >= 3.0:
        state["cut"] = sim.planner.force_lane_change(cutter, -1, sim.time)


def _red_light_start(hd_map, lane_id: str, approach_speed: float, distance: float) -> float:
    """The first time at which a vehicle ``distance`` m short of the stop line, at
    ``approach_speed``, would arrive on red (the scenario starts then)."""
    lane = hd_map.lanes[lane_id]
    light = hd_map.traffic_lights[lane.traffic_light]
    arrival = distance / approach_speed
    t = 0.0
    while t < light.cycle:
        if str(light.state_at(t + arrival)) == "red" and str(light.state_at(t)) == "green":
            return t
        t += 0.5
    return 0.0


SUITE = (
    # On the carriageway the ego starts on, completed by getting on past the cut-in (the
    # basic planner drives 376 m; standing on the brake, 58 m).
    Scenario(
        "cut_in", "highway", 101, 20.0, "east_0", 200.0, 25.0, ("east_",), 250.0, script=_cut_in
    ),
    Scenario("merge", "highway", 102, 30.0, "ramp_in", 20.0, 18.0, ("east_0", "east_1")),
    Scenario(
        "unprotected_left",
        "urban",
        103,
        40.0,
        "h0_e1_1",
        40.0,
        10.0,
        ("v1_n1",),
        route=("h0_e1_1>v1_n1_1",),
    ),
    Scenario(
        "red_light",
        "urban",
        104,
        45.0,
        "h0_e0_1",
        40.0,
        12.0,
        ("h0_e0_0>", "h0_e0_1>"),  # into the junction, once the light lets it
        route=("h0_e0_1>h0_e1_1",),
        red_on_arrival=True,
    ),
    Scenario(  # the basic planner drives 900 m in it
        "dense_highway",
        "highway",
        105,
        40.0,
        "east_1",
        100.0,
        22.0,
        ("east_",),
        600.0,
        density=18.0,
    ),  # fmt: skip
)


def build_scenario(scenario: Scenario) -> Simulation:
    from maya_mj.world.registry import build_scene_map

    hd_map = build_scene_map(scenario.scene)
    sim = Simulation(
        hd_map, SimConfig(seed=scenario.seed, traffic=TrafficConfig(density=scenario.density))
    )
    lane = hd_map.lanes[scenario.ego_lane]
    if scenario.red_on_arrival:  # let the lights run on to the right moment first
        distance = lane.length - scenario.ego_station
        start = _red_light_start(hd_map, lane.id, scenario.ego_speed, distance)
        while sim.time < start - 1e-9:
            sim.step()
    x, y = lane.position(scenario.ego_station)
    ego = sim.place_ego(float(x), float(y), float(lane.heading_at(scenario.ego_station)))
    sim.fleet.place(
        EGO_SLOT,
        float(x),
        float(y),
        float(lane.heading_at(scenario.ego_station)),
        speed=scenario.ego_speed,
    )
    ego.speed = scenario.ego_speed
    ego.exiting = False
    if scenario.route:
        ego.route = list(scenario.route)
    return sim


def _road_of(sim: Simulation) -> str | None:
    ego = sim.ego
    return ego.lane.road if ego is not None else None


def run_scenario(scenario: Scenario, planner: Callable | None) -> dict:
    """One scenario with ``planner`` (None: the basic planner) driving the ego."""
    sim = build_scenario(scenario)
    start = sim.time
    ego_uid = sim.ego.uid
    state: dict = {}
    dt = sim.control_dt
    speeds, lane_violation, off_road, progress, completed = [], 0.0, 0.0, 0.0, False
    while sim.time - start < scenario.duration - 1e-9:
        if scenario.script is not None:
            scenario.script(sim, state)
        ego = sim.agents.get(EGO_SLOT)
        if ego is None or ego.uid != ego_uid:
            break
        if planner is not None:
            observation = observe(sim, num_vehicles=8, map_points=12)
            info = {"time": sim.time, "scenario": scenario.name, "sim": sim}
            asked = planner(observation, info)
            try:
                sim.ego_controls = checked_controls(asked)
            except ProtocolError as error:
                raise ValueError(
                    f"scenario {scenario.name} at t={sim.time - start:.2f} s: the planner "
                    f"returned {asked!r}: {error}"
                ) from None
        sim.step()
        ego = sim.agents.get(EGO_SLOT)
        if ego is None or ego.uid != ego_uid:  # off the end of the map
            break
        speeds.append(ego.speed)
        progress += max(ego.speed, 0.0) * dt
        signalling = sim.fleet.signal_left[EGO_SLOT] or sim.fleet.signal_right[EGO_SLOT]
        edge = 0.5 * ego.lane.width
        if abs(ego.d) > edge + 0.3 and ego.lane_change is None and not signalling:
            lane_violation += dt
        if ego.lane_change is None and abs(ego.d) > ego.lane.width:
            off_road += dt
        completed = completed or (
            ego.lane.id.startswith(scenario.goal_lanes) and progress >= scenario.goal_progress
        )
    mine = [c for c in sim.collisions if ego_uid in c[1:]]
    reds = [v for v in sim.red_light_violations if v[1] == ego_uid]
    # Jerk from the speed every COMFORT_STEP s: what a passenger feels, not wheel noise.
    every = max(int(round(COMFORT_STEP / dt)), 1)
    v = np.asarray(speeds)[::every]
    step = every * dt
    jerk = np.diff(v, 2) / (step * step) if len(v) > 2 else np.zeros(1)
    return {
        "scenario": scenario.name,
        "scripted_event": bool(state.get("cut", scenario.script is None)),
        "collisions": len(mine),
        "red_light_violations": len(reds),
        "lane_violation_s": round(lane_violation, 2),
        "off_road_s": round(off_road, 2),
        "progress_m": round(progress, 1),
        "rms_jerk": round(float(np.sqrt(np.mean(jerk * jerk))), 3),
        "route_completed": bool(completed),
        "simulated_s": round(sim.time - start, 2),
    }


def load_planner(name: str, ports: dict[str, str] | None = None) -> Callable | None:
    """The planner named ``basic``, ``module:function`` or ``port`` (with ``ports``'s
    ``log_port`` and ``control_port``)."""
    if name == "basic":
        return None
    if name == "port":
        ports = ports or {}
        missing = [k for k in ("log_port", "control_port") if not ports.get(k)]
        if missing:
            raise ValueError(
                f"planner=port needs {' and '.join(f'{k}=tcp://HOST:PORT' for k in missing)}"
            )
        return LockstepPlanner(ports["log_port"], ports["control_port"])
    module, _, function = name.partition(":")
    if not module or not function:
        raise ValueError(f"planner={name!r}: expected basic, port or module:function")
    try:
        planner = getattr(importlib.import_module(module), function)
    except (ImportError, AttributeError) as error:
        raise ValueError(f"planner={name!r}: {error}") from error
    if not callable(planner):
        raise ValueError(f"planner={name!r} is not callable")
    return planner


def score(
    planner: str | Callable | None = "basic",
    names: list[str] | None = None,
    ports: dict[str, str] | None = None,
) -> list[dict]:
    """Run the suite (or the scenarios ``names``) with a planner or a planner's name."""
    chosen = [s for s in SUITE if names is None or s.name in names]
    if names is not None and len(chosen) != len(set(names)):
        known = [s.name for s in SUITE]
        raise ValueError(f"scenarios={names}: have {known}")
    if isinstance(planner, str):
        planner = load_planner(planner, ports)
    try:
        return [run_scenario(s, planner) for s in chosen]
    finally:
        if hasattr(planner, "close"):
            planner.close()


def table(rows: list[dict], planner: str) -> str:
    keys = [
        "collisions",
        "red_light_violations",
        "lane_violation_s",
        "off_road_s",
        "progress_m",
        "rms_jerk",
        "route_completed",
    ]
    lines = [
        f"planner: {planner}",
        "",
        "| scenario | " + " | ".join(keys) + " |",
        "|" + " --- |" * (len(keys) + 1),
    ]
    for r in rows:
        lines.append(f"| {r['scenario']} | " + " | ".join(str(r[k]) for k in keys) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return run_tool(TOOLS_DIR, "score", _score, argv)


def _score(cfg) -> int:
    planner = str(cfg.planner)
    scenarios = cfg.scenarios
    if isinstance(scenarios, str):
        scenarios = scenarios.split(",")
    names = None if scenarios is None else [str(n) for n in scenarios]
    ports = {k: str(cfg[k]) for k in ("log_port", "control_port") if cfg[k] is not None}
    try:
        if cfg.out is not None:
            check_writable("out", str(cfg.out))
        rows = score(planner, names, ports)
    except (ValueError, RemotePlannerError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table(rows, planner))
    if cfg.out is not None:
        write_atomic(str(cfg.out), json.dumps({"planner": planner, "scenarios": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
