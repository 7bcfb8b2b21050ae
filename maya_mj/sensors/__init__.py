"""Sensors on the ego vehicle: LIDAR, cameras, and the perception ground truth beside them."""

from __future__ import annotations

import mujoco
import numpy as np

from maya_mj.sensors.lidar import HitKind
from maya_mj.vehicle.looks import is_detail


def classify_geoms(
    model: mujoco.MjModel, vehicle_bodies: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """What each geom is to a sensor: ``(kind (ngeom,) HitKind, vehicle slot (ngeom,) or -1)``.

    Planes are the ground; the flat pavement and paint meshes are drawn over it and are not
    solid; other world geoms are roadside objects; a vehicle's geoms are that vehicle's, but
    for its details (:func:`maya_mj.vehicle.looks.is_detail`), which no ray needs.
    """
    kind = np.full(model.ngeom, HitKind.ROADSIDE, dtype=np.uint8)
    vehicle = np.full(model.ngeom, -1, dtype=np.int32)
    kind[model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE] = HitKind.ROAD
    flat = (model.geom_type == mujoco.mjtGeom.mjGEOM_MESH) & (model.geom_bodyid == 0)
    kind[flat] = HitKind.NONE
    root = model.body_rootid[model.geom_bodyid]
    for slot, body in enumerate(vehicle_bodies):
        mine = root == model.body_rootid[body]
        kind[mine] = HitKind.VEHICLE
        vehicle[mine] = slot
    detail = [g for g in np.flatnonzero(vehicle >= 0) if is_detail(model.geom(g).name)]
    kind[detail] = HitKind.NONE
    return kind, vehicle
