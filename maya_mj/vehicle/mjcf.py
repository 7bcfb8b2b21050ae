"""MJCF vehicle bodies, built with MjSpec from a :class:`VehicleParams`.

A vehicle is one free rigid body whose frame origin is its centre of mass. It carries:

* a collision box for the body (it touches the road only if the suspension bottoms out), and
  inside it the visual body of :mod:`maya_mj.vehicle.looks` (meshes, lamps, bumpers);
* visual wheels (tyre, hub, spokes), which the rangefinders of the own body ignore;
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
from maya_mj.vehicle import looks
from maya_mj.vehicle.params import VehicleParams

WHEEL_NAMES = ("fl", "fr", "rl", "rr")
# Collision-free geoms live in group 1 (visual, looks.VISUAL_GROUP), collision geoms in 0.
VISUAL_GROUP = looks.VISUAL_GROUP
# Vehicles collide with each other and with obstacles on bit 1, never with the road (bit 0):
# the suspension rays and bump stops carry them, and the solver skips 4 box-road pairs each.
VEHICLE_CONTYPE = 0b10
# Static planes and boxes in this group are road surface: the wheels' suspension rays hit them.
ROAD_GROUP = 2


def suspension_site(vehicle: str, wheel: str) -> str:
    return f"{vehicle}/suspension_{wheel}"


def add_wheel_shape(
    body: mujoco.MjsBody, name: str, p: VehicleParams, pos: tuple[float, float, float]
) -> None:
    """A wheel's visual parts (:func:`maya_mj.vehicle.looks.add_wheel_parts`), its axis
    across the vehicle, centred at ``pos``."""
    looks.add_wheel_parts(body, name, p, pos)


def _body_shape(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    shell: mujoco.MjsBody | None,
    name: str,
    p: VehicleParams,
) -> None:
    """The body's shape in the chassis frame (z = 0 at the centre of mass).

    One transparent box on the chassis ``body``, the vehicle's bounding box, is its
    collision shape; the meshes and boxes of :mod:`maya_mj.vehicle.looks` inside it are
    visual, on ``shell`` (none without one).
    """
    frame = looks.body_frame(p)
    c = p.chassis
    body.add_geom(
        name=f"{name}/collision",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[c.length / 2, c.width / 2, c.height / 2],
        pos=[(frame.front + frame.rear) / 2, 0, frame.floor + c.height / 2],
        rgba=[1, 0, 0, 0],
        contype=VEHICLE_CONTYPE,
        conaffinity=VEHICLE_CONTYPE,
        group=0,
        mass=0.0,
    )
    if shell is not None:
        looks.add_body(spec, shell, name, p, looks.paint(name))


def shell_body(vehicle: str) -> str:
    return f"{vehicle}/shell"


def add_vehicle(
    spec: mujoco.MjSpec,
    p: VehicleParams,
    name: str,
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    yaw: float = 0.0,
    drawn: bool = True,
) -> mujoco.MjsBody:
    """Add a vehicle body called ``name`` to ``spec``; ``pos`` is the road point below it.

    The body starts at its static ride height, so a vehicle dropped on a flat road settles
    without a bounce.

    The chassis body holds the collision box and the sites alone; the visual geoms (body,
    wheels, lamps) are on a massless child body welded to it at its origin
    (:func:`shell_body`), so their frame is the chassis's. MuJoCo's collision detection
    bounds a body by all its geoms: with the forty visual ones on the chassis, its
    broadphase and midphase cost half of a traffic step's physics. Without ``drawn`` there is no
    shell: the vehicle of a physics model that draws nothing
    (:func:`maya_mj.world.scene.build_scene`), one body with the same joint. (A chassis
    without children is also one that MuJoCo's mass matrix treats as a simple body.)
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
    shell = body.add_body(name=shell_body(name)) if drawn else None
    _body_shape(spec, body, shell, name, p)

    r, wheel_z = p.wheels.radius, p.wheels.radius - p.chassis.com_height
    top = p.suspension_top()
    for wheel, (mx, my) in zip(WHEEL_NAMES, p.wheel_mounts(), strict=True):
        if not drawn:
            # No site either: the force kernel casts the ray itself, from the parameters'
            # mounts, and MuJoCo would place each site at every step (``mj_local2GlobalQuat``
            # was 4.6 % of a 20-vehicle traffic tick's instructions, mostly these sites).
            continue
        add_wheel_shape(shell, f"{name}/wheel_{wheel}", p, (mx, my, wheel_z))
        # Where the suspension ray starts, drawn; its z axis points down the suspension (a
        # half turn about x). The force kernel casts the ray itself, against the road only.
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
    if drawn:
        looks.box(
            shell, f"{name}/lidar_base", (-0.12, -0.12, roof), (0.12, 0.12, roof + 0.14),
            looks.TRIM,
        )  # fmt: skip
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


def free_body_spec(
    mass: float,
    inertia: tuple[float, float, float],
    timestep: float,
    integrator: int = mujoco.mjtIntegrator.mjINT_EULER,
    jacobian: int = mujoco.mjtJacobian.mjJAC_SPARSE,
) -> mujoco.MjSpec:
    """A spec of one chassis as a free body (frame at its centre of mass, on its principal
    axes) and nothing else: what the MJX backend steps for each vehicle, the wheels being
    forces on it. Contacts are off. Kept free of JAX so that other engines (MuJoCo Warp)
    load the same body."""
    spec = mujoco.MjSpec()
    spec.option.timestep = timestep
    spec.option.integrator = integrator
    spec.option.jacobian = jacobian
    body = spec.worldbody.add_body(name="chassis")
    body.add_freejoint(name="free")
    body.explicitinertial = True
    body.mass = mass
    body.ipos = [0.0, 0.0, 0.0]
    body.inertia = list(inertia)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0], contype=0, conaffinity=0)
    return spec


def vehicle_showroom(p: VehicleParams) -> mujoco.MjSpec:
    """A standalone spec with one of the simulator's vehicle bodies on a floor."""
    spec = floor_spec(p.name, 0.005, 50.0, group=ROAD_GROUP)
    add_vehicle(spec, p, p.name)
    return spec


def asset_path(vehicle_type: str) -> Path:
    return ASSETS_DIR / "vehicles" / f"{vehicle_type}.xml"
