"""Traffic behaviour a user would notice, each over several seeded 10-minute episodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.intents import Intent
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban
from tests.traffic_episodes import episode

# One seed per scene in the default set (CI's 20 minutes); the others in the slow set.
SEEDS = [0, *(pytest.param(seed, marks=pytest.mark.slow) for seed in (1, 2, 3))]
SCENES = ["highway", "urban"]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("scene", SCENES)
def test_no_collisions_in_ten_minutes_of_default_traffic(scene, seed):
    e = episode(scene, seed)
    assert e.sim.time == pytest.approx(600.0)
    assert len(e.sim.kinds) >= 20, "default density must put real traffic on the map"
    assert e.sim.collisions == []


@pytest.mark.parametrize("seed", SEEDS)
def test_no_vehicle_enters_an_intersection_on_red(seed):
    e = episode("urban", seed)
    assert e.sim.red_light_violations == []
    stopped = sum(1 for track in e.tracks.values() for row in track if row[4] == Intent.STOP)
    assert stopped > 1000, "vehicles must actually be stopping at the lights"


def _lane_changes(e):
    """Each completed lane change with its vehicle's track on the target lane."""
    for change in e.sim.completed_lane_changes:
        track = e.tracks[change["uid"]]
        during = [r for r in track if change["start"] <= r[0] <= change["end"]]
        after = [r for r in track if change["start"] <= r[0] <= change["end"] + 3.0]
        yield change, during, [r for r in after if r[1] == change["target"]]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("scene", SCENES)
def test_lane_changes_take_three_to_six_seconds(scene, seed):
    e = episode(scene, seed)
    durations = [
        change["end"] - change["start"]
        for change, during, _ in _lane_changes(e)
        # A change whose vehicle slows below 8 m/s (a merge from a standstill, a jam)
        # moves across as the vehicle rolls and may take longer, by design.
        if during and min(r[3] for r in during) >= 8.0 and change["end"] - change["start"] > 1.0
    ]
    # Urban traffic pulls away from lights at the planned 1-2 m/s², so most of its lane
    # changes start below 8 m/s; ten minutes still give a few dozen above.
    assert len(durations) >= (50 if scene == "highway" else 30)
    assert min(durations) >= 3.0 and max(durations) <= 6.05
    planned = [c["planned"] for c in e.sim.completed_lane_changes]
    assert min(planned) >= 3.0 and max(planned) <= 6.0


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("scene", SCENES)
def test_lane_change_overshoot_stays_under_thirty_centimetres(scene, seed):
    e = episode(scene, seed)
    overshoots = []
    for change, _, on_target in _lane_changes(e):
        if len(on_target) > 5:
            overshoots.append(_overshoot(change, on_target))
    assert len(overshoots) >= 50
    assert max(overshoots) < 0.3


SETTLED = 0.05  # m from the target lane's centre: the swing of a lane change is over


def _overshoot(change: dict, on_target: list) -> float:
    """How far a lane change swings past its target lane's centre: the most the vehicle
    lies beyond it from the change's start until it first settles within ``SETTLED`` of it
    after the profile's end (or the 3 s after the end that ``_lane_changes`` keeps). What
    comes after is lane keeping, whose error under braking is not the manoeuvre's (one
    town car, settled within 5 cm, drifted 30 cm braking for a light 3 s on)."""
    start_side = math.copysign(1.0, on_target[0][2])
    worst = 0.0
    for time, _, d, *_ in on_target:
        worst = max(worst, -start_side * d)
        if time > change["end"] and abs(d) < SETTLED:
            break
    return worst


@pytest.mark.parametrize("vehicle", ["car", "suv", "truck"])
def test_lane_keeping_cross_track_error_is_under_twenty_centimetres_rms_at_100_kmh(vehicle):
    hd_map = build_highway(HighwayConfig(curve_amplitude=20.0, speed_limit=100 / 3.6))
    sim = Simulation(
        hd_map, SimConfig(seed=3, traffic=TrafficConfig(vehicles=1, mix={vehicle: 1.0}))
    )
    sim.cfg.planner.speed_change_rate = 0.0
    sim.cfg.planner.lane_change_cooldown = math.inf
    sim.place_ego(*hd_map.lanes["east_1"].position(10.0), 0.0)
    agent = sim.ego
    agent.exiting = False
    agent.driver = type(agent.driver)(**{**agent.driver.__dict__, "speed_factor": 1.0})
    offsets, speeds = [], []
    while sim.time < 30.0:
        sim.step()
        if sim.time > 10.0:
            offsets.append(sim.ego.d)
            speeds.append(sim.ego.speed)
    assert np.mean(speeds) * 3.6 == pytest.approx(100.0, abs=4.0)
    assert sim.ego.lane.id == "east_1"
    assert math.sqrt(np.mean(np.square(offsets))) < 0.2


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("scene", SCENES)
def test_following_vehicles_keep_a_time_gap_of_at_least_one_second(scene, seed):
    e = episode(scene, seed)
    gaps = []
    for track in e.tracks.values():
        # Steady following: the same leader for 3 s or more, at speed.
        run = []
        for row in [*track, None]:
            if (
                row is not None
                and row[4] == Intent.CAR_FOLLOW
                and row[3] > 5.0
                and (not run or row[6] == run[-1][6])
            ):
                run.append(row)
                continue
            if len(run) >= 60:
                # Once settled behind the leader: a vehicle that cut in ahead (at 0.7 s, as
                # real drivers do) is dropped back from within about 2 s.
                gaps += [r[5] / r[3] for r in run[40:]]
            run = [row] if row is not None and row[4] == Intent.CAR_FOLLOW else []
    assert len(gaps) > 1000
    assert np.percentile(gaps, 1) >= 1.0
    # A mandatory merge (the entrance ramp, an exit) accepts half a gap, so a follower can
    # find itself briefly closer than 1 s before it has dropped back.
    assert min(gaps) >= 0.85


