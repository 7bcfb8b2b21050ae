"""The realistic variant: its calibrated ranges, its drivers (wander, varied and aborted lane
changes) and its tracker, measured the way real recordings are measured."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf
from test_generate import config

from maya_mj.generate import generate
from maya_mj.generation.realism import MeasurementNoise, Realism
from maya_mj.paths import CONF_DIR
from maya_mj.realdata.calibration import track_statistics
from maya_mj.realdata.labels import LabelRules, trim_to_motion
from maya_mj.record.dataset import chain_windows, read_splits
from maya_mj.record.schema import FRAME_FEATURES
from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.drivers import DriverConfig
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.world.highway import HighwayConfig, build_highway


def test_the_config_file_holds_the_calibrated_defaults():
    values = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "realism" / "calibrated.yaml"))
    assert Realism.from_dict(values) == Realism()


def test_bad_realism_values_are_refused_by_name():
    with pytest.raises(ValueError, match="unknown keys \\['wobble'\\]"):
        Realism.from_dict({"wobble": 1.0})
    with pytest.raises(ValueError, match="realism.lane_width=\\[3.75, 3.5\\]"):
        Realism.from_dict({"lane_width": [3.75, 3.5]})
    with pytest.raises(ValueError, match="realism.congested_share=1.5: must be in"):
        Realism.from_dict({"congested_share": 1.5})


@pytest.fixture(scope="module")
def realistic_tracks(tmp_path_factory):
    """Whole tracks of realistic highway traffic (every window kept), as a recording's."""
    cfg = config(
        tmp_path_factory.mktemp("realistic"),
        variant="realistic",
        scale=0.03,
        shard_sequences=20_000,
        episode_seconds=120.0,
        window_stride=1,
        sample_fraction=1.0,
        rarity=0.0,
        drop_intents=[],
        min_episodes_per_shard=1,
    )
    generate(cfg, progress=False)
    data = read_splits(cfg.out, "all")
    return data, track_statistics(chain_windows(data), 5.0)


def test_realistic_traffic_stays_in_the_calibrated_ranges(realistic_tracks):
    data, stats = realistic_tracks
    widths = np.unique(data.context["lane_width"])
    assert widths.min() >= 3.5 and widths.max() <= 3.75
    # The real recordings' medians (maya_mj/conf/realism/calibrated.yaml): peak lateral speed 0.69
    # (MONA) and 1.23 m/s (NGSIM), wander 0.25 m, tracker jitter 0.008 and 0.021 m.
    assert len(stats["lane_change_peak_lateral_speed"]) >= 5
    assert 0.6 <= np.median(stats["lane_change_peak_lateral_speed"]) <= 1.3
    assert 3.0 <= np.median(stats["lane_change_duration"]) <= 8.0
    assert 0.12 <= np.median(stats["lateral_wander"]) <= 0.4
    # Drivers' lines and the map's error together: MONA's held lines spread by 0.40 m (std),
    # the realistic highway's by 0.41 m when calibrated; the distance from the lane's
    # centre reaches 0.81 m at p90 in MONA, 0.72 m here (0.58 m with drivers on the centre
    # and an exact map).
    assert 0.3 <= np.std(stats["lane_keep_position"]) <= 0.55
    assert 0.6 <= np.percentile(stats["lane_keep_offset"], 90) <= 0.9
    # Jitter: MONA 0.008, NGSIM 0.021 m; the realistic highway gave 0.026 m when calibrated.
    assert 0.01 <= np.median(stats["tracking_noise"]) <= 0.04
    # The tracker's heading bias is within +-0.04 rad; a few stretches on curves add more.
    assert np.percentile(np.abs(stats["heading_bias"]), 90) <= 0.045
    # Time headways in moving traffic, medians: MONA 1.77 s, NGSIM 2.09 s; the realistic
    # highway 1.93 s with the IIDM's drivers (2.14 s with plain IDM's) when calibrated.
    assert 1.5 <= np.median(stats["time_headway"]) <= 2.3


