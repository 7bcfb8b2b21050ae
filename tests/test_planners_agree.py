"""The CPU and MJX planners plan alike in the same situations: vehicles placed by hand, the
same drivers, one planning tick on each backend (:mod:`planner_pairs`). Each situation is a
rule: on the highway car following, MOBIL's overtake, the merge and its stop at the lane's
end, the way to the exit; in the town the lights, the left turn's wait, a crossing
connector, the change into the lane of a turn and the gap it needs, forks, and how far
ahead a light counts."""

from __future__ import annotations

import pytest

pytest.importorskip("jax")
pytest.importorskip("mujoco.mjx")

from planner_pairs import DRIVER, cpu_plan, mjx_plan  # noqa: E402

from maya_mj.traffic.intents import Intent  # noqa: E402
from maya_mj.world.highway import HighwayConfig, build_highway  # noqa: E402
from maya_mj.world.urban import UrbanConfig, build_urban  # noqa: E402

TOWN = build_urban(UrbanConfig())
LONG_TOWN = build_urban(UrbanConfig(block_length=400.0, approach_length=400.0))
HIGHWAY = build_highway(HighwayConfig())
FAR_AWAY = {"lane": "v1_s2_1", "s": 60.0, "speed": 5.0, "turn": "straight", "uid": 7}
ONCOMING = {"lane": "west_1", "s": 500.0, "speed": 30.0, "uid": 7}  # the highway's far away


def before(hd_map, lane: str, metres: float) -> float:
    return hd_map.lanes[lane].length - metres