def test_all_seven_intents_occur():
    seen = episode("highway", 0).intents | episode("urban", 0).intents
    assert seen == {int(intent) for intent in Intent}


def test_the_same_seed_gives_the_same_episode():
    def frames(seed):
        sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=seed))
        out = []
        sim.run(20.0, on_readout=out.extend)
        return out

    first, again, other = frames(5), frames(5), frames(6)
    assert first == again
    assert first != other


def test_a_readout_gives_each_vehicle_its_own_values_under_their_names():
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=3))
    sim.run(30.0)
    frames = {frame.uid: frame for frame in sim.readout()}
    fleet, changing = sim.fleet, 0
    assert sorted(frames) == sorted(agent.uid for agent in sim.agents.values())
    for agent in sim.agents.values():
        f, k = frames[agent.uid], agent.slot
        lane_here, centre = agent.physical_lane()
        changing += lane_here != agent.lane.id
        expected = {
            "kind": agent.kind, "time": sim.time, "x": agent.x, "y": agent.y,
            "yaw": agent.yaw, "speed": agent.speed, "steer": fleet.state.steer[k],
            "throttle": fleet.throttle[k], "brake": fleet.brake[k],
            "handbrake": fleet.handbrake[k], "signal_left": fleet.signal_left[k],
            "signal_right": fleet.signal_right[k], "lane_id": lane_here,
            "lane_index": sim.map.lanes[lane_here].index, "road": agent.lane.road,
            "intent": int(agent.intent), "lane_width": agent.lane.width,
            "lane_offset": agent.d - centre, "d": agent.lane.road_offset + agent.d,
            # The compiled calls' Frenet readout, as one vehicle's Python asks it.
            "s": sim._road_station(agent) + agent.station_offset,
            "heading": math.remainder(
                agent.yaw - agent.lane.centre.heading_near(agent.s), 2 * math.pi
            ),
        }  # fmt: skip
        assert {name: getattr(f, name) for name in expected} == expected
        assert abs(f.heading) < 0.3 and f.s > 0 and isinstance(f.skid, bool)
    assert changing, "a vehicle in a lane change reads its lane by where it is"


def _realised_accelerations(e, intent: Intent, span: float = 0.4) -> np.ndarray:
    """Speed change over ``2 span`` seconds around each control tick labelled ``intent``."""
    out = []
    for track in e.tracks.values():
        rows = np.array([(r[0], r[3], r[4]) for r in track])
        if len(rows) < 20:
            continue
        k = max(int(round(span / np.diff(rows[:, 0]).mean())), 1)
        inner = rows[k:-k]
        accel = (rows[2 * k :, 1] - rows[: -2 * k, 1]) / (rows[2 * k :, 0] - rows[: -2 * k, 0])
        out.append(accel[inner[:, 2] == intent])
    return np.concatenate(out)


@pytest.mark.parametrize("seed", SEEDS)
def test_speed_intents_show_in_the_motion(seed):
    """The labels describe what the vehicle does: an ``accelerate`` vehicle speeds up at
    about its planned rate, a lane-keeping one holds its speed, a ``decelerate`` one slows.
    (With a speed PID alone, full throttle on a speed gap and plans the engine could not
    follow gave accelerate frames a median of 0.3 m/s²; and hunting gears, less.)"""
    e = episode("highway", seed)
    accelerate = _realised_accelerations(e, Intent.ACCELERATE)
    keep = _realised_accelerations(e, Intent.LANE_KEEP)
    decelerate = _realised_accelerations(e, Intent.DECELERATE)
    assert len(accelerate) > 500 and len(decelerate) > 100
    assert np.median(accelerate) > 0.6
    assert np.percentile(keep, 95) < 0.9 and abs(np.median(keep)) < 0.2
    assert np.median(decelerate) < -0.5


