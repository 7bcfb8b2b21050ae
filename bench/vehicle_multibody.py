"""The MuJoCo multibody vehicles' cost (maya_mj.vehicle.multibody, the assets), beside the
slip model's, one core: simulated vehicle-seconds per second.

    python bench/vehicle_multibody.py [--counts 1 20] [--seconds 10]

Both drive side by side on a flat pad at part throttle, weaving gently, with no contact
between vehicles. The multibody vehicles step at their assets' 2 ms (MuJoCo's contacts and
joints want it), the slip model at its 5 ms: the comparison is per simulated second.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from maya_mj.vehicle.mjcf import floor_spec  # noqa: E402
from maya_mj.vehicle.multibody import WHEEL_CONTYPE, add_drivable_vehicle  # noqa: E402
from maya_mj.vehicle.params import VEHICLE_TYPES, load_vehicle  # noqa: E402

SPACING = 12.0  # m between the vehicles, side by side
WEAVE = 0.006  # rad at the road wheels
WEAVE_RATE = 2.0  # rad/s


def multibody_rate(count: int, seconds: float) -> float:
    """Simulated vehicle-seconds per second of ``count`` multibody vehicles."""
    types = [load_vehicle(t) for t in VEHICLE_TYPES]
    spec = floor_spec("bench", 0.002, 5000.0, contype=1, conaffinity=1 | WHEEL_CONTYPE)
    for i in range(count):
        add_drivable_vehicle(spec, types[i % 3], f"v{i}", pos=(0.0, i * SPACING, 0.0))
    model = spec.compile()
    data = mujoco.MjData(model)
    throttle = [model.actuator(f"v{i}/throttle").id for i in range(count)]
    steering = [model.actuator(f"v{i}/steering").id for i in range(count)]
    data.ctrl[throttle] = 0.15
    phase = np.arange(count)

    def drive(steps: int) -> None:
        for _ in range(steps // 10):
            data.ctrl[steering] = WEAVE * np.sin(WEAVE_RATE * data.time + phase)
            mujoco.mj_step(model, data, nstep=10)

    drive(500)
    steps = int(seconds / model.opt.timestep)
    start = time.perf_counter()
    drive(steps)
    wall = time.perf_counter() - start
    return count * steps * model.opt.timestep / wall


def slip_rate(count: int, seconds: float) -> float:
    """The same for the slip model (bench/vehicle_physics.py's drive)."""
    from vehicle_physics import measure

    return measure(count, seconds)["vehicle_seconds_per_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 20])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(f"# {platform.processor() or platform.machine()}, one core, MuJoCo {mujoco.__version__}")
    print(f"{'vehicles':>8} {'multibody veh-s/s':>18} {'slip model veh-s/s':>19} {'ratio':>6}")
    for count in args.counts:
        multibody, slip = multibody_rate(count, args.seconds), slip_rate(count, args.seconds)
        print(f"{count:>8} {multibody:>18,.0f} {slip:>19,.0f} {multibody / slip:>6.2f}")


if __name__ == "__main__":
    main()
