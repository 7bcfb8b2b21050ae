"""The standard handling tests (maya_mj.vehicle.handling) against published ranges for
road vehicles: each vehicle type understeers as its class does, responds to a step in time,
and the laden truck tips over where laden trucks do, reported as a tip-over."""

from __future__ import annotations

import math

import pytest
from conftest import figures
from omegaconf import OmegaConf

from maya_mj.paths import CONF_DIR
from maya_mj.vehicle.handling import lane_change_course, steady_circle
from maya_mj.vehicle.params import DrivingConditions, load_vehicle, vehicle_params


@pytest.mark.parametrize(
    ("vehicle", "low", "high"), [("car", 2.0, 4.0), ("suv", 3.0, 5.0), ("truck", 5.0, 10.0)]
)
def test_each_type_understeers_as_its_class_does_on_the_iso_4138_circle(vehicle, low, high):
    circle = figures(vehicle, "steady_circle")
    assert low <= circle["understeer_gradient_deg_per_g"] <= high
    # The curve the gradient is fitted to rises with the lateral acceleration.
    angles = [point["steer_angle_deg"] for point in circle["points"]]
    assert angles == sorted(angles) and len(angles) >= 8


def test_the_car_has_a_road_cars_characteristic_speed_and_roll():
    circle = figures("car", "steady_circle")
    assert 65.0 <= circle["characteristic_speed_kmh"] <= 100.0
    assert 2.5 <= circle["roll_gradient_deg_per_g"] <= 5.0
    assert circle["limit"] == "grip" and 0.8 <= circle["max_lateral_accel_g"] <= 0.95


def test_the_car_answers_an_iso_7401_step_with_a_damped_overshoot():
    step = figures("car", "step_steer")
    assert step["steady_lateral_accel_ms2"] == pytest.approx(4.0, abs=0.1)
    assert 5.0 <= step["overshoot_pct"] <= 20.0
    # Published cars answer in 0.2-0.3 s; ours in 0.205 s (one 5 ms sample of margin below
    # 0.2 is left for another CPU's rounding).
    assert 0.195 <= step["yaw_rate_response_time_s"] <= 0.3
    assert step["yaw_rate_response_time_s"] < step["yaw_rate_peak_time_s"] < 0.6
    # Understeer: below the neutral car's yaw-rate gain v / L.
    assert step["yaw_rate_gain_1_s"] < (80 / 3.6) / load_vehicle("car").geometry.wheelbase


def test_the_laden_truck_tips_over_between_0_35_and_0_5_g_and_says_so():
    tip = figures("truck", "tip_over")
    assert tip["outcome"] == "tip_over"
    assert 0.35 <= tip["lift_lateral_accel_g"] <= 0.5
    assert tip["lift_lateral_accel_g"] < tip["static_stability_factor"]
    # The car slides long before its wheels would lift.
    car = figures("car", "tip_over")
    assert car["outcome"] == "slide" and car["lift_lateral_accel_g"] is None


def test_the_empty_truck_slides_where_the_laden_one_tips():
    empty = steady_circle(load_vehicle("truck_empty"), DrivingConditions())[0]
    assert empty["limit"] == "grip"
    assert empty["max_lateral_accel_g"] > figures("truck", "steady_circle")["max_lateral_accel_g"]
    assert figures("truck", "steady_circle")["limit"] == "tip_over"


def test_sine_with_dwell_finds_the_amplitude_where_a_car_without_stability_control_spins():
    swd = figures("car", "sine_with_dwell")
    runs = swd["runs"]
    assert {r["multiple"] for r in runs} == {1.5 + 0.5 * k for k in range(11)}
    # Stable at small amplitudes: the yaw rate dies out after the steering stops.
    assert all(r["ratio_1_0_s"] < 0.35 for r in runs if r["multiple"] <= 3.0)
    # Responsive: it moves more than the 1.83 m sideways that the standard asks for.
    assert swd["min_lateral_displacement_m"] >= 1.83
    # Without stability control the rear lets go at the largest amplitudes, as the standard
    # was written to catch.
    assert swd["max_yaw_rate_ratio_1_0_s"] > 0.35 and not swd["passed"]


def test_the_double_lane_change_course_follows_iso_3888_2():
    entry, side, exit_ = lane_change_course(1.85)
    assert entry[:2] == (0.0, 12.0) and side[:2] == (25.5, 36.5) and exit_[:2] == (49.0, 61.0)
    assert entry[3] - entry[2] == pytest.approx(1.1 * 1.85 + 0.25)
    assert side[3] - side[2] == pytest.approx(1.85 + 1.0)
    assert side[2] - entry[3] == pytest.approx(1.0)  # the side lane's offset
    assert exit_[3] - exit_[2] == pytest.approx(3.0)  # 1.3 W + 0.25, at least 3 m
    assert exit_[2] == entry[2]


def test_the_car_runs_the_double_lane_change_at_a_plausible_entry_speed():
    assert 50.0 <= figures("car", "double_lane_change")["max_entry_speed_kmh"] <= 90.0


def _car(**overrides) -> object:
    cfg = OmegaConf.merge(
        OmegaConf.load(CONF_DIR / "vehicle" / "car.yaml"),
        OmegaConf.from_dotlist([f"{k}={v}" for k, v in overrides.items()]),
    )
    return vehicle_params(cfg)