def test_the_tracker_moves_a_track_as_one_and_leaves_plain_data_alone():
    rng = np.random.default_rng(0)
    fields = list(FRAME_FEATURES)
    rows = np.zeros((200, len(fields)))
    rows[:, fields.index("s")] = np.arange(200) * 6.0
    rows[:, fields.index("yaw")] = 0.3  # the lane runs at 0.3 rad; heading 0 along it
    noisy = MeasurementNoise(0.03, (0.05, 0.05), (0.0, 0.0)).apply(rows, rng)
    offset = noisy - rows
    assert np.std(offset[:, fields.index("d")]) == pytest.approx(0.05, rel=0.2)
    assert offset[:, fields.index("heading")] == pytest.approx(0.03)
    # x and y move with s and d, rotated into the lane's direction.
    along = offset[:, fields.index("s")]
    across = offset[:, fields.index("d")]
    assert offset[:, fields.index("x")] == pytest.approx(along * np.cos(0.3) - across * np.sin(0.3))
    assert MeasurementNoise().apply(rows, rng) is rows


def test_the_map_moves_lane_offset_by_its_lane_s_error_and_nothing_else():
    fields = list(FRAME_FEATURES)
    rows = np.zeros((30, len(fields)))
    rows[:, fields.index("lane_index")] = np.repeat([0, 1, 2], 10)  # two lane changes
    noise = MeasurementNoise(map_offset=(0.3, -0.2))  # a third lane shares the second's
    offset = noise.apply(rows, np.random.default_rng(0)) - rows
    moved = offset[:, fields.index("lane_offset")]
    assert moved == pytest.approx(np.repeat([-0.3, 0.2, 0.2], 10))
    others = np.delete(offset, fields.index("lane_offset"), axis=1)
    assert not others.any()  # d, s, x, y: the tracked position is not the map's
    assert MeasurementNoise().silent and not noise.silent


def test_drivers_hold_lines_of_their_own():
    sim = Simulation(
        build_highway(HighwayConfig(lane_width=3.6)),
        SimConfig(
            seed=4,
            traffic=TrafficConfig(ramp_share=0.0),
            drivers=DriverConfig(lane_position=0.3),  # no drift: each on their line
            planner=PlannerConfig(exit_share=0.0, wander_time=2.0),
        ),
    )
    while sim.time < 30.0:
        sim.step()
    # Those settled: 10 s (five time constants) since they came or last changed lanes.
    recent = {c["uid"] for c in sim.completed_lane_changes if c["end"] > sim.time - 10.0}
    keeping = [
        a
        for a in sim.agents.values()
        if a.lane_change is None and a.spawned_at < sim.time - 10.0 and a.uid not in recent
    ]
    assert len(keeping) >= 15
    room = [0.5 * (a.lane.width - a.width) - sim.cfg.planner.wander_margin for a in keeping]
    lines = np.array([a.driver.lane_position for a in keeping])
    held = np.array([a.wander for a in keeping])
    assert np.std(lines) == pytest.approx(0.3, rel=0.35)
    # Settled on their line, or on the markings' limit where their line lies past it.
    assert held == pytest.approx(np.clip(lines, -np.array(room), room), abs=0.05)


def test_drivers_wander_in_their_lane_and_give_some_lane_changes_up():
    sim = Simulation(
        build_highway(HighwayConfig(lane_width=3.6)),
        SimConfig(
            seed=3,
            traffic=TrafficConfig(ramp_share=0.0),  # no merges or exits: all discretionary
            drivers=DriverConfig(lateral_wander=(0.3, 0.3)),
            planner=PlannerConfig(
                lane_change_abort_share=1.0, max_lane_change_time=8.0, exit_share=0.0
            ),
        ),
    )
    offsets, intents = [], set()
    while sim.time < 90.0:
        sim.step()
        offsets += [a.d for a in sim.agents.values() if a.lane_change is None]
        intents |= {int(a.intent) for a in sim.agents.values() if a.lane_change is not None}
    assert 0.12 < np.std(offsets) < 0.45
    changes = sim.completed_lane_changes
    given_up = [c for c in changes if c["aborted"]]
    assert given_up, "every lane change is given up at this share"
    returns = [c for c in changes if c["returning"]]
    # Each abort steers back to the lane it left.
    assert {(c["target"], c["uid"]) for c in returns} <= {(c["source"], c["uid"]) for c in given_up}
    assert not [c for c in changes if not c["aborted"] and not c["returning"]]
    # To the labels, as to a recording's, a change given up before the marking is none.
    assert not intents & {1, 2}


