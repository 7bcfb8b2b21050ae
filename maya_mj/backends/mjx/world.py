"""Whole traffic worlds, N at once: spawn, sense, plan, control and physics in pure JAX.

:func:`make_world` builds the static tables (lanes, vehicle types) and the jitted
functions; :func:`rollout` steps every world ``readouts`` times at the readout rate inside
``jax.lax.scan`` (control ticks inside, physics substeps inside those), and returns the
readouts stacked, so nothing comes back to Python between them. Each world has its own
seed, vehicle types and drivers (per-world ``in_axes``). A world's state is a
:class:`WorldState`, named tuples all the way down (the planner's :class:`traffic.Vehicles`,
its lane changes, the controllers, each slot's :class:`VehicleTable`), so ``vmap`` and
``scan`` carry it as a pytree and every field has a name and a unit.

The MJX backend models the highway's main carriageways, the straight parallel lanes of
``scene=highway`` (``curve_amplitude=0``), without the ramps: traffic enters at the road's
ends and leaves at the other, as the CPU backend's does with ``ramp_share=0`` and
``exit_share=0``. Curved roads, ramps and junctions are the CPU backend's alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from maya_mj.backends.mjx import configure_jax, physics, traffic
from maya_mj.traffic.control import LongitudinalModel, default_control
from maya_mj.traffic.drivers import DriverConfig, profile_from_draws
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.vehicle.dynamics import Controls, DriveState, make_vehicle_step
from maya_mj.vehicle.fleet import pack_conditions, pack_params
from maya_mj.vehicle.params import VEHICLE_TYPES, DrivingConditions, load_vehicle
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import LaneKind

NEVER = -1e9
READOUT_FIELDS = (
    "s", "d", "heading", "x", "y", "yaw", "speed", "accel", "steer", "throttle", "brake",
    "handbrake", "signal_left", "signal_right", "lane_index", "lane_offset", "skid", "intent",
)  # fmt: skip


class VehicleTable(NamedTuple):
    """Each slot's vehicle type, as the kernels take it: fixed when the world is made."""

    arrays: Any  # the force kernels' parameters (maya_mj.vehicle.fleet.pack_params)
    lon: traffic.Longitudinal  # the inverted longitudinal model
    length: Any  # m
    vehicle_width: Any  # m
    wheelbase: Any  # m
    max_steer: Any  # rad
    com_height: Any  # m
    model: Any  # the chassis' mjx.Model, with this slot's mass and inertia


class WorldState(NamedTuple):
    """One world's state (a pytree: ``vmap`` batches it over worlds)."""

    kind: Any  # (V,) int, each slot's vehicle type (index into World.types)
    table: VehicleTable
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
    spawn_spacing: float = 35.0
    physics_timestep: float = 0.005
    substeps: int = 10  # per control tick (20 Hz)
    ticks_per_readout: int = 4  # 5 Hz
    planner: PlannerConfig = field(default_factory=lambda: PlannerConfig(exit_share=0.0))
    drivers: DriverConfig = field(default_factory=DriverConfig)
    # "dense" or "sparse" (physics.MASS_MATRIX_LAYOUTS); None: the backend's measured best
    mass_matrix: str | None = None


# Planner and driver options that this backend does not model, each with the one value it
# behaves as: any other is refused by name, never ignored.
FIXED_OPTIONS = {
    "planner": {
        "exit_share": 0.0,  # no ramps
        "lane_change_notice": "decision",  # followers see a lane change from its decision
        "lane_change_abort_share": 0.0,  # no change is given up
    },
}


def _by_slot(mask, new, old):
    """``new`` in the slots of ``mask`` and ``old`` in the others, leaf by leaf of two
    pytrees whose leaves are (V, ...) arrays."""
    return jax.tree.map(
        lambda a, b: jnp.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), a, b), new, old
    )


def check_supported(cfg: WorldConfig) -> None:
    """Refuse, by name, an option of ``cfg`` that the MJX backend would ignore."""
    for part, fixed in FIXED_OPTIONS.items():
        for name, value in fixed.items():
            given = getattr(getattr(cfg, part), name)
            if (tuple(given) if isinstance(value, tuple) else given) != value:
                raise ValueError(
                    f"{part}.{name}={given!r}: the MJX backend does not model it (it behaves "
                    f"as {value!r}); use backend=cpu"
                )


