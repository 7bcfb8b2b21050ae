"""The ego vehicle's sensors together, and the paper's offline dumps of what they see.

:class:`EgoSensors` gives the LIDAR scan (hits on vehicles named by their uid), the three
camera images with the perception ground truth drawn on them, the ground truth itself and
the HD map with the traffic lights' states. :class:`Dumper` writes them to files at the
paper's rates (``dump_png``, ``dump_lidar``, ``dump_hd_map`` every
``dump_*_frequency`` × 10 ms), each file written whole or not at all.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from maya_mj.record.files import write_atomic
from maya_mj.render.dressing import VehicleDressing
from maya_mj.sensors import classify_geoms
from maya_mj.sensors.cameras import CameraConfig, CameraPose, CameraRig, default_cameras
from maya_mj.sensors.ground_truth import GroundTruth, VehicleTruth
from maya_mj.sensors.lidar import Lidar, LidarConfig, LidarScan


@dataclass
class SensorConfig:
    lidar: LidarConfig = field(default_factory=LidarConfig)
    camera_width: int = 640
    camera_height: int = 480
    cameras: bool = True  # False: LIDAR, ground truth and map only (no GL context)
    no_bbox: bool = False  # the paper's options: leave the boxes or names off the images
    no_vehicle_name: bool = False
    camera_shadows: bool = True  # False: the same image at every render of a state


def map_snapshot(sim, t: float | None = None) -> dict:
    """The HD map (road and lane polygons, markers, boundaries, dividers) and every
    traffic light's state and time left in it at ``t`` (default: now)."""
    t = sim.time if t is None else t
    snapshot = sim.map.to_dict()
    snapshot["time"] = round(t, 3)
    states = {}
    for light_id, light in sim.map.traffic_lights.items():
        state, remaining = light.phase_at(t)
        states[light_id] = {"state": str(state), "remaining": round(remaining, 3)}
    snapshot["traffic_light_states"] = states
    return snapshot


class EgoSensors:
    """LIDAR, cameras and ground truth on the simulation's ego vehicle."""

    def __init__(self, sim, cfg: SensorConfig | None = None) -> None:
        self.sim = sim
        self.cfg = cfg or SensorConfig()
        ego = sim.ego
        if ego is None:
            raise ValueError("sensors: the simulation has no ego vehicle")
        self.slot = ego.slot
        fleet = sim.fleet
        model = sim.scene.model  # the drawn model: the rays and cameras see its geoms
        bodies = sim.scene.view_body  # the vehicles' chassis in the drawn model
        self.body = int(bodies[self.slot])
        name = fleet.names[self.slot]
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{name}/lidar")
        kind, vehicle = classify_geoms(model, list(bodies))
        self.lidar = Lidar(model, site, self.body, kind, vehicle, self.cfg.lidar)
        self.truth = GroundTruth(model, list(bodies), self.body)
        self.cameras: CameraRig | None = None
        if self.cfg.cameras:
            configs: list[CameraConfig] = default_cameras(
                model, name, self.cfg.camera_width, self.cfg.camera_height, self.cfg.camera_shadows
            )
            self.cameras = CameraRig(model, name, configs, VehicleDressing(fleet, model, bodies))

    def _uid_of_slot(self) -> np.ndarray:
        table = np.full(len(self.sim.fleet.body_id), -1, dtype=np.int64)
        for slot, agent in self.sim.agents.items():
            table[slot] = agent.uid
        return table

    def scan(self) -> LidarScan:
        """A LIDAR sweep; ``scan.vehicle`` holds the uid of each vehicle hit (-1 for none)."""
        scan = self.lidar.scan(self.sim.view_data())
        uids = self._uid_of_slot()
        scan.vehicle = np.where(scan.vehicle >= 0, uids[np.maximum(scan.vehicle, 0)], -1).astype(
            np.int64
        )
        return scan

    def ground_truth(self, poses: dict[str, CameraPose] | None = None) -> list[VehicleTruth]:
        """Every other vehicle on the map, in the LIDAR frame and in the camera images."""
        sim, data = self.sim, self.sim.view_data()
        site = self.lidar.site
        origin = data.site_xpos[site]
        rotation = data.site_xmat[site].reshape(3, 3)
        fleet = sim.fleet
        out = []
        for slot, agent in sim.agents.items():
            if slot == self.slot:
                continue
            centre, size, yaw, corners, images = self.truth.vehicle(
                data, slot, origin, rotation, poses
            )
            body = int(fleet.body_id[slot])
            velocity = _linear_velocity(fleet.model, fleet.data, body)
            steer = fleet.state.steer[slot]
            left, right = _tire_angles(agent.params, float(steer))
            out.append(
                VehicleTruth(
                    uid=agent.uid,
                    name=agent.name,
                    kind=agent.kind,
                    centre=centre,
                    size=size,
                    yaw=yaw,
                    corners=corners,
                    velocity=velocity,
                    speed=float(agent.speed),
                    tire_angles=(left, right),
                    controls={
                        "throttle": float(fleet.throttle[slot]),
                        "brake": float(fleet.brake[slot]),
                        "handbrake": float(fleet.handbrake[slot]),
                        "steering": float(fleet.steering[slot]),
                        "signal_left": bool(fleet.signal_left[slot]),
                        "signal_right": bool(fleet.signal_right[slot]),
                    },
                    images=images,
                )
            )
        return out

    def images(self) -> tuple[dict[str, np.ndarray], list[VehicleTruth]]:
        """The camera images, with the visible vehicles' boxes and names drawn unless the
        config turns them off, and the ground truth they show."""
        if self.cameras is None:
            raise ValueError("sensors: cameras are off (SensorConfig.cameras=False)")
        frames, poses = self.cameras.render(self.sim.view_data(), self.body)
        truths = self.ground_truth(poses)
        if not (self.cfg.no_bbox and self.cfg.no_vehicle_name):
            for name, image in frames.items():
                frames[name] = draw_boxes(image, truths, name, self.cfg)
        return frames, truths

    def close(self) -> None:
        if self.cameras is not None:
            self.cameras.close()


