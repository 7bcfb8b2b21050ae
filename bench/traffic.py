"""Traffic speed on one core: the highway scene with planning, control and physics, no views.

    python bench/traffic.py [--counts 20 50] [--seconds 120] [--scene highway] [--parts]

Each count is a fresh world (seed 0) run for ``--seconds`` of simulated time after 10 s of
warm-up. Prints simulated vehicle-seconds per wall-clock second and the physics' share of
the time; ``--parts`` also prints each part's µs a control tick (a timer around each).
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

# The parts of a control tick that --parts times: (label, owner attribute or "", method).
PARTS = (
    ("physics", "fleet", "step"),
    ("planner", "planner", "plan"),
    ("sensing", "", "_sense"),
    ("readout", "", "readout"),
    ("controllers", "", "_control"),
    ("paths", "planner", "plan_paths"),
    ("respawns", "", "_respawn"),
    ("collisions", "", "_check_collisions"),
)


def _timed(owner, method: str, totals: dict, label: str) -> None:
    """Wrap ``owner.method`` (on the instance) so that its wall time adds to ``totals[label]``."""
    inner = getattr(owner, method)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[label] += time.perf_counter() - start

    setattr(owner, method, timed)


def measure(scene: str, count: int, seconds: float, parts: bool = False) -> dict:
    """Simulated vehicle-seconds per wall second, the physics' share of the wall time, and
    with ``parts`` each part's µs a control tick (``PARTS``; what is left is ``other``)."""
    traffic = TrafficConfig(vehicles=count)
    sim = Simulation(build_scene_map(scene), SimConfig(seed=0, traffic=traffic))
    sim.run(10.0)
    timed = PARTS if parts else PARTS[:1]  # the physics alone, for its share
    totals = {label: 0.0 for label, _, _ in timed}
    for label, owner, method in timed:
        _timed(getattr(sim, owner) if owner else sim, method, totals, label)
    on_map = 0.0
    ticks = 0
    start = time.perf_counter()
    for at_readout in sim.steps(seconds):
        on_map += len(sim.agents) * sim.control_dt
        ticks += 1
        if at_readout:
            sim.planner.plan_paths(list(sim.agents.values()), sim.time)
            sim.readout()
    wall = time.perf_counter() - start
    row = {
        "vehicles": count,
        "vehicle_seconds_per_s": on_map / wall,
        "physics_share": totals["physics"] / wall,
        "collisions": len(sim.collisions),
    }
    if parts:
        row["us_per_tick"] = {k: v / ticks * 1e6 for k, v in totals.items()}
        row["us_per_tick"]["other"] = (wall - sum(totals.values())) / ticks * 1e6
        row["us_per_tick"]["total"] = wall / ticks * 1e6
    return row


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
    parser.add_argument("--parts", action="store_true", help="also where a tick's time goes")
    args = parser.parse_args()
    print(
        f"# {pin_to_one_core()}; "
        f"{args.scene}, {args.seconds:g} s simulated per row, control 20 Hz, physics 200 Hz, "
        "readouts 5 Hz"
    )
    print(f"{'vehicles':>8} {'vehicle-s/s':>12} {'physics share':>14} {'collisions':>11}")
    for count in args.counts:
        row = measure(args.scene, count, args.seconds, args.parts)
        print(
            f"{row['vehicles']:>8} {row['vehicle_seconds_per_s']:>12,.0f} "
            f"{row['physics_share']:>13.0%} {row['collisions']:>11}"
        )
        if args.parts:
            print("         µs a control tick: " + ", ".join(
                f"{label} {us:,.0f}" for label, us in row["us_per_tick"].items()))  # fmt: skip


if __name__ == "__main__":
    main()