def straight_lanes(hd_map: HDMap) -> tuple[traffic.Lanes, list[str]]:
    """The map's straight driving lanes as :class:`traffic.Lanes`; an error names a lane
    that is not straight."""
    chosen = [lane for lane in hd_map.lanes.values() if lane.kind == LaneKind.DRIVING]
    ids = [lane.id for lane in chosen]
    rows = []
    for lane in chosen:
        points = lane.centre.points
        start, end = points[0], points[-1]
        direction = (end - start) / np.linalg.norm(end - start)
        bend = np.abs((points - start) @ np.array([-direction[1], direction[0]])).max()
        if bend > 0.01:
            raise ValueError(
                f"lane {lane.id!r} bends by {bend:.2f} m: the MJX backend models straight "
                "lanes only (scene=highway with curve_amplitude=0)"
            )
        rows.append((start, direction, lane))

    def neighbour(name):
        return ids.index(name) if name in ids else -1

    lanes = traffic.Lanes(
        origin=np.array([r[0] for r in rows]),
        direction=np.array([r[1] for r in rows]),
        left=np.array([[-r[1][1], r[1][0]] for r in rows]),
        length=np.array([r[2].length for r in rows]),
        width=np.array([r[2].width for r in rows]),
        speed_limit=np.array([r[2].speed_limit for r in rows]),
        left_lane=np.array([neighbour(r[2].left) for r in rows]),
        right_lane=np.array([neighbour(r[2].right) for r in rows]),
        road_offset=np.array([r[2].road_offset for r in rows]),
        index=np.array([r[2].index for r in rows]),
    )
    return lanes, ids


