"""Whole traffic worlds, N at once: spawn, sense, plan, control and physics in pure JAX.

:class:`World` builds the static tables (lanes, vehicle types) and the jitted
functions; :func:`rollout` steps every world ``readouts`` times at the readout rate inside
``jax.lax.scan`` (control ticks inside, physics substeps inside those), and returns the
readouts stacked, so nothing comes back to Python between them. Each world has its own
seed, vehicle types and drivers (per-world ``in_axes``). A world's state is a
:class:`WorldState`, named tuples all the way down (the planner's :class:`traffic.Vehicles`,
its lane changes, the controllers), so ``vmap`` and
``scan`` carry it as a pytree and every field has a name and a unit.

The MJX backend models both scenes. On the highway, straight or bending, with its ramps,
traffic enters at the carriageways' starts and, ``ramp_share`` of the new vehicles, by the
entrance ramp, merging off the acceleration lane; ``exit_share`` of those on the exit's
carriageway leave by the exit ramp; the rest leave at the road's end. In the town, traffic
enters at the streets' ends, picks a movement (``turn_shares``) on each link it enters,
crosses the junctions on their connectors under the lights' fixed-time plans, and leaves
at a street's end or turns round in its bulb. All as on the CPU backend. A vehicle's place
is its road's Frenet frame (:mod:`.roads`), and a lane's end hands it on to the next
road's. All worlds share the World's map, or each has its own (:meth:`World.world_maps`:
the realistic variant's episodes), with as many vehicles as its ``capacity``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from maya_mj.backends.mjx import configure_jax, physics, roads, traffic
from maya_mj.sim import (  # the outside driver's slot, and rules of both backends
    EGO_SLOT,
    OVERTURNED_UP,
    SPAWN_SPEEDS,
)
from maya_mj.traffic.control import LongitudinalModel, default_control
from maya_mj.traffic.drivers import DriverConfig, profile_from_draws
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.vehicle.dynamics import Controls, DriveState, make_vehicle_step
from maya_mj.vehicle.fleet import pack_conditions, pack_params, pack_tyre_curves
from maya_mj.vehicle.params import VEHICLE_TYPES, DrivingConditions, load_vehicle
from maya_mj.world import road_tables
from maya_mj.world.hd_map import HDMap
from maya_mj.world.road_tables import (
    CONNECTOR,
    DRIVING,
    EXIT,
    MAIN_ENTRY,
    RAMP_ENTRY,
    STRAIGHT,
    TURNS,
    U_TURN,
    U_TURN_MOVE,
    WorldMap,
)

NEVER = -1e9
RESPAWN_TICKS = 20  # control ticks between respawns (1 s), as the CPU backend's
RESPAWN_STREAM = 20  # folded into a world's key for its respawn's draws
TURN_STREAM = 21  # folded into a world's key for the movements picked on entering a link
READOUT_FIELDS = (
    "s", "d", "heading", "x", "y", "yaw", "speed", "accel", "steer", "throttle", "brake",
    "handbrake", "signal_left", "signal_right", "lane_index", "lane_offset", "skid", "intent",
)  # fmt: skip


class VehicleTable(NamedTuple):
    """Each slot's vehicle type, as the kernels take it (:meth:`World.vehicle_table`). It
    is gathered from the World's few types by each slot's ``kind`` where it is used, not
    carried in the state: in the state it was 80 % of a world's bytes, copied through
    every step of a rollout."""

    arrays: Any  # the force kernels' parameters (maya_mj.vehicle.fleet.pack_params)
    lon: traffic.Longitudinal  # the inverted longitudinal model
    length: Any  # m
    vehicle_width: Any  # m
    wheelbase: Any  # m
    max_steer: Any  # rad
    understeer: Any  # rad per m/s² (VehicleParams.linear_understeer)
    com_height: Any  # m
    model: Any  # the chassis' mass and inertia (physics.RigidBody, or an mjx.Model)


class WorldState(NamedTuple):
    """One world's state (a pytree: ``vmap`` batches it over worlds)."""

    kind: Any  # (V,) int, each slot's vehicle type (index into World.types)
    capacity: Any  # the slots this world fills (its traffic density), the first ones
    spawn_spacing: Any  # m between its first vehicles' places, and kept free by a new one
    time: Any  # s
    tick: Any  # control ticks so far
    next_uid: Any
    collisions: Any  # new footprint overlaps so far
    key: Any  # the world's PRNG key
    vehicles: traffic.Vehicles
    change: traffic.LaneChangeState
    controller: traffic.ControllerState
    drivers: traffic.Drivers
    body: Any  # the chassis' mjx.Data, batched over slots
    drive: DriveState  # wheels, gearbox and slip of the force kernels
    controls: Controls  # the pedals and the wheel of the last tick
    skid: Any  # (V,) bool, a wheel skidded in the last substep


@dataclass
class WorldConfig:
    vehicles: int = 36  # per world: the CPU backend's count at density 6 on the highway
    mix: dict[str, float] = field(default_factory=lambda: {"car": 0.7, "suv": 0.2, "truck": 0.1})
    spawn_spacing: float = 35.0  # the closest any world's first vehicles start at
    spawn_speed: str = "cruise"  # or "flow" (TrafficConfig's)
    ramp_share: float = 0.2  # of new vehicles that enter by the ramp (TrafficConfig's)
    # the movements drivers pick at a town's junctions (TrafficConfig's)
    turn_shares: dict[str, float] = field(
        default_factory=lambda: {"straight": 0.5, "left": 0.25, "right": 0.25}
    )
    physics_timestep: float = 0.005
    substeps: int = 10  # per control tick (20 Hz)
    ticks_per_readout: int = 4  # 5 Hz
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    drivers: DriverConfig = field(default_factory=DriverConfig)
    # "diagonal" (the closed-form free body), "dense" or "sparse" (mjx.step's layouts,
    # physics.MASS_MATRIX_LAYOUTS); None: diagonal
    mass_matrix: str | None = None
    # True: the world switches JAX to double precision (configure_jax), which the data
    # backend needs to agree with the CPU backend; False: JAX's precision is left as the
    # caller set it (the RL environment runs its worlds in single precision)
    x64: bool = True


