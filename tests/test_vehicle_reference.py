"""Our car beside a model that no one here wrote: CommonRoad's multi-body vehicle model
(commonroad-vehicle-models, the dev extra) with our car's mass, inertia, geometry, springs,
bars, roll centres and tyres, on the same ISO 4138 circle and ISO 7401 step.

The reference has no steering compliance or lag and no tyre relaxation, so ours runs
without them here (maya_mj.vehicle.reference.comparable). The tolerances are what two
different multi-body formulations of one vehicle may differ by: ours is one rigid body
with ray suspensions and an aligning torque, theirs a sprung mass on two unsprung axles
with tyre deflection and none."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("vehiclemodels")

from maya_mj.vehicle import handling, reference  # noqa: E402
from maya_mj.vehicle.params import DrivingConditions, load_vehicle  # noqa: E402


@pytest.fixture(scope="module")
def car():
    return reference.comparable(load_vehicle("car"))


def test_the_steady_circle_agrees_with_commonroads_multibody_model(car):
    ours, _ = handling.steady_circle(car, DrivingConditions())
    theirs = reference.steady_circle(car)
    assert ours["understeer_gradient_deg_per_g"] == pytest.approx(
        theirs["understeer_gradient_deg_per_g"], abs=0.5
    )
    assert ours["roll_gradient_deg_per_g"] == pytest.approx(
        theirs["roll_gradient_deg_per_g"], rel=0.25
    )
    assert ours["sideslip_gradient_deg_per_g"] == pytest.approx(
        theirs["sideslip_gradient_deg_per_g"], abs=0.5
    )


def test_the_step_steer_agrees_with_commonroads_multibody_model(car):
    ours, _ = handling.step_steer(car, DrivingConditions())
    theirs = reference.step_steer(car, math.radians(ours["road_wheel_angle_deg"]))
    assert ours["yaw_rate_gain_1_s"] == pytest.approx(theirs["yaw_rate_gain_1_s"], rel=0.1)
    assert ours["yaw_rate_response_time_s"] == pytest.approx(
        theirs["yaw_rate_response_time_s"], abs=0.05
    )
    assert abs(ours["overshoot_pct"] - theirs["overshoot_pct"]) < 5.0


def test_the_adapter_gives_each_axle_its_own_tyre_at_its_own_load():
    p = load_vehicle("suv")  # its axles' tyres have different nominal loads
    front = reference._coefficients(p.tire.front, 6000.0, reference.multibody_parameters(p).tire)
    rear = reference._coefficients(p.tire.rear, 6000.0, reference.multibody_parameters(p).tire)
    light = reference._coefficients(p.tire.front, 3000.0, reference.multibody_parameters(p).tire)
    assert front.p_ky1 != rear.p_ky1
    # Load-sensitive: less friction and less cornering stiffness per newton under more load.
    assert front.p_dy1 < light.p_dy1 and -front.p_ky1 < -light.p_ky1
