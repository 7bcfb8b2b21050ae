"""Online prediction in the loop: detection latency, predicted paths, risk zones, the CLI."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from seer_data import tiny_dataset
from test_seer import compose_train

from maya_mj.bridge.online import (
    STANDSTILL_GAP,
    Leader,
    OnlineConfig,
    OnlineMetrics,
    RiskZone,
    leaders,
    near_conflicts,
    perceive,
    predict_path,
    risk_zones,
    run,
    time_to_collision,
    travel_behind,
)
from maya_mj.runner import RunConfigError
from maya_mj.sim import SimConfig, Simulation
from maya_mj.traffic.intents import Intent
from maya_mj.world.highway import HighwayConfig, build_highway

LK, LCL, LCR = int(Intent.LANE_KEEP), int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)


def _vehicle(x, y, speed, yaw=0.0, change=None):
    return SimpleNamespace(
        x=x, y=y, yaw=yaw, speed=speed, length=4.6, width=1.9, lane_change=change,
    )  # fmt: skip


def test_latency_runs_from_the_planners_decision_to_the_first_readout_that_shows_it():
    metrics = OnlineMetrics(readout_dt=0.2, horizon_steps=15)
    change = SimpleNamespace(start_time=0.9)
    for step, (label, shown) in enumerate(
        [(LK, LK), (LCL, LK), (LCL, LK), (LCL, LCL), (LCL, LCL), (LK, LK)], start=5
    ):
        agents = {7: _vehicle(25.0 * step * 0.2, 0.0, 25.0, change=change)}
        metrics.update(step * 0.2, step, agents, {7: label}, {7: shown}, {}, [])
    summary = metrics.summary()
    assert summary["lane_changes_detected"] == 1 and summary["lane_changes_missed"] == 0
    assert summary["latency_median_s"] == pytest.approx(1.6 - 0.9)


def test_a_lane_change_shown_during_lane_keeping_is_one_false_alarm_per_episode_of_it():
    metrics = OnlineMetrics(readout_dt=0.2, horizon_steps=15)
    shown = [LK, LCR, LCR, LK, LK, LCL, LK]
    for step, guess in enumerate(shown):
        metrics.update(step * 0.2, step, {3: _vehicle(0, 0, 20)}, {3: LK}, {3: guess}, {}, [])
    assert metrics.false_alarms == 2
    assert metrics.lane_keep_seconds == pytest.approx(0.2 * len(shown))


def test_displacement_errors_compare_each_path_with_where_the_vehicle_went():
    metrics = OnlineMetrics(readout_dt=0.2, horizon_steps=3)
    truth = {1: LK}
    for step in range(6):
        x = 5.0 * step  # 25 m/s
        path = np.array([[x + 5.0 * k, 1.0] for k in (1, 2, 3)])  # 1 m off to the side
        metrics.update(step * 0.2, step, {1: _vehicle(x, 0.0, 25.0)}, truth, truth, {1: path}, [])
    assert metrics.ade and np.allclose(metrics.ade, 1.0) and np.allclose(metrics.fde, 1.0)


def test_warnings_and_near_conflicts_are_counted_as_events():
    metrics = OnlineMetrics(readout_dt=0.2, horizon_steps=5)  # a 1 s horizon
    a, far, close = _vehicle(0.0, 0.0, 20.0), _vehicle(40.0, 0.0, 20.0), _vehicle(8.0, 0.0, 10.0)
    zone = RiskZone((1, 2), (0.0, 0.0), 1.0, (5.0, 2.0), 0.0)
    # Warned for three readouts in a row (one event), then a near-conflict 0.4 s later.
    for step, (b, zones) in enumerate(
        [(far, [zone]), (far, [zone]), (far, [zone]), (far, []), (close, []), (far, [])]
    ):
        metrics.update(step * 0.2, step, {1: a, 2: b}, {}, {}, {}, zones)
    # A second warning long after, of paths that meet 2 s out, that nothing follows.
    later = RiskZone((1, 2), (0.0, 0.0), 2.0, (5.0, 2.0), 0.0)
    for step in range(20, 30):
        metrics.update(step * 0.2, step, {1: a, 2: far}, {}, {}, {}, [later] if step == 20 else [])
    summary = metrics.summary()
    assert summary["warnings"] == 2 and summary["warnings_confirmed"] == 1
    assert summary["risk_by_horizon"]["1.0"]["warnings"] == 1  # only meetings within 1 s
    assert summary["risk_by_horizon"]["1.0"]["warning_precision"] == 1.0
    assert summary["near_conflicts"] == 1 and summary["near_conflicts_warned"] == 1
    assert summary["warning_leads_s"] == [pytest.approx(0.8)]


def test_a_predicted_path_brakes_for_the_vehicle_ahead_up_to_the_limit():
    times = np.arange(1, 16) * 0.2
    stopped = Leader(gap=12.0, speed=0.0, accel=0.0)
    # 8 m/s, 12 m behind a stopped car: 2.9 m/s² stops it short.
    gentle = travel_behind(8.0, 0.9, times, stopped, brake=3.0)
    assert gentle[-1] <= 12.0 - STANDSTILL_GAP + 0.05 and np.all(np.diff(gentle) >= 0)
    # 20 m/s would need 18 m/s²: braking at 3 m/s² it runs into it (a conflict).
    assert travel_behind(20.0, 0.0, times, stopped, brake=3.0)[-1] > 12.0
    # Far behind a faster car, or alone: its own acceleration.
    free = travel_behind(20.0, 0.5, times, None, brake=3.0)
    assert np.allclose(travel_behind(20.0, 0.5, times, Leader(30.0, 25.0, 0.0), 3.0), free)


def test_leaders_are_the_nearest_vehicles_ahead_in_line():
    behind, ahead, further = _vehicle(0, 0, 20), _vehicle(20, 0.5, 15), _vehicle(40, 0, 15)
    beside = _vehicle(5, 6.5, 20)
    found = leaders({1: behind, 2: ahead, 3: further, 4: beside}, {2: -1.0})
    assert set(found) == {1, 2}
    assert found[1] == Leader(pytest.approx(20.0 - 4.6), pytest.approx(15.0), -1.0)
    assert found[2].gap == pytest.approx(20.0 - 4.6) and found[2].accel == 0.0


@pytest.fixture(scope="module")
def model(data_root, tmp_path_factory):
    """A briefly trained LSTM on the tiny dataset A, exported to TorchScript."""
    from seer.export import export
    from seer.train import train

    run_dir = tmp_path_factory.mktemp("online_run")
    cfg = compose_train(
        tiny_dataset(data_root, "A"), run_dir, "+experiment=datasetA_lstm",
        "trainer.max_epochs=1", "logger=csv", "trainer.enable_progress_bar=false",
        "evaluate=false",
    )  # fmt: skip
    cfg.run_dir = str(run_dir)
    train(cfg)
    return export(run_dir / "checkpoints" / "best.ckpt", run_dir / "model.pt")[0]


@pytest.fixture(scope="module")
def highway_sim():
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=1))
    for _ in range(40):
        sim.step()
    return sim


def test_predicted_paths_follow_the_intent(highway_sim):
    sim, cfg = highway_sim, OnlineConfig()
    agent = next(a for a in sim.agents.values() if a.lane_change is None and a.lane.left)
    vehicle = perceive(sim.readout(), sim.map)[agent.uid]  # no planner state in it
    assert vehicle.lane.id == agent.lane.id and vehicle.offset == pytest.approx(agent.d)
    keep = predict_path(vehicle, LK, sim.map, cfg)
    left = predict_path(vehicle, LCL, sim.map, cfg)
    faster = predict_path(vehicle, int(Intent.ACCELERATE), sim.map, cfg)
    slower = predict_path(vehicle, int(Intent.DECELERATE), sim.map, cfg)
    assert keep.shape == (15, 2)
    heading = np.array([math.cos(agent.yaw), math.sin(agent.yaw)])
    side = np.array([-heading[1], heading[0]])
    shift = (left[-1] - keep[-1]) @ side
    assert shift > 0.6 * agent.lane.width  # most of the way to the next lane by 3 s
    assert (faster[-1] - slower[-1]) @ heading > 5.0


def test_paths_that_claim_the_same_road_raise_a_risk_zone_and_apart_ones_do_not():
    cfg = OnlineConfig()
    a, b = _vehicle(0.0, 0.0, 25.0), _vehicle(30.0, 0.0, 10.0)  # closing at 15 m/s
    times = np.arange(1, 16) * 0.2
    paths = {
        1: np.stack([25.0 * times, 0 * times], -1),
        2: np.stack([30 + 10.0 * times, 0 * times], -1),
    }
    zones = risk_zones(paths, {1: a, 2: b}, cfg)
    assert len(zones) == 1 and zones[0].uids == (1, 2) and 1.0 < zones[0].time < 3.0
    beside = {1: a, 2: _vehicle(0.0, 6.5, 25.0)}
    paths[2] = np.stack([25.0 * times, 6.5 + 0 * times], -1)
    assert risk_zones(paths, beside, cfg) == []
    # Ground truth: a near-conflict is a time to collision under 1.5 s.
    assert near_conflicts({1: a, 2: _vehicle(20.0, 0.0, 10.0)}) == {(1, 2)}  # 15.4 m at 15 m/s
    assert near_conflicts({1: a, 2: b}) == set()  # 25.4 m: 1.7 s


def test_time_to_collision_counts_a_car_closing_sideways():
    ego = _vehicle(0.0, 0.0, 25.0)
    yaw = -math.asin(1.5 / 20.0)  # 1.5 m/s toward the ego's lane
    cutting_in = _vehicle(8.0, 3.0, 20.0, yaw=yaw)
    # Level along after (8 - 4.6) / (25 - 19.94) s, across after (3 - 2.2) / 1.5 s.
    assert time_to_collision(ego, cutting_in) == pytest.approx(3.4 / (25 - 20 * math.cos(yaw)))
    assert near_conflicts({1: ego, 2: cutting_in}) == {(1, 2)}
    staying = _vehicle(8.0, 3.0, 20.0)
    assert time_to_collision(ego, staying) == math.inf
    assert near_conflicts({1: ego, 2: staying}) == set()


def test_the_simulator_runs_seer_in_the_loop_and_draws_it(model, tmp_path):
    video = tmp_path / "online.mp4"
    summary = run(
        {
            "scene_name": "highway", "duration": 8.0, "predict": str(model),
            "skeleton": True, "video": str(video), "frame": str(tmp_path / "last.png"),
            "progress": False,
        }
    )  # fmt: skip
    online = summary["online"]
    assert video.stat().st_size > 10_000 and (tmp_path / "last.png").exists()
    assert online["paths_scored"] > 100 and online["ade_m"] is not None
    assert online["lane_keep_hours"] > 0
    json.dumps(summary)  # the CLI prints it
    with pytest.raises(RunConfigError, match="predict=.*nowhere.pt"):
        run({"scene_name": "highway", "duration": 1.0, "predict": str(tmp_path / "nowhere.pt")})


@pytest.mark.parametrize("notice", ["decision", "body"])
def test_drivers_see_a_lane_change_at_the_decision_or_once_its_body_is_in_their_lane(notice):
    from maya_mj.traffic.planner import PlannerConfig

    cfg = SimConfig(seed=3, planner=PlannerConfig(lane_change_notice=notice))
    sim = Simulation(build_highway(HighwayConfig()), cfg)
    changer = sim.place_vehicle("east_1", 500.0, 25.0)
    assert sim.planner.force_lane_change(changer, -1, sim.time)  # into east_0

    def on_target():
        occupancy = sim.planner.occupancy(list(sim.agents.values()))
        return any(other is changer for _, other in occupancy.get("east_0", ()))

    assert on_target() == (notice == "decision")
    while abs(changer.d) > 0.5 * (changer.lane.width + changer.params.chassis.width) - 0.2:
        sim.step()
    assert on_target()
    with pytest.raises(ValueError, match="lane_change_notice='mind'"):
        PlannerConfig(lane_change_notice="mind")


def test_stress_traffic_cuts_in_and_counts_the_risk_of_it(model):
    from maya_mj.bridge.online import StressTraffic, run_episode

    stress = StressTraffic(cut_ins_per_minute=60.0)
    summary = run_episode(model, "highway", seed=0, seconds=60.0, stress=stress)
    assert summary["cut_ins"] > 3, summary
    assert summary["near_conflicts"] >= summary["near_conflicts_warned"] >= 0
    assert summary["warnings"] >= summary["warnings_confirmed"]
    assert len(summary["warning_leads_s"]) == summary["near_conflicts_warned"]


@pytest.mark.parametrize("name", ["cut_in", "merge"])
def test_the_scripted_conflicts_come_to_a_near_conflict(name):
    """The scripts make real conflicts (drivers see a lane change once it is under way):
    the ego and its partner come within the near-conflict time to collision."""
    from maya_mj.bridge.online import SCRIPTS, build_scripted

    scenario, sim = build_scripted(name)
    state: dict = {}
    met = False
    while sim.time < scenario.duration and not met:
        SCRIPTS[name](sim, state)
        sim.step()
        partner = state.get("partner")
        if partner is not None and sim.ego is not None and partner.slot in sim.agents:
            met = bool(near_conflicts({1: sim.ego, 2: partner}))
    assert met


@pytest.mark.parametrize("bad", ["episodes=ten", "cut_ins=-1", "confirm=0", "seconds=abc"])
def test_the_evaluation_cli_names_a_bad_option(bad, capsys):
    from maya_mj.bridge.online import main

    assert main(["model=m.pt", bad]) == 2
    assert f"error: {bad.split('=')[0]}=" in capsys.readouterr().err


def test_inside_a_junction_a_vehicle_is_placed_by_geometry_not_by_its_route():
    """Connectors from one lane overlap; which one a driver takes is their plan. Where a
    turning vehicle is still inside the straight connector and heads along it, perception
    places it there."""
    from maya_mj.world.lanes import LaneKind, Turn
    from maya_mj.world.urban import UrbanConfig, build_urban

    sim = Simulation(build_urban(UrbanConfig()), SimConfig(seed=1))
    checked = 0
    for at_readout in sim.steps(40.0):
        if not at_readout:
            continue
        frames = sim.readout()
        seen = perceive(frames, sim.map)
        for f in frames:
            lane = sim.map.lanes[f.lane_id]
            if lane.kind != LaneKind.CONNECTOR or lane.turn == Turn.STRAIGHT:
                continue
            siblings = {k for p in lane.predecessors for k in sim.map.lanes[p].successors}
            straight = [
                sim.map.lanes[k] for k in siblings if sim.map.lanes[k].turn == Turn.STRAIGHT
            ]
            if not straight:
                continue
            s, d = straight[0].local_coordinates(np.array([f.x, f.y]))
            along = abs(math.remainder(f.yaw - float(straight[0].heading_at(s)), 2 * math.pi))
            if abs(d) <= 0.5 * straight[0].width and along < 0.05:
                assert seen[f.uid].lane.id == straight[0].id
                assert seen[f.uid].offset == pytest.approx(float(d))
                checked += 1
    assert checked > 0, "the drive passes turning vehicles still inside the straight connector"
