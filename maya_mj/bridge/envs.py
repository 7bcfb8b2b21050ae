"""Gymnasium environments: the ego vehicle in traffic, driven by the agent's controls.

    import gymnasium
    env = gymnasium.make("maya_mj.bridge.envs:maya_mj/Highway-v0", observations=("ego", "map"))

**Registration**: ``maya_mj/Highway-v0`` and ``maya_mj/Urban-v0``, by an entry-point
string (so that ``env.spec.to_json()`` works; keep ``make``'s own kwargs plain too: a
``reward_fn`` cannot be written to JSON). Importing this module registers them, and so does
``import maya_mj`` in a process that has already imported Gymnasium (see
:func:`maya_mj.register_gymnasium_envs`). Gymnasium 1.x loads no plugins: it dropped
``load_plugin_envs`` and its ``gymnasium.envs`` entry points in 1.0, so a packaging entry
point would never be read. The id's ``module:`` prefix above is Gymnasium's own way to name
the module that registers an environment, and works in a fresh interpreter.

**Episodes**: the world (HD map, compiled MuJoCo model, fleet) is built at the first
``reset`` and again only when the scene options change (``reset(options={"scene_options":
{...}})``); each ``reset`` after that starts it again (:meth:`Simulation.reset`: 2 ms on
the highway and 4 ms in town on a 2-vCPU VM, against a second to build it). The
traffic's vehicle types (car, SUV, truck in each slot) are what the compiled model holds:
they are drawn once per environment, from ``fleet_seed``. Everything else of an episode
(where the vehicles start, their drivers, routes, the ego's start) comes from ``reset``'s
seed, so a seed gives the same episode whatever ran before.

**Action**: the ego's controls, ``Box(6)``: throttle in [-1, 1] (negative: reverse),
brake, hand brake in [0, 1], steering in [-1, 1] (positive: left), and the left and right
signals (on above 0.5). One step holds them for ``frame_skip`` control ticks (default 2:
10 Hz). The rest of the traffic is the basic planner's.

**Observations** (a ``Dict``; choose with ``observations``):

- ``ego``: speed (m/s), acceleration, lane offset (m, left of the lane's centre), heading
  against the lane (rad), lane width, and the planner's intent for the ego's situation;
- ``vehicles``: the ``num_vehicles`` nearest others in the ego frame (x forward, y left):
  x, y, relative velocity along x and y, relative yaw, and 1 for a present row;
- ``map``: ``map_points`` points of the centre lines of the ego's left neighbour, its lane
  and its right neighbour (rows in that order), every 5 m ahead, in the ego frame (0 with a
  mask where the lane is not there, beside or ahead of the ego);
- ``lidar``: the range of every ray of the roof LIDAR (``range`` where nothing was hit);
- ``camera``: the dash camera's RGB image, without shadows (with them, on Mesa's CPU
  rasteriser a frame also depends on the one drawn before it, so a seed's first
  observation in a new environment and after a reset would differ).

**Reward** (replace it with ``reward_fn(env, info) -> float``): progress, the distance
along the road this step over 30 m/s × the step; minus 0.1 × (lane offset / half the lane
width)², minus 10 for a collision, minus 5 for leaving the road. An episode **terminates**
on a collision, on leaving the road (more than a lane width off any lane) or when the ego
leaves the map, and is **truncated** after ``max_steps``. ``info["ego_left"]`` says why it
left the map: at a road's end (``end_of_road``, no penalty), or pushed off its lane or
overturned in a crash, which count as leaving the road, as the MJX batch scores them.

**Rendering**: the skeleton view (:mod:`maya_mj.render.skeleton`, the map from above with
every vehicle, its intent and planned path), 640 × 360, following the ego.
``render_mode="rgb_array"`` returns it; ``"human"`` shows it in a window at ``render_fps``
(real time), drawn by pygame (``pip install pygame-ce``; highway-env brings it): the
project's OpenCV is opencv-python-headless, whose ``imshow`` has no window system to open
one on. Without pygame, or without a display (SDL falling back to its ``offscreen``
driver), ``render_mode="human"`` is refused at construction with what to do; an explicit
``SDL_VIDEODRIVER=dummy`` or ``offscreen`` draws to no window, on purpose (tests).
"""

from __future__ import annotations

import json
import numbers
import os
from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from maya_mj import register_gymnasium_envs
from maya_mj.io.client import ACTION_HIGH, ACTION_LOW, Controls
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


VIEW_SIZE = (640, 360)  # px: the skeleton view that render() draws


def observation_space(
    observations: tuple[str, ...],
    num_vehicles: int = 8,
    map_points: int = 12,
    lidar_rays: int = 2000,
    camera_size: tuple[int, int] = (96, 128),
) -> spaces.Dict:
    """The ``Dict`` space of ``observations`` (see the module's docstring); the MJX batch
    (:mod:`maya_mj.bridge.vector_env`) has the same parts."""
    big = 1e4  # m, m/s: beyond anything on a map
    parts = {
        "ego": spaces.Box(-big, big, (6,), np.float32),
        "vehicles": spaces.Box(-big, big, (num_vehicles, 6), np.float32),
        "map": spaces.Box(-big, big, (3, map_points, 3), np.float32),
        "lidar": spaces.Box(0.0, big, (lidar_rays,), np.float32),
        "camera": spaces.Box(0, 255, (*camera_size, 3), np.uint8),
    }
    return spaces.Dict({k: parts[k] for k in observations})


