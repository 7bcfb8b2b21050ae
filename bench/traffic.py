"""Traffic speed on one core: the highway scene with planning, control and physics, no views.

    python bench/traffic.py [--counts 20 50] [--seconds 120] [--scene highway]

Each count is a fresh world (seed 0) run for ``--seconds`` of simulated time after 10 s of
warm-up. Prints simulated vehicle-seconds per wall-clock second, and where the time went.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from maya_mj.sim import SimConfig, Simulation, TrafficConfig  # noqa: E402
from maya_mj.world.registry import build_scene_map  # noqa: E402


def measure(scene: str, count: int, seconds: float) -> dict:
    traffic = TrafficConfig(vehicles=count)
    sim = Simulation(build_scene_map(scene), SimConfig(seed=0, traffic=traffic))
    sim.run(10.0)
    physics = 0.0
    step = sim.fleet.step

    def timed_step(substeps: int = 1) -> None:
        nonlocal physics
        start = time.perf_counter()
        step(substeps)
        physics += time.perf_counter() - start

    sim.fleet.step = timed_step
    on_map = 0.0
    start = time.perf_counter()
    for at_readout in sim.steps(seconds):
        on_map += len(sim.agents) * sim.control_dt
        if at_readout:
            sim.planner.plan_paths(list(sim.agents.values()), sim.time)
            sim.readout()
    wall = time.perf_counter() - start
    return {
        "vehicles": count,
        "vehicle_seconds_per_s": on_map / wall,
        "physics_share": physics / wall,
        "collisions": len(sim.collisions),
    }


def pin_to_one_core() -> str:
    """Run on one core (where the OS allows it); the machine, for the header."""
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[20, 50])
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--scene", choices=["highway", "urban"], default="highway")
    args = parser.parse_args()
    print(
        f"# {pin_to_one_core()}; "
        f"{args.scene}, {args.seconds:g} s simulated per row, control 20 Hz, physics 200 Hz, "
        "readouts 5 Hz"
    )
    print(f"{'vehicles':>8} {'vehicle-s/s':>12} {'physics share':>14} {'collisions':>11}")
    for count in args.counts:
        row = measure(args.scene, count, args.seconds)
        print(
            f"{row['vehicles']:>8} {row['vehicle_seconds_per_s']:>12,.0f} "
            f"{row['physics_share']:>13.0%} {row['collisions']:>11}"
        )


if __name__ == "__main__":
    main()