def test_simulated_lane_change_labels_start_with_the_motion_as_real_ones_do():
    rate = 5.0
    times = np.arange(100) / rate
    d = 3.6 * np.clip((times - 4.0) / 8.0, 0, 1) ** 3  # a slow start, then across
    d = np.where(times > 12.0, 3.6, d)
    intents = np.zeros(100, dtype=int)
    intents[20:60] = 2  # the planner: from its decision at 4 s to the profile's end at 12 s
    trimmed = trim_to_motion(intents, d, rate, LabelRules())
    labelled = times[trimmed == 2]
    speed = np.gradient(d) * rate
    assert labelled.min() > 4.5  # not from the decision, where nothing moves yet
    assert speed[trimmed == 2].min() >= 0.2
    assert set(trimmed[(times < 4) | (times > 12.2)]) == {0}
    slow = np.zeros(100, dtype=int)
    slow[20:60] = 1  # never reaches the onset speed to the right: left as it was
    assert np.array_equal(trim_to_motion(slow, np.zeros(100), rate, LabelRules()), slow)


def test_a_wandering_driver_keeps_the_car_inside_its_markings():
    """However wide a driver's drift, the car's side stays ``wander_margin`` inside its
    lane: past the marking is the next lane's traffic, or in town the oncoming (wider wander
    once put cars into the opposite lane at junctions, and they crashed into the queue)."""
    width = 3.5
    sim = Simulation(
        build_highway(HighwayConfig(lane_width=width)),
        SimConfig(
            seed=5,
            traffic=TrafficConfig(ramp_share=0.0),
            drivers=DriverConfig(lateral_wander=(3.0, 3.0)),
            planner=PlannerConfig(exit_share=0.0, wander_time=2.0),
        ),
    )
    planned = []
    while sim.time < 40.0:
        sim.step()
        planned += [(abs(a.wander), a.width) for a in sim.agents.values() if a.lane_change is None]
    wander, car_width = np.array(planned).T
    room = 0.5 * (width - car_width) - sim.cfg.planner.wander_margin
    assert np.all(wander <= room + 1e-9)
    assert np.mean(wander > 0.9 * room) > 0.3, "a 3 m drift should press against the limit"


def test_headways_are_measured_to_the_vehicle_ahead_in_the_same_lane():
    from maya_mj.realdata.calibration import time_headways
    from maya_mj.record.dataset import Track

    n = 20
    t = np.arange(n) / 5.0

    def track(uid, x0, y, speed):
        x = x0 + speed * t
        return Track(0, uid, 100, {"x": x, "y": np.full(n, y), "speed": np.full(n, speed)})

    follower = track(1, 0.0, 0.0, 10.0)
    leader = track(2, 25.0, 0.3, 10.0)  # 25 m ahead, a little off the follower's line
    beside = track(3, 8.0, 3.6, 10.0)  # the next lane: not a leader
    crawling = track(4, -60.0, 0.0, 3.0)  # under 5 m/s: a queue, not measured
    headways = time_headways([follower, leader, beside, crawling], 5.0)
    assert headways == pytest.approx(np.full(n, 2.5))


