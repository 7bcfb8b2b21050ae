"""The test-track figures a vehicle engineer would check first, for each vehicle type."""

from __future__ import annotations

import pytest
from conftest import figures


def test_car_accelerates_from_0_to_100_kmh_in_4_to_9_s():
    assert 4.0 <= figures("car", "accel")["t_0_100_kmh_s"] <= 9.0


def test_car_stops_from_100_kmh_in_36_to_42_m():
    # Car and Driver's 100-0 km/h figures for mid-size sedans on summer tyres.
    assert 36.0 <= figures("car", "brake")["stopping_distance_m"] <= 42.0


def test_car_holds_0_85_to_0_95_g_on_the_skidpad():
    skidpad = figures("car", "skidpad")
    assert 0.85 <= skidpad["peak_lateral_accel_g"] <= 0.95
    assert skidpad["limit"] == "grip"


def test_suv_is_a_little_slower_than_the_car_with_a_lower_lateral_limit():
    car_time = figures("car", "accel")["t_0_100_kmh_s"]
    suv_time = figures("suv", "accel")["t_0_100_kmh_s"]
    assert car_time < suv_time < car_time + 3.0
    assert (
        figures("suv", "skidpad")["peak_lateral_accel_g"]
        < figures("car", "skidpad")["peak_lateral_accel_g"]
    )


def test_truck_reaches_80_kmh_in_15_to_40_s_and_stops_longer_than_the_car():
    assert 15.0 <= figures("truck", "accel")["t_0_80_kmh_s"] <= 40.0
    assert (
        figures("truck", "brake")["stopping_distance_m"]
        > figures("car", "brake")["stopping_distance_m"] + 5.0
    )


@pytest.mark.parametrize("vehicle", ["car", "suv", "truck"])
def test_top_speeds_are_plausible(vehicle):
    low, high = {"car": (200, 260), "suv": (180, 230), "truck": (90, 120)}[vehicle]
    assert low <= figures(vehicle, "accel")["top_speed_kmh"] <= high


def test_lower_traction_lengthens_braking_and_lowers_lateral_grip():
    dry, slick = figures("car", "brake"), figures("car", "brake", traction=0.3)
    assert slick["stopping_distance_m"] > 1.3 * dry["stopping_distance_m"]
    dry_pad, slick_pad = figures("car", "skidpad"), figures("car", "skidpad", traction=0.3)
    assert slick_pad["peak_lateral_accel_g"] < 0.8 * dry_pad["peak_lateral_accel_g"]


@pytest.mark.parametrize("vehicle", ["car", "suv", "truck"])
def test_gearbox_reaches_sixth_and_rpm_stays_between_idle_and_redline(vehicle):
    from maya_mj.vehicle.params import load_vehicle

    p = load_vehicle(vehicle).powertrain
    accel = figures(vehicle, "accel")
    assert accel["max_gear"] == 6
    assert accel["min_rpm_moving"] >= p.idle_rpm
    assert accel["max_rpm"] <= p.redline_rpm


def test_traction_control_keeps_forward_slip_near_its_limit_at_full_throttle():
    # The car is traction-limited at launch; the limit is forward_slip_limit = 0.1.
    assert 0.08 <= figures("car", "accel")["launch_mean_forward_slip"] <= 0.12


def test_a_step_near_the_limit_settles_to_an_understeering_yaw_rate():
    step = figures("car", "limit_step_steer")
    # Neutral steer would give v / L = 22.2 / 2.85 = 7.8 1/s; a road car understeers.
    assert 3.0 < step["yaw_rate_gain_1_s"] < 7.8
    assert step["rise_time_s"] < 0.5
    assert step["overshoot_pct"] < 40.0


def test_handbrake_turn_slides_the_rear_out():
    turn = figures("car", "handbrake_turn")
    assert turn["max_rear_slip_angle_deg"] > 10.0
    assert turn["heading_change_deg"] > 45.0


def test_coasting_loses_speed_to_drag_rolling_and_engine_braking():
    assert 5.0 < figures("car", "coast")["speed_lost_kmh"] < 30.0
