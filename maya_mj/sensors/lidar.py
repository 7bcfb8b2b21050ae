"""A roof-mounted spinning LIDAR on the ego vehicle, cast with ``mujoco.mj_multiRay``.

The rays form a grid of ``channels`` elevations by ``rays / channels`` azimuths, like a
mechanical multi-beam LIDAR, and come back as 3D points in the LIDAR frame (x forward,
y left, z up, at the roof site), each with what it hit: the road, a roadside object, or a
vehicle (its fleet slot). The ego vehicle is excluded.

``mj_multiRay`` tests every ray against every geom it is given, which over a whole scene
(hundreds of trees and posts) costs several times the scan budget. The LIDAR therefore
keeps its own copy of the model whose geom groups it rewrites before each scan: a broad
phase that leaves only the geoms within range, and casts each azimuth sector against only
the geoms whose bounding spheres reach into it. The flat pavement and paint meshes, a few
centimetres above the ground plane, are left to the plane: they are drawn, not solid.
"""

from __future__ import annotations

import copy
import enum
import math
from dataclasses import dataclass

import mujoco
import numpy as np

EXCLUDED_GROUP = 5  # never cast against: the broad phase parks culled geoms here
CAST_GROUPS = np.array([1, 1, 1, 1, 1, 0], dtype=np.uint8)


class HitKind(enum.IntEnum):
    """What a LIDAR ray hit."""

    NONE = 0  # nothing within range
    ROAD = 1  # the ground: road surface and the terrain around it
    ROADSIDE = 2  # trees, posts, barriers, traffic-light poles
    VEHICLE = 3


@dataclass
class LidarConfig:
    rays: int = 10_000  # the paper's default
    channels: int = 25  # elevation layers; rays / channels azimuths each
    horizontal_fov: float = 360.0  # degrees, centred on the vehicle's heading
    vertical_fov: tuple[float, float] = (-25.0, 5.0)  # degrees, lowest and highest beam
    range: float = 100.0  # m
    sectors: int = 16  # azimuth sectors of the broad phase

    def check(self) -> None:
        if self.rays < 1 or self.channels < 1 or self.channels > self.rays:
            raise ValueError(
                f"lidar: rays={self.rays} and channels={self.channels} need 1 <= channels <= rays"
            )
        if not 0.0 < self.horizontal_fov <= 360.0:
            raise ValueError(f"lidar.horizontal_fov={self.horizontal_fov} must be in (0, 360]")
        low, high = self.vertical_fov
        if not -90.0 <= low <= high <= 90.0:
            raise ValueError(f"lidar.vertical_fov={list(self.vertical_fov)} must rise within ±90")
        if self.range <= 0.0:
            raise ValueError(f"lidar.range={self.range} must be positive")


@dataclass
class LidarScan:
    """One sweep, one row per ray that hit something within range."""

    points: np.ndarray  # (M, 3) float32, metres in the LIDAR frame
    distance: np.ndarray  # (M,) float32
    kind: np.ndarray  # (M,) uint8, HitKind
    vehicle: np.ndarray  # (M,) int32: the fleet slot of a vehicle hit, else -1
    geom: np.ndarray  # (M,) int32: the MuJoCo geom hit
    ray: np.ndarray  # (M,) int32: which ray of the pattern
    origin: np.ndarray  # (3,) the LIDAR's world position
    rotation: np.ndarray  # (3, 3) LIDAR frame to world


def ray_pattern(cfg: LidarConfig) -> np.ndarray:
    """Unit directions (rays, 3) in the LIDAR frame, azimuth-major (sector slices are
    contiguous), elevation fastest."""
    columns = math.ceil(cfg.rays / cfg.channels)
    half = math.radians(cfg.horizontal_fov) / 2.0
    endpoint = cfg.horizontal_fov < 360.0
    azimuth = np.linspace(-half, half, columns, endpoint=endpoint)
    elevation = np.radians(np.linspace(cfg.vertical_fov[0], cfg.vertical_fov[1], cfg.channels))
    az, el = np.meshgrid(azimuth, elevation, indexing="ij")
    directions = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1)
    return directions.reshape(-1, 3)[: cfg.rays].copy()


