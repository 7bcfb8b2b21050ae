"""MJCF vehicle bodies, built with MjSpec from a :class:`VehicleParams`.

A vehicle is one free rigid body whose frame origin is its centre of mass. It carries:

* collision boxes for the body shape (they touch the road only if the suspension bottoms out);
* visual wheels, which the rangefinders of the own body ignore;
* four suspension-top sites whose z axis points down the suspension: the force kernel casts
  each wheel's ray from there onto the road-surface geoms (``ROAD_GROUP``), so slopes, ramps
  and bumps reach the tires, while the cost does not grow with the scene's other geoms;
* a roof site for the LIDAR.

The asset files ``maya_mj/assets/vehicles/<type>.xml`` (:func:`asset_path`) are not these
bodies, which nothing outside our simulator drives, but the same vehicles as stock MuJoCo
multibodies: ``python -m maya_mj.vehicle.multibody`` writes them; the YAML stays the source
of truth.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco

from maya_mj.paths import ASSETS_DIR
from maya_mj.vehicle.params import VehicleParams

WHEEL_NAMES = ("fl", "fr", "rl", "rr")
PAINT = {
    "sedan": (0.15, 0.35, 0.75, 1.0),
    "suv": (0.55, 0.55, 0.58, 1.0),
    "box_truck": (0.85, 0.85, 0.82, 1.0),
}
GLASS = (0.1, 0.12, 0.15, 1.0)
RUBBER = (0.05, 0.05, 0.05, 1.0)
# Collision-free geoms live in group 1 (visual), collision geoms in group 0.
VISUAL_GROUP = 1
# Vehicles collide with each other and with obstacles on bit 1, never with the road (bit 0):
# the suspension rays and bump stops carry them, and the solver skips 4 box-road pairs each.
VEHICLE_CONTYPE = 0b10
# Static planes and boxes in this group are road surface: the wheels' suspension rays hit them.
ROAD_GROUP = 2


def suspension_site(vehicle: str, wheel: str) -> str:
    return f"{vehicle}/suspension_{wheel}"


def _box(
    body: mujoco.MjsBody,
    name: str,
    half: tuple[float, float, float],
    pos: tuple[float, float, float],
    rgba: tuple[float, ...],
) -> None:
    """A visual box: drawn and seen by rays (LIDAR), but not part of collisions."""
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(half),
        pos=list(pos),
        rgba=list(rgba),
        contype=0,
        conaffinity=0,
        group=VISUAL_GROUP,
        mass=0.0,
    )


def add_wheel_shape(
    body: mujoco.MjsBody, name: str, p: VehicleParams, pos: tuple[float, float, float]
) -> None:
    """A wheel's visual cylinder, its axis across the vehicle, centred at ``pos``."""
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[p.wheels.radius, p.wheels.width / 2, 0],
        pos=list(pos),
        quat=[math.sqrt(0.5), math.sqrt(0.5), 0, 0],
        rgba=list(RUBBER),
        contype=0,
        conaffinity=0,
        group=VISUAL_GROUP,
        mass=0.0,
    )


