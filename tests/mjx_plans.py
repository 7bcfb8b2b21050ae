"""Plan-level checks of the MJX planner: one planning tick for vehicles placed by hand."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from maya_mj.backends.mjx import traffic
from maya_mj.backends.mjx.world import World
from maya_mj.traffic.intents import Intent


def plan_tick(
    world: World, vehicles: list[dict], t: float = 50.0, tick: int = 0, drivers: dict | None = None
):
    """One planning tick of ``world``'s planner for vehicles placed by hand: each a dict of
    their fields (``lane`` a lane id, ``s`` the road's station), uids 0, 1, ... unless given
    (uid 0 decides at tick 0). ``drivers``: driver fields that every vehicle shares (None:
    those the World drew)."""
    n = len(vehicles)
    state = world.init(0, world.map, n)
    table = world.vehicle_table(state.kind)
    fields = {"active": jnp.ones(n, bool), "uid": jnp.arange(n), "d": jnp.zeros(n),
              "intent": jnp.full(n, int(Intent.LANE_KEEP)), "intent_since": jnp.zeros(n),
              "last_change": jnp.full(n, -100.0), "exiting": jnp.zeros(n, bool)}  # fmt: skip
    names = ("lane", "s", "speed", "target_speed", "exiting", "last_change", "turn", "uid",
             "route_draw")  # fmt: skip
    for name in names:
        given = [v.get(name) for v in vehicles]
        if given[0] is not None:
            values = [world.lane_ids.index(g) for g in given] if name == "lane" else given
            fields[name] = jnp.asarray(values)
    v = state.vehicles._replace(**fields)
    shared = {k: jnp.full(n, value) for k, value in (drivers or {}).items()}
    return traffic.plan(
        world.cfg.planner, world.map.lanes, state.drivers._replace(**shared), table.lon,
        table.length,
        v, state.change, t, tick, world.control_dt, jax.random.PRNGKey(0),
        world.map.lights if world.junctions else None,
    ), state, table  # fmt: skip
