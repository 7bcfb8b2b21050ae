"""Physics properties of the vehicle model: holding still, determinism, finiteness, bumps."""

from __future__ import annotations

import numpy as np
import pytest

from maya_mj.vehicle.fleet import PhysicsDiverged
from maya_mj.vehicle.params import DrivingConditions, load_vehicle
from maya_mj.vehicle.testdrive import endurance, park
from maya_mj.vehicle.track import track_fleet


def test_parked_car_creeps_less_than_a_centimetre_in_a_minute(car):
    result, _ = park(car, DrivingConditions(), grade=0.0, seconds=60.0)
    assert result["creep_m"] < 0.01


@pytest.mark.parametrize("vehicle", ["car", "suv", "truck"])
def test_hand_brake_holds_on_a_five_percent_slope(vehicle):
    result, _ = park(load_vehicle(vehicle), DrivingConditions(), grade=0.05, seconds=60.0)
    assert result["creep_m"] < 0.01


def test_without_the_hand_brake_a_car_rolls_down_the_slope(car):
    fleet = track_fleet([("car", car)], grade=0.05)
    x0 = fleet.readout(0).position[0]
    fleet.step(2000)  # 10 s
    r = fleet.readout(0)
    assert r.position[0] < x0 - 1.0, "a 5 % slope must move an unbraked car"


def test_the_car_rests_on_its_springs_at_the_configured_ride_height(car):
    fleet = track_fleet([("car", car)])
    fleet.step(400)
    r = fleet.readout(0)
    assert r.position[2] == pytest.approx(car.chassis.com_height, abs=0.01)
    assert sum(r.normal_force) == pytest.approx(car.chassis.mass * 9.81, rel=0.01)


def test_same_inputs_give_a_bit_identical_trajectory(car):
    a, _ = endurance(car, DrivingConditions(), seconds=20.0)
    b, _ = endurance(car, DrivingConditions(), seconds=20.0)
    assert a == b

    def trajectory() -> np.ndarray:
        fleet = track_fleet([("car", car)])
        fleet.set_controls(0, throttle=0.7, steering=0.2)
        rows = []
        for _ in range(200):
            fleet.step(5)
            rows.append(fleet.data.qpos.copy())
        return np.array(rows)

    assert np.array_equal(trajectory(), trajectory())


def test_nothing_goes_nan_over_a_ten_minute_drive(car):
    result, _ = endurance(car, DrivingConditions(), seconds=600.0)
    assert result["finite"]
    assert result["distance_m"] > 1000.0


def test_a_diverged_vehicle_stops_the_fleet_by_name_instead_of_a_silent_reset(car):
    """MuJoCo resets all of mjData on a NaN or huge acceleration and steps on: every vehicle
    would carry on from its initial pose as if nothing had happened."""
    fleet = track_fleet([("calm", car), ("wild", car)])
    fleet.place(0, 0.0, 0.0, 0.0, speed=5.0)
    fleet.place(1, 0.0, 10.0, 0.0, speed=5.0)
    fleet.step(200)
    placed = fleet.readout("calm").position[0]
    a = fleet.dof_adr[1]
    fleet.data.qvel[a + 3 : a + 6] = 1e9  # spun beyond anything a force could do
    with pytest.raises(PhysicsDiverged, match=r"t=1\.000 s: vehicle 'wild'.*acceleration"):
        fleet.step(10)
    assert fleet.readout("calm").position[0] < placed - 1.0  # what was reset without the error
    fleet.reset()
    fleet.step(10)  # usable again after a reset


@pytest.mark.parametrize("vehicle", ["car", "truck"])
def test_a_vehicle_on_its_roof_lies_on_the_test_track_instead_of_falling_through(vehicle):
    """The suspension rays carry an upright vehicle; one rolled over (the endurance drive
    tips a laden truck) rests on the pad on its body."""
    fleet = track_fleet([("v", load_vehicle(vehicle))])
    a = fleet.model.jnt_qposadr[fleet.model.body_jntadr[fleet.body_id[0]]]
    fleet.data.qpos[a + 2] = 3.0
    fleet.data.qpos[a + 3 : a + 7] = [0.0, 1.0, 0.0, 0.0]  # upside down
    fleet.step(600)  # 3 s
    assert 0.0 < fleet.data.qpos[a + 2] < 3.0 and abs(fleet.data.qvel[a + 2]) < 0.05


def test_a_bump_compresses_the_suspension_and_the_car_drives_over_it(car):
    fleet = track_fleet([("car", car)], bumps=[(20.0, 0.06, 0.5)])
    fleet.place(0, 0.0, 0.0, 0.0, speed=8.0)
    front_load = []
    for _ in range(800):  # 4 s
        fleet.set_controls(0, throttle=0.2)
        fleet.step()
        front_load.append(fleet.telemetry.normal_force[0, 0])
    r = fleet.readout(0)
    static = car.chassis.mass * 9.81 / 4
    assert max(front_load) > 1.3 * static, "the bump must load the front suspension"
    assert r.position[0] > 25.0 and all(np.isfinite(r.position))


def test_mixed_fleet_steps_all_vehicle_types_together():
    types = [load_vehicle(t) for t in ("car", "suv", "truck")]
    fleet = track_fleet([(f"v{i}", p) for i, p in enumerate(types)])
    for i in range(3):
        fleet.set_controls(i, throttle=0.5)
    fleet.step(1000)
    speeds = [fleet.readout(i).speed for i in range(3)]
    assert all(s > 3.0 for s in speeds)
    assert speeds[2] < speeds[0], "the truck accelerates slowest"


def test_a_wheel_pushed_below_the_road_meets_its_bump_stop_instead_of_falling_through(car):
    fleet = track_fleet([("car", car)])
    # Put the car so low that its suspension tops are 0.1 m below the road surface.
    fleet.place(0, 0.0, 0.0, 0.0, z=-0.1 - car.suspension_top())
    fleet.step(1)
    assert all(n > 5 * car.chassis.mass * 9.81 / 4 for n in fleet.telemetry.normal_force[0])
    fleet.step(20)
    assert fleet.readout(0).velocity[2] > 1.0, "the bump stop must push the car back up"


def test_an_airborne_car_has_no_wheel_contact_and_no_load(car):
    fleet = track_fleet([("car", car)])
    fleet.place(0, 0.0, 0.0, 0.0, z=car.chassis.com_height + 2.0)  # airborne
    fleet.step(1)
    assert not fleet.telemetry.contact[0].any()
    assert np.all(fleet.telemetry.normal_force[0] == 0.0)


@pytest.mark.parametrize("vehicle", ["car", "truck"])
def test_a_three_metre_drop_lands_on_the_bump_stops_without_bouncing(vehicle):
    params = load_vehicle(vehicle)
    fleet = track_fleet([(vehicle, params)])
    fleet.place(0, 0.0, 0.0, 0.0, z=params.chassis.com_height + 3.0)
    dof = fleet.dof_adr[0] + 2
    vertical = []
    for _ in range(600):  # 3 s
        fleet.step(1)
        vertical.append(fleet.data.qvel[dof])
    impact = int(np.argmin(vertical))
    assert vertical[impact] < -7.0, "it must have fallen about 3 m"
    assert max(vertical[impact:]) < 0.2 * -vertical[impact], "the bump stop is damped"
    r = fleet.readout(0)
    assert r.position[2] == pytest.approx(params.chassis.com_height, abs=0.02)
