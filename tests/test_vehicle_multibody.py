"""The vehicle assets drive in stock MuJoCo: loaded from their XML files alone, with
MuJoCo's own contacts, joints and actuators, and nothing of our simulator."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from maya_mj.vehicle.mjcf import asset_path
from maya_mj.vehicle.params import VEHICLE_TYPES, load_vehicle


class Drive:
    def __init__(self, vehicle: str) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(asset_path(vehicle)))
        self.data = mujoco.MjData(self.model)
        self.name = vehicle

    def control(self, **values: float) -> None:
        for key, value in values.items():
            self.data.ctrl[self.model.actuator(f"{self.name}/{key}").id] = value

    def run(self, seconds: float, **values: float) -> None:
        self.control(**values)
        for _ in range(int(round(seconds / self.model.opt.timestep))):
            mujoco.mj_step(self.model, self.data)

    @property
    def yaw(self) -> float:
        w, x, y, z = self.data.qpos[3:7]
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    @property
    def speed(self) -> float:
        vx, vy = self.data.qvel[0], self.data.qvel[1]
        return vx * math.cos(self.yaw) + vy * math.sin(self.yaw)


@pytest.mark.parametrize("vehicle", VEHICLE_TYPES)
def test_an_asset_stands_at_its_ride_height_drives_steers_and_stops(vehicle):
    p = load_vehicle(vehicle)
    car = Drive(vehicle)
    car.run(1.0)
    assert car.data.qpos[2] == pytest.approx(p.chassis.com_height, abs=0.03)
    car.run(5.0, throttle=0.25)
    assert car.speed > 4.0 and abs(car.data.qpos[1]) < 0.1 and abs(car.yaw) < 0.01
    car.run(3.0, throttle=0.05, steering=0.03)  # rad at the road wheels, to the left
    q = car.model.jnt_qposadr
    left = car.data.qpos[q[car.model.joint(f"{vehicle}/steer_fl").id]]
    right = car.data.qpos[q[car.model.joint(f"{vehicle}/steer_fr").id]]
    # The steering yields to the lateral force as its compliance says, both wheels alike.
    assert 0.5 * 0.03 < left <= 0.03 and right == pytest.approx(left, abs=0.002)
    assert car.data.qvel[5] > 0.02  # it turns left
    car.run(8.0, throttle=0.0, steering=0.0, brake=1.0)
    assert abs(car.speed) < 0.1
    assert np.all(np.isfinite(car.data.qpos))


def test_the_anti_roll_bars_are_springs_on_each_axle_s_stroke_difference():
    model = Drive("car").model
    p = load_vehicle("car")
    bar = model.tendon("car/anti_roll_front")
    assert model.tendon_stiffness[bar.id] == pytest.approx(
        p.suspension.roll_stiffness_front / p.geometry.track_front**2, rel=1e-4
    )  # the XML keeps six digits


def test_the_throttle_reverses_and_the_suspension_moves_within_its_travel():
    p = load_vehicle("car")
    car = Drive("car")
    car.run(3.0, throttle=-0.2)
    assert car.speed < -1.0
    travel = [car.model.jnt_range[car.model.joint(f"car/suspension_{w}").id] for w in ("fl", "rr")]
    for low, high in travel:
        assert high - low == pytest.approx(p.suspension.travel)


def _multibody(kind: str):
    p = load_vehicle(kind)
    p.model = "mjcf"
    return p


def test_vehicle_model_mjcf_runs_the_test_track_on_the_multibody_vehicle():
    """``vehicle.model=mjcf``: the same manoeuvres drive MuJoCo's own vehicle, which brakes,
    holds a circle and answers a step as a car does, if not as our slip model's car."""
    from maya_mj.vehicle.multibody_fleet import MultibodyFleet
    from maya_mj.vehicle.params import DrivingConditions
    from maya_mj.vehicle.testdrive import run_maneuver
    from maya_mj.vehicle.track_runs import new_run

    p = _multibody("car")
    assert isinstance(new_run(p, DrivingConditions()).fleet, MultibodyFleet)
    braking, _ = run_maneuver("brake", p)
    assert 30.0 < braking["stopping_distance_m"] < 80.0
    step, _ = run_maneuver("step_steer", p)
    assert step["steady_lateral_accel_ms2"] == pytest.approx(4.0, abs=0.3)
    assert 0.05 < step["yaw_rate_response_time_s"] < 0.6


def test_the_multibody_readout_carries_the_load_on_its_tyres():
    from maya_mj.vehicle.track import track_fleet

    p = _multibody("car")
    fleet = track_fleet([("mb", p)])
    fleet.step(500)
    r = fleet.readout(0)
    weight = p.chassis.mass * 9.81
    assert sum(r.normal_force) == pytest.approx(weight, rel=0.05)
    front, rear = p.static_wheel_loads()
    assert r.normal_force[0] == pytest.approx(front, rel=0.15)
    assert r.normal_force[2] == pytest.approx(rear, rel=0.15)
    fleet.set_controls(0, throttle=0.3, steering=0.2)
    fleet.step(1000)
    r = fleet.readout(0)
    assert r.speed > 2.0 and r.steer_angle > 0.0 and r.yaw_rate > 0.0
    with pytest.raises(ValueError, match="throttle"):
        fleet.set_controls(0, throttle=2.0)


def test_the_traffic_refuses_multibody_vehicles_with_a_clear_error():
    from maya_mj.vehicle.fleet import Fleet
    from maya_mj.vehicle.track import track_spec

    p = load_vehicle("car")
    model = track_spec([("v", p)]).compile()
    p.model = "mjcf"
    with pytest.raises(ValueError, match="model=mjcf"):
        Fleet(model, [("v", p)])
