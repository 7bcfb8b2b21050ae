"""A scene as MuJoCo models: the ground, the HD map's pavement and paint, traffic lights,
roadside objects and the vehicles, built with MjSpec.

The ground plane is the only road surface the wheel rays test (``ROAD_GROUP``): the maps are
flat, and the pavement and paint are thin visual meshes on top of it that nothing collides
with. Props and light poles do not collide either (traffic keeps off them); the LIDAR sees
every geom.

Two models of the same bodies, joints and sites come out: :attr:`SceneModel.model`, all of
it, which cameras draw and the LIDAR casts against, and :attr:`SceneModel.physics`, the
ground and the vehicles' collision boxes alone, which the fleet steps. MuJoCo poses every
geom of a model each step; the drawn model's thousand (the vehicles' looks, markings,
props) would cost the physics a third of its time and change nothing it computes. The
drawn model is posed from the physics model's ``qpos`` when something looks
(:meth:`SceneModel.pose_view`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from maya_mj.vehicle.mjcf import ROAD_GROUP, add_vehicle
from maya_mj.vehicle.params import VehicleParams
from maya_mj.world.hd_map import HDMap
from maya_mj.world.traffic_lights import LightState

PAVEMENT_RGBA = (0.22, 0.22, 0.24, 1.0)
PAVED_RGBA = (0.3, 0.3, 0.31, 1.0)
GRASS_RGBA = (0.32, 0.45, 0.25, 1.0)
PAINT_RGBA = {"white": (0.95, 0.95, 0.95, 1.0), "yellow": (0.95, 0.78, 0.1, 1.0)}
LIGHT_RGBA = {
    LightState.GREEN: (0.1, 0.95, 0.2, 1.0),
    LightState.YELLOW: (1.0, 0.8, 0.0, 1.0),
    LightState.RED: (1.0, 0.1, 0.05, 1.0),
}
# Where vehicles that are not on the map wait: off to the side, spaced out on the ground.
DEPOT = (-3000.0, -3000.0)
DEPOT_SPACING = 20.0


def depot_position(k: int) -> tuple[float, float]:
    return DEPOT[0] + DEPOT_SPACING * (k % 50), DEPOT[1] - DEPOT_SPACING * (k // 50)


def _flat_mesh(spec: mujoco.MjSpec, name: str, polygons: Sequence[np.ndarray], z: float) -> bool:
    """One mesh of many thin slabs, one per polygon (strips or convex polygons)."""
    vertices, faces = [], []
    for polygon in polygons:
        polygon = np.asarray(polygon, dtype=np.float64)
        if len(polygon) < 3:
            continue
        base = len(vertices) // 3
        m = len(polygon)
        for top in (z, z - 0.005):
            for x, y in polygon:
                vertices += [float(x), float(y), top]
        if m % 2 == 0 and m > 4:
            # A strip: right side forward, left side back. Quads between opposite points.
            half = m // 2
            for i in range(half - 1):
                a, b = i, i + 1
                c, d = m - 1 - (i + 1), m - 1 - i
                faces += [base + a, base + b, base + c, base + a, base + c, base + d]
        else:
            faces += [v for i in range(1, m - 1) for v in (base, base + i, base + i + 1)]
    if not faces:
        return False
    mesh = spec.add_mesh(name=name)
    mesh.uservert = vertices
    mesh.userface = faces
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    return True


def _visual(geom: mujoco.MjsGeom, rgba) -> None:
    geom.contype = 0
    geom.conaffinity = 0
    geom.rgba = list(rgba)


@dataclass
class SceneModel:
    """The compiled scene and the handles the simulation needs into it."""

    model: mujoco.MjModel  # drawn and sensed: every geom
    hd_map: HDMap
    vehicles: list[tuple[str, VehicleParams]]
    light_geoms: dict[str, int]  # traffic light id -> lamp geom id in ``model``
    physics: mujoco.MjModel  # stepped: the ground and the collision boxes
    view: mujoco.MjData  # ``model``'s data, posed by :meth:`pose_view`
    view_body: np.ndarray  # each vehicle's chassis body in ``model``

    def pose_view(self, physics: mujoco.MjData) -> mujoco.MjData:
        """:attr:`view` posed as ``physics`` (the physics model's data) is now: positions,
        velocities and time copied, then the poses of bodies, geoms, sites, cameras and
        lights. The joints of the two models are the same (the drawn model's vehicles have
        a jointless shell body each besides: :attr:`view_body` are their chassis there).
        Velocities and accelerations are the physics data's to read."""
        view = self.view
        view.time = physics.time
        view.qpos[:] = physics.qpos
        view.qvel[:] = physics.qvel
        mujoco.mj_kinematics(self.model, view)
        mujoco.mj_camlight(self.model, view)
        return view

    def show_lights(self, t: float) -> None:
        """Colour the lamps for time ``t`` (they are drawn, not simulated)."""
        for light_id, geom in self.light_geoms.items():
            state = self.hd_map.traffic_lights[light_id].state_at(t)
            self.model.geom_rgba[geom] = LIGHT_RGBA[state]


def build_scene(
    hd_map: HDMap,
    vehicles: Sequence[tuple[str, VehicleParams]],
    timestep: float = 0.005,
) -> SceneModel:
    spec = mujoco.MjSpec()
    spec.modelname = hd_map.name
    spec.option.timestep = timestep
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    # Near and far planes in units of the extent: 0.2 m to 1.5 km, a depth range that keeps
    # the thin pavement layers apart.
    spec.stat.extent = 100.0
    spec.visual.map.znear = 0.002
    spec.visual.map.zfar = 15.0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    # Cylinders and spheres (wheels, hubs, tree crowns) in 16 slices, not 28: no facet shows
    # at camera resolutions, and Mesa renders the traffic's wheels a fifth faster.
    spec.visual.quality.numslices = 16
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.55, 0.7, 0.9],
        rgb2=[0.9, 0.93, 0.97],
        width=256,
        height=256,
    )

    world = spec.worldbody
    ground = world.add_geom(
        name="ground",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0],  # infinite
        rgba=list(GRASS_RGBA),
        group=ROAD_GROUP,
    )
    ground.conaffinity = 0
    ground.contype = 0
    world.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[0, 0, 100],
        dir=[0.3, 0.2, -1],
    )
    layers = [
        ("paved", hd_map.paved_areas, 0.02, PAVED_RGBA),
        ("pavement", hd_map.road_polygons, 0.04, PAVEMENT_RGBA),
    ]
    for color in PAINT_RGBA:
        pieces = [p for m in hd_map.markers if m.color == color for p in m.polygons]
        layers.append((f"paint_{color}", pieces, 0.06, PAINT_RGBA[color]))
    for name, polygons, z, rgba in layers:
        if _flat_mesh(spec, name, polygons, z):
            geom = world.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)
            _visual(geom, rgba)

    for k, prop in enumerate(hd_map.props):
        x, y = prop.position
        sx, sy, sz = prop.size
        if prop.kind == "tree":
            trunk = world.add_geom(
                name=f"prop{k}/tree",
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[sx, sz / 2, 0],
                pos=[x, y, sz / 2],
            )
            _visual(trunk, (0.4, 0.28, 0.15, 1.0))
            crown = world.add_geom(
                name=f"prop{k}/crown",
                type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                size=[1.8, 1.8, 2.2],
                pos=[x, y, sz + 1.2],
            )
            _visual(crown, (0.15, 0.42, 0.15, 1.0))
        elif prop.kind == "post":
            post = world.add_geom(
                name=f"prop{k}/post",
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[sx, sz / 2, 0],
                pos=[x, y, sz / 2],
            )
            _visual(post, (0.55, 0.55, 0.58, 1.0))
        else:
            barrier = world.add_geom(
                name=f"prop{k}/{prop.kind}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[sx, sy, sz],
                pos=[x, y, sz],
                quat=[math.cos(prop.yaw / 2), 0, 0, math.sin(prop.yaw / 2)],
            )
            _visual(barrier, (0.7, 0.7, 0.72, 1.0))

    for light in hd_map.traffic_lights.values():
        x, y = light.position
        pole = world.add_geom(
            name=f"{light.id}/pole",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.1, 2.0, 0],
            pos=[x, y, 2.0],
        )
        _visual(pole, (0.2, 0.2, 0.2, 1.0))
        lamp = world.add_geom(
            name=f"{light.id}/lamp",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.2, 0.2, 0.5],
            pos=[x, y, 4.5],
        )
        _visual(lamp, LIGHT_RGBA[LightState.RED])

    _add_vehicles(spec, vehicles, drawn=True)
    model = spec.compile()
    light_geoms = {
        light_id: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{light_id}/lamp")
        for light_id in hd_map.traffic_lights
    }
    physics = _physics_model(hd_map.name, timestep, vehicles)
    view_body = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) for name, _ in vehicles],
        dtype=np.int64,
    )
    return SceneModel(
        model, hd_map, list(vehicles), light_geoms, physics, mujoco.MjData(model), view_body
    )