def test_realistic_drivers_follow_by_the_iidm_and_the_paper_s_by_idm():
    """The realistic variant's drivers close up to their time headway near their desired
    speed (the IIDM); the plain presets keep the paper's IDM, so they reproduce."""
    from maya_mj.generation.scenes import episode_world
    from maya_mj.sim import Simulation

    for scene in ("highway", "urban"):
        realistic = episode_world(scene, "realistic", seed=1, density=0.02)
        plain = episode_world(scene, "plain", seed=1, density=0.02)
        assert realistic.sim_config.drivers.car_following == Realism().car_following == "iidm"
        assert plain.sim_config.drivers.car_following == DriverConfig().car_following == "idm"
    sim = Simulation(realistic.hd_map, realistic.sim_config)
    assert sim.agents and all(agent.driver.improved_idm for agent in sim.agents.values())
    with pytest.raises(ValueError, match="realism.car_following='gipps'"):
        Realism.from_dict({"car_following": "gipps"})
    with pytest.raises(ValueError, match="drivers.car_following: 'gipps'"):
        DriverConfig(car_following="gipps")


def test_town_lane_changes_may_be_quicker_than_the_highway_s():
    """NGSIM's town lane changes last 2.8 s at the median: the realistic town lets a change
    take 2 m/s² of lateral acceleration, the highway keeps the planner's 1.3."""
    from maya_mj.generation.scenes import episode_world

    town = episode_world("urban", "realistic", seed=1, density=0.02)
    highway = episode_world("highway", "realistic", seed=1, density=0.02)
    assert town.sim_config.planner.max_lateral_accel == Realism().urban_lane_change_accel == 2.0
    assert highway.sim_config.planner.max_lateral_accel == PlannerConfig().max_lateral_accel
    plain = episode_world("urban", "plain", seed=1, density=0.02)
    assert plain.sim_config.planner.max_lateral_accel == PlannerConfig().max_lateral_accel


def _starts_as_its_queue_flows(sim) -> None:
    """Every vehicle of the first spawn at its cruise on the lane, but no faster than its
    gap to the one ahead on its lane lets it flow, nor than it could brake to that one's
    speed in the gap (and no slower)."""
    lanes: dict[str, list] = {}
    for agent in sim.agents.values():
        lanes.setdefault(agent.lane.id, []).append(agent)
    held = 0
    for queue in lanes.values():
        queue.sort(key=lambda a: -a.s)
        for k, agent in enumerate(queue):
            d = agent.driver
            expected = agent.lane.speed_limit * d.speed_factor * 0.85
            if k:
                leader = queue[k - 1]
                gap = leader.s - agent.s - 0.5 * (leader.length + agent.length)
                room = max(gap - d.min_gap, 0.0)
                flowing = room / d.time_headway
                braking = leader.speed + np.sqrt(2.0 * d.comfort_decel * room)
                held += min(flowing, braking) < expected
                expected = min(expected, flowing, braking)
            assert agent.speed == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert held > 0.3 * len(sim.agents), "a congested road holds most of its queues back"


def test_a_share_of_the_highway_s_episodes_is_congested():
    """Drawn from a stream of their own: the other episodes are drawn as before, and the
    town never is; a congested one holds its density and starts its vehicles closer."""
    from maya_mj.generation.scenes import CONGESTED_FILL, episode_world

    realism = Realism()
    congested = []
    for seed in range(24):
        world = episode_world("highway", "realistic", seed, 6.0, True, realism)
        free = episode_world("highway", "realistic", seed, 6.0, True, Realism(congested_share=0.0))
        traffic = world.sim_config.traffic
        if traffic.density >= realism.congested_density[0]:
            congested.append(seed)
            assert traffic.density <= realism.congested_density[1]
            assert traffic.spawn_spacing == pytest.approx(1000.0 * CONGESTED_FILL / traffic.density)
        else:
            assert world.sim_config == free.sim_config
        if seed < 6:
            town = episode_world("urban", "realistic", seed, 12.0, True, realism)
            assert town.sim_config.traffic.spawn_spacing == 35.0
            assert town.sim_config.traffic.density < realism.congested_density[0]
    assert 0.15 <= len(congested) / 24 <= 0.45  # of a share of 0.3