def _linear_velocity(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    """World-frame linear velocity of a body's origin."""
    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
    return velocity[3:].copy()


def _tire_angles(params, steer: float) -> tuple[float, float]:
    """The front wheels' Ackermann angles for a bicycle steer angle (as the physics has)."""
    length, half_track = params.geometry.wheelbase, 0.5 * params.geometry.track_front
    tan_d = np.tan(steer)
    left = float(np.arctan(length * tan_d / (length - half_track * tan_d)))
    right = float(np.arctan(length * tan_d / (length + half_track * tan_d)))
    return left, right


def draw_boxes(image: np.ndarray, truths: list[VehicleTruth], camera: str, cfg) -> np.ndarray:
    """The visible vehicles' image boxes and names on a copy of ``image``."""
    import cv2

    out = np.ascontiguousarray(image).copy()
    for t in truths:
        box = t.images.get(camera)
        if box is None or not box.visible:
            continue
        x0, y0, x1, y1 = (int(round(v)) for v in box.box)
        if not cfg.no_bbox:
            cv2.rectangle(out, (x0, y0), (x1, y1), (40, 220, 60), 2)
        if not cfg.no_vehicle_name:
            cv2.putText(
                out,
                t.name,
                (x0, max(y0 - 4, 10)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                (255, 255, 255),
                1,
                cv2.LINE_AA,
            )
    return out


@dataclass
class DumpConfig:
    """The paper's dump options; frequencies in units of 10 ms."""

    out: str = "dumps"
    dump_png: bool = False
    dump_lidar: bool = False
    dump_hd_map: bool = False
    dump_png_frequency: int = 500
    dump_lidar_frequency: int = 500
    dump_hd_map_frequency: int = 5000
    lidar_format: str = "npz"  # or npy (points only)

    def check(self) -> None:
        for name in ("dump_png_frequency", "dump_lidar_frequency", "dump_hd_map_frequency"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}={getattr(self, name)} must be at least 1 (× 10 ms)")
        if self.lidar_format not in ("npz", "npy"):
            raise ValueError(f"lidar_format={self.lidar_format!r} must be npz or npy")


class Dumper:
    """Writes the ego's sensors to files as the simulation runs: call :meth:`update` after
    every simulation step."""

    def __init__(self, sensors: EgoSensors, cfg: DumpConfig) -> None:
        cfg.check()
        self.sensors, self.cfg = sensors, cfg
        self.out = Path(cfg.out)
        self._due = {"png": 0.0, "lidar": 0.0, "hd_map": 0.0}
        self.written: list[Path] = []

    def _stamp(self) -> str:
        return f"{int(round(self.sensors.sim.time * 100)):08d}"  # in units of 10 ms

    def update(self) -> None:
        t = self.sensors.sim.time
        cfg = self.cfg
        if cfg.dump_png and t >= self._due["png"] - 1e-9:
            self._due["png"] = t + cfg.dump_png_frequency * 0.01
            self.dump_png()
        if cfg.dump_lidar and t >= self._due["lidar"] - 1e-9:
            self._due["lidar"] = t + cfg.dump_lidar_frequency * 0.01
            self.dump_lidar()
        if cfg.dump_hd_map and t >= self._due["hd_map"] - 1e-9:
            self._due["hd_map"] = t + cfg.dump_hd_map_frequency * 0.01
            self.dump_hd_map()

    def dump_png(self) -> None:
        import cv2

        from maya_mj.render.video import write_image

        images, truths = self.sensors.images()
        stamp = self._stamp()
        for name, image in images.items():
            path = self.out / "images" / f"{stamp}_{name}.png"
            self.written.append(write_image(path, cv2.cvtColor(image, cv2.COLOR_RGB2BGR)))
        truth = {"time": self.sensors.sim.time, "vehicles": [t.to_json() for t in truths]}
        path = self.out / "images" / f"{stamp}_ground_truth.json"
        write_atomic(path, json.dumps(truth).encode())
        self.written.append(path)

    def dump_lidar(self) -> None:
        scan = self.sensors.scan()
        buffer = io.BytesIO()
        if self.cfg.lidar_format == "npy":
            np.save(buffer, scan.points)
        else:
            np.savez_compressed(
                buffer,
                points=scan.points,
                distance=scan.distance,
                kind=scan.kind,
                vehicle=scan.vehicle,
                ray=scan.ray,
                origin=scan.origin,
                rotation=scan.rotation,
                time=np.float64(self.sensors.sim.time),
            )
        path = self.out / "lidar" / f"{self._stamp()}.{self.cfg.lidar_format}"
        write_atomic(path, buffer.getvalue())
        self.written.append(path)

    def dump_hd_map(self) -> None:
        path = self.out / "hd_map" / f"{self._stamp()}.json"
        write_atomic(path, json.dumps(map_snapshot(self.sensors.sim)).encode())
        self.written.append(path)
