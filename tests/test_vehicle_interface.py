"""The vehicle's public surface: controls, configuration, MJCF assets, the test-drive CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from omegaconf import OmegaConf
from repository import ROOT

from maya_mj.paths import CONF_DIR
from maya_mj.vehicle.fleet import ControlError
from maya_mj.vehicle.mjcf import asset_path, vehicle_showroom
from maya_mj.vehicle.multibody import drivable_showroom
from maya_mj.vehicle.params import (
    VEHICLE_TYPES,
    DrivingConditions,
    VehicleConfigError,
    load_vehicle,
    vehicle_params,
)
from maya_mj.vehicle.track import track_fleet


@pytest.fixture()
def fleet(car):
    return track_fleet([("car", car)])


@pytest.mark.parametrize(
    ("control", "value"),
    [
        ("throttle", math.nan),
        ("brake", math.inf),
        ("steering", 1.5),
        ("handbrake", -0.1),
        ("throttle", -1.01),
        ("brake", "lots"),
    ],
)
def test_bad_control_input_is_a_clear_error_and_changes_nothing(fleet, control, value):
    fleet.set_controls(0, throttle=0.3, brake=0.0, steering=0.1, handbrake=0.0)
    before = fleet.controls()
    with pytest.raises((ControlError, ValueError), match=control):
        other = "brake" if control == "handbrake" else "handbrake"
        fleet.set_controls(0, **{other: 0.5, control: value})
    after = fleet.controls()
    for a, b in zip(before, after, strict=True):
        assert np.array_equal(a, b)


def test_signals_are_recorded_in_the_readout(fleet):
    fleet.set_controls("car", signal_left=True)
    r = fleet.readout("car")
    assert r.signal_left and not r.signal_right


def test_readout_reports_the_state_a_recorder_needs(fleet):
    fleet.set_controls(0, throttle=1.0, steering=0.2)
    fleet.step(400)
    r = fleet.readout(0)
    assert r.speed > 5.0 and r.gear >= 1 and r.engine_rpm > 0
    assert r.tire_angle[0] > r.tire_angle[1] > 0.0, "Ackermann: the inner (left) wheel turns more"
    assert r.tire_angle[2] == r.tire_angle[3] == 0.0
    assert len(r.wheel_speed) == 4 and all(w > 0 for w in r.wheel_speed)
    assert math.hypot(*r.acceleration[:2]) > 0.5
    assert abs(r.yaw) > 0.0


def test_steering_is_rate_limited(car, fleet):
    fleet.place(0, 0.0, 0.0, 0.0, speed=10.0)
    fleet.set_controls(0, steering=1.0)
    fleet.step(20)  # 0.1 s
    bicycle = fleet.state.steer[0]
    assert bicycle == pytest.approx(car.steering.max_rate * 0.1, rel=0.05)


def test_unknown_vehicle_type_names_the_known_ones():
    with pytest.raises(VehicleConfigError, match="unknown vehicle type 'bus'.*car"):
        load_vehicle("bus")


def test_bad_vehicle_file_names_file_field_and_value(tmp_path):
    cfg = OmegaConf.load(CONF_DIR / "vehicle" / "car.yaml")
    cfg.chassis.mass = -5.0
    path = tmp_path / "broken.yaml"
    OmegaConf.save(cfg, path)
    with pytest.raises(VehicleConfigError, match=r"broken\.yaml.*chassis\.mass=-5\.0"):
        load_vehicle(path)


def test_unknown_vehicle_key_is_rejected():
    cfg = OmegaConf.load(CONF_DIR / "vehicle" / "car.yaml")
    cfg.chassis.colour = "red"
    with pytest.raises(VehicleConfigError, match="colour"):
        vehicle_params(cfg, source="car.yaml")


def test_a_gearbox_that_would_hunt_is_rejected():
    cfg = OmegaConf.load(CONF_DIR / "vehicle" / "car.yaml")
    cfg.powertrain.downshift_rpm = [2000.0, 3000.0]
    with pytest.raises(VehicleConfigError, match="downshift_rpm.*hunt"):
        vehicle_params(cfg, source="car.yaml")


def test_driving_conditions_reject_out_of_range_options():
    with pytest.raises(VehicleConfigError, match="traction=1.5"):
        DrivingConditions(traction=1.5)
    with pytest.raises(VehicleConfigError, match="forward_slip_limit=0"):
        DrivingConditions(forward_slip_limit=0)


@pytest.mark.parametrize("vehicle", VEHICLE_TYPES)
def test_mjcf_assets_match_the_parameter_files(vehicle):
    """maya_mj/assets/vehicles/*.xml are generated: `make assets` after changing
    maya_mj/conf/vehicle."""
    expected = drivable_showroom(load_vehicle(vehicle)).to_xml()
    assert asset_path(vehicle).read_text() == expected


@pytest.mark.parametrize("vehicle", VEHICLE_TYPES)
def test_mjcf_body_carries_the_configured_mass_and_inertia(vehicle):
    p = load_vehicle(vehicle)
    model = vehicle_showroom(p).compile()
    body = model.body(vehicle)
    assert body.mass[0] == pytest.approx(p.chassis.mass)
    assert np.allclose(sorted(body.inertia), sorted(p.chassis.inertia))


def test_testdrive_cli_prints_json_on_the_last_line():
    out = subprocess.run(
        [sys.executable, "-m", "maya_mj.vehicle.testdrive", "vehicle=truck", "maneuver=brake"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
        check=True,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["vehicle"] == "truck" and result["maneuver"] == "brake"
    assert result["stopping_distance_m"] > 40.0


def test_testdrive_cli_rejects_an_unknown_vehicle():
    out = subprocess.run(
        [sys.executable, "-m", "maya_mj.vehicle.testdrive", "vehicle=bus"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert out.returncode != 0
    assert "bus" in out.stderr


def test_force_kernel_gives_the_same_answer_on_jax_arrays(car):
    """The MJX backend runs the same physics source; on CPU JAX it must agree with numba's."""
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    from maya_mj.vehicle.dynamics import Controls, make_batched_vehicle_step
    from maya_mj.vehicle.fleet import (
        _gather_kinematics,
        empty_kinematics,
        empty_telemetry,
        vehicle_step,
    )
    from maya_mj.vehicle.params import load_vehicle

    fleet = track_fleet([("car", car), ("truck", load_vehicle("truck"))])
    fleet.set_controls(0, throttle=0.8, steering=0.3, brake=0.1)
    fleet.set_controls(1, throttle=0.5, steering=-0.2)
    fleet.step(300)
    d = fleet.data
    kin = empty_kinematics(2)
    _gather_kinematics(d.xpos, d.xmat, d.qvel, fleet.body_id, fleet.dof_adr, kin)
    before = jax.tree_util.tree_map(jnp.asarray, (kin, fleet.state, Controls(*fleet.controls())))
    wrench, telemetry = np.zeros((2, 6)), empty_telemetry(2)
    args = (fleet.road, fleet.state, fleet.controls(), fleet.arrays, fleet.tyre_curves)
    args += (fleet.packed_conditions,)
    vehicle_step(kin, *args, fleet.timestep, wrench, telemetry)  # updates fleet.state

    batched_step = make_batched_vehicle_step(fleet.tyre_curves)
    road, conditions, dt = fleet.road, fleet.packed_conditions, fleet.timestep
    j_force, j_torque, j_state, j_tel = jax.jit(
        lambda k, s, c, p: batched_step(k, road, s, c, p, conditions, dt)
    )(*before, jax.tree_util.tree_map(jnp.asarray, fleet.arrays))
    assert np.allclose(wrench[:, :3], j_force, rtol=1e-9, atol=1e-6)
    assert np.allclose(wrench[:, 3:], j_torque, rtol=1e-9, atol=1e-6)
    for name in ("wheel_speed", "forward_slip", "sideways_slip", "compression", "steer"):
        assert np.allclose(getattr(fleet.state, name), getattr(j_state, name), atol=1e-9), name
    assert np.array_equal(fleet.state.gear, j_state.gear)
    assert np.allclose(telemetry.engine_rpm, j_tel.engine_rpm, rtol=1e-9)
    assert np.array_equal(telemetry.contact, j_tel.contact)