@pytest.mark.parametrize("seed", SEEDS)
def test_default_highway_traffic_keeps_moving(seed):
    """At the default density nothing should stand on the main carriageway. Seed 0 once
    jammed for good at 85 % of its frames: a ramp car began its merge nose to tail behind
    another waiting at the ramp's end, stood across both lanes and stopped the right lane."""
    e = episode("highway", seed)
    main = [r for t in e.tracks.values() for r in t if not r[1].endswith(("accel", "decel"))]
    main = [r for r in main if not r[1].startswith("ramp")]
    assert np.mean([r[3] < 0.5 for r in main]) < 0.02


@pytest.mark.parametrize("vehicle", ["car", "suv", "truck"])
def test_the_gearbox_does_not_hunt_while_the_speed_controller_accelerates(vehicle):
    """From a crawl to the limit, each vehicle shifts up through its gears without hunting:
    the torque gap of a shift and a kick-down at part throttle once chased each other (1-2-1
    three times a second), and the vehicle stopped gaining speed."""
    hd_map = build_highway(HighwayConfig(speed_limit=25.0))
    sim = Simulation(
        hd_map, SimConfig(seed=3, traffic=TrafficConfig(vehicles=1, mix={vehicle: 1.0}))
    )
    sim.cfg.planner.lane_change_cooldown = math.inf
    x, y = hd_map.lanes["east_1"].position(10.0)
    ego = sim.place_ego(x, y, 0.0)
    ego.exiting, ego.speed = False, 5.0
    sim.fleet.place(ego.slot, x, y, 0.0, speed=5.0)
    gears = []
    while sim.time < 25.0:
        sim.step()
        gears.append(int(sim.fleet.state.gear[sim.ego.slot]))
    changes = np.diff(gears)
    # One kick-down as the controller floors it at the start is what a gearbox does.
    assert (changes < 0).sum() <= 1, f"downshifts while speeding up: {gears[::20]}"
    assert sim.ego.speed > 15.0


def test_in_town_a_car_going_straight_overtakes_a_slow_one():
    """Both lanes of a street lead straight on, so a driver going straight may pass a slow
    vehicle; town drivers once changed lanes only when their turn required it, and so at the
    speeds of the approach to a junction, not mid-block."""
    hd_map = build_urban(UrbanConfig(block_length=400.0, approach_length=300.0))
    sim = Simulation(hd_map, SimConfig(seed=2, traffic=TrafficConfig(vehicles=2)))
    lane = hd_map.lanes["h0_e0_0"]
    ego = sim.place_ego(*lane.position(20.0), float(lane.heading_at(20.0)))
    ego.turn = "straight"
    slow = sim.place_vehicle(lane.id, 60.0, 4.0)
    slow.driver = type(slow.driver)(**{**slow.driver.__dict__, "speed_factor": 0.3})
    slow.turn = "straight"
    while sim.time < 25.0 and not sim.completed_lane_changes:
        sim.step()
    changes = [c for c in sim.completed_lane_changes if c["uid"] == ego.uid]
    assert changes and changes[0]["source"] == lane.id and changes[0]["direction"] == 1


def test_a_car_abreast_in_the_next_lane_blocks_a_lane_change():
    """The initial spawn puts cars on adjacent lanes at the same stations: one exactly
    abreast was neither leader nor follower to the gap check, and a car changed lanes into
    its side (a following gap of 0.36 s in plain highway seed 2)."""
    hd_map = build_highway(HighwayConfig())
    sim = Simulation(hd_map, SimConfig(seed=1, traffic=TrafficConfig(vehicles=2)))
    x, y = hd_map.lanes["east_2"].position(300.0)
    ego = sim.place_ego(x, y, 0.0)
    beside = sim.place_vehicle("east_1", 300.0, ego.speed)
    occupancy = sim.planner.occupancy(list(sim.agents.values()))
    target = hd_map.lanes["east_1"]
    s, _ = target.centre.project_near(ego.x, ego.y, ego.s, 10.0)
    behind = sim.planner.follower(ego, target, s, occupancy)
    assert behind is not None and behind.vehicle is beside and behind.gap < 0


def test_in_town_a_driver_takes_the_connector_of_the_movement_they_picked(monkeypatch):
    """At every junction whose lane makes the movement its driver picked on entering the
    link, the vehicle takes that movement's connector. (The way on used to be picked for
    the last junction's movement, so one who meant to go straight on turned right.)"""
    from maya_mj.world.lanes import LaneKind

    taken = []
    enter = Simulation._enter

    def record(self, agent, lane):
        if lane.kind == LaneKind.CONNECTOR:
            makes = {self.map.lanes[c].turn.value for c in agent.lane.successors}
            taken.append((agent.turn, lane.turn.value, agent.turn in makes))
        enter(self, agent, lane)

    monkeypatch.setattr(Simulation, "_enter", record)
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(seed=0))
    for _ in sim.steps(180.0):
        pass
    able = [(picked, took) for picked, took, could in taken if could]
    assert len(able) > 50
    assert all(picked == took for picked, took in able), [x for x in able if x[0] != x[1]]
