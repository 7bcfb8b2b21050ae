"""Running a scene from a config: build the map and the traffic, step, draw, summarise.

``python -m maya_mj`` (see :mod:`maya_mj.__main__`) is a thin Hydra wrapper around
:func:`run`, which tests and the data generator call directly.
"""

from __future__ import annotations

import collections
import json
import math
import numbers
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from maya_mj.record.cli import UsageError, check_field_types
from maya_mj.record.files import check_writable
from maya_mj.sim import SimConfig, Simulation, TrafficConfig
from maya_mj.traffic.control import ControlConfig, PIDGains, default_control
from maya_mj.traffic.intents import Intent
from maya_mj.traffic.planner import PlannerConfig
from maya_mj.vehicle.params import DrivingConditions
from maya_mj.world.hd_map import HDMap
from maya_mj.world.registry import SCENES, build_scene_map


class RunConfigError(ValueError):
    """A bad option; the message names it and says what is allowed."""


def build_map(cfg: DictConfig | dict) -> HDMap:
    """The HD map of the configured scene; its options sit at the config's top level."""
    name = cfg.get("scene_name")
    if name not in SCENES:
        raise RunConfigError(f"scene={name!r} is not a scene; have {sorted(SCENES)}")
    return build_scene_map(name, cfg)


def sim_config(cfg: DictConfig | dict) -> SimConfig:
    traffic = cfg.get("traffic") or {}
    if isinstance(traffic, DictConfig):
        traffic = OmegaConf.to_container(traffic)
    return SimConfig(
        seed=int(cfg.get("seed", 0)),
        planner=_options(PlannerConfig, "planner", _plain(cfg.get("planner"))),
        control=_control_config(_plain(cfg.get("control"))),
        control_frequency=cfg.get("control_frequency", 5),
        log_frequency=cfg.get("log_frequency", 20),
        traffic=_options(TrafficConfig, "traffic", traffic),
        conditions=DrivingConditions(
            traction=float(cfg.get("traction", 0.5)),
            forward_slip_limit=float(cfg.get("forward_slip_limit", 0.1)),
            sideway_slip_limit=float(cfg.get("sideway_slip_limit", 0.1)),
        ),
    )


