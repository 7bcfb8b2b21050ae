"""Vehicles that drive in stock MuJoCo: wheels on joints, carried and driven by MuJoCo's own
contacts, built with MjSpec from the same :class:`VehicleParams` as our slip model.

The simulator's vehicles (:mod:`maya_mj.vehicle.mjcf`) are one free body whose forces our
kernels compute; outside our simulator nothing would drive them. These are complete MuJoCo
vehicles that anyone can drop into their own scene:

* the chassis, a free body with the sprung mass and inertia;
* per corner an upright on a slide joint along the chassis z axis: the suspension, with the
  spring's stiffness, its damping and its travel as the joint's range, the spring preloaded
  so that the vehicle stands at its ride height, and the anti-roll bars as springs on the
  difference of an axle's two strokes (fixed tendons); the front uprights steer on a hinge;
* a wheel on a hinge (its spin), a cylinder whose contact with the road is the tyre:
  MuJoCo's Coulomb friction at the tyre's peak friction, a soft contact (``solref``) of the
  tyre's vertical stiffness, and torsional and rolling friction (``condim`` 6);
* actuators: ``throttle`` (a motor on the driven wheels through a fixed tendon, which
  splits the torque evenly as an open differential does, up to the wheel torque of first
  gear at the torque curve's peak), ``steering`` (a position servo on the front left
  steering hinge as stiff as the steering, the right one held to it by an equality; control
  in rad at the road wheels; the kingpin stands the caster trail ahead of the wheel, so the
  servo yields to the lateral force as the steering's compliance does) and ``brake`` (a
  damper on every wheel's spin, capped at the brakes' torque: MuJoCo has no friction an
  actuator can set, so below 36 km/h the full lever weakens with the speed; the throttle's
  reverse torque stops the vehicle the rest of the way).

``python -m maya_mj.vehicle.multibody`` (``make assets``) writes them, each on a floor, to
``maya_mj/assets/vehicles/<type>.xml``; ``python -m mujoco.viewer
--mjcf=maya_mj/assets/vehicles/car.xml`` drives one with the control sliders.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco

from maya_mj.record.files import write_atomic
from maya_mj.vehicle.mjcf import WHEEL_NAMES, _body_shape, add_wheel_shape, asset_path, floor_spec
from maya_mj.vehicle.params import VEHICLE_TYPES, VehicleParams, load_vehicle

GRAVITY = 9.81
UPRIGHT_SHARE = 0.4  # of a corner's unsprung mass in the upright; the wheel has the rest
TYRE_VERTICAL_STIFFNESS = 250000.0  # N/m, a passenger tyre's (its contact's solref)
BRAKE_SPEED = 10.0  # m/s: from here up the full brake lever gives the brakes' torque
STEER_STIFFNESS = 150000.0  # N·m/rad: a rigid steering's servo, where no compliance is given
WHEEL_CONTYPE = 0b100  # wheels touch the road (conaffinity bit 0 of the floor) only


def add_drivable_vehicle(
    spec: mujoco.MjSpec, p: VehicleParams, name: str, pos: tuple[float, float, float] = (0, 0, 0)
) -> mujoco.MjsBody:
    """Add the drivable vehicle ``name`` to ``spec``, standing at ``pos`` (the road below
    its centre of mass), and its tendons, equality and actuators."""
    c, w, s = p.chassis, p.wheels, p.suspension
    unsprung = w.mass
    chassis = spec.worldbody.add_body(name=name, pos=[pos[0], pos[1], pos[2] + c.com_height])
    chassis.add_freejoint(name=f"{name}/free")
    chassis.explicitinertial = True
    chassis.mass = c.mass - 4.0 * unsprung
    chassis.ipos = [0.0, 0.0, 0.0]
    chassis.inertia = list(c.inertia)
    _body_shape(spec, chassis, chassis, name, p)
    # The body's shapes are visual, but its bounding box collides with other vehicles.
    loads = p.static_wheel_loads()
    wheel_z = w.radius - c.com_height
    friction = min(p.tire.front.p_dy1, p.tire.rear.p_dy1)
    # solref's time constant: a spring of the tyre's stiffness under a wheel's load.
    timeconst = math.sqrt(max(loads) / GRAVITY / TYRE_VERTICAL_STIFFNESS)
    steer_inertia = 1.0 + w.mass * w.radius**2 / 4.0  # about the kingpin: upright and wheel
    lock = math.degrees(p.steering.max_angle) if spec.compiler.degree else p.steering.max_angle
    for k, (wheel, (mx, my)) in enumerate(zip(WHEEL_NAMES, p.wheel_mounts(), strict=True)):
        front = k < 2
        load = loads[0] if front else loads[1]
        sag = (load - unsprung * GRAVITY) / s.stiffness  # the spring's preload at rest
        # The kingpin stands the caster trail ahead of the wheel's centre, so the lateral
        # force turns the wheel back against the steering's stiffness: compliance steer.
        caster = p.steering.caster_trail if front else 0.0
        upright = chassis.add_body(name=f"{name}/upright_{wheel}", pos=[mx + caster, my, wheel_z])
        upright.explicitinertial = True
        upright.mass = UPRIGHT_SHARE * unsprung
        upright.ipos = [0.0, 0.0, 0.0]
        upright.inertia = [0.5, 0.5, 0.5]
        upright.add_joint(
            name=f"{name}/suspension_{wheel}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, 0, 1],
            stiffness=s.stiffness,
            springref=-sag,
            damping=s.damping,
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            range=[-(s.travel - sag), sag],
        )
        if front:
            upright.add_joint(
                name=f"{name}/steer_{wheel}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=[0, 0, 1],
                # The servo's damping, on the joint, where MuJoCo integrates it implicitly.
                damping=2.0 * math.sqrt(_steering_stiffness(p) * steer_inertia),
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                # A hinge's range is in the spec's angle unit (degrees, unless set otherwise).
                range=[-lock, lock],
            )
        body = upright.add_body(name=f"{name}/wheel_{wheel}", pos=[-caster, 0.0, 0.0])
        body.explicitinertial = True
        mass = (1.0 - UPRIGHT_SHARE) * unsprung
        body.mass = mass
        body.ipos = [0.0, 0.0, 0.0]
        # The spin inertia is the paper's (a disc of the whole corner's mass); across the axle
        # at least half of it, as a rigid body needs.
        spin = p.wheel_spin_inertia
        across = max(mass * (3.0 * w.radius**2 + w.width**2) / 12.0, 0.5 * spin)
        body.inertia = [across, spin, across]
        body.add_joint(
            name=f"{name}/spin_{wheel}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 1, 0],
            damping=0.05,
            frictionloss=p.tire.rolling_resistance * load * w.radius,
        )
        # The tyre's contact: an ellipsoid of the wheel's radius and the tread's half width,
        # which meets the road at one point, as a rounded tyre profile does (a cylinder's
        # two edge points would scrub against the steering); the cylinder is for the eye.
        body.add_geom(
            name=f"{name}/tyre_{wheel}",
            type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            size=[w.radius, w.width / 2, w.radius],
            rgba=[0, 0, 0, 0],
            contype=WHEEL_CONTYPE,
            conaffinity=0,
            condim=6,
            friction=[friction, 0.01, 0.0],
            solref=[timeconst, 1.0],
            mass=0.0,
        )
        add_wheel_shape(body, f"{name}/wheel_{wheel}", p, (0.0, 0.0, 0.0))
    # Anti-roll bars: a spring on the difference of an axle's two suspension strokes.
    g = p.geometry
    for axle, (left, right), stiffness, track in (
        ("front", ("fl", "fr"), s.roll_stiffness_front, g.track_front),
        ("rear", ("rl", "rr"), s.roll_stiffness_rear, g.track_rear),
    ):
        if stiffness > 0:
            bar = spec.add_tendon(name=f"{name}/anti_roll_{axle}", stiffness=stiffness / track**2)
            bar.wrap_joint(f"{name}/suspension_{left}", 1.0)
            bar.wrap_joint(f"{name}/suspension_{right}", -1.0)
    _actuate(spec, p, name)
    return chassis


def _steering_stiffness(p: VehicleParams) -> float:
    """The servo's stiffness, the steering's: 1 / compliance at the road wheel (a rigid
    steering where no compliance is given)."""
    return 1.0 / p.steering.compliance if p.steering.compliance > 0 else STEER_STIFFNESS


def _actuate(spec: mujoco.MjSpec, p: VehicleParams, name: str) -> None:
    pt, b = p.powertrain, p.brakes
    shares = p.drive_shares()
    drive = spec.add_tendon(name=f"{name}/drive")
    for wheel, share in zip(WHEEL_NAMES, shares, strict=True):
        if share > 0:
            drive.wrap_joint(f"{name}/spin_{wheel}", share)
    peak = pt.peak_torque * pt.gear_ratios[0] * pt.final_drive * pt.efficiency
    spec.add_actuator(
        name=f"{name}/throttle",
        target=f"{name}/drive",
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        gainprm=[peak] + [0.0] * 9,
        ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        ctrlrange=[-1.0, 1.0],
    )
    spec.add_equality(
        name=f"{name}/steering_link",
        type=mujoco.mjtEq.mjEQ_JOINT,
        name1=f"{name}/steer_fr",
        name2=f"{name}/steer_fl",
        data=[0, 1, 0, 0, 0] + [0.0] * 7,
    )
    steer_kp = _steering_stiffness(p)
    spec.add_actuator(
        name=f"{name}/steering",
        target=f"{name}/steer_fl",
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        gainprm=[steer_kp] + [0.0] * 9,
        biasprm=[0.0, -steer_kp, 0.0] + [0.0] * 7,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        ctrlrange=[-p.steering.max_angle, p.steering.max_angle],
    )
    # The rear wheels' coefficient is the brake balance: they take that share of the torque.
    brakes = spec.add_tendon(name=f"{name}/brakes")
    for k, wheel in enumerate(WHEEL_NAMES):
        brakes.wrap_joint(f"{name}/spin_{wheel}", 1.0 if k < 2 else b.rear_brake_ratio)
    # A damper on the summed wheel speeds, capped at the brakes' mean torque a wheel: the
    # full lever reaches it at BRAKE_SPEED, a lighter one at a higher speed.
    torque = b.brake_torque  # at each front wheel
    kv = torque / (2.0 * (1.0 + b.rear_brake_ratio**2) * BRAKE_SPEED / p.wheels.radius)
    spec.add_actuator(
        name=f"{name}/brake",
        target=f"{name}/brakes",
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        gaintype=mujoco.mjtGain.mjGAIN_AFFINE,
        gainprm=[0.0, 0.0, -kv] + [0.0] * 7,
        ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        ctrlrange=[0.0, 1.0],
        forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        forcerange=[-torque, torque],
    )


def drivable_showroom(p: VehicleParams) -> mujoco.MjSpec:
    """A standalone spec with one drivable vehicle on a floor: the asset files."""
    spec = floor_spec(p.name, 0.002, 200.0, contype=1, conaffinity=1 | WHEEL_CONTYPE)
    add_drivable_vehicle(spec, p, p.name)
    return spec


def write_assets() -> list[Path]:
    """Write one MJCF file per vehicle type under ``maya_mj/assets/vehicles``."""
    written = []
    for vehicle_type in VEHICLE_TYPES:
        path = asset_path(vehicle_type)
        written.append(write_atomic(path, drivable_showroom(load_vehicle(vehicle_type)).to_xml()))
    return written


__all__ = ["add_drivable_vehicle", "drivable_showroom", "write_assets"]


if __name__ == "__main__":
    from maya_mj.paths import TOOLS_DIR
    from maya_mj.record.cli import run_tool

    def _write(cfg) -> int:
        for written_path in write_assets():
            print(written_path, file=sys.stdout)
        return 0

    sys.exit(run_tool(TOOLS_DIR, "mjcf", _write))