# (name, map, vehicles, t): the eastbound approach's light is green over 0-22 s, yellow to
# 25.5 s and red to 55 s.
SITUATIONS = [
    ("red light 25 m ahead", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 25), "speed": 10.0, "turn": "straight"}],
     40.0),
    ("green light 25 m ahead", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 25), "speed": 10.0, "turn": "straight"}],
     10.0),
    ("yellow, 8 m before the line, turning left", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 8), "speed": 10.0, "turn": "left"}], 23.0),
    ("yellow, 8 m before the line, straight on", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 8), "speed": 10.0, "turn": "straight"}],
     23.0),
    ("left turn, oncoming car due in 1.5 s", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 20), "speed": 6.0, "turn": "left"},
      {"lane": "h0_w1_1", "s": before(TOWN, "h0_w1_1", 15), "speed": 10.0, "turn": "straight",
       "uid": 3}], 10.0),
    ("left turn, oncoming car 11 s away", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 20), "speed": 6.0, "turn": "left"},
      {"lane": "h0_w1_1", "s": before(TOWN, "h0_w1_1", 110), "speed": 10.0,
       "turn": "straight", "uid": 3}], 10.0),
    ("a crossing connector taken", TOWN,
     [{"lane": "h0_e0_1", "s": before(TOWN, "h0_e0_1", 20), "speed": 8.0, "turn": "straight"},
      {"lane": "v0_n0_1>v0_n1_1", "s": 12.0, "speed": 5.0, "turn": "straight", "uid": 3}], 5.0),
    ("bound right in the left lane, the right lane free", TOWN,
     [{"lane": "h0_e0_1", "s": 30.0, "speed": 10.0, "turn": "right"}], 10.0),
    ("bound right in the left lane, a car exactly abreast", TOWN,
     [{"lane": "h0_e0_1", "s": 30.0, "speed": 10.0, "turn": "right"},
      {"lane": "h0_e0_0", "s": 30.0, "speed": 10.0, "turn": "straight", "uid": 1}], 10.0),
    ("bound right, the follower still on the connector behind", TOWN,
     [{"lane": "h0_e1_1", "s": 8.0, "speed": 10.0, "turn": "right"},
      {"lane": "h0_e0_0>h0_e1_0", "s": 25.0, "speed": 12.0, "turn": "straight", "uid": 3}],
     5.0),
    ("on a connector, a car just took the other branch at the next link's end", TOWN,
     [{"lane": "h0_e0_1>h0_e1_1", "s": 29.0, "speed": 10.0, "turn": "straight", "draw": 0.1},
      {"lane": "h0_e1_1>v1_n1_1", "s": 3.0, "speed": 3.0, "turn": "left", "uid": 3}], 5.0),
    ("on a connector, the next link's light red 158 m ahead", TOWN,
     [{"lane": "h0_e0_1>h0_e1_1", "s": 2.0, "speed": 10.0, "turn": "straight"}], 40.0),
    ("a red light 160 m ahead, past the planner's lookahead", LONG_TOWN,
     [{"lane": "h0_e0_1", "s": before(LONG_TOWN, "h0_e0_1", 160), "speed": 13.0,
       "turn": "straight", "uid": 1}], 40.0),
    ("a red light 140 m ahead", LONG_TOWN,
     [{"lane": "h0_e0_1", "s": before(LONG_TOWN, "h0_e0_1", 140), "speed": 13.0,
       "turn": "straight", "uid": 1}], 40.0),
    ("a free carriageway", HIGHWAY,
     [{"lane": "east_1", "s": 300.0, "speed": 25.0, "target_speed": 30.0}], 50.0),
    ("behind a slower car 30 m ahead", HIGHWAY,
     [{"lane": "east_1", "s": 300.0, "speed": 28.0, "target_speed": 30.0, "uid": 1},
      {"lane": "east_1", "s": 330.0, "speed": 22.0, "target_speed": 22.0, "uid": 2}], 50.0),
    ("a slow car close ahead, the lane to the left free", HIGHWAY,
     [{"lane": "east_0", "s": 300.0, "speed": 28.0, "target_speed": 30.0},
      {"lane": "east_0", "s": 330.0, "speed": 18.0, "target_speed": 18.0, "uid": 2}], 50.0),
    ("on the acceleration lane, the carriageway free", HIGHWAY,
     [{"lane": "east_accel", "s": 60.0, "speed": 22.0, "target_speed": 30.0}], 50.0),
    ("at the acceleration lane's end, the carriageway taken", HIGHWAY,
     [{"lane": "east_accel", "s": 175.0, "speed": 0.3, "target_speed": 30.0},
      {"lane": "east_0", "s": 378.0, "speed": 0.0, "target_speed": 30.0, "uid": 2}], 50.0),
    ("bound for the exit beside its lane", HIGHWAY,
     [{"lane": "east_0", "s": 655.0, "speed": 20.0, "target_speed": 30.0, "exiting": True}],
     50.0),
    ("bound for the exit two lanes from it", HIGHWAY,
     [{"lane": "east_1", "s": 560.0, "speed": 24.0, "target_speed": 30.0, "exiting": True}],
     50.0),
]  # fmt: skip


@pytest.mark.parametrize(("hd_map", "vehicles", "t"), [s[1:] for s in SITUATIONS],
                         ids=[s[0] for s in SITUATIONS])  # fmt: skip
def test_both_planners_plan_the_same(hd_map, vehicles, t):
    vehicles = [*vehicles, ONCOMING if hd_map is HIGHWAY else FAR_AWAY]
    assert_same_plans(cpu_plan(hd_map, vehicles, t), mjx_plan(hd_map, vehicles, t))


def assert_same_plans(cpu: list[dict], mjx: list[dict]) -> None:
    """Each vehicle's acceleration to 1e-9, and the same intent, lane, change and hold."""
    for k, (a, b) in enumerate(zip(cpu, mjx, strict=True)):
        assert a["accel"] == pytest.approx(b["accel"], abs=1e-9), (k, a, b)
        assert (a["intent"], a["lane"], a["change"], a["hold"]) == (
            b["intent"], b["lane"], b["change"], b["hold"]
        ), (k, a, b)  # fmt: skip