def _options(config_type, prefix: str, options: dict):
    """``config_type(**options)``, refusing unknown keys by their full name."""
    known = {f.name for f in fields(config_type)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise RunConfigError(
            f"{', '.join(f'{prefix}.{k}' for k in unknown)}: not an option; have {sorted(known)}"
        )
    try:
        check_field_types(config_type, options, f"{prefix}.")
    except UsageError as error:
        raise RunConfigError(str(error)) from None
    return config_type(**options)


def _plain(node) -> dict:
    if node is None:
        return {}
    return OmegaConf.to_container(node) if isinstance(node, DictConfig) else dict(node)


def _control_config(options: dict) -> ControlConfig:
    """The defaults with the configured gains and limits laid over them."""
    control = default_control()
    for loop in ("steer", "speed"):
        if loop in options:
            gains = getattr(control, loop)
            setattr(control, loop, PIDGains(**{**gains.__dict__, **options.pop(loop)}))
    for key, value in options.items():
        if not hasattr(control, key):
            raise RunConfigError(f"control.{key} is not a control option")
        setattr(control, key, value)
    return control


def make_simulation(cfg: DictConfig | dict) -> Simulation:
    if cfg.get("ego", "planner") != "planner":
        raise RunConfigError(
            f"ego={cfg.get('ego')!r}: only ego=planner (the basic planner drives the ego "
            "vehicle) is available here"
        )
    sim = Simulation(build_map(cfg), sim_config(cfg))
    start = cfg.get("start_position")
    if start is not None:
        if len(start) != 3 or not all(math.isfinite(float(v)) for v in start):
            raise RunConfigError(f"start_position={list(start)!r} must be [x, y, yaw]")
        sim.place_ego(float(start[0]), float(start[1]), float(start[2]))
    return sim


def run(cfg: DictConfig | dict, online=None) -> dict[str, Any]:
    """Run the configured scene; returns the summary that the CLI prints. ``online``: a
    function of the simulation that returns an overlay (``update()``, ``drawn_vehicles()``,
    ``zones``, ``metrics.summary()``), e.g. :func:`maya_mj.bridge.online.from_config`'s."""
    try:
        duration = float(cfg.get("duration", 60.0))
    except (TypeError, ValueError):
        raise RunConfigError(f"duration={cfg.get('duration')!r}: not a number of seconds") from None
    if not 0 < duration < math.inf:
        raise RunConfigError(f"duration={duration} must be a positive number of seconds")
    _check_outputs(cfg)
    if cfg.get("predict") and online is None:  # before the world is built
        raise RunConfigError(
            "predict=: seer in the loop is maya_mj.bridge.online.run (or python -m maya_mj)"
        )
    paced = _paced(cfg)
    sim = make_simulation(cfg)
    online = online(sim) if online is not None else None
    view = None if cfg.get("nographics", False) else _make_view(cfg, sim, online)
    counts: collections.Counter = collections.Counter()
    video = None
    if view is not None and cfg.get("video"):
        from maya_mj.render.video import VideoWriter

        video = VideoWriter(cfg["video"], fps=1.0 / (cfg.get("video_frequency", 10) * 0.01))
    frame_ticks = max(1, round(cfg.get("video_frequency", 10) * 0.01 / sim.control_dt))
    sensors = _make_sensors(cfg, sim)
    dumper = _make_dumper(cfg, sensors)
    streams = _make_streams(cfg, sim, sensors)
    last_frame = None
    start = time.perf_counter()
    clock = start  # the pacing's origin: the wall time at which the world's time was 0
    progress = _progress(cfg, duration)
    try:
        for at_readout in sim.steps(duration, streams.before_step if streams else None):
            if streams is not None:
                streams.after_step()
            if paced:  # pace the world to the wall clock
                ahead = clock + sim.time / paced - time.perf_counter()
                if ahead > 0:
                    time.sleep(ahead)
                elif ahead < -PACING_SLACK:  # a stall is not made up in a burst of frames
                    clock -= ahead
            if at_readout:
                sim.planner.plan_paths(list(sim.agents.values()), sim.time)
                for frame in sim.readout():
                    counts[Intent(frame.intent).label] += 1
                if online is not None:
                    online.update()
            # A video draws every frame; frame= alone is drawn once, at the end.
            if video is not None and sim.tick % frame_ticks == 0:
                last_frame = view(sim)
                video.write(last_frame)
            if dumper is not None:
                dumper.update()
            if progress is not None:
                progress.update(sim.time)
    except BaseException:
        if video is not None:
            video.abort()
        raise
    finally:
        if progress is not None:
            progress.close()
        if streams is not None:
            streams.close()
        if sensors is not None:
            sensors.close()
    if video is not None:
        video.close()
    if view is not None and cfg.get("frame"):
        from maya_mj.render.video import write_image

        write_image(cfg["frame"], last_frame if last_frame is not None else view(sim))
    wall = time.perf_counter() - start
    vehicle_seconds = len(sim.kinds) * duration
    return {
        "scene": sim.map.name,
        "seed": sim.cfg.seed,
        "simulated_s": round(sim.time, 3),
        "vehicles": len(sim.kinds),
        "vehicles_seen": sim.vehicles_seen,
        "readouts_by_intent": dict(sorted(counts.items())),
        "lane_changes": sum(
            not (c["aborted"] or c["returning"]) for c in sim.completed_lane_changes
        ),
        "collisions": len(sim.collisions),
        "red_light_violations": len(sim.red_light_violations),
        "wall_s": round(wall, 2),
        "vehicle_seconds_per_s": round(vehicle_seconds / wall, 1),
        "video": str(video.path) if video is not None else None,
        "dumped_files": len(dumper.written) if dumper is not None else 0,
        "streams": streams.stats() if streams is not None else {},
        "online": (
            {k: v for k, v in online.metrics.summary().items() if k != "latencies_s"}
            if online is not None
            else None
        ),
    }


def _number(cfg, key: str, default, whole: bool = False) -> float | int | None:
    """``cfg[key]`` as a number (numpy's and text that spells one too), None if it is none;
    with ``whole``, None for one with a fraction (a seed of 1.5 ran as 1)."""
    value = cfg.get(key, default)
    if isinstance(value, bool):
        return None
    try:
        number = float(value) if not isinstance(value, numbers.Real) else value
    except (TypeError, ValueError):
        return None
    if whole:
        return int(number) if math.isfinite(number) and number == int(number) else None
    return float(number)


def _writes_images(suffix: str) -> bool:
    import cv2  # here: the core loads OpenCV only to draw

    return bool(cv2.haveImageWriter(f"x{suffix}"))


def _check_outputs(cfg) -> None:
    """Refuse, before any work, what a run could not draw or write at its end: a drawing
    where ``nographics`` draws nothing, a format that is not one, a folder that cannot be
    made, a video rate that is no rate, a picture of no size, and a seed that is none."""
    seed = _number(cfg, "seed", 0, whole=True)
    if seed is None or seed < 0:
        raise RunConfigError(f"seed={cfg.get('seed')!r}: must be a whole number, at least 0")
    for key in ("width", "height"):
        value = _number(cfg, key, 16, whole=True)
        if value is None or value < 16:
            raise RunConfigError(f"{key}={cfg.get(key)!r}: must be a whole number of pixels, >= 16")
    for key, default in (("pixels_per_metre", 6.0), ("video_frequency", 10)):
        value = _number(cfg, key, default)
        if value is None or not 0 < value < math.inf:
            raise RunConfigError(f"{key}={cfg.get(key)!r}: must be a positive number")
    for key in ("video", "frame"):
        value = cfg.get(key)
        if not value:
            continue
        if cfg.get("nographics", False):
            raise RunConfigError(f"{key}={value}: nographics=true draws nothing; drop one")
        suffix = Path(str(value)).suffix.lower()
        if key == "video" and suffix not in (".mp4", ".avi"):
            raise RunConfigError(f"{key}={value}: the file must end in .mp4 or .avi")
        if key == "frame" and suffix and not _writes_images(suffix):
            raise RunConfigError(f"{key}={value}: OpenCV writes no {suffix} images")
        try:
            check_writable(key, str(value))
        except ValueError as error:
            raise RunConfigError(str(error)) from None


# s of wall time the paced world may fall behind the clock and catch up by running faster
# (the frames of a second behind, in a burst, would overflow an outside driver's queue):
# further behind (the first tick's compilation, a slow frame), the clock starts again.
PACING_SLACK = 0.1


def _paced(cfg) -> float | None:
    """The simulated seconds per wall second to pace the world to (``realtime=true``, for
    an outside driver: ``realtime_factor``, 1 by default), or None for as fast as it can.
    ``batchmode=true`` is the paper's data collection: no window (there never is one here,
    drawing is offscreen) and no pacing, with the dumps, streams and video as set;
    ``realtime=true`` beside it is a contradiction, refused rather than one silently
    dropped."""
    batchmode, realtime = cfg.get("batchmode", False), cfg.get("realtime", False)
    for key, value in (("batchmode", batchmode), ("realtime", realtime)):
        if not isinstance(value, bool):
            raise RunConfigError(f"{key}={value!r}: must be true or false")
    if batchmode and realtime:
        raise RunConfigError(
            "realtime=true: batchmode=true runs as fast as it can, not to the wall clock; "
            "drop one of them"
        )
    factor = cfg.get("realtime_factor", 1.0)
    if isinstance(factor, bool) or not isinstance(factor, int | float) or not 0 < factor < math.inf:
        raise RunConfigError(
            f"realtime_factor={factor!r}: must be a positive number (simulated seconds per "
            "wall second)"
        )
    if factor != 1.0 and not realtime:
        raise RunConfigError(
            f"realtime_factor={factor!r} paces realtime=true, which is not set: add "
            "realtime=true, or drop realtime_factor"
        )
    return float(factor) if realtime else None


STREAM_OPTIONS = (
    "log_port",
    "log_port_lidar",
    "log_port_image",
    "log_port_hd_map",
    "control_port",
    "control_token",
    "log_frequency",
    "log_lidar_frequency",
    "log_image_frequency",
    "log_hd_map_frequency",
)
DUMP_OPTIONS = (
    "dump_png",
    "dump_lidar",
    "dump_hd_map",
    "dump_png_frequency",
    "dump_lidar_frequency",
    "dump_hd_map_frequency",
    "lidar_format",
)


def _make_sensors(cfg, sim: Simulation):
    """The ego's sensors, if a dump or a stream needs them (cameras only for images)."""
    lidar_use = cfg.get("dump_lidar") or cfg.get("log_port_lidar")
    image_use = cfg.get("dump_png") or cfg.get("log_port_image")
    if not (lidar_use or image_use):
        return None
    from maya_mj.sensors.lidar import LidarConfig
    from maya_mj.sensors.suite import EgoSensors, SensorConfig

    lidar, cameras = _plain(cfg.get("lidar", {})), _plain(cfg.get("cameras", {}))
    if "vertical_fov" in lidar:
        lidar["vertical_fov"] = tuple(float(v) for v in lidar["vertical_fov"])
    sensors = SensorConfig(
        lidar=_options(LidarConfig, "lidar", lidar),
        camera_width=int(cameras.get("width", 640)),
        camera_height=int(cameras.get("height", 480)),
        cameras=bool(image_use),
        no_bbox=bool(cfg.get("no_bbox", False)),
        no_vehicle_name=bool(cfg.get("no_vehicle_name", False)),
    )
    try:
        return EgoSensors(sim, sensors)
    except ValueError as error:
        raise RunConfigError(str(error)) from error


def _make_dumper(cfg, sensors):
    """The dump writer, if any ``dump_*`` option is on."""
    if not (cfg.get("dump_png") or cfg.get("dump_lidar") or cfg.get("dump_hd_map")):
        return None
    from maya_mj.sensors.suite import DumpConfig, Dumper

    if sensors is None:  # dump_hd_map alone
        raise RunConfigError("dump_hd_map needs dump_lidar or dump_png as well, for now")
    options = {key: cfg[key] for key in DUMP_OPTIONS if cfg.get(key) is not None}
    try:
        return Dumper(sensors, DumpConfig(out=str(cfg.get("dump_dir", "dumps")), **options))
    except ValueError as error:
        raise RunConfigError(str(error)) from error


def _make_streams(cfg, sim: Simulation, sensors):
    """The streaming ports and the control port, if any is configured."""
    from maya_mj.io.shm import RingError
    from maya_mj.io.streams import StreamConfig, Streams

    options = {key: cfg[key] for key in STREAM_OPTIONS if cfg.get(key) is not None}
    streams = StreamConfig(**options)
    if not streams.any:
        return None
    try:
        return Streams(sim, streams, sensors)
    except (ValueError, OSError, RingError) as error:  # a shm name another simulator holds
        raise RunConfigError(f"streams: {error}") from error


def _make_view(cfg, sim: Simulation, online=None):
    """A function of the simulation that returns the current frame (BGR)."""
    if cfg.get("skeleton", False):
        from maya_mj.render.skeleton import SkeletonConfig, SkeletonView

        view = SkeletonView(
            sim.map,
            SkeletonConfig(
                width=cfg.get("width", 960),
                height=cfg.get("height", 540),
                pixels_per_metre=cfg.get("pixels_per_metre", 6.0),
            ),
        )
        if online is not None:
            return lambda s: view.render(
                online.drawn_vehicles(), s.time, caption=_caption(s), risk_zones=online.zones
            )
        return lambda s: view.render(s.drawn_vehicles(), s.time, caption=_caption(s))
    from maya_mj.render.chase import ChaseCamera, ChaseCameraConfig
    from maya_mj.render.dressing import VehicleDressing

    camera = ChaseCamera(
        sim.scene.model,
        ChaseCameraConfig(
            camera_distance=cfg.get("camera_distance", 5.0),
            camera_height=cfg.get("camera_height", 1.5),
            camera_look_at_height=cfg.get("camera_look_at_height", 0.5),
            width=cfg.get("width", 960),
            height=cfg.get("height", 540),
        ),
        VehicleDressing(sim.fleet, sim.scene.model, sim.scene.view_body),
    )

    def chase(s: Simulation):
        s.scene.show_lights(s.time)
        ego = s.ego
        x, y, yaw = (ego.x, ego.y, ego.yaw) if ego is not None else (0.0, 0.0, 0.0)
        return camera.render(s.view_data(), x, y, yaw)[:, :, ::-1].copy()

    return chase


def _caption(sim: Simulation) -> str:
    ego = sim.ego
    if ego is None:
        return f"{sim.map.name}  t={sim.time:6.1f}s"
    return (
        f"{sim.map.name}  t={sim.time:6.1f}s  ego {ego.speed * 3.6:5.1f} km/h  "
        f"{Intent(ego.intent).label}"
    )


class _Progress:
    def __init__(self, duration: float) -> None:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        self.bar = Progress(
            TextColumn("simulating"),
            BarColumn(),
            TextColumn("{task.completed:.0f}/{task.total:.0f} s"),
            TimeRemainingColumn(),
            transient=True,
        )
        self.task = self.bar.add_task("sim", total=duration)
        self.bar.start()

    def update(self, t: float) -> None:
        self.bar.update(self.task, completed=t)

    def close(self) -> None:
        self.bar.stop()


def _progress(cfg, duration: float) -> _Progress | None:
    if not cfg.get("progress", True) or duration < 20:
        return None
    return _Progress(duration)


def summary_json(summary: dict) -> str:
    return json.dumps(summary, sort_keys=True)