class MayaDrivingEnv(gym.Env):
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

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
        scene_options: dict | None = None,
        fleet_seed: int = 0,
    ) -> None:
        if isinstance(observations, str):
            raise ValueError(f"observations={observations!r}: a tuple of names, as ('ego',)")
        unknown = [o for o in observations if o not in OBSERVATIONS]
        if unknown or not observations:
            raise ValueError(f"observations {unknown or '()'}: choose from {list(OBSERVATIONS)}")
        if scene not in ("highway", "urban"):
            raise ValueError(f"scene={scene!r} must be highway or urban")
        for name, value, least in (
            ("num_vehicles", num_vehicles, 1),
            ("map_points", map_points, 1),
            ("frame_skip", frame_skip, 1),
            ("max_steps", max_steps, 1),
            ("lidar_rays", lidar_rays, 1),
            ("fleet_seed", fleet_seed, 0),
        ):
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise ValueError(f"{name}={value!r}: must be a whole number, at least {least}")
        if (
            not isinstance(camera_size, tuple | list)
            or len(camera_size) != 2
            or not all(isinstance(v, numbers.Integral) and v >= 1 for v in camera_size)
        ):
            raise ValueError(f"camera_size={camera_size!r}: must be (height, width) in pixels")
        if reward_fn is not None and not callable(reward_fn):
            raise ValueError(f"reward_fn={reward_fn!r}: must be a function (env, info) -> float")
        _check_scene_options(scene, scene_options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r}: choose from {self.metadata['render_modes']}"
            )
        self.scene, self.observations = scene, tuple(observations)
        self.scene_options = dict(scene_options or {})
        self.fleet_seed = int(fleet_seed)
        self.num_vehicles, self.map_points = num_vehicles, map_points
        self.frame_skip, self.max_steps = frame_skip, max_steps
        self.reward_fn = reward_fn or default_reward
        self.lidar_rays, self.camera_size = lidar_rays, camera_size
        self.render_mode = render_mode
        self._window = None
        if render_mode == "human":
            _open_display()
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        self.observation_space = observation_space(
            self.observations, num_vehicles, map_points, lidar_rays, camera_size
        )
        self.sim: Simulation | None = None
        self.sensors = None
        self._world_key: str | None = None

    @property
    def step_seconds(self) -> float:
        return self.frame_skip * (self.sim.control_dt if self.sim else 0.05)

    def _build(self) -> None:
        """The world for the scene and its options: map, compiled model, fleet, sensors.
        Once per environment, or when the options change: it costs a second or more."""
        from maya_mj.world.registry import build_scene_map

        if self.sensors is not None:
            self.sensors.close()
            self.sensors = None
        hd_map = build_scene_map(self.scene, self.scene_options)
        self.sim = Simulation(hd_map, SimConfig(seed=self.fleet_seed))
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
                    camera_shadows=False,  # a seed's observations are the same images
                ),
            )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if unknown := sorted(set(options or {}) - {"scene_options"}):
            raise ValueError(f"reset options {unknown}: the environment takes scene_options")
        if options and "scene_options" in options:
            _check_scene_options(self.scene, options["scene_options"])
            self.scene_options = dict(options["scene_options"] or {})
        key = json.dumps([self.scene, self.scene_options], sort_keys=True, default=str)
        if self.sim is None or key != self._world_key:
            self._build()
            self._world_key = key
        world_seed = int(self.np_random.integers(0, 2**31 - 1))
        self.sim.reset(world_seed, keep_fleet=True)  # the fleet, so the model, is kept
        dressing = self.sensors.cameras.dressing if self.sensors and self.sensors.cameras else None
        if dressing is not None:
            dressing.spin = np.zeros_like(dressing.spin)  # the wheels as a new rig has them
        self._ego = self.sim.ego
        self._steps = 0
        self._collisions = 0
        self._station = self._road_station()
        observation, info = self._observe(), self._info(progress=0.0)
        if self.render_mode == "human":
            self.render()
        return observation, info

    def _road_station(self) -> float:
        ego = self.sim.ego
        return float(self.sim._road_station(ego) + ego.station_offset)  # noqa: SLF001

    def step(self, action):
        if self.sim is None:
            raise gym.error.ResetNeeded("call reset() before step(), and after close()")
        try:
            action = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action {action!r}: not an array of 6 numbers") from None
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action of shape {action.shape}: expected {self.action_space.shape} (throttle, "
                "brake, hand brake, steering, left signal, right signal)"
            )
        if not np.isfinite(action).all():
            raise ValueError(f"action {action.tolist()}: NaN or infinite")
        action = np.clip(action, self.action_space.low, self.action_space.high)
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
        self.sim.sense()  # where the step ended, not where its last tick began
        self._steps += 1
        gone = self._ego_gone()
        station = self._station if gone else self._road_station()
        progress, self._station = station - self._station, station
        info = self._info(progress=progress)
        info["ego_left_map"] = gone
        # Why it left: leaving the map at a road's end pays nothing; pushed off its lane or
        # overturned in a crash is leaving the road, as the MJX environment scores it.
        info["ego_left"] = self._ego.left if gone else None
        if gone and self._ego.left in ("off_road", "overturned"):
            info["off_road"] = True
        terminated = bool(gone or info["collision"] or info["off_road"])
        truncated = self._steps >= self.max_steps and not terminated
        observation = (
            self._observe()
            if not gone  # the last one seen, as a copy: a caller may hold the earlier one
            else {k: v.copy() for k, v in self._last_observation.items()}
        )
        if self.render_mode == "human":
            self.render()
        return observation, self.reward_fn(self, info), terminated, truncated, info

    def _ego_gone(self) -> bool:
        ego = self.sim.agents.get(EGO_SLOT)
        return ego is None or ego.uid != self._ego.uid

    def _info(self, progress: float) -> dict:
        sim = self.sim
        ego = sim.agents.get(EGO_SLOT)
        collided = any(self._ego.uid in pair[1:] for pair in sim.collisions[self._collisions :])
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
            "ego_left_map": False,  # the same keys at reset as at a step
            "ego_left": None,
        }

    def _observe(self) -> dict:
        out = observe(self.sim, self.num_vehicles, self.map_points, self.observations, self.sensors)
        self._last_observation = out
        return out

    def render(self):
        """The skeleton view now: an RGB array (``rgb_array``), or shown in the window
        (``human``, which :meth:`reset` and :meth:`step` call by themselves)."""
        if self.render_mode is None or self.sim is None:
            return None
        from maya_mj.render.skeleton import SkeletonConfig, SkeletonView

        if getattr(self, "_view_map", None) is not self.sim.map:
            width, height = VIEW_SIZE
            self._view = SkeletonView(self.sim.map, SkeletonConfig(width=width, height=height))
            self._view_map = self.sim.map
        frame = self._view.render(self.sim.drawn_vehicles(), self.sim.time)
        rgb = np.ascontiguousarray(frame[..., ::-1])  # BGR to RGB
        if self.render_mode == "rgb_array":
            return rgb
        self._show(rgb)
        return None

    def _show(self, rgb: np.ndarray) -> None:
        import pygame

        if self._window is None:
            self._window = pygame.display.set_mode(VIEW_SIZE)
            pygame.display.set_caption(f"maya_mj/{self.scene}")
            self._clock = pygame.time.Clock()
        pygame.event.pump()  # keeps the window responsive
        self._window.blit(pygame.surfarray.make_surface(rgb.swapaxes(0, 1)), (0, 0))
        pygame.display.flip()
        self._clock.tick(self.metadata["render_fps"])

    def close(self) -> None:
        if self.sensors is not None:
            self.sensors.close()
            self.sensors = None
        self.sim, self._world_key = None, None  # a reset after this builds the world anew
        if self.render_mode == "human":
            import pygame

            pygame.display.quit()
            self._window = None


