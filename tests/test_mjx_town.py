"""The town on the MJX backend: its lights' tables, the movement each driver takes at a
junction, the stop for red, the left turn's wait for oncoming traffic, the change into a
lane that makes the turn, whole worlds of town traffic, a queue at red that moves off as
on the CPU backend, dataset C (slow) and the refusal of turn shares it cannot use.
Plan-level checks place vehicles by hand and run one planning tick
(:func:`mjx_plans.plan_tick`)."""

from __future__ import annotations

import numpy as np
import pytest

jax = pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

import jax.numpy as jnp  # noqa: E402
from mjx_plans import plan_tick  # noqa: E402

from maya_mj.backends.mjx import traffic  # noqa: E402
from maya_mj.backends.mjx.world import World, WorldConfig, rollout  # noqa: E402
from maya_mj.traffic.intents import Intent  # noqa: E402
from maya_mj.world.lanes import Turn  # noqa: E402
from maya_mj.world.road_tables import LEFT, LIGHT_STATES, RIGHT, STRAIGHT, pack_map  # noqa: E402
from maya_mj.world.urban import UrbanConfig, build_urban  # noqa: E402

FAR_AWAY = {"lane": "v1_s2_1", "s": 60.0, "speed": 5.0, "target_speed": 13.9}


@pytest.fixture(scope="module")
def town():
    hd_map = build_urban(UrbanConfig())
    return hd_map, World(hd_map, WorldConfig(vehicles=2))


def before_end(world: World, lane: str, metres: float) -> float:
    """The road station ``metres`` before ``lane``'s end."""
    return float(world.map_np.lanes.length[world.lane_ids.index(lane)] - metres)


def test_the_lights_tables_show_each_lights_state_as_its_plan_does():
    hd_map = build_urban(UrbanConfig(green_wave=7.0))
    lights = jax.tree.map(jnp.asarray, pack_map(hd_map).lights)
    times = np.arange(0.0, 130.0, 0.25)
    for g, light in enumerate(hd_map.traffic_lights.values()):
        shown = traffic.light_state(lights, jnp.full(len(times), g), jnp.asarray(times))
        assert shown.tolist() == [LIGHT_STATES.index(light.state_at(t)) for t in times], light.id
    none = traffic.light_state(lights, jnp.asarray([-1]), 40.0)
    assert none.tolist() == [LIGHT_STATES.index(LIGHT_STATES[0])]  # no light: never a stop


def test_a_driver_takes_the_successor_of_their_turn_else_the_one_their_draw_picks(town):
    hd_map, world = town
    ids = world.lane_ids
    lane = ids.index("h0_e0_0")  # the rightmost lane: straight on, or right
    options = [ids[k] for k in world.map_np.lanes.successors[lane] if k >= 0]
    by_turn = {hd_map.lanes[o].turn: o for o in options}
    assert set(by_turn) == {Turn.STRAIGHT, Turn.RIGHT}

    def takes(turn, draw):
        k = traffic.next_lane(world.map.lanes, jnp.asarray([lane]), jnp.asarray([turn]),
                              jnp.asarray([draw]))  # fmt: skip
        return ids[int(k[0])]

    assert takes(RIGHT, 0.01) == takes(RIGHT, 0.99) == by_turn[Turn.RIGHT]
    assert takes(STRAIGHT, 0.99) == by_turn[Turn.STRAIGHT]
    # A turn this lane does not make (a left), or none: the draw picks, both in turn.
    assert {takes(LEFT, 0.1), takes(LEFT, 0.9)} == {takes(-1, 0.1), takes(-1, 0.9)} == set(options)
    end = ids.index("h0_e2_1")  # the street's end, left lane: it leaves the map
    assert int(traffic.next_lane(world.map.lanes, jnp.asarray([end]), jnp.asarray([-1]),
                                 jnp.asarray([0.5]))[0]) == -1  # fmt: skip


@pytest.mark.parametrize(("t", "stops"), [(10.0, False), (40.0, True)])
def test_a_vehicle_stops_for_red_and_drives_on_at_green(town, t, stops):
    """The eastbound approach's light is green over 0-22 s and red from 25.5 s of its
    55 s cycle."""
    _, world = town
    vehicle = {"lane": "h0_e0_1", "s": before_end(world, "h0_e0_1", 25.0), "speed": 10.0,
               "target_speed": 13.9, "turn": STRAIGHT}  # fmt: skip
    plan, _, _ = plan_tick(world, [vehicle, {**FAR_AWAY, "turn": STRAIGHT}], t=t)
    assert (int(plan.intent[0]) == int(Intent.STOP)) is stops
    assert (float(plan.planned_accel[0]) < -1.5) is stops