def _body_shape(body: mujoco.MjsBody, name: str, p: VehicleParams) -> None:
    """Boxes for the body style, in the chassis frame (z = 0 at the centre of mass).

    One transparent box, the vehicle's bounding box, is its collision shape; the shaped
    boxes around it are visual.
    """
    c = p.chassis
    floor = 0.55 * p.wheels.radius - c.com_height  # ground clearance, as a z in the frame
    paint = PAINT[c.style]
    half_l, half_w = c.length / 2, c.width / 2
    # Longitudinal centre of the body: the overhangs split the length beyond the axles.
    g = p.geometry
    overhang = (c.length - g.wheelbase) / 2
    centre_x = g.front_axle + overhang - half_l
    body.add_geom(
        name=f"{name}/collision",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half_l, half_w, c.height / 2],
        pos=[centre_x, 0, floor + c.height / 2],
        rgba=[1, 0, 0, 0],
        contype=VEHICLE_CONTYPE,
        conaffinity=VEHICLE_CONTYPE,
        group=0,
        mass=0.0,
    )
    if c.style == "box_truck":
        frame_top = floor + 0.5
        _box(
            body,
            f"{name}/frame",
            (half_l, half_w * 0.9, (frame_top - floor) / 2),
            (centre_x, 0, (floor + frame_top) / 2),
            (0.2, 0.2, 0.2, 1),
        )
        cab_len = 0.25 * c.length
        cab_x = centre_x + half_l - cab_len / 2
        cab_top = floor + 0.8 * c.height
        _box(
            body,
            f"{name}/cab",
            (cab_len / 2, half_w, (cab_top - frame_top) / 2),
            (cab_x, 0, (frame_top + cab_top) / 2),
            paint,
        )
        _box(
            body,
            f"{name}/windscreen",
            (0.02, half_w * 0.85, 0.35),
            (cab_x + cab_len / 2, 0, cab_top - 0.5),
            GLASS,
        )
        box_len = c.length - cab_len - 0.15
        box_x = centre_x - half_l + box_len / 2
        top = floor + c.height
        _box(
            body,
            f"{name}/cargo",
            (box_len / 2, half_w, (top - frame_top) / 2),
            (box_x, 0, (frame_top + top) / 2),
            (0.95, 0.95, 0.95, 1),
        )
        return
    shoulder = floor + (0.5 if c.style == "sedan" else 0.6) * c.height
    top = floor + c.height
    _box(
        body,
        f"{name}/body",
        (half_l, half_w, (shoulder - floor) / 2),
        (centre_x, 0, (floor + shoulder) / 2),
        paint,
    )
    cabin_len = (0.5 if c.style == "sedan" else 0.7) * c.length
    cabin_x = centre_x - (0.08 if c.style == "sedan" else 0.12) * c.length
    _box(
        body,
        f"{name}/cabin",
        (cabin_len / 2, half_w * 0.92, (top - shoulder) / 2),
        (cabin_x, 0, (shoulder + top) / 2),
        paint,
    )
    _box(
        body,
        f"{name}/windscreen",
        (0.02, half_w * 0.85, (top - shoulder) / 2 * 0.8),
        (cabin_x + cabin_len / 2, 0, (shoulder + top) / 2),
        GLASS,
    )


def add_vehicle(
    spec: mujoco.MjSpec,
    p: VehicleParams,
    name: str,
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    yaw: float = 0.0,
) -> mujoco.MjsBody:
    """Add a vehicle body called ``name`` to ``spec``; ``pos`` is the road point below it.

    The body starts at its static ride height, so a vehicle dropped on a flat road settles
    without a bounce.
    """
    x, y, z = pos
    body = spec.worldbody.add_body(
        name=name,
        pos=[x, y, z + p.chassis.com_height],
        quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)],
    )
    body.add_freejoint(name=f"{name}/free")
    body.explicitinertial = True
    body.mass = p.chassis.mass
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = list(p.chassis.inertia)
    _body_shape(body, name, p)

    r, wheel_z = p.wheels.radius, p.wheels.radius - p.chassis.com_height
    top = p.suspension_top()
    for wheel, (mx, my) in zip(WHEEL_NAMES, p.wheel_mounts(), strict=True):
        add_wheel_shape(body, f"{name}/wheel_{wheel}", p, (mx, my, wheel_z))
        # Where the suspension ray starts; its z axis points down the suspension (a half
        # turn about x). The force kernel casts the ray itself, against the road only.
        body.add_site(
            name=suspension_site(name, wheel),
            pos=[mx, my, top],
            quat=[0, 1, 0, 0],
            size=[0.03, 0, 0],
            group=VISUAL_GROUP + 2,
        )
    roof = p.chassis.height + 0.55 * r - p.chassis.com_height
    body.add_site(
        name=f"{name}/lidar", pos=[0, 0, roof + 0.15], size=[0.08, 0, 0], group=VISUAL_GROUP + 2
    )
    _box(body, f"{name}/lidar_base", (0.12, 0.12, 0.07), (0, 0, roof + 0.07), (0.05, 0.05, 0.05, 1))
    return body


def floor_spec(name: str, timestep: float, half_size: float, **floor) -> mujoco.MjSpec:
    """A spec of a lit floor, ``floor`` the plane geom's further attributes."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.option.timestep = timestep
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[half_size, half_size, 1],
        rgba=[0.35, 0.35, 0.35, 1],
        **floor,
    )
    spec.worldbody.add_light(pos=[0, 0, 20], dir=[0, 0, -1])
    return spec


def vehicle_showroom(p: VehicleParams) -> mujoco.MjSpec:
    """A standalone spec with one of the simulator's vehicle bodies on a floor."""
    spec = floor_spec(p.name, 0.005, 50.0, group=ROAD_GROUP)
    add_vehicle(spec, p, p.name)
    return spec


def asset_path(vehicle_type: str) -> Path:
    return ASSETS_DIR / "vehicles" / f"{vehicle_type}.xml"
