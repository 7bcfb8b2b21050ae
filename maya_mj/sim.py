"""A traffic world in motion: the scene, its vehicles, their planners and controllers.

Physics steps at the model's time step (5 ms); planning and control run every
``control_frequency`` × 10 ms; readouts every ``log_frequency`` × 10 ms (the paper's 20:
5 Hz). Everything random comes from one seeded generator, so a seed is an episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import mujoco
import numpy as np

from maya_mj.traffic import sensing
from maya_mj.traffic.agent import Agent
from maya_mj.traffic.control import MEMORY, ControlConfig, VehicleController, default_control
from maya_mj.traffic.drivers import DriverConfig, sample_driver
from maya_mj.traffic.kernels import CPU
from maya_mj.traffic.planner import Planner, PlannerConfig
from maya_mj.traffic.tracking import COLUMNS, VehicleTables, track
from maya_mj.traffic.tracking import gains as tracking_gains
from maya_mj.vehicle.fleet import Fleet
from maya_mj.vehicle.params import VEHICLE_TYPES, DrivingConditions, load_vehicle
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind, Turn
from maya_mj.world.packed import PackedLines, heading_near_all, project_near_all
from maya_mj.world.road_tables import lane_km
from maya_mj.world.scene import SceneModel, build_scene, depot_position
from maya_mj.world.traffic_lights import LightState

TICK = 0.01  # s: the paper's unit of frequencies
EGO_SLOT = 0
# A vehicle whose up axis has tipped this far (the cosine of 60° of roll or pitch) lies on
# its side or roof: it is taken off the map (the roads carry upright vehicles only, on
# their suspension rays; one rolled over would fall through them). Both backends.
OVERTURNED_UP = 0.5
# How far from where its lane puts it a vehicle's station on its road's reference line is
# searched (m): a lane's and its road's stations part on curves.
ROAD_STATION_WINDOW = 30.0
SPAWN_SPEEDS = ("cruise", "flow")  # TrafficConfig.spawn_speed's rules


@dataclass
class TrafficConfig:
    vehicles: int | None = None  # fleet size; None: from density
    density: float = 6.0  # vehicles per km per lane at the start
    mix: dict[str, float] = field(default_factory=lambda: {"car": 0.7, "suv": 0.2, "truck": 0.1})
    spawn_spacing: float = 35.0  # m kept free around a new vehicle
    # How fast a new vehicle starts: "cruise", at its cruise speed (a respawn no faster than
    # the traffic within 120 m ahead), as the paper's presets have it; "flow", no faster
    # than its gap to the vehicle ahead lets it flow either (the realistic variant, whose
    # congested episodes start vehicles metres apart)
    spawn_speed: str = "cruise"
    ramp_share: float = 0.2  # of highway respawns that enter by the ramp
    turn_shares: dict[str, float] = field(
        default_factory=lambda: {"straight": 0.5, "left": 0.25, "right": 0.25}
    )

    def check(self) -> None:
        """Refuse, by name, what would otherwise be clamped in silence (a density of -5 ran
        one vehicle)."""
        if self.vehicles is not None and (isinstance(self.vehicles, bool) or self.vehicles < 1):
            raise ValueError(f"traffic.vehicles={self.vehicles!r} must be at least 1")
        if not (isinstance(self.density, int | float) and 0 < self.density < 1000):
            raise ValueError(f"traffic.density={self.density!r} must be in (0, 1000) per km-lane")
        if not self.spawn_spacing > 0:
            raise ValueError(f"traffic.spawn_spacing={self.spawn_spacing} must be positive")
        if self.spawn_speed not in SPAWN_SPEEDS:
            raise ValueError(
                f"traffic.spawn_speed={self.spawn_speed!r} must be one of {', '.join(SPAWN_SPEEDS)}"
            )
        for key in ("mix", "turn_shares"):
            shares = getattr(self, key)
            if any(not v >= 0 for v in shares.values()) or not sum(shares.values()) > 0:
                raise ValueError(f"traffic.{key}={shares} must be shares >= 0, not all zero")
        if not 0 <= self.ramp_share <= 1:
            raise ValueError(f"traffic.ramp_share={self.ramp_share} must be in [0, 1]")


@dataclass
class SimConfig:
    seed: int = 0
    control_frequency: int = 5  # × 10 ms: planning and control at 20 Hz
    log_frequency: int = 20  # × 10 ms: readouts at 5 Hz
    physics_timestep: float = 0.005
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    drivers: DriverConfig = field(default_factory=DriverConfig)
    control: ControlConfig = field(default_factory=default_control)
    conditions: DrivingConditions = field(default_factory=DrivingConditions)

    def check(self) -> None:
        for key in ("control_frequency", "log_frequency"):
            value = getattr(self, key)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"{key}={value!r} must be a whole number of 10 ms ticks, >= 1")
        substeps = self.control_frequency * TICK / self.physics_timestep
        if abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(
                f"control_frequency={self.control_frequency} (× 10 ms) must be a whole number "
                f"of physics steps of {self.physics_timestep} s"
            )
        if self.log_frequency % self.control_frequency:
            raise ValueError(
                f"log_frequency={self.log_frequency} must be a multiple of control_frequency="
                f"{self.control_frequency}"
            )
        self.traffic.check()


class VehicleFrame(NamedTuple):
    """One vehicle at one readout: the dataset schema's per-frame values and the label.

    A named tuple, not a frozen dataclass: a frozen dataclass sets each of its 24 fields
    through ``object.__setattr__``, which took 6 µs a frame, over half of a readout's time;
    a tuple is made at once (0.8 µs). Read its fields by name.
    """

    uid: int
    kind: str
    time: float
    s: float  # along the road's reference line, m
    d: float  # across it, positive to the left, m
    heading: float  # relative to the road's tangent, rad
    x: float
    y: float
    yaw: float
    speed: float
    accel: float
    steer: float
    throttle: float
    brake: float
    handbrake: float
    signal_left: bool
    signal_right: bool
    lane_id: str
    lane_index: int
    road: str
    skid: bool
    intent: int
    lane_width: float
    lane_offset: float  # m from the centre of the lane the vehicle's centre is in


class Simulation:
    """A scene with traffic. ``step()`` advances one control period."""

    def __init__(self, hd_map: HDMap, cfg: SimConfig | None = None) -> None:
        self.cfg = cfg or SimConfig()
        self.cfg.check()
        self.map = hd_map
        self.rng = np.random.default_rng(self.cfg.seed)
        tc = self.cfg.traffic
        count = tc.vehicles if tc.vehicles is not None else self._count_from_density()
        if count < 1:
            raise ValueError(f"traffic.vehicles={count} must be at least 1")
        room = len(self._spawn_places())
        if count > room:  # said before the fleet's model is built: that takes a while
            raise ValueError(
                f"traffic.vehicles={count} do not fit on the map {hd_map.name!r} "
                f"at spawn_spacing={tc.spawn_spacing} m (room for {room})"
            )
        # Loaded once: a reset that changes the fleet's vehicle types builds from these.
        self._types = {kind: load_vehicle(kind) for kind in VEHICLE_TYPES}
        unknown = [k for k in tc.mix if k not in self._types]
        if unknown:
            raise ValueError(
                f"traffic.mix names unknown vehicle types {unknown}; have {list(self._types)}"
            )
        self.kinds = self._draw_kinds(count)
        self._build_fleet()
        self.planner = Planner(hd_map, self.cfg.planner, self.rng)
        # The roads' reference lines, for the readouts' Frenet s (one compiled call a readout).
        self._road_row = {road_id: k for k, road_id in enumerate(hd_map.roads)}
        self._references = PackedLines([road.reference for road in hd_map.roads.values()])
        self._gains = tracking_gains(self.cfg.control)
        self.substeps = round(self.cfg.control_frequency * TICK / self.cfg.physics_timestep)
        self.control_dt = self.substeps * self.cfg.physics_timestep
        self.ticks_per_readout = self.cfg.log_frequency // self.cfg.control_frequency
        self._start()

    def _draw_kinds(self, count: int) -> list[str]:
        """Each slot's vehicle type, the first draws of the seed's generator."""
        mix = self.cfg.traffic.mix
        kinds = list(mix)
        shares = np.array([mix[k] for k in kinds], dtype=float)
        chosen = self.rng.choice(len(kinds), size=count, p=shares / shares.sum())
        return [kinds[c] for c in chosen]

    def _build_fleet(self) -> None:
        """The compiled scene for :attr:`kinds`, its fleet and each slot's controller: the
        part of a world that costs a second to build and that a reset keeps."""
        vehicles = [(f"vehicle{i}", self._types[kind]) for i, kind in enumerate(self.kinds)]
        self.scene: SceneModel = build_scene(self.map, vehicles, self.cfg.physics_timestep)
        self.fleet = Fleet(self.scene.physics, vehicles, self.cfg.conditions)
        # Each slot's controller: its vehicle is the same all episode, so its models and
        # constants are built once (a respawn reuses them) and its state is a row of one
        # array, which the compiled tracking step reads and writes.
        self._memory = np.zeros((len(vehicles), MEMORY))
        self._controllers = [
            VehicleController(self.cfg.control, params, memory=self._memory[slot])
            for slot, (_, params) in enumerate(vehicles)
        ]
        self._tracking = VehicleTables(self._controllers)
        self._vehicle_geoms = self._collision_geoms()

    def _start(self) -> None:
        """The episode's state at time 0, and the first vehicles placed: what a reset
        renews (the fleet's physics data and the controllers' memory already fresh)."""
        self.agents: dict[int, Agent] = {}  # slot -> agent on the map
        # Set by an outside driver (the control port): the ego's controls, in place of its
        # planner's. Any object with the fields of maya_mj.io.client.Controls.
        self.ego_controls = None
        self._next_uid = 0
        self.tick = 0
        self.collisions: list[tuple[float, int, int]] = []
        self.red_light_violations: list[tuple[float, int, str]] = []
        self.planner.completed_lane_changes = []
        self._spawn_initial()

    def reset(self, seed: int, keep_fleet: bool = False) -> bool:
        """Start the world again from time 0 as ``Simulation(map, cfg with seed=seed)``
        would, reusing the compiled model: a new episode costs milliseconds, not the
        second or more of building the scene.

        The seed's first draws choose each slot's vehicle type. Where they differ from the
        fleet's, the scene is built anew for them (as slow as the constructor: sensors and
        views built on the old :attr:`scene` must then be rebuilt) unless ``keep_fleet``:
        then the fleet keeps its types and everything after those draws (placement,
        drivers, routes) comes from the seed as before, so that the same fleet and seed
        give the same episode. Returns whether the scene was built anew.
        """
        self.cfg = replace(self.cfg, seed=seed)
        # In place: the planner draws from the same generator.
        self.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        kinds = self._draw_kinds(len(self.kinds))
        rebuilt = not keep_fleet and kinds != self.kinds
        if rebuilt:
            self.kinds = kinds
            self._build_fleet()
        else:
            fleet = self.fleet
            fleet.reset()  # mj_resetData, the drive state
            for controls in (fleet.throttle, fleet.brake, fleet.handbrake, fleet.steering,
                             fleet.signal_left, fleet.signal_right):  # fmt: skip
                controls[:] = 0
            self._memory[:] = 0.0
        self._start()
        return rebuilt

    # -- set-up --------------------------------------------------------------------------
    def _count_from_density(self) -> int:
        return max(1, int(round(self.cfg.traffic.density * lane_km(self.map))))

    def _collision_geoms(self) -> dict[int, int]:
        model = self.fleet.model  # the physics model: its contacts are the collisions
        slot_of_body = {int(b): i for i, b in enumerate(self.fleet.body_id)}
        return {
            g: slot_of_body[int(model.geom_bodyid[g])]
            for g in range(model.ngeom)
            if int(model.geom_bodyid[g]) in slot_of_body and model.geom_contype[g]
        }

    @property
    def time(self) -> float:
        return self.tick * self.control_dt

    def view_data(self) -> mujoco.MjData:
        """The drawn model's data (``scene.model``: every geom, for cameras, views and the
        LIDAR), posed as the physics is now. The fleet steps a model of the collision boxes
        alone (``scene.physics``); this poses the other one on demand."""
        return self.scene.pose_view(self.fleet.data)

    def _spawn_lanes(self) -> list[Lane]:
        return [
            lane
            for lane in self.map.lanes.values()
            if lane.kind == LaneKind.DRIVING and lane.length > 40.0
        ]

    @cached_property
    def road_ahead(self) -> dict[str, float]:
        """How far a vehicle can drive from the start of each lane along the lane graph:
        the longest way to a lane with no successor (a highway's end, an acceleration
        lane's), or inf where the way leads into a loop (a town's streets with their U-turn
        bulbs). Where the ego spawns is chosen on it; the map does not change, so it is
        worked out once."""
        lanes, ahead = self.map.lanes, {}
        for root in lanes:
            if root in ahead:
                continue
            stack, on_path = [(root, iter(lanes[root].successors))], {root}
            while stack:  # depth first without recursion: a town's ways run deep
                lane_id, successors = stack[-1]
                nxt = next(successors, None)
                if nxt is None:
                    stack.pop()
                    on_path.discard(lane_id)
                    lane = lanes[lane_id]
                    # A successor still on the path (not yet in ``ahead``) closes a loop.
                    ahead[lane_id] = lane.length + max(
                        (ahead.get(n, math.inf) for n in lane.successors), default=0.0
                    )
                elif nxt not in ahead and nxt not in on_path:
                    on_path.add(nxt)
                    stack.append((nxt, iter(lanes[nxt].successors)))
        return ahead

    def _spawn_places(self) -> list[tuple[Lane, float]]:
        """Where vehicles may start: every ``spawn_spacing`` m of the driving lanes, clear
        of their ends."""
        places = []
        for lane in self._spawn_lanes():
            end = lane.length - (30.0 if lane.stop_line is not None else 60.0)
            for s in np.arange(15.0, end, self.cfg.traffic.spawn_spacing):
                places.append((lane, float(s)))
        return places

    def _spawn_initial(self) -> None:
        candidates = self._spawn_places()
        order = self.rng.permutation(len(candidates))
        if candidates:
            # The ego takes the first place in the shuffled order with the most road ahead
            # (a highway carriageway from its start; any street of a town, whose routes
            # loop), so that an outside driver can drive the whole road before the ego
            # leaves the map. It swaps with the vehicle that would have had that place: the
            # rest of the traffic starts where it did, and the draws are the same.
            ahead = self.road_ahead
            room = [ahead[lane.id] - s for lane, s in candidates]
            most = max(room)
            pick = next(i for i, k in enumerate(order) if room[k] >= most - 1.0)
            order[[0, pick]] = order[[pick, 0]]
        # Every slot has a place: __init__ counted them.
        for slot, k in enumerate(order[: len(self.kinds)]):
            lane, s = candidates[k]
            self._spawn(slot, lane, s)
        if self.cfg.traffic.spawn_speed == "flow":
            self._settle_queues()

    def _settle_queues(self) -> None:
        """The first spawn's vehicles no faster than their place in the queue lets them
        flow: each lane's from its front to its back, so that every vehicle's leader has
        its speed already (the traffic kernels' ``spawn_speed``). Vehicles on the lane that
        a lane leads onto are not looked at: no vehicle starts in a lane's last 30-60 m,
        so they are that far ahead at least."""
        lanes: dict[str, list[Agent]] = {}
        for agent in self.agents.values():
            lanes.setdefault(agent.lane.id, []).append(agent)
        for queue in lanes.values():
            queue.sort(key=lambda a: -a.s)
            for leader, agent in zip(queue, queue[1:], strict=False):
                gap = leader.s - agent.s - 0.5 * (leader.length + agent.length)
                d = agent.driver
                speed = CPU.spawn_speed(
                    agent.speed, gap, leader.speed, d.min_gap, d.time_headway, d.comfort_decel
                )
                if speed < agent.speed:
                    agent.speed = speed
                    self.fleet.place(agent.slot, agent.x, agent.y, agent.yaw, speed=speed)

    def _spawn(
        self,
        slot: int,
        lane: Lane,
        s: float,
        speed: float | None = None,
        cap: float = math.inf,
        gap: float = math.inf,
        leader_speed: float = math.inf,
    ) -> Agent:
        """A new vehicle in ``slot`` at station ``s`` of ``lane``: at ``speed`` if given (a
        scripted one), else at its driver's cruise on the lane, no faster than ``cap`` nor
        than its ``gap`` (m, bumper to bumper) to the vehicle ahead at ``leader_speed``
        lets it flow (the traffic kernels' ``spawn_speed``)."""
        params = self.fleet.params[slot]
        driver = sample_driver(self.rng, self.cfg.drivers)
        controller = self._controllers[slot]
        controller.reset()
        x, y = lane.position(s)
        yaw = float(lane.heading_at(s))
        if speed is None:
            cruise = min(lane.speed_limit * driver.speed_factor * 0.85, cap)
            speed = CPU.spawn_speed(
                cruise, gap, leader_speed, driver.min_gap, driver.time_headway,
                driver.comfort_decel,
            )  # fmt: skip
        agent = Agent(
            uid=self._next_uid,
            slot=slot,
            name=self.fleet.names[slot],
            kind=self.kinds[slot],
            params=params,
            driver=driver,
            controller=controller,
            lane=lane,
            s=s,
            x=float(x),
            y=float(y),
            yaw=yaw,
            speed=speed,
            spawned_at=self.time,
        )
        self._next_uid += 1
        exiting = (
            bool(self.planner.exit_lanes(lane.road))
            and self.rng.random() < self.cfg.planner.exit_share
        )
        # The ego keeps to the carriageway (the exit ramp ends the map): drawn all the same,
        # so that the traffic's draws do not depend on which slot is the ego.
        agent.exiting = exiting and slot != EGO_SLOT
        self._choose_turn(agent)
        self.fleet.place(slot, float(x), float(y), yaw, speed=speed)
        fleet = self.fleet
        fleet.throttle[slot] = fleet.brake[slot] = fleet.steering[slot] = 0.0
        # An outside driver's hand brake and signals are the only controls that the
        # planner's tracking step never writes: the slot's next vehicle starts without them.
        fleet.handbrake[slot] = 0.0
        fleet.signal_left[slot] = fleet.signal_right[slot] = False
        self.agents[slot] = agent
        return agent

    def _despawn(self, agent: Agent, reason: str) -> None:
        """Take ``agent`` off the map, to its slot's depot; ``reason`` is kept as
        :attr:`Agent.left` (the streams announce it for an ego)."""
        agent.left = reason
        x, y = depot_position(agent.slot)
        self.fleet.place(agent.slot, x, y, 0.0)
        self.fleet.throttle[agent.slot] = 0.0
        self.fleet.brake[agent.slot] = 1.0
        self.fleet.steering[agent.slot] = 0.0
        self.fleet.signal_left[agent.slot] = self.fleet.signal_right[agent.slot] = False
        del self.agents[agent.slot]

    def _respawn(self) -> None:
        """Fill empty slots at the map's entries when there is room (the ego's at the first
        entry onto the main road that has room)."""
        free = [slot for slot in range(len(self.kinds)) if slot not in self.agents]  # ego first
        if not free:
            return
        entries = [
            lane
            for lane in self.map.lanes.values()
            if not lane.predecessors and lane.kind in (LaneKind.DRIVING, LaneKind.ENTRANCE_RAMP)
        ]
        ramps = [lane for lane in entries if lane.kind == LaneKind.ENTRANCE_RAMP]
        mains = [lane for lane in entries if lane.kind == LaneKind.DRIVING]
        occupancy = self.planner.occupancy(list(self.agents.values()))
        for slot in free:
            pool = ramps if ramps and self.rng.random() < self.cfg.traffic.ramp_share else mains
            drawn = pool[int(self.rng.integers(len(pool)))]
            s = 5.0
            for lane in [drawn] if slot != EGO_SLOT else self._ego_entries(mains, drawn):
                nearest = min(
                    (abs(other_s - s) for other_s, _ in occupancy.get(lane.id, ())),
                    default=math.inf,
                )
                if nearest >= self.cfg.traffic.spawn_spacing:
                    break
            else:
                continue
            occupants = occupancy.get(lane.id, ())
            leader_speed = min((a.speed for at, a in occupants if at < 120.0), default=math.inf)
            gap = speed = math.inf
            flows = self.cfg.traffic.spawn_speed == "flow"
            ahead = [(at, a) for at, a in occupants if at > s] if flows else []
            if ahead:
                at, nearest = min(ahead, key=lambda entry: entry[0])
                length = self._types[self.kinds[slot]].chassis.length
                gap, speed = at - s - 0.5 * (length + nearest.length), nearest.speed
            agent = self._spawn(slot, lane, s, cap=leader_speed, gap=gap, leader_speed=speed)
            occupancy[lane.id].append((s, agent))

    def _ego_entries(self, mains: list[Lane], drawn: Lane) -> list[Lane]:
        """Where a new ego may enter, in the order tried: the entries onto the main road
        with the most road ahead (never a ramp, whose lane ends), the one drawn first, so
        that the ego is back at the first respawn that finds room on any of them."""
        ahead = self.road_ahead
        most = max((ahead[lane.id] for lane in mains), default=0.0)
        through = [lane for lane in mains if ahead[lane.id] >= most - 1.0]
        return sorted(through, key=lambda lane: lane is not drawn)

    def _choose_turn(self, agent: Agent) -> None:
        """Pick the movement at the end of the agent's link (urban streets)."""
        lane = agent.lane
        turns = {self.map.lanes[c].turn.value for x in self.map.link(lane) for c in x.successors}
        if (
            not turns
            or lane.kind != LaneKind.DRIVING
            or turns == {Turn.STRAIGHT.value}
            and len(lane.successors) <= 1
        ):
            agent.turn = None
            return
        if Turn.U_TURN.value in turns:
            agent.turn = Turn.U_TURN.value
            return
        names = [t for t in self.cfg.traffic.turn_shares if t in turns]
        weights = np.array([self.cfg.traffic.turn_shares[t] for t in names])
        agent.turn = names[int(self.rng.choice(len(names), p=weights / weights.sum()))]

    # -- the loop ------------------------------------------------------------------------
    @property
    def at_readout(self) -> bool:
        """Whether the last step ended on a readout (every ``ticks_per_readout`` ticks)."""
        return self.tick % self.ticks_per_readout == 0

    @property
    def readout_index(self) -> int:
        """How many readouts have passed: the frame index of the newest."""
        return self.tick // self.ticks_per_readout

    def steps(self, seconds: float, before: Callable[[], None] | None = None) -> Iterator[bool]:
        """Step the world for ``seconds`` of simulated time (a whole number of control
        ticks, rounded), calling ``before`` ahead of each step; after each, yield whether it
        ended on a readout. The one step-and-readout loop of every driver of a simulation::

            for at_readout in sim.steps(60.0):
                if at_readout:
                    record(sim.readout())
        """
        for _ in range(int(round(seconds / self.control_dt))):
            if before is not None:
                before()
            self.step()
            yield self.at_readout

    def step(self) -> None:
        """One control period: sense, plan, control, then physics."""
        dt = self.control_dt
        ego = self.agents.get(EGO_SLOT)
        if ego is not None:
            ego.driven_from_outside = self.ego_controls is not None
            if ego.driven_from_outside:
                ego.lane_change = None  # a plan of the planner's that nobody drives
        self._sense(dt)
        agents = list(self.agents.values())
        self.planner.plan(agents, self.time, dt)
        self._control(agents, dt)
        self.fleet.step(self.substeps)
        self.tick += 1
        self._check_collisions()
        if self.tick % 20 == 0:
            self._respawn()

    def sense(self) -> None:
        """Read every vehicle's state from the physics now. A tick senses at its start, so
        after :meth:`step` the vehicles' fields are a tick old; an observer that looks
        after a step (the RL environment) reads the state the step ended in."""
        self._sense(0.0)

    def _sense(self, dt: float) -> None:
        data, fleet = self.fleet.data, self.fleet
        agents = list(self.agents.values())
        if not agents:
            return
        index = self.planner.centres.index
        # One flat list read at once (a list of rows would cost more than the compiled call).
        rows = [v for agent in agents for v in (agent.slot, index[agent.lane.id], agent.s)]
        sensed = sensing.sense(
            np.fromiter(rows, np.float64, len(rows)).reshape(-1, 3), dt, data.xpos,
            data.xmat, data.qvel, fleet.body_id, fleet.dof_adr, self.planner.centres,
        ).tolist()  # fmt: skip
        for agent, (x, y, yaw, speed, s, d, up) in zip(agents, sensed, strict=True):
            agent.x, agent.y, agent.yaw, agent.speed, agent.s, agent.d = x, y, yaw, speed, s, d
            while agent.s > agent.lane.length:
                if not agent.route:
                    if not agent.lane.successors:
                        self._despawn(agent, "end_of_road")
                    break
                self._enter(agent, self.map.lanes[agent.route.pop(0)])
            if agent.slot not in self.agents:  # left the map: its last state stays as it was
                continue
            if agent.driven_from_outside:
                self._follow_lane_under(agent)
            if abs(agent.d) > 8.0 + agent.lane.width:
                # Lost its lane (pushed off by a crash): take it off the map.
                self._despawn(agent, "off_road")
            elif up < OVERTURNED_UP:
                self._despawn(agent, "overturned")

    def _follow_lane_under(self, agent: Agent) -> None:
        """Put a vehicle that an outside driver steers on the lane under it: it changes
        lanes when its driver does, not when a planner decides to."""
        for _ in range(len(self.map.roads[agent.lane.road].lanes)):
            lane = agent.lane
            neighbour = lane.left if agent.d > 0 else lane.right
            if abs(agent.d) <= 0.5 * lane.width or neighbour is None:
                return
            other = self.map.lanes[neighbour]
            s, d = agent.frenet_on(other, 30.0)
            if abs(d) >= abs(agent.d):
                return
            agent.lane, agent.s, agent.d, agent.route = other, s, d, []

    def _enter(self, agent: Agent, lane: Lane) -> None:
        previous = agent.lane
        if previous.traffic_light is not None:
            state = self.map.light_state(previous, self.time)
            if state is not None and state[0] == LightState.RED:
                self.red_light_violations.append((self.time, agent.uid, previous.traffic_light))
        # A lane change is planned on one road: it ends where the lane does.
        self.planner.finish_lane_change(agent, self.time)
        before = self._road_station(agent)
        agent.lane = lane
        agent.s, agent.d = lane.centre.project_near(agent.x, agent.y, 0.0)
        if lane.road != previous.road:
            agent.station_offset += before - self._road_station(agent)
        if lane.kind == LaneKind.DRIVING or lane.kind == LaneKind.EXIT_RAMP:
            self._choose_turn(agent)
            # The way on from this lane was picked for the driver's last movement, before
            # the new one: the planner picks it again (one who meant to go straight on
            # turned right because the last junction's turn had been a right).
            agent.route = []
            if lane.kind == LaneKind.EXIT_RAMP:
                agent.exiting = False

    def _road_station(self, agent: Agent) -> float:
        """The agent's s on its road's reference line, without the continuity offset."""
        reference = self.map.roads[agent.lane.road].reference
        hint = agent.lane.road_station + agent.s
        return reference.project_near(agent.x, agent.y, hint, ROAD_STATION_WINDOW)[0]

    def _control(self, agents: list[Agent], dt: float) -> None:
        """Every vehicle's steering and pedals for its plan (:mod:`maya_mj.traffic.tracking`,
        one compiled call), and its turn signals: with a lane change (an attempt given up
        too), not on the way back."""
        index = self.planner.centres.index
        rows: list = []  # COLUMNS a vehicle
        for agent in agents:
            if agent.slot == EGO_SLOT and self.ego_controls is not None:
                self._apply_ego_controls()
                continue
            change, route = agent.lane_change, agent.route
            row = [
                agent.slot, agent.x, agent.y, agent.yaw, agent.speed, agent.s,
                index[agent.lane.id], index[route[0]] if route else -1, agent.planned_accel,
                agent.hold, 0.0, 0.0, 0.0, 1.0, agent.wander, 0.0,
            ]  # fmt: skip
            if change is not None:
                row[10:14] = 1.0, change.start_offset, change.elapsed, change.duration
                row[15] = 0.0 if change.returning else change.direction
            rows += row  # one flat list, read at once: a list of rows costs more
        if rows:
            track(
                np.fromiter(rows, np.float64, len(rows)).reshape(-1, COLUMNS),
                self.planner.centres, self._memory, self._tracking, self._gains, dt, self.fleet,
            )  # fmt: skip

    def _apply_ego_controls(self) -> None:
        """An outside driver's controls (the control port) in place of the ego's planner."""
        fleet, c = self.fleet, self.ego_controls
        fleet.throttle[EGO_SLOT] = c.throttle
        fleet.brake[EGO_SLOT] = c.brake
        fleet.handbrake[EGO_SLOT] = c.handbrake
        fleet.steering[EGO_SLOT] = c.steering
        fleet.signal_left[EGO_SLOT] = c.signal_left
        fleet.signal_right[EGO_SLOT] = c.signal_right

    def _check_collisions(self) -> None:
        data = self.fleet.data
        for k in range(data.ncon):
            contact = data.contact[k]
            a = self._vehicle_geoms.get(int(contact.geom1))
            b = self._vehicle_geoms.get(int(contact.geom2))
            if a is not None and b is not None and a != b and a in self.agents and b in self.agents:
                pair = (self.agents[a].uid, self.agents[b].uid)
                if not self.collisions or self.collisions[-1][1:] != pair:
                    self.collisions.append((self.time, *pair))

    @property
    def completed_lane_changes(self) -> list[dict]:
        return self.planner.completed_lane_changes

    @property
    def vehicles_seen(self) -> int:
        return self._next_uid

    @property
    def ego(self) -> Agent | None:
        """The ego vehicle: slot 0, whoever drives it now."""
        return self.agents.get(EGO_SLOT)

    def place_vehicle(self, lane_id: str, s: float, speed: float) -> Agent:
        """Move the non-ego vehicle farthest from the ego to station ``s`` of a lane, at
        ``speed``: to script a scenario around the ego."""
        if lane_id not in self.map.lanes:
            raise ValueError(f"place_vehicle: no lane {lane_id!r}")
        ego = self.ego
        others = [a for a in self.agents.values() if a.slot != EGO_SLOT]
        if not others:
            raise ValueError("place_vehicle: there is no other vehicle to move")
        far = max(others, key=lambda a: math.hypot(a.x - ego.x, a.y - ego.y) if ego else a.uid)
        self._despawn(far, "replaced")
        lane = self.map.lanes[lane_id]
        return self._spawn(far.slot, lane, min(max(s, 0.0), lane.length), speed)

    def place_ego(self, x: float, y: float, yaw: float) -> Agent:
        """Put the ego vehicle at ``(x, y)`` heading ``yaw``, on the lane there."""
        lane, s, d = self.map.nearest_lane((x, y), heading=yaw)
        if abs(d) > lane.width:
            raise ValueError(
                f"start_position=[{x}, {y}, {yaw}] is {abs(d):.1f} m from the nearest lane "
                f"({lane.id}); put it on a lane"
            )
        if EGO_SLOT in self.agents:
            self.agents.pop(EGO_SLOT).left = "replaced"
        agent = self._spawn(EGO_SLOT, lane, min(max(s, 0.0), lane.length))
        self.fleet.place(EGO_SLOT, x, y, yaw, speed=agent.speed)
        agent.x, agent.y, agent.yaw = x, y, yaw
        agent.s, agent.d = lane.centre.project_near(x, y, s)
        return agent

    def drawn_vehicles(self) -> list:
        """The vehicles as the skeleton view draws them."""
        from maya_mj.render.skeleton import DrawnVehicle

        return [
            DrawnVehicle(
                uid=a.uid,
                kind=a.kind,
                x=a.x,
                y=a.y,
                yaw=a.yaw,
                length=a.params.chassis.length,
                width=a.params.chassis.width,
                intent=int(a.intent),
                path=a.path,
                ego=a.slot == EGO_SLOT,
            )
            for a in self.agents.values()
        ]

    # -- readout -------------------------------------------------------------------------
    def readout(self) -> list[VehicleFrame]:
        """Every vehicle on the map now, as the recorder stores it."""
        fleet, data = self.fleet, self.fleet.data
        # The fleet's arrays read once as lists: a numpy scalar a field costs more than the
        # rest of a frame.
        body, dof = fleet.body_id, fleet.dof_adr
        xmat = data.xmat[body]
        accel = (data.qacc[dof] * xmat[:, 0] + data.qacc[dof + 1] * xmat[:, 3]).tolist()
        steer, throttle = fleet.state.steer.tolist(), fleet.throttle.tolist()
        brake, handbrake = fleet.brake.tolist(), fleet.handbrake.tolist()
        left, right = fleet.signal_left.tolist(), fleet.signal_right.tolist()
        tel = fleet.telemetry
        skid = tel.skid.any(axis=1).tolist() if tel is not None else [False] * len(steer)
        lanes = self.map.lanes
        now = self.time
        agents = list(self.agents.values())
        stations, headings = self._frenet_readout(agents)
        frames = []
        for agent, station, lane_heading in zip(agents, stations, headings, strict=True):
            # The dataset's Frenet coordinates: s along the road's reference line, run on
            # across junctions; d the lane's offset on the road plus the offset in the lane.
            lane = agent.lane
            heading = math.remainder(agent.yaw - lane_heading, 2 * math.pi)
            lane_here, centre = agent.physical_lane()
            slot = agent.slot
            # In VehicleFrame's order (positional: a tuple's keywords cost what they save).
            frames.append(
                VehicleFrame(
                    agent.uid, agent.kind, now,
                    station + agent.station_offset,  # s
                    lane.road_offset + agent.d,  # d
                    heading, agent.x, agent.y, agent.yaw, agent.speed, accel[slot],
                    steer[slot], throttle[slot], brake[slot], handbrake[slot], left[slot],
                    right[slot], lane_here, lanes[lane_here].index, lane.road, skid[slot],
                    int(agent.intent), lane.width,
                    agent.d - centre,  # lane_offset
                )
            )  # fmt: skip
        return frames

    def _frenet_readout(self, agents: list[Agent]) -> tuple[list[float], list[float]]:
        """Each agent's station on its road's reference line (:meth:`_road_station`) and
        its lane's heading where it is, in two compiled calls for all."""
        n = len(agents)
        if n == 0:
            return [], []
        index, roads = self.planner.centres.index, self._road_row
        flat = []
        for a in agents:
            lane = a.lane
            flat += index[lane.id], roads[lane.road], a.x, a.y, lane.road_station + a.s, a.s
        lane, road, x, y, hint, s = np.fromiter(flat, np.float64, 6 * n).reshape(n, 6).T.copy()
        lane, road = lane.astype(np.int64), road.astype(np.int64)
        stations, offsets, headings = np.empty(n), np.empty(n), np.empty(n)
        lines, centres = self._references, self.planner.centres
        project_near_all(
            lines.points, lines.stations, lines.direction, lines.segment_length,
            lines.point_start, road, x, y, hint, ROAD_STATION_WINDOW, stations, offsets,
        )  # fmt: skip
        heading_near_all(
            centres.stations, centres.point_heading, centres.point_start, lane, s, headings
        )
        return stations.tolist(), headings.tolist()

    def run(
        self,
        duration: float,
        on_readout: Callable[[list[VehicleFrame]], None] | None = None,
        progress: Callable[[Simulation], None] | None = None,
    ) -> None:
        """Step for ``duration`` s, calling ``on_readout(frames)`` at the log rate, with
        the planned paths of every vehicle up to date (the views draw them)."""
        for at_readout in self.steps(duration):
            if at_readout:
                self.planner.plan_paths(list(self.agents.values()), self.time)
                if on_readout is not None:
                    on_readout(self.readout())
                if progress is not None:
                    progress(self)