@pytest.mark.parametrize(("metres", "waits"), [(15.0, True), (110.0, False)])
def test_a_left_turn_waits_for_oncoming_traffic_due_within_its_gap(town, metres, waits):
    """At green, a car 20 m before the line that turns left yields to an oncoming car that
    goes straight on and reaches the junction in 1.5 s (its driver needs 6-8 s), not to
    one 11 s away."""
    _, world = town
    turning = {"lane": "h0_e0_1", "s": before_end(world, "h0_e0_1", 20.0), "speed": 6.0,
               "target_speed": 13.9, "turn": LEFT}  # fmt: skip
    oncoming = {"lane": "h0_w1_1", "s": before_end(world, "h0_w1_1", metres), "speed": 10.0,
                "target_speed": 13.9, "turn": STRAIGHT}  # fmt: skip
    plan, _, _ = plan_tick(world, [turning, oncoming], t=10.0)
    assert (int(plan.intent[0]) == int(Intent.STOP)) is waits
    assert int(plan.intent[1]) != int(Intent.STOP)  # straight on has right of way


@pytest.mark.parametrize(("turn", "direction"), [(RIGHT, -1), (LEFT, 0), (STRAIGHT, 0)])
def test_a_driver_bound_to_turn_changes_into_a_lane_that_makes_the_turn(town, turn, direction):
    """In the left lane, whose connectors go straight on and left: a right turn needs the
    right lane (a mandatory change); a left turn or straight on needs none."""
    _, world = town
    start = float(world.map_np.lanes.start[world.lane_ids.index("h0_e0_1")])
    vehicle = {"lane": "h0_e0_1", "s": start + 40.0, "speed": 10.0, "target_speed": 13.9,
               "turn": turn}  # fmt: skip
    plan, _, _ = plan_tick(world, [vehicle, {**FAR_AWAY, "turn": STRAIGHT}], t=10.0)
    assert int(plan.change.direction[0]) == direction
    if direction:
        assert world.lane_ids[int(plan.lane[0])] == "h0_e0_0"


@pytest.fixture(scope="module")
def town_frames():
    world = World(build_urban(UrbanConfig()), WorldConfig(vehicles=24))
    chunks = list(rollout(world, [0, 1], 60.0, chunk_readouts=75))
    frames = {k: np.concatenate([c[1][k] for c in chunks]) for k in chunks[0][1]}
    return world, frames


def test_town_traffic_turns_at_the_junctions_stops_at_lights_and_keeps_clear(town_frames):
    world, frames = town_frames
    active = frames["active"]
    assert active[-1].sum() >= 40  # the slots stay filled
    # Some leave at a street's end (the rest turn round in its bulb) and new ones enter.
    seen = [len(np.unique(frames["uid"][:, w][active[:, w]])) for w in range(2)]
    assert sum(seen) > 48, seen
    assert world.last_collisions.sum() == 0
    intents = frames["intent"][active]
    stopped = np.mean(intents == int(Intent.STOP))
    assert 0.1 < stopped < 0.5, stopped  # red lights and queues behind them
    assert np.isin(intents, [int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)]).any()
    # Turns: a vehicle's heading moves from one compass quarter to the next, both ways.
    quarters = {-1: 0, 1: 0}
    for w in range(active.shape[1]):
        for uid in np.unique(frames["uid"][:, w][active[:, w]]):
            mine = active[:, w] & (frames["uid"][:, w] == uid)
            q = np.round(frames["yaw"][:, w][mine] / (np.pi / 2)).astype(int) % 4
            steps = np.diff(q) % 4
            quarters[1] += int(np.sum(steps == 1))
            quarters[-1] += int(np.sum(steps == 3))
    assert quarters[1] >= 10 and quarters[-1] >= 3, quarters
    speeds = frames["speed"][active]
    assert speeds.max() < 13.9 * 1.15 + 0.5 and np.isfinite(speeds).all()