# Planner and driver options that this backend does not model, each with the one value it
# behaves as: any other is refused by name, never ignored.
FIXED_OPTIONS = {
    "planner": {
        "lane_change_notice": "decision",  # followers see a lane change from its decision
    },
}


def check_supported(cfg: WorldConfig) -> None:
    """Refuse, by name, an option of ``cfg`` that the MJX backend would ignore, or a share
    out of [0, 1]."""
    if cfg.spawn_speed not in SPAWN_SPEEDS:
        raise ValueError(
            f"spawn_speed={cfg.spawn_speed!r} must be one of {', '.join(SPAWN_SPEEDS)}"
        )
    shares = {"ramp_share": cfg.ramp_share, "planner.exit_share": cfg.planner.exit_share}
    for name, share in shares.items():
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"{name}={share!r} must be in [0, 1]")
    moves = {t.value for t in TURNS}
    unknown = sorted(set(cfg.turn_shares) - moves)
    if unknown or any(not w >= 0 for w in cfg.turn_shares.values()):
        raise ValueError(
            f"turn_shares={cfg.turn_shares}: shares >= 0 of the movements {sorted(moves)}"
        )
    for part, fixed in FIXED_OPTIONS.items():
        for name, value in fixed.items():
            given = getattr(getattr(cfg, part), name)
            if (tuple(given) if isinstance(value, tuple) else given) != value:
                raise ValueError(
                    f"{part}.{name}={given!r}: the MJX backend does not model it (it behaves "
                    f"as {value!r}); use backend=cpu"
                )