def test_a_congested_highway_crawls_without_crashes_and_changes_lanes_both_ways():
    """At 50-55 vehicles a km-lane the main road moves at town speeds. Its first vehicles
    start no faster than their queue lets them flow (spawned at the cruise speed, they ran
    into the slower ones ahead), and nobody crashes (before the steering's derivative left
    the drift out, lane keepers whose wheel it threw from lock to lock swiped the ones beside
    them: 51 crashes in a minute of this episode, all 29 of its first 30 s such)."""
    from maya_mj.generation.scenes import episode_world

    realism = Realism(congested_share=1.0, congested_density=(50.0, 55.0))
    world = episode_world("highway", "realistic", 2, 6.0, True, realism)
    planner = world.sim_config.planner
    assert planner.keep_right_bias > 0 and planner.keep_right_speed == realism.keep_right_speed
    assert world.sim_config.traffic.spawn_speed == "flow"
    sim = Simulation(world.hd_map, world.sim_config)
    assert len(sim.agents) > 250
    _starts_as_its_queue_flows(sim)
    speeds = []
    while sim.time < 30.0:
        sim.run(1.0)
        speeds += [a.speed for a in sim.agents.values() if a.lane.kind.name == "DRIVING"]
    assert 6.0 <= np.median(speeds) <= 16.0
    assert sim.collisions == []
    changes = [c for c in sim.completed_lane_changes if not c["returning"]]
    assert {c["direction"] for c in changes} == {-1, 1} and len(changes) >= 15


@pytest.mark.parametrize(("keep_right_speed", "lefts"), [(0.0, False), (1e9, True)])
def test_the_bias_to_the_right_holds_at_and_above_its_speed_only(keep_right_speed, lefts):
    """With a bias no gain outweighs, nobody moves left by choice where it holds (from 0
    m/s: every speed), and drivers still do where it never does."""
    planner = PlannerConfig(
        exit_share=0.0, keep_right_bias=100.0, keep_right_speed=keep_right_speed
    )
    cfg = SimConfig(seed=3, traffic=TrafficConfig(ramp_share=0.0, density=12.0), planner=planner)
    sim = Simulation(build_highway(HighwayConfig()), cfg)
    sim.run(30.0)
    directions = [c["direction"] for c in sim.completed_lane_changes]
    assert -1 in directions
    assert (1 in directions) == lefts


@pytest.mark.parametrize("rule", ["flow", "cruise"])
def test_a_vehicle_entering_behind_a_slow_one_starts_as_its_gap_lets_it_flow(rule):
    """A slot refilled at a carriageway's start 11 m behind a car at 10 m/s: the realistic
    rule starts it at what the 6.4 m gap lets it flow at; the paper's presets at the speed
    of the traffic ahead, as before."""
    from maya_mj.traffic.kernels import CPU
    from maya_mj.world.lanes import LaneKind

    hd_map = build_highway(HighwayConfig())
    traffic = TrafficConfig(
        vehicles=7, spawn_spacing=10.0, spawn_speed=rule, ramp_share=0.0, mix={"car": 1.0}
    )
    sim = Simulation(hd_map, SimConfig(seed=0, traffic=traffic))
    for agent in list(sim.agents.values()):
        sim._despawn(agent, "replaced")
    entries = [
        lane for lane in hd_map.lanes.values()
        if not lane.predecessors and lane.kind == LaneKind.DRIVING
    ]  # fmt: skip
    for slot, lane in enumerate(entries, start=1):  # every entry has a slow car ahead
        sim._spawn(slot, lane, 16.0, speed=10.0)
    sim._respawn()
    new, d = sim.agents[0], sim.agents[0].driver
    assert new.s == 5.0
    cruise = min(new.lane.speed_limit * d.speed_factor * 0.85, 10.0)
    gap = 16.0 - 5.0 - new.length
    flowing = CPU.spawn_speed(cruise, gap, 10.0, d.min_gap, d.time_headway, d.comfort_decel)
    assert flowing < cruise
    assert new.speed == (flowing if rule == "flow" else cruise)
    with pytest.raises(ValueError, match="traffic.spawn_speed='fast' must be one of cruise"):
        TrafficConfig(spawn_speed="fast").check()