@pytest.mark.slow
def test_dataset_c_on_mjx_has_the_schema_and_the_towns_traffic(tmp_path):
    """The realistic town on the MJX backend, each world its own town (blocks, approaches,
    signal plan) and density: the shards verify and hold the town's intents."""
    from test_generate import config

    from maya_mj.generate import generate
    from maya_mj.record.dataset import read_split, verify
    from maya_mj.record.schema import INTENT_NAMES

    cfg = config(tmp_path, "C", backend="mjx", density=3.0)
    assert cfg.variant == "realistic"
    manifest = generate(cfg, progress=False)
    assert manifest["splits"]["train"]["sequences"] == round(206_000 * 0.002)
    assert verify(cfg.out).ok
    train = read_split(cfg.out, "train")
    majority = [np.bincount(row, minlength=len(INTENT_NAMES)).argmax()
                for row in train.frames["intent"]]  # fmt: skip
    shares = np.bincount(majority, minlength=len(INTENT_NAMES)) / len(majority)
    assert shares[INTENT_NAMES.index("stop")] > 0.1  # the lights
    assert shares[INTENT_NAMES.index("change_lane_left")] > 0.02
    assert shares[INTENT_NAMES.index("change_lane_right")] > 0.02
    assert shares[INTENT_NAMES.index("car_follow")] == 0.0  # dropped, as on the CPU backend


@pytest.mark.parametrize("shares", [{"sideways": 1.0}, {"left": -0.5}])
def test_turn_shares_of_no_movement_or_below_zero_are_refused_by_name(shares):
    with pytest.raises(ValueError, match=r"turn_shares=.* shares >= 0 of the movements"):
        World(build_urban(UrbanConfig()), WorldConfig(turn_shares=shares))


def test_a_queue_at_red_moves_off_at_green_as_on_the_cpu_backend():
    """Five cars queued at a red light (the northbound approach: red until 27.5 s), the
    same drivers on both backends, straight on: each crosses the stop line at the same
    readout on both, sensing, planning, control, physics and the hand-on to the connector
    all in the loop."""
    from planner_pairs import DRIVER

    from maya_mj.sim import SimConfig, Simulation, TrafficConfig
    from maya_mj.traffic.drivers import DriverProfile
    from maya_mj.traffic.planner import PlannerConfig

    town, n, seconds = build_urban(UrbanConfig()), 5, 45.0
    lane = town.lanes["v0_n0_1"]
    spots = [lane.length - 4.4 - 7.5 * k for k in range(n)]
    planner = PlannerConfig(speed_change_rate=0.0)  # no new cruise speeds: no draws
    cfg = SimConfig(seed=0, traffic=TrafficConfig(vehicles=n, mix={"car": 1.0}), planner=planner)
    sim = Simulation(town, cfg)
    for agent in list(sim.agents.values()):
        sim._despawn(agent, "replaced")
    uids = []
    for slot, s in enumerate(spots):
        agent = sim._spawn(slot, lane, s, 0.0)
        agent.driver, agent.turn, agent.cruise = DriverProfile(**DRIVER), "straight", 1.0
        uids.append(agent.uid)
    cpu = []
    for at_readout in sim.steps(seconds):
        if at_readout:
            frames = {f.uid: f.s for f in sim.readout()}
            cpu.append([frames.get(u, np.nan) for u in uids])

    world = World(town, WorldConfig(vehicles=n, mix={"car": 1.0}, planner=planner))
    k = world.lane_ids.index("v0_n0_1")
    state = world.init(0, world.map, n)
    state = world._spawn(
        world.map, state._replace(next_uid=jnp.asarray(0)), jnp.ones(n, bool), jnp.full(n, k),
        jnp.asarray([world.map_np.lanes.start[k] + s for s in spots]), jax.random.PRNGKey(1),
        jnp.zeros(n),  # at most standing
    )  # fmt: skip
    same = {f: jnp.full(n, DRIVER[f]) for f in traffic.Drivers._fields if f in DRIVER}
    state = state._replace(
        vehicles=state.vehicles._replace(turn=jnp.full(n, STRAIGHT), cruise=jnp.ones(n)),
        drivers=state.drivers._replace(**same),
    )
    state = jax.tree.map(lambda a: a[None], world._sense(world.map, state))
    _, frames = world.make_rollout(int(round(seconds / world.readout_dt)))(state)
    mjx = np.where(np.asarray(frames["active"])[:, 0], np.asarray(frames["s"])[:, 0], np.nan)

    line = lane.road_station + lane.length

    def crossings(s):  # the readout at which each car is first past the line
        return [int(np.argmax(np.nan_to_num(s[:, j], nan=-1.0) > line)) for j in range(n)]

    first = crossings(np.asarray(cpu))
    assert 27.5 / 0.2 < first[0] < first[1] < first[-1] < seconds / 0.2  # at green, in turn
    assert crossings(mjx) == first
