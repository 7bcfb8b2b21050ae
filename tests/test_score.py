"""The planner scoring suite: the basic planner's baseline is clean, the scripted events
happen, and a bad planner scores worse."""

from __future__ import annotations

import json

import pytest

from maya_mj.bridge.score import SUITE, load_planner, main, run_scenario, score


@pytest.fixture(scope="module")
def baseline():
    return {row["scenario"]: row for row in score("basic")}


def test_the_basic_planner_drives_every_scenario_cleanly(baseline):
    assert set(baseline) == {s.name for s in SUITE}
    for row in baseline.values():
        assert row["collisions"] == 0 and row["red_light_violations"] == 0, row
        assert row["route_completed"] and row["scripted_event"], row
        assert row["off_road_s"] == 0.0 and row["progress_m"] > 50.0, row
        assert 0.0 < row["rms_jerk"] < 10.0


def test_a_planner_that_only_brakes_scores_worse(baseline):
    def brake(observation, info):
        assert {"ego", "vehicles", "map"} <= set(observation)
        return {"brake": 1.0}

    for name in ("merge", "cut_in"):  # the cut-in's goal is the lane it starts on: distance
        row = run_scenario(next(s for s in SUITE if s.name == name), brake)
        assert row["progress_m"] < 0.3 * baseline[name]["progress_m"]
        assert not row["route_completed"], name


def test_a_planners_controls_are_checked_by_name():
    cut_in = next(s for s in SUITE if s.name == "cut_in")
    for returned, why in (
        ({"throttle": 5.0}, r"control.throttle=5.0 is outside \[-1.0, 1.0\]"),
        ({"brake": float("nan")}, "control.brake=nan is not a finite number"),
        ({"horn": 1.0}, r"unknown fields \['horn'\]"),
        (None, "not a dict of their fields"),
    ):
        with pytest.raises(ValueError, match=f"scenario cut_in at t=0.00 s: .*{why}"):
            run_scenario(cut_in, lambda observation, info, r=returned: r)


def test_planners_are_named_as_module_function(tmp_path, capsys):
    assert load_planner("basic") is None
    assert callable(load_planner("examples.score_planners:hold_lane"))
    for bad in ("nope", "json:no_such_function", "no.such.module:f"):
        with pytest.raises(ValueError, match="planner="):
            load_planner(bad)
    out = tmp_path / "score.json"
    assert (
        main(["planner=examples.score_planners:hold_lane", "scenarios=cut_in", f"out={out}"]) == 0
    )
    saved = json.loads(out.read_text())
    assert saved["planner"].endswith("hold_lane") and saved["scenarios"][0]["scenario"] == "cut_in"
    assert main(["scenarios=nowhere"]) == 2


def _lane_keeper(**options):
    """The example client's controller, called in process on the vehicle stream's frame."""
    from examples.lane_keeping_client import LaneKeeper
    from maya_mj.io.streams import vehicles_message

    keeper = LaneKeeper(**options)
    return lambda observation, info: keeper.controls(vehicles_message(info["sim"]))


def test_the_cut_in_is_a_collision_for_a_planner_blind_to_traffic(baseline):
    blind = _lane_keeper(target_speed=25.0, speed_gain=0.5)
    row = run_scenario(next(s for s in SUITE if s.name == "cut_in"), blind)
    assert row["scripted_event"] and row["collisions"] >= 1
    assert baseline["cut_in"]["collisions"] == 0


def test_a_client_on_the_control_port_scores_as_the_same_planner_in_process():
    """Lockstep: the outside process (the example lane keeper, unchanged) gets every
    frame and the simulation waits for its answer, so its row is the in-process row."""
    import threading

    from examples.lane_keeping_client import drive
    from maya_mj.io.lockstep import LockstepPlanner

    cut_in = next(s for s in SUITE if s.name == "cut_in")
    expected = run_scenario(cut_in, _lane_keeper())  # drive()'s own settings
    with LockstepPlanner("tcp://127.0.0.1:0", "tcp://127.0.0.1:0") as remote:
        ports = remote.urls
        client = threading.Thread(
            target=drive, args=(ports["log_port"], ports["control_port"]), daemon=True
        )
        client.start()
        row = run_scenario(cut_in, remote)
        assert remote.frames_sent == round(cut_in.duration / 0.05)
    client.join(timeout=15)
    assert not client.is_alive(), "the client saw the stream end"
    assert row == expected


def test_an_outside_planner_that_never_connects_or_answers_is_an_error_naming_the_port():
    import socket

    from maya_mj.io.lockstep import LockstepPlanner, RemotePlannerError

    with pytest.raises(ValueError, match="planner=port needs log_port"):
        load_planner("port", {"control_port": "tcp://127.0.0.1:0"})
    with pytest.raises(ValueError, match="tcp://"):
        LockstepPlanner("shm://x", "tcp://127.0.0.1:0")
    cut_in = next(s for s in SUITE if s.name == "cut_in")
    lone = LockstepPlanner("tcp://127.0.0.1:0", "tcp://127.0.0.1:0", connect_timeout=0.3)
    with lone, pytest.raises(RemotePlannerError, match="no planner connected"):
        run_scenario(cut_in, lone)
    silent = LockstepPlanner("tcp://127.0.0.1:0", "tcp://127.0.0.1:0", reply_timeout=0.3)
    ports = silent.urls
    sockets = [
        socket.create_connection(("127.0.0.1", int(ports[k].rsplit(":", 1)[1])))
        for k in ("log_port", "control_port")
    ]
    try:
        with pytest.raises(RemotePlannerError, match="did not answer"):
            run_scenario(cut_in, silent)
    finally:
        silent.close()
        for s in sockets:
            s.close()
