"""MJX backend throughput: vehicle-steps per second as the number of worlds grows.

    python bench/mjx_rollout.py [--worlds 1,16,256,1024,4096,16384] [--vehicles 20]
        [--scene highway|urban] [--seconds 10] [--plot docs/mjx_rollout.png]
        [--cpu-rate VEHICLE_S_PER_S] [--mass-matrix diagonal|sparse|dense] [--devices N]
    python bench/mjx_rollout.py --from-json run.json --plot docs/mjx_rollout.png

Each world is the highway, its ramps' traffic included, or the default town with its
lights and junctions (``--scene urban``), under the defaults of
:class:`~maya_mj.backends.mjx.world.WorldConfig`, with ``--vehicles`` vehicles of all three
types; a vehicle-step is one 5 ms physics step of one vehicle, with its share of planning
(20 Hz) and control included. The first chunk (compilation) is not timed. ``--cpu-rate``
puts the CPU backend's simulated vehicle-seconds per second per core (bench/traffic.py) on
the plot. The worlds are shared out over all visible devices (``--devices N``: the first
N), as :func:`maya_mj.backends.mjx.world.rollout` does; the peak memory is theirs together.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import jax
import numpy as np

from maya_mj.backends.mjx.physics import DEFAULT_MASS_MATRIX, LAYOUTS
from maya_mj.backends.mjx.world import World, WorldConfig, world_sharding
from maya_mj.record.files import save_figure, write_atomic
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban


def measure(world: World, worlds: int, seconds: float, chunk: int, devices: list) -> dict:
    if worlds % len(devices):
        raise SystemExit(f"--worlds {worlds}: not a multiple of the {len(devices)} devices")
    step = world.make_rollout(chunk)
    states = jax.device_put(world.init_many(np.arange(worlds)), world_sharding(devices))
    states, frames = step(states)  # compile and warm up
    jax.block_until_ready(frames)
    chunks = max(1, int(round(seconds / (chunk * world.readout_dt))))
    t0 = time.perf_counter()
    for _ in range(chunks):
        states, frames = step(states)
    jax.block_until_ready(frames)
    wall = time.perf_counter() - t0
    simulated = chunks * chunk * world.readout_dt
    vehicles = worlds * world.cfg.vehicles
    steps = vehicles * simulated / world.cfg.physics_timestep
    active = float(np.asarray(frames["active"]).mean())
    peaks = [(d.memory_stats() or {}).get("peak_bytes_in_use") for d in devices]
    memory = None if None in peaks else sum(peaks)  # all the devices', together
    return {
        "peak_bytes": memory,
        "worlds": worlds,
        "vehicles": vehicles,
        "wall_s": wall,
        "vehicle_steps_per_s": steps / wall,
        "vehicle_seconds_per_s": vehicles * simulated / wall,
        "active_share": active,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", default="1,16,256,1024,4096,16384")
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument("--scene", choices=("highway", "urban"), default="highway")
    parser.add_argument("--mass-matrix", choices=LAYOUTS, help=f"default: {DEFAULT_MASS_MATRIX}")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--chunk", type=int, default=25, help="readouts per jitted call")
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_rollout.json"))
    parser.add_argument("--plot", type=Path)
    parser.add_argument("--cpu-rate", type=float, help="CPU backend vehicle-s/s per core")
    parser.add_argument("--from-json", type=Path, help="only draw --plot from a saved run")
    parser.add_argument(
        "--devices", type=int, help="share the worlds over the first N devices (default: all)"
    )
    args = parser.parse_args()
    if args.from_json:
        plot(json.loads(args.from_json.read_text()), args.cpu_rate, args.plot)
        return
    devices = jax.devices()[: args.devices]
    device = devices[0]
    config = WorldConfig(vehicles=args.vehicles, mass_matrix=args.mass_matrix)
    hd_map = build_urban(UrbanConfig()) if args.scene == "urban" else build_highway(HighwayConfig())
    world = World(hd_map, config)
    print(
        f"# {args.scene}; {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"JAX {jax.__version__} on {len(devices)} x {device.device_kind}; "
        f"{world.body.mass_matrix} mass matrix"
    )
    rows = []
    for n in [int(w) for w in args.worlds.split(",")]:
        try:
            row = measure(world, n, args.seconds, args.chunk, devices)
        except Exception as error:  # out of memory: report where the curve ends
            print(f"  {n} worlds: {str(error).splitlines()[0][:200]}")
            break
        rows.append(row)
        # saved after each row, so that a cut-short run keeps the rows it has
        save(
            args.json,
            f"{len(devices)} x {device.device_kind}",
            args.vehicles,
            world.body.mass_matrix,
            rows,
            args.scene,
        )
        print(
            f"  {n:>6} worlds: {row['vehicle_steps_per_s'] / 1e6:8.2f} M vehicle-steps/s, "
            f"{row['vehicle_seconds_per_s']:12,.0f} vehicle-s/s ({row['wall_s']:.1f} s wall)"
            + (f", peak {row['peak_bytes'] / 2**30:.2f} GiB" if row["peak_bytes"] else "")
        )
    if args.plot and rows:
        plot(json.loads(args.json.read_text()), args.cpu_rate, args.plot)


def save(
    path: Path, device: str, vehicles: int, mass_matrix: str, rows: list[dict], scene: str
) -> None:
    out = {"device": device, "scene": scene, "vehicles_per_world": vehicles,
           "mass_matrix": mass_matrix, "rows": rows}  # fmt: skip
    write_atomic(path, json.dumps(out, indent=1))


def plot(result: dict, cpu_rate: float | None, path: Path) -> None:
    """Throughput against the number of worlds, log-log, with the CPU backend's line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.loglog(
        [r["worlds"] for r in rows],
        [r["vehicle_seconds_per_s"] for r in rows],
        "o-",
        label=f"MJX, {result['device']}",
    )
    if cpu_rate:
        ax.axhline(cpu_rate, color="grey", ls="--", label="CPU backend, one core")
    ax.set_xlabel(f"worlds of {result['vehicles_per_world']} vehicles")
    ax.set_ylabel("simulated vehicle-seconds per second")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


if __name__ == "__main__":
    main()
