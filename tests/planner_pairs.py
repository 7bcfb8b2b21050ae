"""One planning tick of both backends' planners for vehicles placed by hand, with the same
drivers: the CPU planner (:class:`maya_mj.traffic.planner.Planner` on a Simulation's
agents) and the MJX one (:func:`maya_mj.backends.mjx.traffic.plan`).

A vehicle is a dict: ``lane`` (an id), ``s`` (m along the lane), ``speed``, and optionally
``turn`` (a Turn's value), ``exiting`` (bound for the highway's exit), ``uid``,
``target_speed`` and ``draw (the MJX route's draw,
where the turn leaves the successor open: give such a vehicle a turn its lane makes)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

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


def mjx_plan(hd_map: HDMap, vehicles: list[dict], t: float, tick: int = 0) -> list[dict]:
    n = len(vehicles)
    world = _world(hd_map, n)
    state = world.init(0, world.map, n)
    table = world.vehicle_table(state.kind)
    ids = world.lane_ids
    lane = [ids.index(v["lane"]) for v in vehicles]
    start = world.map_np.lanes.start
    fields = {
        "active": jnp.ones(n, bool),
        "uid": jnp.asarray([v.get("uid", i) for i, v in enumerate(vehicles)]),
        "lane": jnp.asarray(lane),
        "s": jnp.asarray([start[k] + v["s"] for k, v in zip(lane, vehicles, strict=True)]),
        "d": jnp.zeros(n),
        "speed": jnp.asarray([float(v["speed"]) for v in vehicles]),
        "target_speed": jnp.asarray([float(v.get("target_speed", 13.9)) for v in vehicles]),
        "intent": jnp.full(n, int(Intent.LANE_KEEP)),
        "intent_since": jnp.zeros(n),
        "last_change": jnp.full(n, -100.0),
        "exiting": jnp.asarray([bool(v.get("exiting")) for v in vehicles]),
        "turn": jnp.asarray([TURN_INDEX[v["turn"]] if v.get("turn") else -1 for v in vehicles]),
        "route_draw": jnp.asarray([v.get("draw", 0.5) for v in vehicles]),
    }
    drivers = state.drivers._replace(
        **{k: jnp.full(n, DRIVER[k]) for k in traffic.Drivers._fields if k in DRIVER},
        lateral_wander=jnp.zeros(n),
        lane_position=jnp.zeros(n),
    )
    plan = traffic.plan(
        world.cfg.planner, world.map.lanes, drivers, table.lon, table.length,
        state.vehicles._replace(**fields), state.change, t, tick, world.control_dt,
        jax.random.PRNGKey(0), world.map.lights if world.junctions else None,
    )  # fmt: skip
    return [
        {
            "accel": float(plan.planned_accel[i]),
            "intent": Intent(int(plan.intent[i])),
            "lane": ids[int(plan.lane[i])],
            "change": int(plan.change.direction[i]) if bool(plan.change.active[i]) else 0,
            "hold": bool(plan.hold[i]),
        }
        for i in range(n)
    ]


def cpu_plan(hd_map: HDMap, vehicles: list[dict], t: float) -> list[dict]:
    n = len(vehicles)
    cfg = SimConfig(seed=0, traffic=TrafficConfig(vehicles=n, mix={"car": 1.0}))
    sim = Simulation(hd_map, cfg)
    for agent in list(sim.agents.values()):
        sim._despawn(agent, "replaced")
    agents = []
    for slot, v in enumerate(vehicles):
        agent = sim._spawn(slot, hd_map.lanes[v["lane"]], float(v["s"]), float(v["speed"]))
        agent.uid = v.get("uid", slot)
        agent.driver = DriverProfile(**DRIVER)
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
