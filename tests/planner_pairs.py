"""One planning tick of both backends' planners for vehicles placed by hand, with the same
drivers: the CPU planner (:class:`maya_mj.traffic.planner.Planner` on a Simulation's
agents) and the MJX one (:func:`maya_mj.backends.mjx.traffic.plan`).

A vehicle is a dict: ``lane`` (an id), ``s`` (m along the lane), ``speed``, and optionally
``turn`` (a Turn's value), ``exiting`` (bound for the highway's exit), ``uid``,
``target_speed`` and ``draw`` (the MJX route's draw, where the turn leaves the successor
open: give such a vehicle a turn its lane makes). Every vehicle has the driver ``DRIVER``,
or the fields of :class:`~maya_mj.traffic.drivers.DriverProfile` given as ``driver``."""

from __future__ import annotations

from mjx_plans import plan_tick

from maya_mj.backends.mjx import traffic
from maya_mj.backends.mjx.world import World, WorldConfig
from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.drivers import DriverProfile
from maya_mj.traffic.intents import Intent
from maya_mj.world.hd_map import HDMap
from maya_mj.world.road_tables import TURNS

DRIVER = {"speed_factor": 1.0, "aggressiveness": 0.5, "politeness": 0.3,
          "time_headway": 1.6, "min_gap": 2.0, "comfort_accel": 1.7, "comfort_decel": 2.5,
          "lane_change_threshold": 0.275, "lane_change_duration": 4.5,
          "gap_acceptance": 7.0}  # fmt: skip
TURN_INDEX = {t.value: k for k, t in enumerate(TURNS)}


_WORLDS: dict[tuple[int, int], World] = {}


def _world(hd_map: HDMap, n: int) -> World:
    """One World a map and vehicle count (maps are not hashable: by identity)."""
    key = (id(hd_map), n)
    if key not in _WORLDS:
        _WORLDS[key] = World(hd_map, WorldConfig(vehicles=n, mix={"car": 1.0}))
    return _WORLDS[key]


def mjx_plan(
    hd_map: HDMap, vehicles: list[dict], t: float, tick: int = 0, driver: dict = DRIVER
) -> list[dict]:
    world = _world(hd_map, len(vehicles))
    start = world.map_np.lanes.start
    placed = [
        {
            "lane": v["lane"],
            "s": start[world.lane_ids.index(v["lane"])] + v["s"],
            "speed": float(v["speed"]),
            "target_speed": float(v.get("target_speed", 13.9)),
            "exiting": bool(v.get("exiting")),
            "turn": TURN_INDEX[v["turn"]] if v.get("turn") else -1,
            "uid": v.get("uid", i),
            "route_draw": v.get("draw", 0.5),
        }
        for i, v in enumerate(vehicles)
    ]
    same = {k: float(driver[k]) for k in traffic.Drivers._fields if k in driver}
    same = {"lateral_wander": 0.0, "lane_position": 0.0, "improved_idm": 0.0} | same
    plan, _, _ = plan_tick(world, placed, t, tick, drivers=same)
    ids = world.lane_ids
    return [
        {
            "accel": float(plan.planned_accel[i]),
            "intent": Intent(int(plan.intent[i])),
            "lane": ids[int(plan.lane[i])],
            "change": int(plan.change.direction[i]) if bool(plan.change.active[i]) else 0,
            "hold": bool(plan.hold[i]),
        }
        for i in range(len(vehicles))
    ]


def cpu_plan(hd_map: HDMap, vehicles: list[dict], t: float, driver: dict = DRIVER) -> list[dict]:
    n = len(vehicles)
    cfg = SimConfig(seed=0, traffic=TrafficConfig(vehicles=n, mix={"car": 1.0}))
    sim = Simulation(hd_map, cfg)
    for agent in list(sim.agents.values()):
        sim._despawn(agent, "replaced")
    agents = []
    for slot, v in enumerate(vehicles):
        agent = sim._spawn(slot, hd_map.lanes[v["lane"]], float(v["s"]), float(v["speed"]))
        agent.uid = v.get("uid", slot)
        agent.driver = DriverProfile(**driver)
        agent.turn = v.get("turn")
        agent.target_speed = float(v.get("target_speed", 13.9))
        agent.last_lane_change = -100.0
        agent.cruise = 1.0
        agent.exiting = bool(v.get("exiting"))
        agents.append(agent)
    sim.planner.cfg.speed_change_rate = 0.0  # no new cruise speeds in the tick
    for agent in agents:
        sim.planner._update_route(agent)  # as after earlier ticks
    sim.planner.plan(agents, t, sim.control_dt)
    return [
        {
            "accel": agent.planned_accel,
            "intent": agent.intent,
            "lane": agent.lane.id,
            "change": agent.lane_change.direction if agent.lane_change else 0,
            "hold": agent.hold,
        }
        for agent in agents
    ]