class World:
    """The static side of N worlds on one map: tables and the jitted step functions."""

    def __init__(self, hd_map: HDMap, cfg: WorldConfig | None = None) -> None:
        self.cfg = cfg or WorldConfig()
        check_supported(self.cfg)
        configure_jax()
        self.lanes_np, self.lane_ids = straight_lanes(hd_map)
        self.lanes = jax.tree.map(jnp.asarray, self.lanes_np)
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
        self.body = physics.body_model(params, self.cfg.physics_timestep, 0, self.cfg.mass_matrix)
        self.conditions = pack_conditions(DrivingConditions())
        self.road = physics.scene_road(hd_map, params[0], self.cfg.physics_timestep)
        self.kernels = make_vehicle_step(jnp)
        self.substep = physics.make_substep(self.body, self.road, self.conditions)
        self.control_cfg = default_control()
        self.control_dt = self.cfg.substeps * self.cfg.physics_timestep
        self.readout_dt = self.control_dt * self.cfg.ticks_per_readout

    # -- per-vehicle tables ---------------------------------------------------------------
    def _of(self, kind):
        return VehicleTable(
            arrays=jax.tree.map(lambda a: a[kind], self.arrays),
            lon=jax.tree.map(lambda a: a[kind], self.lon),
            length=self.length[kind],
            vehicle_width=self.width[kind],
            wheelbase=self.wheelbase[kind],
            max_steer=self.max_steer[kind],
            com_height=self.com_height[kind],
            model=self.body.model.tree_replace(
                {
                    "body_mass": self.body.model.body_mass[kind],
                    "body_inertia": self.body.model.body_inertia[kind],
                }
            ),
        )

    # -- spawning -----------------------------------------------------------------------
    def _drivers(self, key, n):
        cfg = self.cfg.drivers
        k1, k2, k3 = jax.random.split(key, 3)
        k_wander, k_line = jax.random.split(jax.random.fold_in(key, 1))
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
        return traffic.Drivers(**{k: fields[k] for k in traffic.Drivers._fields})

    def _place(self, state: WorldState, slot_mask, lane, s, speed):
        """Put the vehicles of ``slot_mask`` on ``lane`` at ``s`` rolling at ``speed``."""
        lanes, table = self.lanes, state.table
        xy = lanes.origin[lane] + s[:, None] * lanes.direction[lane]
        yaw = jnp.arctan2(lanes.direction[lane, 1], lanes.direction[lane, 0])
        placed = physics.place(state.body, xy[:, 0], xy[:, 1], yaw, table.com_height, speed)
        body = _by_slot(slot_mask, placed, state.body)
        compression = physics.pose_compression(
            self.kernels, physics.kinematics(body), self.road, table.arrays
        )
        drive = state.drive
        m = slot_mask[:, None]
        drive = drive._replace(
            wheel_speed=jnp.where(m, (speed / table.arrays.radius)[:, None], drive.wheel_speed),
            forward_slip=jnp.where(m, 0.0, drive.forward_slip),
            sideways_slip=jnp.where(m, 0.0, drive.sideways_slip),
            compression=jnp.where(m, compression, drive.compression),
        )
        return body, drive

    def _spawn(self, state: WorldState, slot_mask, lane, s, speed, key):
        """New vehicles (new uids, drivers, plans) in the slots of ``slot_mask``."""
        n = slot_mask.shape[0]
        v = state.vehicles
        drivers = self._drivers(key, n)
        speed = jnp.where(
            jnp.isnan(speed),
            self.lanes.speed_limit[lane] * drivers.speed_factor * 0.85,
            speed,
        )
        body, drive = self._place(state, slot_mask, lane, s, speed)
        order = jnp.cumsum(slot_mask) - 1
        t = state.time
        fresh = {
            "active": jnp.ones(n, bool),
            "uid": state.next_uid + order,
            "lane": lane,
            "s": s,
            "d": jnp.zeros(n),
            "speed": speed,
            "cruise": jnp.ones(n),
            "intent": jnp.full(n, int(Intent.LANE_KEEP)),
            "intent_since": jnp.full(n, t),
            "last_change": jnp.full(n, NEVER),
            "target_speed": jnp.zeros(n),
            "planned_accel": jnp.zeros(n),
            "colliding": jnp.zeros(n, bool),
            "wander": jnp.zeros(n),
        }
        cleared = jax.tree.map(jnp.zeros_like, (state.change, state.controller))
        change, ctrl = _by_slot(slot_mask, cleared, (state.change, state.controller))
        return state._replace(
            vehicles=_by_slot(slot_mask, v._replace(**fresh), v),
            change=change,
            controller=ctrl,
            drivers=_by_slot(slot_mask, drivers, state.drivers),
            body=body,
            drive=drive,
            next_uid=state.next_uid + jnp.sum(slot_mask),
        )

    def init(self, seed) -> WorldState:
        """One world's state: vehicle types from the mix, spawned over all lanes as the CPU
        backend does (random candidates every ``spawn_spacing`` m)."""
        key = jax.random.PRNGKey(seed)
        k_kind, k_pos, k_drv, key = jax.random.split(key, 4)
        n = self.cfg.vehicles
        shares = jnp.asarray([self.cfg.mix.get(t, 0.0) for t in self.types])
        kind = jax.random.choice(k_kind, len(self.types), (n,), p=shares / shares.sum())
        table = self._of(kind)
        lanes_np = self.lanes_np
        candidates = [
            (k, s)
            for k in range(len(self.lane_ids))
            for s in np.arange(15.0, lanes_np.length[k] - 60.0, self.cfg.spawn_spacing)
        ]
        if len(candidates) < n:
            raise ValueError(
                f"vehicles={n} do not fit on the map at spawn_spacing="
                f"{self.cfg.spawn_spacing} m (room for {len(candidates)})"
            )
        chosen = jax.random.permutation(k_pos, len(candidates))[:n]
        cand = jnp.asarray(candidates)
        lane = cand[chosen, 0].astype(jnp.int64)
        s = cand[chosen, 1]
        zeros = jnp.zeros(n)
        body = physics.initial_bodies(self.body, n)
        false = jnp.zeros(n, bool)
        state = WorldState(
            kind=kind,
            table=table,
            time=jnp.zeros(()),
            tick=jnp.zeros((), jnp.int64),
            next_uid=jnp.zeros((), jnp.int64),
            collisions=jnp.zeros((), jnp.int64),
            key=key,
            vehicles=traffic.Vehicles(
                active=false,
                uid=jnp.zeros(n, jnp.int64),
                lane=lane,
                s=s,
                d=zeros,
                x=zeros,
                y=zeros,
                yaw=zeros,
                speed=zeros,
                cruise=zeros + 1,
                intent=jnp.zeros(n, jnp.int64),
                intent_since=zeros,
                last_change=zeros + NEVER,
                target_speed=zeros,
                planned_accel=zeros,
                colliding=false,
                vehicle_width=table.vehicle_width,
                wander=zeros,
            ),
            change=traffic.LaneChangeState(
                active=false,
                source=jnp.zeros(n, jnp.int64),
                direction=jnp.zeros(n, jnp.int64),
                start=zeros,
                duration=zeros + 1.0,
                start_offset=zeros,
                start_speed=zeros,
                elapsed=zeros,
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
                jnp.ones(n, jnp.int64),
                zeros,
            ),  # fmt: skip
            controls=Controls(zeros, zeros, zeros, zeros),
            skid=false,
        )
        state = self._spawn(state, jnp.ones(n, bool), lane, s, jnp.full(n, jnp.nan), k_drv)
        return self._sense(state)

    # -- one control tick ----------------------------------------------------------------
    def _sense(self, state: WorldState) -> WorldState:
        v, lanes = state.vehicles, self.lanes
        kin = physics.kinematics(state.body)
        x, y = kin.position[:, 0], kin.position[:, 1]
        rot, vel = kin.rotation, kin.velocity
        yaw = jnp.arctan2(rot[:, 1, 0], rot[:, 0, 0])
        speed = vel[:, 0] * rot[:, 0, 0] + vel[:, 1] * rot[:, 1, 0]
        lane = v.lane
        p = jnp.stack([x, y], -1) - lanes.origin[lane]
        s = jnp.sum(p * lanes.direction[lane], -1)
        d = jnp.sum(p * lanes.left[lane], -1)
        gone = v.active & ((s > lanes.length[lane]) | (jnp.abs(d) > 8.0 + lanes.width[lane]))
        active = v.active & ~gone
        v = v._replace(x=x, y=y, yaw=yaw, speed=speed, s=s, d=d, active=active)
        change = state.change._replace(active=state.change.active & active)
        state = state._replace(vehicles=v, change=change)
        return self._park(state, gone)

    def _park(self, state: WorldState, mask) -> WorldState:
        """Take the vehicles of ``mask`` off the map, to the depot, braked."""
        n = mask.shape[0]
        slot = jnp.arange(n)
        x, y = -2000.0 - 20.0 * (slot % 50), -2000.0 - 20.0 * (slot // 50)
        placed = physics.place(state.body, x, y, jnp.zeros(n), state.table.com_height, jnp.zeros(n))
        return state._replace(body=_by_slot(mask, placed, state.body))

    def tick(self, state: WorldState) -> WorldState:
        cfg = self.cfg
        dt, t = self.control_dt, state.time
        key, k_plan, k_spawn = jax.random.split(state.key, 3)
        state = self._sense(state)
        v, table, drivers = state.vehicles, state.table, state.drivers
        plan = traffic.plan(
            cfg.planner, self.lanes, drivers, table.lon, table.length,
            v, state.change, t, state.tick, dt, k_plan,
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
            self.control_cfg, self.lanes, table.lon, table.wheelbase, table.max_steer,
            v, plan.change, plan.planned_accel, ctrl, dt,
        )  # fmt: skip
        controls = Controls(
            jnp.where(active, throttle, 0.0),
            jnp.where(active, brake, 1.0),
            jnp.zeros_like(throttle),
            jnp.where(active, steering, 0.0),
        )

        def physics_step(carry, _):
            body, drive = carry
            body, drive, telemetry = self.substep(body, drive, controls, table.arrays, table.model)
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
        return jax.lax.cond(
            state.tick % 20 == 0, lambda st: self._respawn(st, k_spawn), lambda st: st, state
        )

    def _respawn(self, state: WorldState, key) -> WorldState:
        """Fill empty slots at the lanes' starts where there is room (the CPU's rule)."""
        n = state.vehicles.active.shape[0]
        lanes = self.lanes
        n_lanes = lanes.length.shape[0]

        def one(slot, carry):
            state, key = carry
            key, k_lane, k_drv = jax.random.split(key, 3)
            v = state.vehicles
            lane = jax.random.randint(k_lane, (), 0, n_lanes)
            on = v.active & (v.lane == lane)
            nearest = jnp.min(jnp.where(on, jnp.abs(v.s - 5.0), jnp.inf))
            leader_speed = jnp.min(jnp.where(on & (v.s < 120.0), v.speed, jnp.inf))
            go = ~v.active[slot] & (nearest >= self.cfg.spawn_spacing)
            mask = (jnp.arange(n) == slot) & go
            spawned = self._spawn(
                state, mask, jnp.full(n, lane), jnp.full(n, 5.0), jnp.full(n, jnp.nan), k_drv
            )
            # Not faster than the traffic just ahead.
            capped = jnp.minimum(spawned.vehicles.speed, leader_speed)
            body, drive = self._place(spawned, mask, jnp.full(n, lane), jnp.full(n, 5.0), capped)
            spawned = spawned._replace(
                vehicles=spawned.vehicles._replace(
                    speed=jnp.where(mask, capped, spawned.vehicles.speed)
                ),
                body=body,
                drive=drive,
            )
            return jax.lax.cond(go, lambda: spawned, lambda: state), key

        state, _ = jax.lax.fori_loop(0, n, one, (state, key))
        return state

    # -- readouts --------------------------------------------------------------------------
    def readout(self, state: WorldState) -> dict:
        """Every slot's frame (``active`` says which are on the map), the dataset's fields."""
        v, lanes, ctrl = state.vehicles, self.lanes, state.controls
        lane = v.lane
        heading = jnp.arctan2(lanes.direction[lane, 1], lanes.direction[lane, 0])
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
            "s": v.s,
            "d": lanes.road_offset[lane] + v.d,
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
            "signal_left": change.active & (change.direction > 0),
            "signal_right": change.active & (change.direction < 0),
            "lane_index": lanes.index[lane_here],
            "lane_offset": v.d - centre,
            "skid": state.skid,
            "intent": v.intent,
            "lane_width": width,
        }

    def make_rollout(self, readouts: int):
        """``rollout(states) -> (states, frames)``: ``readouts`` readouts of every world,
        jitted; ``frames`` maps each field to an array (readouts, worlds, vehicles)."""

        def one_world(state):
            def readout_step(st, _):
                st = jax.lax.fori_loop(0, self.cfg.ticks_per_readout, lambda _, s: self.tick(s), st)
                return st, self.readout(st)

            return jax.lax.scan(readout_step, state, None, length=readouts)

        def rollout(states):
            states, frames = jax.vmap(one_world)(states)
            return states, {k: jnp.swapaxes(f, 0, 1) for k, f in frames.items()}

        return jax.jit(rollout, donate_argnums=0)

    def init_many(self, seeds) -> Any:
        return jax.jit(jax.vmap(self.init))(jnp.asarray(seeds))


