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
