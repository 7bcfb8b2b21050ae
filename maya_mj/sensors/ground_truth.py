"""Perception ground truth: every vehicle's 3D box in the LIDAR frame and in each camera
image, with a visible flag, and its velocity, tire angles and controls.

A vehicle's box is the union of its geoms' bounding boxes in its body frame, computed once
from the model, so it fits what the LIDAR hits and the cameras draw. A box is visible in a
camera when it projects into the image, at least ``MIN_BOX_PIXELS`` across and high, and a
ray from the camera reaches the vehicle at its centre or the middle of one of its faces
first.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from maya_mj.sensors.cameras import CameraPose

# px: a box narrower or lower than this is not visible. A vehicle that far off covers no
# pixel centre, so the camera draws none of it, though a ray may still reach it (a car at
# 296 m was a 1.6 x 1.5 px box with nothing drawn in a 320 x 240 image).
MIN_BOX_PIXELS = 2.0

# The 8 corners of a unit box, in the order (x, y, z) in {-1, 1}³.
UNIT_CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))


def body_box(model: mujoco.MjModel, body: int) -> tuple[np.ndarray, np.ndarray]:
    """(centre (3,), half size (3,)) of the body's geoms, in the body frame: its own and
    those of the bodies welded to it at its origin (a vehicle's visual shell).

    A mesh counts by its vertices: MuJoCo turns a mesh geom's frame to the mesh's principal
    axes, and the corners of its box in that frame would overstate the vehicle's size.
    """
    corners = []
    for g in np.flatnonzero(model.body_weldid[model.geom_bodyid] == body):
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        mesh = model.geom_dataid[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and mesh >= 0:
            start = model.mesh_vertadr[mesh]
            local = model.mesh_vert[start : start + model.mesh_vertnum[mesh]]
        else:
            centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            local = centre + UNIT_CORNERS * half
        corners.append(local @ rot.reshape(3, 3).T + model.geom_pos[g])
    points = np.concatenate(corners)
    low, high = points.min(0), points.max(0)
    return 0.5 * (low + high), 0.5 * (high - low)


@dataclass
class ImageBox:
    box: tuple[float, float, float, float]  # x0, y0, x1, y1 pixels, clipped to the image
    visible: bool


@dataclass
class VehicleTruth:
    """One vehicle, as a perception stack would want to have detected it."""

    uid: int
    name: str
    kind: str
    centre: np.ndarray  # (3,) box centre in the LIDAR frame
    size: np.ndarray  # (3,) length, width, height
    yaw: float  # heading in the LIDAR frame, rad
    corners: np.ndarray  # (8, 3) in the LIDAR frame
    velocity: np.ndarray  # (3,) world frame, m/s
    speed: float
    tire_angles: tuple[float, float]  # front left, front right, rad
    controls: dict[str, float]  # throttle, brake, handbrake, steering, signal_left/right
    images: dict[str, ImageBox] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "uid": self.uid,
            "name": self.name,
            "kind": self.kind,
            "centre": self.centre.round(4).tolist(),
            "size": self.size.round(4).tolist(),
            "yaw": round(self.yaw, 5),
            "corners": self.corners.round(4).tolist(),
            "velocity": self.velocity.round(4).tolist(),
            "speed": round(self.speed, 4),
            "tire_angles": [round(a, 5) for a in self.tire_angles],
            "controls": self.controls,
            "images": {
                name: {"box": [round(v, 2) for v in b.box], "visible": b.visible}
                for name, b in self.images.items()
            },
        }


class GroundTruth:
    """Boxes of a fleet's vehicles, from one ego vehicle's LIDAR and cameras."""

    def __init__(self, model: mujoco.MjModel, vehicle_bodies: list[int], ego_body: int) -> None:
        self.model = model
        self.vehicle_bodies = list(vehicle_bodies)
        self.ego_body = int(ego_body)
        self.boxes = [body_box(model, b) for b in self.vehicle_bodies]
        roots = model.body_rootid[model.geom_bodyid]
        self._root_of_geom = roots

    def _visible(
        self, data: mujoco.MjData, pose: CameraPose, body: int, targets: np.ndarray
    ) -> bool:
        geomid = np.zeros(1, np.int32)
        root = self.model.body_rootid[body]
        ego_root = self.model.body_rootid[self.ego_body]
        for target in targets:
            direction = target - pose.position
            # ``mj_ray`` excludes one body, the chassis; a ray that leaves through the ego's
            # own shell (a camera inside its glass) casts on from just past it.
            travelled = 0.0
            for _ in range(4):
                start = pose.position + travelled * direction
                dist = mujoco.mj_ray(
                    self.model, data, start, direction, None, 1, self.ego_body, geomid
                )
                if dist < 0.0 or travelled + dist > 1.0:
                    break
                hit = self._root_of_geom[geomid[0]]
                if hit != ego_root:
                    if hit == root:
                        return True
                    break
                travelled += dist + 1e-6
        return False

    def vehicle(
        self,
        data: mujoco.MjData,
        slot: int,
        lidar_origin: np.ndarray,
        lidar_rotation: np.ndarray,
        poses: dict[str, CameraPose] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, dict[str, ImageBox]]:
        """(centre, size, yaw, corners) in the LIDAR frame and the image boxes of one slot."""
        body = self.vehicle_bodies[slot]
        centre_body, half = self.boxes[slot]
        xmat = data.xmat[body].reshape(3, 3)
        world_corners = data.xpos[body] + (centre_body + UNIT_CORNERS * half) @ xmat.T
        world_centre = data.xpos[body] + xmat @ centre_body
        to_lidar = lidar_rotation
        corners = (world_corners - lidar_origin) @ to_lidar
        centre = (world_centre - lidar_origin) @ to_lidar
        forward = xmat[:, 0] @ to_lidar
        yaw = float(np.arctan2(forward[1], forward[0]))
        images = {}
        for name, pose in (poses or {}).items():
            pixels, depth = pose.project(world_corners)
            front = depth > 0.05
            if not front.any():
                images[name] = ImageBox((0.0, 0.0, 0.0, 0.0), False)
                continue
            x0, y0 = pixels[front].min(0)
            x1, y1 = pixels[front].max(0)
            x0, x1 = float(np.clip(x0, 0, pose.width)), float(np.clip(x1, 0, pose.width))
            y0, y1 = float(np.clip(y0, 0, pose.height)), float(np.clip(y1, 0, pose.height))
            inside = x1 - x0 >= MIN_BOX_PIXELS and y1 - y0 >= MIN_BOX_PIXELS
            faces = world_centre + (np.vstack([np.zeros(3), np.eye(3), -np.eye(3)]) * half) @ xmat.T
            visible = inside and self._visible(data, pose, body, faces)
            images[name] = ImageBox((x0, y0, x1, y1), visible)
        return centre, 2.0 * half, yaw, corners, images