CPU_GROUP = 32  # worlds per call on CPU JAX (see rollout)


def rollout(world: World, seeds, seconds: float, chunk_readouts: int = 25):
    """Yield ``(first readout index, frames)`` chunks of numpy arrays for every world of
    ``seeds``, over ``seconds`` of simulated time.

    On an accelerator all worlds step in one call, and the next chunk is dispatched before
    the last one is copied to the host, so the device keeps stepping while the host
    records. On CPU JAX the worlds go in groups of ``CPU_GROUP``, each chunk finished
    before the next: with about 100 worlds in one call (or one chunk run ahead), XLA's CPU
    runtime stalled with every thread waiting (JAX 0.10.2).
    """
    seeds = np.asarray(seeds)
    total = int(round(seconds / world.readout_dt))
    step = world.make_rollout(chunk_readouts)
    ahead = jax.devices()[0].platform != "cpu"
    groups = [seeds] if ahead else np.array_split(seeds, -(-len(seeds) // CPU_GROUP))
    states = [world.init_many(group) for group in groups]
    done = 0
    pending = None
    while done < total:
        outputs = [step(state) for state in states] if ahead else []
        if not ahead:
            for state in states:
                out = step(state)
                jax.block_until_ready(out)
                outputs.append(out)
        states = [o[0] for o in outputs]
        frames = [o[1] for o in outputs]
        if pending is not None:
            yield pending[0], _gather(pending[1])
        pending = (done, frames)
        done += chunk_readouts
    if pending is not None:
        yield pending[0], _gather(pending[1])
    world.last_collisions = np.concatenate([np.asarray(s.collisions) for s in states])


def _gather(frames: list[dict]) -> dict:
    """Groups' frames (readouts, worlds, vehicles) side by side, on the host."""
    return {k: np.concatenate([np.asarray(f[k]) for f in frames], axis=1) for k in frames[0]}
