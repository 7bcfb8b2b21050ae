"""The 3D view: MuJoCo's offscreen renderer from a camera that chases a vehicle.

Offscreen rendering needs ``MUJOCO_GL=egl`` (or osmesa) chosen before MuJoCo is imported
(:mod:`maya_mj.render.offscreen`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from maya_mj.render.offscreen import check_offscreen_gl

if TYPE_CHECKING:
    from maya_mj.render.dressing import VehicleDressing


@dataclass
class ChaseCameraConfig:
    """The paper's chase camera: 5 m behind, 1.5 m up, looking at 0.5 m above the ground."""

    camera_distance: float = 5.0
    camera_height: float = 1.5
    camera_look_at_height: float = 0.5
    width: int = 960
    height: int = 540


class ChaseCamera:
    """The chase view; ``dressing`` (the fleet's wheels and lamps) is applied to each frame."""

    def __init__(
        self,
        model: mujoco.MjModel,
        cfg: ChaseCameraConfig | None = None,
        dressing: VehicleDressing | None = None,
    ) -> None:
        check_offscreen_gl()
        self.cfg = cfg or ChaseCameraConfig()
        self.dressing = dressing
        self.renderer = mujoco.Renderer(model, self.cfg.height, self.cfg.width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE

    def render(
        self, data: mujoco.MjData, x: float, y: float, yaw: float, ground: float = 0.0
    ) -> np.ndarray:
        """An RGB frame from behind the vehicle at ``(x, y)`` heading ``yaw``."""
        cfg = self.cfg
        rise = cfg.camera_height - cfg.camera_look_at_height
        cam = self.camera
        cam.lookat[:] = [x, y, ground + cfg.camera_look_at_height]
        cam.distance = math.hypot(cfg.camera_distance, rise)
        cam.azimuth = math.degrees(yaw)
        cam.elevation = -math.degrees(math.atan2(rise, cfg.camera_distance))
        self.renderer.update_scene(data, camera=cam)
        if self.dressing is not None:
            self.dressing.dress(self.renderer.scene, data)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> ChaseCamera:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