class World:
    """The static side of N worlds on one map: tables and the jitted step functions."""

    def __init__(
        self,
        hd_map: HDMap,
        cfg: WorldConfig | None = None,
        map_size: tuple[int, ...] | None = None,
        shortest_segment: float | None = None,
    ) -> None:
        """``hd_map`` is the worlds' map, or for worlds of a map each (:meth:`world_maps`)
        the template of their scene: none of their carriageways or links may be shorter,
        ``map_size`` (points a reference line, entries of its curvature table, conflicts a
        connector: :func:`road_tables.map_size`; None: ``hd_map``'s) must hold the largest,
        and ``shortest_segment`` (m; None: ``hd_map``'s) bounds their reference
        lines' segments from below (it sizes the projection's search)."""
        self.cfg = cfg or WorldConfig()
        check_supported(self.cfg)
        configure_jax(self.cfg.x64)
        self.map_np = road_tables.pack_map(hd_map, *(map_size or ()))
        self.map_size = road_tables.map_size(self.map_np)
        self.map = jax.tree.map(jnp.asarray, self.map_np)
        self.lane_ids = [lane.id for lane in road_tables.traffic_lanes(hd_map)]
        # A town's junctions: their rules are traced only for maps that have them.
        kinds = self.map_np.lanes.kind
        self.junctions = bool(((kinds == CONNECTOR) | (kinds == U_TURN)).any())
        self.turn_weights = jnp.asarray(
            [float(self.cfg.turn_shares.get(t.value, 0.0)) for t in TURNS]
        )
        floor = road_tables.shortest_segment(self.map_np)
        self.shortest_segment = floor if shortest_segment is None else min(floor, shortest_segment)
        self.segments = roads.window_segments(6.0, self.shortest_segment)
        self.types = list(VEHICLE_TYPES)
        params = [load_vehicle(kind) for kind in self.types]
        self.type_params = params
        unknown = [k for k in self.cfg.mix if k not in self.types]
        if unknown:
            raise ValueError(f"mix names unknown vehicle types {unknown}; have {self.types}")
        self.arrays = jax.tree.map(jnp.asarray, pack_params(params))  # per type
        self.lon = jax.tree.map(
            jnp.asarray,
            traffic.pack_longitudinal([LongitudinalModel.from_params(p) for p in params]),
        )
        self.length = jnp.asarray([p.chassis.length for p in params])
        self.width = jnp.asarray([p.chassis.width for p in params])
        self.com_height = jnp.asarray([p.chassis.com_height for p in params])
        self.wheelbase = jnp.asarray([p.geometry.wheelbase for p in params])
        self.max_steer = jnp.asarray([p.steering.max_angle for p in params])
        self.understeer = jnp.asarray([p.linear_understeer() for p in params])
        self.body = physics.body_model(params, self.cfg.physics_timestep, 0, self.cfg.mass_matrix)
        self.conditions = pack_conditions(DrivingConditions())
        self.road = physics.scene_road(hd_map, params[0], self.cfg.physics_timestep)
        self.kernels = make_vehicle_step(jnp)
        self.substep = physics.make_substep(
            self.body, self.road, self.conditions, pack_tyre_curves(params)
        )
        self.control_cfg = default_control()
        self.control_dt = self.cfg.substeps * self.cfg.physics_timestep
        self.readout_dt = self.control_dt * self.cfg.ticks_per_readout

    # -- per-vehicle tables ---------------------------------------------------------------
    def vehicle_table(self, kind) -> VehicleTable:
        """The parameters of each slot's vehicle type, ``kind`` (V,) its index into
        :attr:`types`."""
        return VehicleTable(
            arrays=jax.tree.map(lambda a: a[kind], self.arrays),
            lon=jax.tree.map(lambda a: a[kind], self.lon),
            length=self.length[kind],
            vehicle_width=self.width[kind],
            wheelbase=self.wheelbase[kind],
            max_steer=self.max_steer[kind],
            understeer=self.understeer[kind],
            com_height=self.com_height[kind],
            model=self._chassis_of(kind),
        )

    def _chassis_of(self, kind):
        """The chassis' mass and inertia of each slot: a RigidBody for the diagonal layout,
        the mjx.Model with those fields replaced for ``mjx.step``'s."""
        if self.body.mass_matrix == "diagonal":
            return physics.RigidBody(*(a[kind] for a in self.body.model))
        return self.body.model.tree_replace(
            {
                "body_mass": self.body.model.body_mass[kind],
                "body_inertia": self.body.model.body_inertia[kind],
            }
        )

    # -- spawning -----------------------------------------------------------------------
    def _drivers(self, key, n):
        cfg = self.cfg.drivers
        k1, k2, k3, k_wander, k_line = jax.random.split(key, 5)
        a = jax.random.beta(k1, 2.0, 2.0, (n,))
        lo, hi = cfg.politeness
        fields = profile_from_draws(
            a,
            jax.random.uniform(k2, (n,)),
            jax.random.uniform(k3, (n,), minval=lo, maxval=hi),
            cfg,
        )
        # The drift of maya_mj.traffic.drivers.sample_driver: a spread per driver, uniform
        # in its range, about a line of their own, normal about the centre.
        low, high = cfg.lateral_wander
        fields["lateral_wander"] = jax.random.uniform(k_wander, (n,), minval=low, maxval=high)
        fields["lane_position"] = cfg.lane_position * jax.random.normal(k_line, (n,))
        fields["improved_idm"] = jnp.full((n,), float(cfg.improved_idm))
        return traffic.Drivers(**{k: fields[k] for k in traffic.Drivers._fields})

    def _place(self, m: WorldMap, state: WorldState, slot_mask, lane, s, speed):
        """Put the vehicles of ``slot_mask`` on ``lane`` at ``s`` rolling at ``speed``: their
        bodies, their drives, and their poses ``(x, y, yaw)``."""
        table = self.vehicle_table(state.kind)
        road, offset = m.lanes.road[lane], m.lanes.road_offset[lane]
        x, y = jax.vmap(lambda r, at, e: roads.position(m.roads, r, at, e))(road, s, offset)
        yaw = jax.vmap(lambda r, at: roads.heading(m.roads, r, at))(road, s)
        placed = physics.place(state.body, x, y, yaw, table.com_height, speed)
        body = traffic.by_slot(slot_mask, placed, state.body)
        compression = physics.pose_compression(
            self.kernels, physics.kinematics(body), self.road, table.arrays
        )
        drive = state.drive
        m = slot_mask[:, None]
        drive = drive._replace(
            wheel_speed=jnp.where(m, (speed / table.arrays.radius)[:, None], drive.wheel_speed),
            forward_slip=jnp.where(m, 0.0, drive.forward_slip),
            sideways_slip=jnp.where(m, 0.0, drive.sideways_slip),
            wheel_angle=jnp.where(m, 0.0, drive.wheel_angle),
            lateral_force=jnp.where(m, 0.0, drive.lateral_force),
            compression=jnp.where(m, compression, drive.compression),
        )
        return body, drive, (x, y, yaw)

    def _spawn(
        self, m: WorldMap, state: WorldState, slot_mask, lane, s, key, cap=jnp.inf,
        gap=jnp.inf, leader_speed=jnp.inf,
    ):  # fmt: skip
        """New vehicles (new uids, drivers, plans) in the slots of ``slot_mask``, at their
        drivers' cruise on the lane, no faster than ``cap`` nor than their ``gap`` (m,
        bumper to bumper) to the vehicle ahead at ``leader_speed`` lets them flow (the CPU
        backend's rule, the traffic kernels' ``spawn_speed``)."""
        n = slot_mask.shape[0]
        v = state.vehicles
        # Streams of their own: fold_in(key, 1) is split(key, 5)[1], one of the drivers'
        # draws, which made those bound for the exit the drivers of one kind.
        k_drivers, k_exit, k_turn = jax.random.split(key, 3)
        drivers = self._drivers(k_drivers, n)
        cruise = jnp.minimum(m.lanes.speed_limit[lane] * drivers.speed_factor * 0.85, cap)
        speed = traffic.K.spawn_speed(
            cruise, gap, leader_speed, drivers.min_gap, drivers.time_headway,
            drivers.comfort_decel,
        )  # fmt: skip
        # Its pose too: a readout on the tick of a spawn must not show the depot.
        body, drive, (x, y, yaw) = self._place(m, state, slot_mask, lane, s, speed)
        order = jnp.cumsum(slot_mask) - 1
        t = state.time
        # Some of those on a carriageway with an exit leave by it (never the ego: the exit
        # ramp ends the map), drawn at the start as on the CPU backend.
        leaves = jax.random.uniform(k_exit, (n,)) < self.cfg.planner.exit_share
        exiting = (m.lanes.exit_lane[lane] >= 0) & leaves & (jnp.arange(n) != EGO_SLOT)
        fresh = {
            "active": jnp.ones(n, bool),
            "uid": state.next_uid + order,
            "lane": lane,
            "s": s,
            "d": jnp.zeros(n),
            "x": x,
            "y": y,
            "yaw": yaw,
            "speed": speed,
            "cruise": jnp.ones(n),
            "intent": jnp.full(n, int(Intent.LANE_KEEP)),
            "intent_since": jnp.full(n, t),
            "last_change": jnp.full(n, NEVER),
            "target_speed": jnp.zeros(n),
            "planned_accel": jnp.zeros(n),
            "colliding": jnp.zeros(n, bool),
            "wander": jnp.zeros(n),
            "exiting": exiting,
            "station_offset": jnp.zeros(n),
            **self._route(m, lane, k_turn),
        }
        # No lane change, no controller history, and the pedals at rest (not the depot's brake).
        kept = (state.change, state.controller, state.controls)
        change, ctrl, controls = traffic.by_slot(
            slot_mask, jax.tree.map(jnp.zeros_like, kept), kept
        )
        return state._replace(
            vehicles=traffic.by_slot(slot_mask, v._replace(**fresh), v),
            change=change,
            controller=ctrl,
            controls=controls,
            drivers=traffic.by_slot(slot_mask, drivers, state.drivers),
            body=body,
            drive=drive,
            next_uid=state.next_uid + jnp.sum(slot_mask),
        )

    def _route(self, m: WorldMap, lane, key) -> dict:
        """The movement the drivers on ``lane`` pick for the end of its link, and the draw
        that picks a successor where the movement does not (the CPU backend's
        ``_choose_turn``): none off a link or where the link only goes straight on; the
        U-turn where the street ends; else one of the link's movements by
        ``turn_shares``."""
        lanes, n = m.lanes, lane.shape[0]
        if not self.junctions:  # no movement to pick, and nothing to trace for it
            return {"turn": jnp.full(n, traffic.NO_TURN, lane.dtype), "route_draw": jnp.zeros(n)}
        k_turn, k_draw = jax.random.split(key)
        turns = lanes.link_turns[lane]  # (V, T)
        successors = (lanes.successors[lane] >= 0).sum(axis=1)
        only_straight = turns[:, STRAIGHT] & ~jnp.delete(turns, STRAIGHT, axis=1).any(axis=1)
        none = (
            ~turns.any(axis=1) | (lanes.kind[lane] != DRIVING) | (only_straight & (successors <= 1))
        )
        weights = jnp.where(turns, self.turn_weights[None, :], 0.0)
        draw = jax.random.uniform(k_turn, (n,)) * weights.sum(axis=1)
        pick = jnp.argmax(jnp.cumsum(weights, axis=1) > draw[:, None], axis=1)
        turn = jnp.where(turns[:, U_TURN_MOVE], U_TURN_MOVE, pick)
        return {
            "turn": jnp.where(none, traffic.NO_TURN, turn).astype(lane.dtype),
            "route_draw": jax.random.uniform(k_draw, (n,)),
        }

    def init(self, seed, m: WorldMap, capacity, spacing=None) -> WorldState:
        """One world's state on map ``m``: vehicle types from the mix, ``capacity`` of the
        slots (at most ``cfg.vehicles``) spawned over all lanes as the CPU backend does
        (random candidates every ``spacing`` m; None: ``cfg.spawn_spacing``, the closest
        any world may have, which :meth:`init_many` holds it to), the rest kept empty; with
        ``cfg.spawn_speed`` "flow", each no faster than its place in its lane's queue lets
        it flow."""
        spacing = jnp.asarray(self.cfg.spawn_spacing if spacing is None else spacing, float)
        key = jax.random.PRNGKey(seed)
        k_kind, k_pos, k_drv, key = jax.random.split(key, 4)
        n = self.cfg.vehicles
        shares = jnp.asarray([self.cfg.mix.get(t, 0.0) for t in self.types])
        kind = jax.random.choice(k_kind, len(self.types), (n,), p=shares / shares.sum())
        table = self.vehicle_table(kind)
        # A random order of the map's spawn places, those of this world's map first.
        lane_of, offset, fits = self._spawn_places(m.lanes, jnp, spacing)
        order = jax.random.permutation(k_pos, lane_of.shape[0])
        chosen = order[jnp.argsort(~fits[order], stable=True)][:n]
        lane = lane_of[chosen]
        s = m.lanes.start[lane] + offset[chosen]
        zeros = jnp.zeros(n)
        body = physics.initial_bodies(self.body, n)
        false = jnp.zeros(n, bool)
        state = WorldState(
            kind=kind,
            capacity=jnp.asarray(capacity, int),
            spawn_spacing=spacing,
            time=jnp.zeros(()),
            tick=jnp.zeros((), int),
            next_uid=jnp.zeros((), int),
            collisions=jnp.zeros((), int),
            key=key,
            vehicles=traffic.Vehicles(
                active=false,
                uid=jnp.zeros(n, int),
                lane=lane,
                s=s,
                d=zeros,
                x=zeros,
                y=zeros,
                yaw=zeros,
                speed=zeros,
                cruise=zeros + 1,
                intent=jnp.zeros(n, int),
                intent_since=zeros,
                last_change=zeros + NEVER,
                target_speed=zeros,
                planned_accel=zeros,
                colliding=false,
                vehicle_width=table.vehicle_width,
                wander=zeros,
                exiting=false,
                station_offset=zeros,
                turn=jnp.full(n, traffic.NO_TURN, int),
                route_draw=zeros,
            ),
            change=traffic.LaneChangeState(
                active=false,
                source=jnp.zeros(n, int),
                direction=jnp.zeros(n, int),
                start=zeros,
                duration=zeros + 1.0,
                start_offset=zeros,
                start_speed=zeros,
                elapsed=zeros,
                abort_at=zeros + traffic.NO_ABORT,
                returning=false,
            ),
            controller=traffic.ControllerState(
                steer_integral=zeros,
                steer_previous=zeros,
                steer_has_previous=false,
                speed_integral=zeros,
                speed_previous=zeros,
                reference=zeros,
                has_reference=false,
            ),
            drivers=self._drivers(k_drv, n),
            body=body,
            drive=DriveState(
                jnp.zeros((n, 4)),
                jnp.zeros((n, 4)),
                jnp.zeros((n, 4)),
                jnp.zeros((n, 4)),
                zeros,
                jnp.ones(n, int),
                zeros,
                jnp.zeros((n, 4)),
                jnp.zeros((n, 4)),
            ),  # fmt: skip
            controls=Controls(zeros, zeros, zeros, zeros),
            skid=false,
        )
        used = jnp.arange(n) < capacity
        state = self._spawn(m, state, used, lane, s, k_drv)
        if self.cfg.spawn_speed == "flow":
            state = self._settle_queues(m, state, used)
        return self._sense(m, self._park(state, ~used))

    def _settle_queues(self, m: WorldMap, state: WorldState, used) -> WorldState:
        """The first spawn's vehicles (``used``) no faster than their place in the queue
        lets them flow: each lane's from its front to its back, so that every vehicle's
        leader has its speed already (the CPU backend's ``Simulation._settle_queues``;
        vehicles on the lane that a lane leads onto are not looked at: no vehicle starts in
        a lane's last 30-60 m, so they are that far ahead at least)."""
        v, d = state.vehicles, state.drivers
        length = self.vehicle_table(state.kind).length
        order = jnp.lexsort((-v.s, jnp.where(used, v.lane, jnp.iinfo(v.lane.dtype).max)))

        def settle(ahead, k):
            lane, s, speed, long = ahead
            same = used[k] & (v.lane[k] == lane)
            gap = jnp.where(same, s - v.s[k] - 0.5 * (long + length[k]), jnp.inf)
            settled = traffic.K.spawn_speed(
                v.speed[k], gap, jnp.where(same, speed, jnp.inf), d.min_gap[k],
                d.time_headway[k], d.comfort_decel[k],
            )  # fmt: skip
            return (v.lane[k], v.s[k], settled, length[k]), settled

        start = (jnp.asarray(-1, v.lane.dtype), jnp.zeros(()), jnp.asarray(jnp.inf), jnp.zeros(()))
        _, settled = jax.lax.scan(settle, start, order)
        speed = jnp.zeros_like(v.speed).at[order].set(settled)
        slower = used & (speed < v.speed)
        body, drive, _ = self._place(m, state, slower, v.lane, v.s, speed)
        vehicles = v._replace(speed=jnp.where(slower, speed, v.speed))
        return state._replace(vehicles=vehicles, body=body, drive=drive)

    # -- one control tick ----------------------------------------------------------------
    def _sense(self, m: WorldMap, state: WorldState) -> WorldState:
        v, lanes = state.vehicles, m.lanes
        kin = physics.kinematics(state.body)
        x, y = kin.position[:, 0], kin.position[:, 1]
        rot, vel = kin.rotation, kin.velocity
        yaw = jnp.arctan2(rot[:, 1, 0], rot[:, 0, 0])
        speed = vel[:, 0] * rot[:, 0, 0] + vel[:, 1] * rot[:, 1, 0]
        # A vehicle about to pass its lane's end is placed on the lane it leads onto (on
        # another road: a ramp's and its carriageway's) and ends a lane change there: one
        # is planned on one road. One projection a vehicle, onto the road it will be on.
        hint = v.s + speed * self.control_dt
        onto = traffic.next_lane(lanes, v.lane, v.turn, v.route_draw)
        hand_on = v.active & (hint > lanes.length[v.lane]) & (onto >= 0)
        lane = jnp.where(hand_on, onto, v.lane)
        joint = lanes.length[v.lane] - lanes.start[onto]  # the old road's station less the new
        hint = jnp.where(hand_on, hint - joint, hint)
        s, e = jax.vmap(
            lambda r, px, py, at: roads.project_near(m.roads, r, px, py, at, 6.0, self.segments)
        )(lanes.road[lane], x, y, hint)
        d = e - lanes.road_offset[lane]
        # Past the end of a lane that leads on (the prediction fell short, braking or on a
        # bend's inside) it is handed on at the next tick, not taken off the map.
        past_end = (s > lanes.length[lane]) & (lanes.successor[lane] < 0)
        overturned = rot[:, 2, 2] < OVERTURNED_UP  # on its side or roof
        gone = v.active & (past_end | (jnp.abs(d) > 8.0 + lanes.width[lane]) | overturned)
        active = v.active & ~gone
        ended = hand_on & state.change.active
        # On a new link the driver picks the movement at its end.
        route = self._route(m, lane, jax.random.fold_in(state.key, TURN_STREAM))
        new_link = hand_on & ((lanes.kind[lane] == DRIVING) | (lanes.kind[lane] == EXIT))
        v = v._replace(
            x=x, y=y, yaw=yaw, speed=speed, s=s, d=d, active=active, lane=lane,
            station_offset=v.station_offset + jnp.where(hand_on, joint, 0.0),
            exiting=v.exiting & ~(hand_on & (lanes.kind[lane] == EXIT)),  # on its way out
            last_change=jnp.where(ended, state.time, v.last_change),
            wander=jnp.where(ended, 0.0, v.wander),
            turn=jnp.where(new_link, route["turn"], v.turn),
            route_draw=jnp.where(new_link, route["route_draw"], v.route_draw),
        )  # fmt: skip
        change = state.change._replace(active=state.change.active & active & ~hand_on)
        state = state._replace(vehicles=v, change=change)
        return self._park(state, gone)

    def _ego_on_the_lane_under_it(self, m: WorldMap, state: WorldState) -> WorldState:
        """Slot :data:`EGO_SLOT` on the lane its centre is in: an outside driver changes
        lanes without the planner, so the lane it had is the neighbour's once the car is
        over the marking (the station is the road's, shared by its lanes), where that lane
        is: the deceleration lane lies beside the carriageway over its stations only."""
        v, lanes = state.vehicles, m.lanes
        lane, d, s = v.lane[EGO_SLOT], v.d[EGO_SLOT], v.s[EGO_SLOT]
        half = 0.5 * lanes.width[lane]
        side = jnp.where(
            d > half, lanes.left_lane[lane], jnp.where(d < -half, lanes.right_lane[lane], -1)
        )
        there = (lanes.start[side] <= s) & (s <= lanes.length[side])
        new = jnp.where((side >= 0) & there, side, lane)
        d = d + lanes.road_offset[lane] - lanes.road_offset[new]
        v = v._replace(lane=v.lane.at[EGO_SLOT].set(new), d=v.d.at[EGO_SLOT].set(d))
        return state._replace(vehicles=v)

    def _park(self, state: WorldState, mask) -> WorldState:
        """Take the vehicles of ``mask`` off the map, to the depot, braked."""
        n = mask.shape[0]
        slot = jnp.arange(n)
        x, y = -2000.0 - 20.0 * (slot % 50), -2000.0 - 20.0 * (slot // 50)
        height = self.com_height[state.kind]
        placed = physics.place(state.body, x, y, jnp.zeros(n), height, jnp.zeros(n))
        return state._replace(body=traffic.by_slot(mask, placed, state.body))

    def tick(self, m: WorldMap, state: WorldState, ego: Controls | None = None) -> WorldState:
        """One control tick of one world: sense, plan, control, then the physics substeps
        (the respawn is the rollout's, every RESPAWN_TICKS ticks).

        ``ego``: controls (scalars) that drive slot :data:`EGO_SLOT` in place of its
        planner's, an outside driver's (the RL environment's); its lane is then the lane
        under the car, not one the planner chose."""
        cfg = self.cfg
        dt, t = self.control_dt, state.time
        key, k_plan = jax.random.split(state.key)
        state = self._sense(m, state)
        if ego is not None:
            state = self._ego_on_the_lane_under_it(m, state)
        v, drivers = state.vehicles, state.drivers
        table = self.vehicle_table(state.kind)
        plan = traffic.plan(
            cfg.planner, m.lanes, drivers, table.lon, table.length,
            v, state.change, t, state.tick, dt, k_plan, m.lights if self.junctions else None,
        )  # fmt: skip
        active = v.active
        v = v._replace(
            planned_accel=plan.planned_accel,
            target_speed=plan.target_speed,
            intent=plan.intent,
            intent_since=plan.intent_since,
            cruise=plan.cruise,
            lane=plan.lane,
            d=plan.d,
            last_change=plan.last_change,
            wander=plan.wander,
        )
        ctrl = state.controller
        reset = plan.steer_reset
        ctrl = ctrl._replace(
            steer_integral=jnp.where(reset, 0.0, ctrl.steer_integral),
            steer_has_previous=ctrl.steer_has_previous & ~reset,
        )
        steering, throttle, brake, ctrl = traffic.control(
            self.control_cfg, m, self.segments, table.lon, table.wheelbase, table.max_steer,
            table.understeer, v, plan.change, plan.planned_accel, plan.hold, ctrl, dt,
        )  # fmt: skip
        controls = Controls(
            jnp.where(active, throttle, 0.0),
            jnp.where(active, brake, 1.0),
            jnp.zeros_like(throttle),
            jnp.where(active, steering, 0.0),
        )
        if ego is not None:
            driven = active & (jnp.arange(active.shape[0]) == EGO_SLOT)
            controls = Controls(
                *(jnp.where(driven, e, c) for e, c in zip(ego, controls, strict=True))
            )

        # The carry stays a tuple of fields: packed as one array it ran 11 % slower on an H100.
        def physics_step(carry, _):
            body, drive = carry
            # Gathered here, in the loop, for XLA to fuse into the kernels that read it.
            arrays = jax.tree.map(lambda a: a[state.kind], self.arrays)
            model = self._chassis_of(state.kind)
            body, drive, telemetry = self.substep(body, drive, controls, arrays, model)
            return (body, drive), telemetry.skid.any(axis=1)

        (body, drive), skid = jax.lax.scan(
            physics_step, (state.body, state.drive), None, length=cfg.substeps
        )
        colliding = physics.footprint_overlaps(
            v.x, v.y, v.yaw, table.length, table.vehicle_width, active
        )
        new_collisions = jnp.sum(colliding & ~v.colliding) // 2
        v = v._replace(colliding=colliding)
        state = state._replace(
            vehicles=v,
            change=plan.change,
            controller=ctrl,
            body=body,
            drive=drive,
            controls=controls,
            skid=skid[-1],
            tick=state.tick + 1,
            time=t + dt,
            key=key,
            collisions=state.collisions + new_collisions,
        )
        return state

    def _respawn(self, m: WorldMap, state: WorldState) -> WorldState:
        """Fill the world's empty slots at the map's entries where there is room: the CPU's
        rule, each empty slot drawing the ramp (``ramp_share`` of them; never the ego) or
        a carriageway's start, then one of those lanes, no faster than the traffic just
        ahead.

        Slot by slot, a spawn on a lane leaves no room there for the slots after it, and
        changes nothing on the other lanes; so the slots that spawn are, at once, the first
        of those that drew each lane with room (one pass, not a loop over the slots)."""
        v, lanes = state.vehicles, m.lanes
        n = v.active.shape[0]
        key = jax.random.fold_in(state.key, RESPAWN_STREAM)
        k_pool, k_lane, k_drv = jax.random.split(key, 3)
        n_lanes = lanes.length.shape[0]
        slot = jnp.arange(n)
        ramps, mains = lanes.entry == RAMP_ENTRY, lanes.entry == MAIN_ENTRY
        by_ramp = (jax.random.uniform(k_pool, (n,)) < self.cfg.ramp_share) & (slot != EGO_SLOT)
        pool = jnp.where((by_ramp & ramps.any())[:, None], ramps[None, :], mains[None, :])
        pick = jnp.floor(jax.random.uniform(k_lane, (n,)) * pool.sum(axis=1))
        lane = jnp.argmax(jnp.cumsum(pool, axis=1) > pick[:, None], axis=1)
        on = traffic.occupancy(v, state.change, jnp.arange(n_lanes))  # (L, V)
        along = v.s[None, :] - lanes.start[:, None]  # m from each lane's start
        nearest = jnp.min(jnp.where(on, jnp.abs(along - 5.0), jnp.inf), axis=1)
        leader_speed = jnp.min(jnp.where(on & (along < 120.0), v.speed, jnp.inf), axis=1)
        candidate = ~v.active & (slot < state.capacity) & (nearest[lane] >= state.spawn_spacing)
        earlier = (
            candidate[None, :] & (lane[None, :] == lane[:, None]) & (slot[None, :] < slot[:, None])
        )
        go = candidate & ~earlier.any(axis=1)
        entry = lanes.start[lane] + 5.0
        if self.cfg.spawn_speed != "flow":
            return self._spawn(m, state, go, lane, entry, k_drv, leader_speed[lane])
        # Bumper to bumper to the nearest vehicle ahead of the entry on each slot's lane.
        ahead = on[lane] & (along[lane] > 5.0)  # (V, V): slot's lane, each other vehicle
        nearest_ahead = jnp.argmin(jnp.where(ahead, along[lane], jnp.inf), axis=1)
        found = ahead.any(axis=1)
        length = self.vehicle_table(state.kind).length
        gap = jnp.where(
            found,
            along[lane, nearest_ahead] - 5.0 - 0.5 * (length[nearest_ahead] + length),
            jnp.inf,
        )
        speed_ahead = jnp.where(found, v.speed[nearest_ahead], jnp.inf)
        return self._spawn(m, state, go, lane, entry, k_drv, leader_speed[lane], gap, speed_ahead)

    # -- readouts --------------------------------------------------------------------------
    def readout(self, m: WorldMap, state: WorldState) -> dict:
        """Every slot's frame (``active`` says which are on the map), the dataset's fields."""
        v, lanes, ctrl = state.vehicles, m.lanes, state.controls
        lane = v.lane
        heading = jax.vmap(lambda r, at: roads.heading(m.roads, r, at))(lanes.road[lane], v.s)
        kin = physics.kinematics(state.body)
        qacc = state.body.qacc
        accel = qacc[:, 0] * kin.rotation[:, 0, 0] + qacc[:, 1] * kin.rotation[:, 1, 0]
        change = state.change
        # The lane the centre is in (the planner moves a vehicle onto its target lane the
        # moment it decides; the recording must not show the decision).
        width = lanes.width[lane]
        on_source = change.active & (jnp.abs(v.d) > 0.5 * width)
        lane_here = jnp.where(on_source, change.source, lane)
        centre = jnp.where(on_source, jnp.sign(v.d) * width, 0.0)
        return {
            "active": v.active,
            "uid": v.uid,
            "kind": state.kind,
            "s": v.s + v.station_offset,
            "d": lanes.recorded_offset[lane] + v.d,
            "heading": jnp.remainder(v.yaw - heading + jnp.pi, 2 * jnp.pi) - jnp.pi,
            "x": v.x,
            "y": v.y,
            "yaw": v.yaw,
            "speed": v.speed,
            "accel": accel,
            "steer": state.drive.steer,
            "throttle": ctrl.throttle,
            "brake": ctrl.brake,
            "handbrake": ctrl.handbrake,
            # Signals with a lane change (one given up too), not on the way back.
            "signal_left": change.active & ~change.returning & (change.direction > 0),
            "signal_right": change.active & ~change.returning & (change.direction < 0),
            "lane_index": lanes.index[lane_here],
            "lane_offset": v.d - centre,
            "skid": state.skid,
            "intent": v.intent,
            "lane_width": width,
        }

    def make_rollout(self, readouts: int):
        """``rollout(states, maps=None) -> (states, frames)``: ``readouts`` readouts of every
        world, jitted; ``frames`` maps each field to an array (readouts, worlds, vehicles).
        ``maps`` (from :meth:`world_maps`) gives each world its own road; None, the one
        this World was made with.

        The worlds step in lockstep, so the tick count that times the respawns is one for
        all of them, outside ``vmap``: the respawn runs on its ticks only, where a
        per-world count would make ``vmap`` run it (masked) on every tick."""

        def on_worlds(fn, states, maps):
            if maps is None:
                return jax.vmap(lambda st: fn(self.map, st))(states)
            return jax.vmap(fn)(maps, states)

        def one_tick(maps):
            def step(_, carry):
                states, tick = carry
                states = on_worlds(self.tick, states, maps)
                tick = tick + 1
                states = jax.lax.cond(
                    tick % RESPAWN_TICKS == 0,
                    lambda st: on_worlds(self._respawn, st, maps),
                    lambda st: st,
                    states,
                )
                return states, tick

            return step

        def rollout(states, maps=None):
            def readout_step(carry, _):
                carry = jax.lax.fori_loop(0, self.cfg.ticks_per_readout, one_tick(maps), carry)
                frames = on_worlds(self.readout, carry[0], maps)
                return carry, jax.tree.map(as_recorded, frames)

            start = (states, states.tick[0])
            (states, _), frames = jax.lax.scan(readout_step, start, None, length=readouts)
            return states, frames

        return jax.jit(rollout, donate_argnums=0)

    def _spawn_places(self, lanes, xp, spacing):
        """The first spawn's places, as the CPU backend's: every ``spacing`` m of the
        carriageways and links over 40 m, from 15 m to 60 m before the end (30 m before a
        stop line). As (lane, m from its start, whether it lies on ``lanes``) over every
        lane and offset that a map of this World's size may have at ``cfg.spawn_spacing``,
        the closest, so that each world draws from its own map's at its own ``spacing``
        (``xp``: numpy or jax.numpy; [...]: one world's, or a batch's (W,))."""
        kind = self.map_np.lanes.kind
        end = self.map_size[1] * road_tables.CURVATURE_STEP
        steps = np.arange(len(np.arange(15.0, end, self.cfg.spawn_spacing)))
        drivable = np.flatnonzero(kind == DRIVING)
        lane_of = xp.asarray(np.repeat(drivable, len(steps)))
        offset = 15.0 + xp.asarray(spacing)[..., None] * xp.asarray(np.tile(steps, len(drivable)))
        # [..., lane]: one world's lanes (L,), or a batch's (W, L)
        room = lanes.length[..., lane_of] - lanes.start[..., lane_of]
        margin = xp.where(lanes.light[..., lane_of] >= 0, 30.0, 60.0)
        return lane_of, offset, (room > 40.0) & (offset < room - margin) & (offset < end)

    def init_many(self, seeds, maps: WorldMap | None = None, capacity=None, spacing=None) -> Any:
        """The states of the worlds ``seeds``, on ``maps`` (None: this World's) with
        ``capacity`` vehicles each (None: ``cfg.vehicles``; at most that, and no more
        than a world's map has places for) spawned ``spacing`` m apart (None:
        ``cfg.spawn_spacing``; no closer than that)."""
        seeds = jnp.asarray(seeds)
        capacity = np.full(len(seeds), self.cfg.vehicles) if capacity is None else capacity
        capacity = np.asarray(capacity)
        spacing = np.broadcast_to(
            np.asarray(self.cfg.spawn_spacing if spacing is None else spacing, float),
            capacity.shape,
        )
        if capacity.max(initial=0) > self.cfg.vehicles or capacity.min(initial=1) < 1:
            raise ValueError(
                f"capacity={capacity.tolist()}: each world holds 1 to vehicles="
                f"{self.cfg.vehicles} vehicles"
            )
        if not (spacing >= self.cfg.spawn_spacing).all():
            raise ValueError(
                f"spacing={spacing.min()} m: no world's vehicles start closer than "
                f"spawn_spacing={self.cfg.spawn_spacing} m, which the World's places are for"
            )
        lanes = self.map_np.lanes if maps is None else jax.tree.map(np.asarray, maps.lanes)
        room = self._spawn_places(lanes, np, spacing)[2].sum(axis=-1)
        if (capacity > room).any():
            w = int(np.argmax(capacity > room))
            raise ValueError(
                f"vehicles={capacity[w]} do not fit on world {w}'s map at spawn_spacing="
                f"{spacing[w]} m (room for {room[w]})"
            )
        if maps is None:
            init = jax.vmap(lambda seed, c, gap: self.init(seed, self.map, c, gap))
            return jax.jit(init)(seeds, jnp.asarray(capacity), jnp.asarray(spacing))
        arrays = (jnp.asarray(capacity), jnp.asarray(spacing))
        return jax.jit(jax.vmap(self.init))(seeds, maps, *arrays)

    def world_maps(self, maps: list[HDMap | WorldMap]) -> WorldMap:
        """One map per world, stacked for :meth:`make_rollout`: each a variant of this
        World's scene (an HD map, or one packed at :attr:`map_size`), with as many lanes of
        traffic, and no carriageway or link and no reference-line segment shorter than its
        template's (the spawn points and the projection's window were sized by them)."""
        template = self.map_np
        carriageway = template.lanes.kind == DRIVING

        def stretch(lanes):
            return (lanes.length - lanes.start)[carriageway]

        packed = []
        for k, m in enumerate(maps):
            if isinstance(m, HDMap):
                m = road_tables.pack_map(m, *self.map_size)
            shape = road_tables.map_size(m)
            if m.lanes.road.shape != template.lanes.road.shape or shape != self.map_size:
                raise ValueError(
                    f"map {k} has {m.lanes.road.shape[0]} lanes of traffic and tables of "
                    f"{shape}, the World's {template.lanes.road.shape[0]} and "
                    f"{self.map_size}: one World runs maps of one scene"
                )
            if (stretch(m.lanes) < stretch(template.lanes) - 1e-6).any():
                raise ValueError(
                    f"map {k} has a carriageway or link shorter than the World's template: "
                    "make the World with the scene's smallest variant"
                )
            segment = road_tables.shortest_segment(m)
            if segment < self.shortest_segment:
                raise ValueError(
                    f"map {k} has a reference-line segment of {segment:.3f} m, shorter than "
                    f"the World's shortest_segment={self.shortest_segment:.3f} m (a ramp's "
                    "way points close up on a bend's inside): make the World with "
                    f"shortest_segment={segment:.3f} or less"
                )
            packed.append(m)
        return jax.tree.map(jnp.asarray, road_tables.stack_maps(packed))


CPU_GROUP = 32  # worlds per device and call on CPU JAX (see rollout)


def as_recorded(values):
    """A readout field in float32, as the dataset keeps it, or int32 (the schema's integers
    are small): the world steps in float64, but the frames it stacks over a rollout chunk
    are most of the memory a chunk adds, and half of it would be bits the recorder drops."""
    if jnp.issubdtype(values.dtype, jnp.floating):
        return values.astype(jnp.float32)
    if jnp.issubdtype(values.dtype, jnp.integer):
        return values.astype(jnp.int32)
    return values


def world_sharding(devices: list | None = None) -> NamedSharding:
    """The worlds split along their first axis over ``devices`` (None: all that JAX sees),
    an equal share on each. The worlds never exchange anything, so ``jit`` runs each share
    on its own device: the same code steps one GPU or a host of them."""
    devices = list(jax.devices() if devices is None else devices)
    return NamedSharding(Mesh(np.array(devices), ("worlds",)), PartitionSpec("worlds"))


def _world_groups(count: int, devices: int, per_call: int | None) -> list[tuple[np.ndarray, int]]:
    """The worlds of each call, at most ``per_call`` (None: all), and how many are its
    own: each group is padded to a multiple of ``devices`` by repeating its last world (the
    copies are stepped and left out of what comes back)."""
    calls = 1 if per_call is None else -(-count // per_call)
    groups = []
    for part in np.array_split(np.arange(count), calls):
        pad = -len(part) % devices
        groups.append((np.concatenate([part, np.repeat(part[-1:], pad)]), len(part)))
    return groups


def rollout(
    world: World,
    seeds,
    seconds: float,
    chunk_readouts: int = 25,
    maps: WorldMap | None = None,
    capacity=None,
    devices: list | None = None,
    spacing=None,
):
    """Yield ``(first readout index, frames)`` chunks of numpy arrays for every world of
    ``seeds``, over ``seconds`` of simulated time; ``maps``, ``capacity`` and ``spacing``,
    per world, as :meth:`World.init_many` takes them.

    The worlds are shared out over ``devices`` (None: every device JAX sees;
    :func:`world_sharding`), a number of worlds that does not divide among them padded
    with copies; with one device nothing changes. On an accelerator all worlds step in one
    call, and the next chunk is dispatched before the last one is copied to the host, so
    the devices keep stepping while the host records. On CPU JAX the worlds go in groups of
    ``CPU_GROUP`` a device, each chunk finished before the next: with about 100 worlds in
    one call (or one chunk run ahead), XLA's CPU runtime stalled with every thread waiting
    (JAX 0.10.2).
    """
    seeds = np.asarray(seeds)
    if len(seeds) == 0:
        raise ValueError("seeds: no worlds to roll out")
    sharding = world_sharding(devices)
    shares = sharding.mesh.size
    total = int(round(seconds / world.readout_dt))
    step = world.make_rollout(chunk_readouts)
    ahead = sharding.mesh.devices.flat[0].platform != "cpu"
    groups, kept = zip(
        *_world_groups(len(seeds), shares, None if ahead else CPU_GROUP * shares), strict=True
    )
    group_maps = [
        None if maps is None else jax.device_put(jax.tree.map(lambda a, g=g: a[g], maps), sharding)
        for g in groups
    ]
    states = [
        jax.device_put(
            world.init_many(
                seeds[g], m, *(None if a is None else np.asarray(a)[g] for a in (capacity, spacing))
            ),
            sharding,
        )
        for g, m in zip(groups, group_maps, strict=True)
    ]
    done = 0
    pending = None
    while done < total:
        outputs = []
        for state, m in zip(states, group_maps, strict=True):
            out = step(state, m)
            if not ahead:
                jax.block_until_ready(out)
            outputs.append(out)
        states = [o[0] for o in outputs]
        frames = [o[1] for o in outputs]
        if pending is not None:
            yield pending[0], _gather(pending[1], kept)
        pending = (done, frames)
        done += chunk_readouts
    if pending is not None:
        yield pending[0], _gather(pending[1], kept)
    world.last_collisions = np.concatenate(
        [np.asarray(s.collisions)[:n] for s, n in zip(states, kept, strict=True)]
    )


def _gather(frames: list[dict], kept: list[int]) -> dict:
    """Groups' frames (readouts, worlds, vehicles) side by side, on the host, each group's
    first ``kept`` worlds (the rest are the padding's copies)."""
    return {
        k: np.concatenate(
            [np.asarray(f[k])[:, :n] for f, n in zip(frames, kept, strict=True)], axis=1
        )
        for k in frames[0]
    }