def test_the_paper_s_unity_tyres_remain_an_option_and_handle_near_neutral():
    unity = steady_circle(_car(**{"tire.model": "unity", "steering.compliance": 0.0}),
                          DrivingConditions())[0]  # fmt: skip
    assert abs(unity["understeer_gradient_deg_per_g"]) < 1.0
    assert figures("car", "steady_circle")["understeer_gradient_deg_per_g"] > 2.0


def test_anti_roll_bars_and_roll_centres_lower_the_roll_gradient():
    bare = _car(**{f"suspension.{k}": 0.0 for k in (
        "roll_stiffness_front", "roll_stiffness_rear", "roll_centre_front", "roll_centre_rear"
    )})  # fmt: skip
    rolled = steady_circle(bare, DrivingConditions())[0]["roll_gradient_deg_per_g"]
    assert rolled > 1.5 * figures("car", "steady_circle")["roll_gradient_deg_per_g"]


def test_steering_compliance_adds_understeer_and_the_controller_knows_it():
    stiff = _car(**{"steering.compliance": 0.0})
    assert stiff.linear_understeer() < load_vehicle("car").linear_understeer()
    gradient = steady_circle(stiff, DrivingConditions())[0]["understeer_gradient_deg_per_g"]
    assert gradient < figures("car", "steady_circle")["understeer_gradient_deg_per_g"] - 1.0
    # The bicycle model's estimate that the controller feeds forward is near the measure.
    estimate = math.degrees(load_vehicle("car").linear_understeer()) * 9.81
    assert estimate == pytest.approx(
        figures("car", "steady_circle")["understeer_gradient_deg_per_g"], abs=0.8
    )


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("tire.model", "pacejka", "tire.model='pacejka' must be one of"),
        ("tire.front.p_ey1", 1.5, "tire.front.p_ey1=1.5 must be at most 0.9"),
        ("tire.rear.p_ky1", -3, "tire.rear.p_ky1=-3.0 must be positive"),
        ("suspension.roll_stiffness_front", -1, "suspension.roll_stiffness_front=-1.0"),
        ("steering.compliance", -1e-4, "steering.compliance=-0.0001 must not be negative"),
    ],
)
def test_a_bad_handling_parameter_is_named(key, value, message):
    from maya_mj.vehicle.params import VehicleConfigError

    with pytest.raises(VehicleConfigError, match=message.replace("(", r"\(").replace(".", r"\.")):
        _car(**{key: value})


def test_the_report_marks_each_figure_against_its_published_range():
    from maya_mj.vehicle.handling_report import ROWS, table

    results = {"car": {m: {} for m, _, _ in ROWS}}
    results["car"]["brake"] = {"stopping_distance_m": 44.0}
    results["car"]["steady_circle"] = {"understeer_gradient_deg_per_g": 2.5, "limit": "grip"}
    text = table(results)
    assert "| 100-0 km/h, m | 44.0 ✗ (36-42) |" in text
    assert "| understeer gradient, deg/g | 2.50 ✓ (2-4) |" in text
    assert "| what ends it | grip |" in text and "| top speed, km/h | - |" in text


@pytest.mark.parametrize("shape", [(1.35, -0.5), (1.65, 0.4), (1.9, 0.9), (1.2, -2.0)])
def test_the_kernels_tabulated_tyre_curve_is_the_magic_formula(shape):
    """The force kernels interpolate a table of the pure-slip curve instead of evaluating it:
    over the slips the kernels allow, for the fleet's own shapes and the range yaml may give,
    the lateral force stays within 1e-5 of the peak of Pacejka's formula at the same load."""
    import numpy as np

    from maya_mj.vehicle.dynamics import MAX_TRANSIENT_SLIP, make_vehicle_step, pure_slip_curve
    from maya_mj.vehicle.fleet import pack_params, pack_tyre_curves

    car = load_vehicle("car")
    car.tire.front.p_cy1, car.tire.front.p_ey1 = shape
    p, curves = pack_params([car]), pack_tyre_curves([car])
    kernels = make_vehicle_step(np)
    tyre = car.tire.front
    slips = np.linspace(-MAX_TRANSIENT_SLIP, MAX_TRANSIENT_SLIP, 4001)
    for load in (0.4 * tyre.nominal_load, tyre.nominal_load, 1.8 * tyre.nominal_load):
        peak = tyre.friction(load)[1] * load
        b = tyre.cornering_stiffness(load) / (tyre.p_cy1 * peak)
        expected = peak * pure_slip_curve(b * slips, *shape)
        got = np.array(
            [kernels.magic_formula(0.0, s, load, p, curves, 0, 0, 1.0)[1] for s in slips]
        )
        assert np.abs(got - expected).max() < 1e-5 * peak, shape
        # The longitudinal curve of a rear wheel: its own row of the table.
        rear = car.tire.rear
        peak_x = rear.friction(load)[0] * load
        b_x = rear.p_kx1 * load / (rear.p_cx1 * peak_x)
        expected_x = peak_x * pure_slip_curve(b_x * slips, rear.p_cx1, rear.p_ex1)
        got_x = np.array(
            [kernels.magic_formula(s, 0.0, load, p, curves, 0, 2, 1.0)[0] for s in slips]
        )
        assert np.abs(got_x - expected_x).max() < 1e-5 * peak_x