def _add_vehicles(
    spec: mujoco.MjSpec, vehicles: Sequence[tuple[str, VehicleParams]], drawn: bool
) -> None:
    for k, (name, params) in enumerate(vehicles):
        x, y = depot_position(k)
        add_vehicle(spec, params, name, pos=(x, y, 0.0), drawn=drawn)


def _physics_model(
    name: str, timestep: float, vehicles: Sequence[tuple[str, VehicleParams]]
) -> mujoco.MjModel:
    """The scene as the physics sees it: the ground and the vehicles without their looks,
    in the drawn model's order, so that their joints and degrees of freedom have the same
    ids (their bodies do not: the drawn vehicles' shells are bodies of their own)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"{name}/physics"
    spec.option.timestep = timestep
    ground = spec.worldbody.add_geom(
        name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0], group=ROAD_GROUP
    )
    ground.conaffinity = 0
    ground.contype = 0
    _add_vehicles(spec, vehicles, drawn=False)
    model = spec.compile()
    model.opt.disableflags |= unused_passive_stages(model)
    return model


def unused_passive_stages(model: mujoco.MjModel) -> int:
    """MuJoCo's disable flags for the passive forces, where ``model`` has no element that
    makes any: no spring, damper or friction loss on a joint, an actuator, a tendon or a
    flex, no fluid (density, viscosity, wind), no gravity compensation and no plugin (the
    vehicles' forces are the force kernels', not MuJoCo's). Else none: with springs and
    dampers both off, ``mj_passive`` returns before the fluid and the gravity compensation
    too. MuJoCo runs those stages over every degree of freedom even when all are zero: with
    20 chassis they were 1.6 of a physics step's 11.4 µs, adding nothing (a force of zero
    either way: the traffic stays the same to the bit). Judged on the model as compiled:
    options changed later are not looked at again."""
    zero = [
        "jnt_stiffness", "jnt_stiffnesspoly", "dof_damping", "dof_dampingpoly",
        "dof_frictionloss", "actuator_damping", "actuator_dampingpoly", "body_gravcomp",
    ]  # fmt: skip
    passive = (
        any(np.any(getattr(model, name, 0.0)) for name in zero)
        or model.ntendon > 0
        or model.nflex > 0
        or model.nplugin > 0
        or model.opt.density != 0.0
        or model.opt.viscosity != 0.0
        or np.any(model.opt.wind)
    )
    if passive:
        return 0
    flags = mujoco.mjtDisableBit
    return int(flags.mjDSBL_SPRING | flags.mjDSBL_DAMPER | flags.mjDSBL_FRICTIONLOSS)
