"""The planner scoring suite: the basic planner's baseline is clean, the scripted events
happen, and a bad planner scores worse."""

from __future__ import annotations

import json

import pytest

from maya_mj.score import SUITE, load_planner, main, run_scenario, score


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

    merge = next(s for s in SUITE if s.name == "merge")
    row = run_scenario(merge, brake)
    assert row["progress_m"] < 0.2 * baseline["merge"]["progress_m"]
    assert not row["route_completed"]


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