IIDM_SITUATIONS = [
    ("a leader 40 m ahead near the follower's desired speed", HIGHWAY,
     [{"lane": "east_1", "s": 300.0, "speed": 28.5, "target_speed": 29.0, "uid": 1},
      {"lane": "east_1", "s": 340.0, "speed": 28.5, "target_speed": 28.5, "uid": 2}], 50.0),
    ("a slower car ahead, the lane to the left free", HIGHWAY,
     [{"lane": "east_0", "s": 300.0, "speed": 28.0, "target_speed": 30.0},
      {"lane": "east_0", "s": 370.0, "speed": 24.0, "target_speed": 24.0, "uid": 2}], 50.0),
    ("closing on a queue in town", TOWN,
     [{"lane": "h0_e0_1", "s": 30.0, "speed": 10.0, "turn": "straight"},
      {"lane": "h0_e0_1", "s": 55.0, "speed": 9.0, "turn": "straight", "uid": 3}], 10.0),
]  # fmt: skip


@pytest.mark.parametrize(("hd_map", "vehicles", "t"), [s[1:] for s in IIDM_SITUATIONS],
                         ids=[s[0] for s in IIDM_SITUATIONS])  # fmt: skip
def test_both_planners_plan_the_same_for_drivers_of_the_iidm(hd_map, vehicles, t):
    """The realistic drivers' car following (the improved IDM) reaches both planners: they
    agree with each other, and plan otherwise than plain IDM's drivers."""
    vehicles = [*vehicles, ONCOMING if hd_map is HIGHWAY else FAR_AWAY]
    improved = DRIVER | {"improved_idm": True}
    cpu = cpu_plan(hd_map, vehicles, t, driver=improved)
    assert_same_plans(cpu, mjx_plan(hd_map, vehicles, t, driver=improved))
    plain = cpu_plan(hd_map, vehicles, t)
    assert abs(cpu[0]["accel"] - plain[0]["accel"]) > 0.05


def test_the_situations_exercise_the_rules():
    """The situations are not all alike: the town's rules decide them differently (a test
    of agreement on situations that all plan free driving could not fail)."""
    plans = {
        name: mjx_plan(m, [*v, ONCOMING if m is HIGHWAY else FAR_AWAY], t)[0]
        for name, m, v, t in SITUATIONS
    }
    assert plans["red light 25 m ahead"]["intent"] == Intent.STOP
    assert plans["green light 25 m ahead"]["intent"] != Intent.STOP
    assert plans["yellow, 8 m before the line, turning left"]["intent"] == Intent.STOP
    assert plans["yellow, 8 m before the line, straight on"]["intent"] != Intent.STOP
    assert plans["left turn, oncoming car due in 1.5 s"]["intent"] == Intent.STOP
    assert plans["left turn, oncoming car 11 s away"]["intent"] != Intent.STOP
    assert plans["a crossing connector taken"]["intent"] == Intent.STOP
    assert plans["bound right in the left lane, the right lane free"]["change"] == -1
    assert plans["bound right in the left lane, a car exactly abreast"]["change"] == 0
    fork = plans["on a connector, a car just took the other branch at the next link's end"]
    assert fork["accel"] < 1.2  # behind the car on the other branch
    far, near = (plans[f"a red light {m} m ahead" + x] for m, x in
                 ((160, ", past the planner's lookahead"), (140, "")))  # fmt: skip
    assert near["intent"] == Intent.STOP and far["intent"] != Intent.STOP
    assert plans["behind a slower car 30 m ahead"]["intent"] == Intent.CAR_FOLLOW
    assert plans["a slow car close ahead, the lane to the left free"]["change"] == 1
    assert plans["on the acceleration lane, the carriageway free"]["change"] == 1
    blocked = plans["at the acceleration lane's end, the carriageway taken"]
    assert blocked["hold"] and blocked["intent"] == Intent.STOP
    assert plans["bound for the exit beside its lane"]["lane"] == "east_decel"
    assert plans["bound for the exit two lanes from it"]["change"] == -1
