"""Sensor speed: a 10,000-ray LIDAR scan and the three cameras, in the highway with traffic.

    MUJOCO_GL=egl python bench/sensors.py [--rays 10000] [--width 640 --height 480]

The LIDAR runs on one core (median of 200 scans, the traffic moving between them); the
cameras render at the given resolution (frames per second of all three together, and of
one). Under ``MUJOCO_GL=egl`` a CPU machine renders with Mesa and a GPU one with the
NVIDIA driver.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")

from maya_mj.sensors.lidar import LidarConfig  # noqa: E402
from maya_mj.sensors.suite import EgoSensors, SensorConfig  # noqa: E402
from maya_mj.sim import SimConfig, Simulation  # noqa: E402
from maya_mj.world.highway import HighwayConfig, build_highway  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=10_000)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--scans", type=int, default=200)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--no-cameras", action="store_true")
    args = parser.parse_args()
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=0))
    for _ in range(200):
        sim.step()
    cfg = SensorConfig(
        lidar=LidarConfig(rays=args.rays),
        camera_width=args.width,
        camera_height=args.height,
        cameras=not args.no_cameras,
    )
    sensors = EgoSensors(sim, cfg)
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"MUJOCO_GL={os.environ['MUJOCO_GL']}; highway, {len(sim.agents)} vehicles"
    )
    times, points = [], []
    for _ in range(args.scans):
        sim.step()
        t0 = time.perf_counter()
        scan = sensors.scan()
        times.append(time.perf_counter() - t0)
        points.append(len(scan.points))
    print(
        f"lidar {args.rays:,} rays: median {statistics.median(times) * 1e3:.2f} ms a scan "
        f"(p90 {sorted(times)[int(0.9 * len(times))] * 1e3:.2f} ms), "
        f"{statistics.mean(points):,.0f} points"
    )
    if sensors.cameras is not None:
        rig = sensors.cameras
        rig.render(sim.view_data(), sensors.body)  # contexts and textures up
        t0 = time.perf_counter()
        for _ in range(args.frames):
            sim.step()
            rig.render(sim.view_data(), sensors.body)
        elapsed = time.perf_counter() - t0
        print(
            f"cameras {args.width}x{args.height}: {args.frames / elapsed:.1f} frames/s of all "
            f"three, {3 * args.frames / elapsed:.1f} camera images/s"
        )
    sensors.close()


if __name__ == "__main__":
    main()
