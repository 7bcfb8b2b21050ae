"""The ego vehicle's three cameras: left side, right side, and the dash board facing front.

Each camera renders offscreen with ``mujoco.Renderer`` (``MUJOCO_GL=egl``: Mesa on a CPU
machine, the NVIDIA driver on a GPU one) at its own resolution. A camera is a pose in the
vehicle's body frame and a vertical field of view; it is placed as a free MuJoCo camera
each frame, so the vehicle models stay as they are. The pinhole intrinsics follow MuJoCo's
own (square pixels, the principal point at the centre), so that a world point projects
onto the rendered pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from maya_mj.render.offscreen import check_offscreen_gl
from maya_mj.vehicle.looks import dash_mount

if TYPE_CHECKING:
    from maya_mj.render.dressing import VehicleDressing


@dataclass
class CameraConfig:
    """A camera on the vehicle: position (m, body frame: x forward, y left, z up from the
    centre of mass), heading and pitch (degrees; heading 90 looks left), resolution, fovy,
    and whether it draws the sun's shadows. Without them a frame depends on the state
    alone: on Mesa's CPU rasteriser (``MUJOCO_GL=egl`` with no GPU) a shadowed frame also
    depends on the frame its renderer drew before (a few pixels of the far ground at the
    horizon), so a state drawn first by a new renderer and again later differs."""

    name: str
    position: tuple[float, float, float]
    heading: float = 0.0
    pitch: float = 0.0
    width: int = 640
    height: int = 480
    fovy: float = 60.0
    shadows: bool = True

    def check(self) -> None:
        if self.width < 8 or self.height < 8 or self.width > 4096 or self.height > 4096:
            raise ValueError(
                f"camera {self.name!r}: resolution {self.width}x{self.height} must be 8..4096"
            )
        if not 5.0 <= self.fovy <= 150.0:
            raise ValueError(f"camera {self.name!r}: fovy={self.fovy} must be in [5, 150] degrees")


def default_cameras(
    model: mujoco.MjModel,
    vehicle: str,
    width: int = 640,
    height: int = 480,
    shadows: bool = True,
) -> list[CameraConfig]:
    """The paper's three, placed on ``vehicle``'s own body: the dash camera just ahead of
    the windscreen at its middle (the vehicle's dash-mount site), the side cameras where the
    mirrors would be, just outside the body."""
    mount = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, dash_mount(vehicle))
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{vehicle}/collision")
    if mount < 0 or body < 0:
        raise ValueError(
            f"cameras: the model has no vehicle {vehicle!r} (no {dash_mount(vehicle)!r} site "
            "or collision box; build it with maya_mj.vehicle.mjcf.add_vehicle)"
        )
    x, _, z = model.site_pos[mount]
    half_width = model.geom_size[body][1]
    side = x - 0.15, half_width + 0.12, z
    return [
        CameraConfig("dash", (x + 0.05, 0.0, z), 0.0, -3.0, width, height, 60.0, shadows),
        CameraConfig("left", side, 90.0, -8.0, width, height, 80.0, shadows),
        CameraConfig("right", (side[0], -side[1], z), -90.0, -8.0, width, height, 80.0, shadows),
    ]


@dataclass
class CameraPose:
    """Where a camera is at one frame: world position and axes (columns: right, up, back)."""

    position: np.ndarray
    rotation: np.ndarray  # camera frame (x right, y up, z back, as OpenGL) to world
    intrinsics: np.ndarray  # 3x3 pinhole matrix, pixels, origin at the top left
    width: int
    height: int

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) to pixels (N, 2) and depth in front of the camera (N,)."""
        local = (np.asarray(points, dtype=np.float64) - self.position) @ self.rotation
        depth = -local[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.intrinsics[0, 0] * local[:, 0] / depth + self.intrinsics[0, 2]
            v = -self.intrinsics[1, 1] * local[:, 1] / depth + self.intrinsics[1, 2]
        return np.stack([u, v], -1), depth


@dataclass
class CameraRig:
    """The cameras of one vehicle and a renderer for each (``configs`` default to the
    paper's three on ``vehicle``)."""

    model: mujoco.MjModel
    vehicle: str
    configs: list[CameraConfig] | None = None
    dressing: VehicleDressing | None = None  # the fleet's live wheels and lamps in each image

    def __post_init__(self) -> None:
        check_offscreen_gl()
        if self.configs is None:
            self.configs = default_cameras(self.model, self.vehicle)
        names = [c.name for c in self.configs]
        if len(set(names)) != len(names):
            raise ValueError(f"cameras: names {names} must be unique")
        for c in self.configs:
            c.check()
        largest = max(max(c.width for c in self.configs), max(c.height for c in self.configs))
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, largest)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, largest)
        self._renderers = {
            c.name: mujoco.Renderer(self.model, c.height, c.width) for c in self.configs
        }
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE

    def poses(self, data: mujoco.MjData, body: int) -> dict[str, CameraPose]:
        """Each camera's pose on ``body`` at ``data``'s state."""
        origin = data.xpos[body]
        xmat = data.xmat[body].reshape(3, 3)
        yaw = math.atan2(xmat[1, 0], xmat[0, 0])
        out = {}
        for c in self.configs:
            position = origin + xmat @ np.asarray(c.position, dtype=np.float64)
            heading, pitch = yaw + math.radians(c.heading), math.radians(c.pitch)
            forward = np.array(
                [
                    math.cos(pitch) * math.cos(heading),
                    math.cos(pitch) * math.sin(heading),
                    math.sin(pitch),
                ]
            )
            right = np.array([math.sin(heading), -math.cos(heading), 0.0])
            up = np.cross(right, forward)
            rotation = np.stack([right, up, -forward], axis=1)
            focal = 0.5 * c.height / math.tan(math.radians(c.fovy) / 2.0)
            intrinsics = np.array(
                [[focal, 0.0, c.width / 2.0], [0.0, focal, c.height / 2.0], [0.0, 0.0, 1.0]]
            )
            out[c.name] = CameraPose(position, rotation, intrinsics, c.width, c.height)
        return out

    def render(
        self, data: mujoco.MjData, body: int
    ) -> tuple[dict[str, np.ndarray], dict[str, CameraPose]]:
        """RGB images (H, W, 3) uint8 of every camera, and the poses they were taken from."""
        poses = self.poses(data, body)
        images = {}
        cam = self._camera
        for c in self.configs:
            pose = poses[c.name]
            forward = -pose.rotation[:, 2]
            cam.distance = 1.0
            cam.lookat[:] = pose.position + forward * cam.distance
            cam.azimuth = math.degrees(math.atan2(forward[1], forward[0]))
            cam.elevation = math.degrees(math.asin(max(min(forward[2], 1.0), -1.0)))
            self.model.vis.global_.fovy = c.fovy
            renderer = self._renderers[c.name]
            renderer.update_scene(data, camera=cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = c.shadows
            if self.dressing is not None:
                self.dressing.dress(renderer.scene, data)
            images[c.name] = renderer.render()
        return images, poses

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()

    def __enter__(self) -> CameraRig:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