class Lidar:
    """Scans from ``site`` (the vehicle's roof LIDAR site), never hitting ``body``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        site: int,
        body: int,
        geom_kind: np.ndarray,
        geom_vehicle: np.ndarray,
        cfg: LidarConfig | None = None,
    ) -> None:
        self.cfg = cfg or LidarConfig()
        self.cfg.check()
        self.site, self.body = int(site), int(body)
        self.geom_kind, self.geom_vehicle = geom_kind, geom_vehicle
        self.directions = ray_pattern(self.cfg)
        self._model = copy.copy(model)
        # Never the scanning vehicle itself: ``mj_multiRay`` excludes one body, and the
        # vehicle's visual shell is a body of its own, welded to the chassis.
        own = model.body_rootid[model.geom_bodyid] == model.body_rootid[self.body]
        solid = (geom_kind != HitKind.NONE) & ~own
        self._groups = np.where(solid, model.geom_group, EXCLUDED_GROUP).astype(np.int32)
        self._plane = model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
        n = len(self.directions)
        self._sector_of_ray = np.minimum(
            (np.arange(n) * self.cfg.sectors) // n, self.cfg.sectors - 1
        )
        bounds = np.searchsorted(self._sector_of_ray, np.arange(self.cfg.sectors + 1))
        self._slices = [slice(bounds[k], bounds[k + 1]) for k in range(self.cfg.sectors)]
        az = np.arctan2(self.directions[:, 1], self.directions[:, 0])
        self._sector_azimuth = [
            (az[s].min(), az[s].max()) if s.stop > s.start else (0.0, 0.0) for s in self._slices
        ]
        self._geomid = np.zeros(n, np.int32)
        self._dist = np.zeros(n)

    def _sector_geoms(self, data: mujoco.MjData, origin: np.ndarray, rotation: np.ndarray):
        """For each sector, the geoms to cast against (a mask over all geoms)."""
        offset = data.geom_xpos - origin
        reach = np.linalg.norm(offset, axis=1)
        rbound = self._model.geom_rbound
        candidates = (self._groups != EXCLUDED_GROUP) & (
            (reach - rbound < self.cfg.range) | self._plane
        )
        local = offset @ rotation  # into the LIDAR frame
        azimuth = np.arctan2(local[:, 1], local[:, 0])
        # The azimuths a bounding sphere spans are those of its shadow on the LIDAR's
        # horizontal plane, a disc of its radius about the centre's foot: as seen from the
        # origin, wider than the sphere itself wherever it lies above or below the plane
        # (a roadside barrier below a roof-mounted LIDAR).
        flat = np.hypot(local[:, 0], local[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            spread = np.where(
                flat > rbound, np.arcsin(np.clip(rbound / np.maximum(flat, 1e-9), 0, 1)), np.pi
            )
        masks = []
        for low, high in self._sector_azimuth:
            centre, half = 0.5 * (low + high), 0.5 * (high - low)
            gap = np.abs((azimuth - centre + np.pi) % (2 * np.pi) - np.pi)
            masks.append(candidates & ((gap <= half + spread) | self._plane))
        return masks

    def scan(self, data: mujoco.MjData) -> LidarScan:
        """One sweep at ``data``'s state (after ``mj_kinematics`` or a step)."""
        origin = data.site_xpos[self.site].copy()
        rotation = data.site_xmat[self.site].reshape(3, 3).copy()
        world = self.directions @ rotation.T
        cutoff = self.cfg.range
        self._geomid.fill(-1)
        self._dist.fill(-1.0)
        for mask, rows in zip(
            self._sector_geoms(data, origin, rotation), self._slices, strict=True
        ):
            count = rows.stop - rows.start
            if count == 0:
                continue
            self._model.geom_group[:] = np.where(mask, self._groups, EXCLUDED_GROUP)
            geomid, dist = self._geomid[rows], self._dist[rows]
            mujoco.mj_multiRay(
                self._model,
                data,
                origin,
                np.ascontiguousarray(world[rows]).reshape(-1),
                CAST_GROUPS,
                True,
                self.body,
                geomid,
                dist,
                None,
                count,
                cutoff,
            )
        hit = (self._geomid >= 0) & (self._dist >= 0.0) & (self._dist <= cutoff)
        rays = np.flatnonzero(hit).astype(np.int32)
        geoms = self._geomid[rays]
        distance = self._dist[rays]
        return LidarScan(
            points=(self.directions[rays] * distance[:, None]).astype(np.float32),
            distance=distance.astype(np.float32),
            kind=self.geom_kind[geoms].astype(np.uint8),
            vehicle=self.geom_vehicle[geoms].astype(np.int32),
            geom=geoms,
            ray=rays,
            origin=origin,
            rotation=rotation,
        )