def _check_scene_options(scene: str, options: dict | None) -> None:
    """Refuse, by name, a scene option that the scene's config does not have: the map
    builder reads only the keys it knows (a run's whole config may go to it), so a typo
    here would build the default map in silence."""
    from dataclasses import fields

    from maya_mj.world.registry import scene_config_type

    if options is None:
        return
    if not hasattr(options, "keys"):
        raise ValueError(f"scene_options={options!r}: a dict of the scene's config")
    known = [f.name for f in fields(scene_config_type(scene))]
    if unknown := sorted(set(options) - set(known)):
        raise ValueError(f"scene_options {unknown}: not options of scene {scene!r}; have {known}")


def _open_display() -> None:
    """Refuse ``render_mode="human"`` now, saying why and what to do, where no window can
    be shown: rather than at the first frame, or never (SDL falls back to drawing off
    screen in silence)."""
    try:
        import pygame
    except ImportError as error:
        raise gym.error.DependencyNotInstalled(
            'render_mode="human" shows the skeleton view in a pygame window: pip install '
            "pygame-ce (the project's OpenCV, opencv-python-headless, opens no windows); "
            'or use render_mode="rgb_array" and show the frames yourself'
        ) from error
    pygame.display.init()
    driver = pygame.display.get_driver()
    if driver in ("offscreen", "dummy") and os.environ.get("SDL_VIDEODRIVER") != driver:
        pygame.display.quit()
        raise RuntimeError(
            f'render_mode="human" found no display: SDL fell back to its {driver!r} driver, '
            "which draws to no window. Run it on a desktop (an X or Wayland session: DISPLAY "
            'or WAYLAND_DISPLAY set), or use render_mode="rgb_array"; set '
            f"SDL_VIDEODRIVER={driver} to draw to no window on purpose"
        )


def register() -> None:
    """Register ``maya_mj/Highway-v0`` and ``maya_mj/Urban-v0`` (see the module's
    docstring)."""
    register_gymnasium_envs()


register()
