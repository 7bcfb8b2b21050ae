"""Gymnasium environments: the ego vehicle in traffic, driven by the agent's controls.

    import gymnasium
    import maya_mj.bridge.envs  # registers maya_mj/Highway-v0 and maya_mj/Urban-v0
    env = gymnasium.make("maya_mj/Highway-v0", observations=("ego", "vehicles", "map"))

**Action**: the ego's controls, ``Box(6)``: throttle in [-1, 1] (negative: reverse),
brake, hand brake in [0, 1], steering in [-1, 1] (positive: left), and the left and right
signals (on above 0.5). One step holds them for ``frame_skip`` control ticks (default 2:
10 Hz). The rest of the traffic is the basic planner's.

**Observations** (a ``Dict``; choose with ``observations``):

- ``ego``: speed (m/s), acceleration, lane offset (m, left of the lane's centre), heading
  against the lane (rad), lane width, and the planner's intent for the ego's situation;
- ``vehicles``: the ``num_vehicles`` nearest others in the ego frame (x forward, y left):
  x, y, relative velocity along x and y, relative yaw, and 1 for a present row;
- ``map``: ``map_points`` points of the centre lines of the ego's lane and its left and
  right neighbours, every 5 m ahead, in the ego frame (0 with a mask where there is none);
- ``lidar``: the range of every ray of the roof LIDAR (``range`` where nothing was hit);
- ``camera``: the dash camera's RGB image.

**Reward** (replace it with ``reward_fn(env, info) -> float``): progress, the distance
along the road this step over 30 m/s × the step; minus 0.1 × (lane offset / half the lane
width)², minus 10 for a collision, minus 5 for leaving the road. An episode **terminates**
on a collision, on leaving the road (more than a lane width off any lane) or when the ego
leaves the map, and is **truncated** after ``max_steps``.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from maya_mj.io.client import Controls
from maya_mj.observation import OBSERVATIONS, observe
from maya_mj.sim import EGO_SLOT, SimConfig, Simulation


def default_reward(env: MayaDrivingEnv, info: dict) -> float:
    """Progress along the road, a little for staying centred, much for not crashing."""
    reward = info["progress"] / (30.0 * env.step_seconds)
    half = max(info["lane_width"] / 2.0, 0.5)
    reward -= 0.1 * (info["lane_offset"] / half) ** 2
    if info["collision"]:
        reward -= 10.0
    if info["off_road"]:
        reward -= 5.0
    return float(reward)


class MayaDrivingEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scene: str = "highway",
        observations: tuple[str, ...] = ("ego", "vehicles", "map"),
        num_vehicles: int = 8,
        map_points: int = 12,
        frame_skip: int = 2,
        max_steps: int = 600,
        reward_fn: Callable[[MayaDrivingEnv, dict], float] | None = None,
        lidar_rays: int = 2000,
        camera_size: tuple[int, int] = (96, 128),
        render_mode: str | None = None,
    ) -> None:
        unknown = [o for o in observations if o not in OBSERVATIONS]
        if unknown or not observations:
            raise ValueError(f"observations {unknown or '()'}: choose from {list(OBSERVATIONS)}")
        if scene not in ("highway", "urban"):
            raise ValueError(f"scene={scene!r} must be highway or urban")
        self.scene, self.observations = scene, tuple(observations)
        self.num_vehicles, self.map_points = num_vehicles, map_points
        self.frame_skip, self.max_steps = frame_skip, max_steps
        self.reward_fn = reward_fn or default_reward
        self.lidar_rays, self.camera_size = lidar_rays, camera_size
        self.render_mode = render_mode
        self.action_space = spaces.Box(
            low=np.array([-1, 0, 0, -1, 0, 0], np.float32),
            high=np.array([1, 1, 1, 1, 1, 1], np.float32),
            dtype=np.float32,
        )
        big = 1e4  # m, m/s: beyond anything on a map
        parts = {
            "ego": spaces.Box(-big, big, (6,), np.float32),
            "vehicles": spaces.Box(-big, big, (num_vehicles, 6), np.float32),
            "map": spaces.Box(-big, big, (3, map_points, 3), np.float32),
            "lidar": spaces.Box(0.0, big, (lidar_rays,), np.float32),
            "camera": spaces.Box(0, 255, (*camera_size, 3), np.uint8),
        }
        self.observation_space = spaces.Dict({k: parts[k] for k in self.observations})
        self.sim: Simulation | None = None
        self.sensors = None

    @property
    def step_seconds(self) -> float:
        return self.frame_skip * (self.sim.control_dt if self.sim else 0.05)

    def _build(self, seed: int) -> None:
        from maya_mj.world.registry import build_scene_map

        if self.sensors is not None:
            self.sensors.close()
            self.sensors = None
        hd_map = build_scene_map(self.scene)
        self.sim = Simulation(hd_map, SimConfig(seed=seed))
        if "lidar" in self.observations or "camera" in self.observations:
            from maya_mj.sensors.lidar import LidarConfig
            from maya_mj.sensors.suite import EgoSensors, SensorConfig

            channels = min(16, self.lidar_rays)
            self.sensors = EgoSensors(
                self.sim,
                SensorConfig(
                    lidar=LidarConfig(rays=self.lidar_rays, channels=channels),
                    camera_width=self.camera_size[1],
                    camera_height=self.camera_size[0],
                    cameras="camera" in self.observations,
                    no_bbox=True,
                    no_vehicle_name=True,
                ),
            )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        world_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._build(world_seed)
        self._ego_uid = self.sim.ego.uid
        self._steps = 0
        self._collisions = 0
        self._station = self._road_station()
        return self._observe(), self._info(progress=0.0)

    def _road_station(self) -> float:
        ego = self.sim.ego
        return float(self.sim._road_station(ego) + ego.station_offset)  # noqa: SLF001

    def step(self, action):
        action = np.clip(
            np.asarray(action, dtype=np.float64), self.action_space.low, self.action_space.high
        )
        self.sim.ego_controls = Controls(
            throttle=float(action[0]),
            brake=float(action[1]),
            handbrake=float(action[2]),
            steering=float(action[3]),
            signal_left=bool(action[4] > 0.5),
            signal_right=bool(action[5] > 0.5),
        )
        for _ in range(self.frame_skip):
            self.sim.step()
            if self._ego_gone():
                break
        self._steps += 1
        gone = self._ego_gone()
        station = self._station if gone else self._road_station()
        progress, self._station = station - self._station, station
        info = self._info(progress=progress)
        info["ego_left_map"] = gone
        terminated = bool(gone or info["collision"] or info["off_road"])
        truncated = self._steps >= self.max_steps and not terminated
        observation = self._observe() if not gone else self._last_observation
        return observation, self.reward_fn(self, info), terminated, truncated, info

    def _ego_gone(self) -> bool:
        ego = self.sim.agents.get(EGO_SLOT)
        return ego is None or ego.uid != self._ego_uid

    def _info(self, progress: float) -> dict:
        sim = self.sim
        ego = sim.agents.get(EGO_SLOT)
        collided = any(self._ego_uid in pair[1:] for pair in sim.collisions[self._collisions :])
        self._collisions = len(sim.collisions)
        offset = float(ego.d) if ego is not None else 0.0
        width = float(ego.lane.width) if ego is not None else 3.5
        return {
            "progress": float(progress),
            "lane_offset": offset,
            "lane_width": width,
            "collision": bool(collided),
            "off_road": bool(ego is not None and abs(offset) > width),
            "speed": float(ego.speed) if ego is not None else 0.0,
            "time": sim.time,
        }

    def _observe(self) -> dict:
        out = observe(self.sim, self.num_vehicles, self.map_points, self.observations, self.sensors)
        self._last_observation = out
        return out

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from maya_mj.render.skeleton import SkeletonConfig, SkeletonView

        if getattr(self, "_view_map", None) is not self.sim.map:
            self._view = SkeletonView(self.sim.map, SkeletonConfig(width=640, height=360))
            self._view_map = self.sim.map
        frame = self._view.render(self.sim.drawn_vehicles(), self.sim.time)
        return np.ascontiguousarray(frame[..., ::-1])  # BGR to RGB

    def close(self) -> None:
        if self.sensors is not None:
            self.sensors.close()
            self.sensors = None


def register() -> None:
    for name, scene in (("Highway-v0", "highway"), ("Urban-v0", "urban")):
        env_id = f"maya_mj/{name}"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=MayaDrivingEnv, kwargs={"scene": scene})


register()
