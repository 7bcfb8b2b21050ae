"""Vehicle physics speed on one core: vehicle-steps and simulated vehicle-seconds per second.

    python bench/vehicle_physics.py [--counts 1 10 20 50] [--seconds 20] [--kernels]

Vehicles of all three types drive side by side on a flat pad at part throttle, weaving
gently (the steering a 2 rad/s sine, each vehicle in its own phase), so that the tire,
powertrain and suspension paths all run, and nothing collides or tips: a bench that turned
circles at top speed measured the contact solver on rolled-over trucks. Each count is a
fresh model. ``--kernels`` adds the force kernels alone (``vehicle_step`` looped on the
settled fleet, best of five), without MuJoCo's step. The rows go to stdout; nothing is
written.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from maya_mj.vehicle import fleet as fleet_module  # noqa: E402
from maya_mj.vehicle.params import VEHICLE_TYPES, load_vehicle  # noqa: E402
from maya_mj.vehicle.track import track_fleet  # noqa: E402

WEAVE = 0.01  # of the steering's range
WEAVE_RATE = 2.0  # rad/s
WEAVE_UPDATE = 10  # physics steps between steering updates


@numba.njit
def _kernel_loop(steps, kin, road, state, controls, params, curves, conditions, dt, wrench, tel):
    for _ in range(steps):
        fleet_module.vehicle_step(
            kin, road, state, controls, params, curves, conditions, dt, wrench, tel
        )


def kernel_time(fleet, steps: int = 4000) -> float:
    """µs per step of the force kernels alone, on ``fleet``'s state as it stands."""
    args = (fleet._kinematics, fleet.road, fleet.state, fleet.controls(), fleet.arrays,
            fleet.tyre_curves, fleet.packed_conditions, fleet.timestep, fleet._wrench,
            fleet._telemetry)  # fmt: skip
    _kernel_loop(10, *args)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        _kernel_loop(steps, *args)
        best = min(best, (time.perf_counter() - start) / steps * 1e6)
    return best


def measure(count: int, seconds: float, kernels: bool = False) -> dict:
    types = [load_vehicle(t) for t in VEHICLE_TYPES]
    vehicles = [(f"v{i}", types[i % len(types)]) for i in range(count)]
    fleet = track_fleet(vehicles)
    fleet.throttle[:] = 0.4
    phase = np.arange(count)

    def drive(steps: int) -> None:
        for _ in range(steps // WEAVE_UPDATE):
            fleet.steering[:] = WEAVE * np.sin(WEAVE_RATE * fleet.time + phase)
            fleet.step(WEAVE_UPDATE)

    drive(200)  # warm up: compile, settle, get rolling
    steps = int(seconds / fleet.timestep) // WEAVE_UPDATE * WEAVE_UPDATE
    start = time.perf_counter()
    drive(steps)
    wall = time.perf_counter() - start
    if fleet.data.ncon:
        raise RuntimeError(f"{fleet.data.ncon} contacts: the bench's vehicles collided or tipped")
    return {
        "vehicles": count,
        "us_per_step": wall / steps * 1e6,
        "vehicle_steps_per_s": count * steps / wall,
        "vehicle_seconds_per_s": count * steps * fleet.timestep / wall,
        "kernel_us_per_step": kernel_time(fleet) if kernels else float("nan"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 10, 20, 50])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated time per count")
    parser.add_argument("--kernels", action="store_true", help="also time the kernels alone")
    args = parser.parse_args()
    with contextlib.suppress(AttributeError, OSError):  # not every OS pins threads
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"one core used, timestep 5 ms"
    )
    print(
        f"{'vehicles':>8} {'us/step':>9} {'vehicle-steps/s':>16} {'vehicle-s/s':>12}"
        f"{' kernels us/step' if args.kernels else ''}"
    )
    for count in args.counts:
        row = measure(count, args.seconds, args.kernels)
        print(
            f"{row['vehicles']:>8} {row['us_per_step']:>9.1f} "
            f"{row['vehicle_steps_per_s']:>16,.0f} {row['vehicle_seconds_per_s']:>12,.0f}"
            + (f" {row['kernel_us_per_step']:>16.1f}" if args.kernels else "")
        )


if __name__ == "__main__":
    main()
