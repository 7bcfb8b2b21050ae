"""Online prediction in the loop: detection latency, predicted paths, risk zones, the CLI."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from seer_data import tiny_dataset
from test_seer import compose_train

from maya_mj.online import (
    OnlineConfig,
    OnlineMetrics,
    bumper_gap,
    near_conflicts,
    predict_path,
    risk_zones,
)
from maya_mj.runner import RunConfigError, run
from maya_mj.sim import SimConfig, Simulation
from maya_mj.traffic.intents import Intent
from maya_mj.world.highway import HighwayConfig, build_highway

LK, LCL, LCR = int(Intent.LANE_KEEP), int(Intent.CHANGE_LANE_LEFT), int(Intent.CHANGE_LANE_RIGHT)


def _vehicle(x, y, speed, yaw=0.0, change=None):
    return SimpleNamespace(
        x=x, y=y, yaw=yaw, speed=speed, length=4.6, lane_change=change,
        params=SimpleNamespace(chassis=SimpleNamespace(width=1.9)),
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
    keep = predict_path(agent, LK, sim, cfg)
    left = predict_path(agent, LCL, sim, cfg)
    faster = predict_path(agent, int(Intent.ACCELERATE), sim, cfg)
    slower = predict_path(agent, int(Intent.DECELERATE), sim, cfg)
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
    assert bumper_gap(a, beside[2]) == math.inf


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
