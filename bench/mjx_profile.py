"""Where the MJX backend's time goes: the device kernels of one rollout chunk, by time.

    python bench/mjx_profile.py [--worlds 16384] [--vehicles 20] [--readouts 5]
        [--json outputs/bench/mjx_profile.json]

Prints XLA's cost analysis of one control tick as this device's build compiles it (FLOPs
and bytes accessed after its fusion, per vehicle; XLA counts the body of the tick's
10-substep ``scan`` once), then runs one rollout chunk of ``--readouts`` readouts under
``jax.profiler`` and sums the device kernels' time by kernel name from the Perfetto
trace. It answers the question that bench/mjx_rollout.py leaves open: which kernels
move the bytes, and how many kernels a substep launches.
"""

from __future__ import annotations

import argparse
import gzip
import json
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import jax
import numpy as np

from maya_mj.backends.mjx.world import World, WorldConfig
from maya_mj.files import write_atomic
from maya_mj.world.highway import HighwayConfig, build_highway


def cost(compiled) -> dict:
    """FLOPs and bytes accessed of one call of the compiled program, as XLA counts them."""
    analysis = compiled.cost_analysis()
    if isinstance(analysis, list):  # older JAX returns one dict per device
        analysis = analysis[0]
    return {key: float(analysis.get(key, 0.0)) for key in ("flops", "bytes accessed")}


def device_kernels(trace: dict) -> tuple[str, dict[str, list[float]]]:
    """Durations (µs) of the trace's events by name, for the process that ran the device
    work: the GPU's streams where there is one, else the busiest process (CPU JAX)."""
    names = {
        e["pid"]: e.get("args", {}).get("name", "")
        for e in trace["traceEvents"]
        if e.get("ph") == "M" and e.get("name") == "process_name"
    }
    by_process: dict[int, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for e in trace["traceEvents"]:
        if e.get("ph") == "X" and "dur" in e:
            by_process[e["pid"]][e["name"]].append(float(e["dur"]))
    if not by_process:
        raise SystemExit("the profiler trace holds no timed events")
    gpus = [pid for pid in by_process if "GPU" in names.get(pid, "")]
    pid = gpus[0] if gpus else max(by_process, key=lambda p: sum(map(len, by_process[p].values())))
    return names.get(pid, str(pid)), by_process[pid]


def read_trace(log_dir: Path) -> dict:
    found = sorted(log_dir.rglob("*.trace.json.gz"))
    if not found:
        raise SystemExit(f"no Perfetto trace under {log_dir}: is the profiler plugin there?")
    with gzip.open(found[-1], "rt") as f:
        return json.load(f)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=16384)
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument("--readouts", type=int, default=5, help="readouts in the profiled chunk")
    parser.add_argument("--top", type=int, default=15)
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_profile.json"))
    args = parser.parse_args()
    device = jax.devices()[0]
    world = World(build_highway(HighwayConfig()), WorldConfig(vehicles=args.vehicles))
    step = world.make_rollout(args.readouts)
    states = world.init_many(np.arange(args.worlds))
    vehicles = args.worlds * args.vehicles
    tick = jax.jit(jax.vmap(world.tick)).lower(states).compile()
    counted = {key: value / vehicles for key, value in cost(tick).items()}
    substeps = args.readouts * world.cfg.ticks_per_readout * world.cfg.substeps
    print(f"# {device.device_kind}, JAX {jax.__version__}: {args.worlds} worlds x {args.vehicles}")
    print(
        f"cost analysis of one control tick, per vehicle (substep counted once): "
        f"{counted['flops']:,.0f} FLOPs, {counted['bytes accessed']:,.0f} bytes accessed"
    )
    states, frames = step(states)  # compile and warm up outside the trace
    jax.block_until_ready(frames)
    with tempfile.TemporaryDirectory() as log_dir:
        t0 = time.perf_counter()
        with jax.profiler.trace(log_dir, create_perfetto_trace=True):
            states, frames = step(states)
            jax.block_until_ready(frames)
        wall = time.perf_counter() - t0
        process, kernels = device_kernels(read_trace(Path(log_dir)))
    total = sum(sum(d) for d in kernels.values())
    launches = sum(len(d) for d in kernels.values())
    print(
        f"{process}: {launches:,} events, {launches / substeps:.0f} a substep; "
        f"{total / 1e3:.1f} ms of kernel time in {wall * 1e3:.0f} ms wall "
        f"({total / substeps:.0f} µs a substep)"
    )
    ranked = sorted(kernels.items(), key=lambda kv: -sum(kv[1]))
    rows = []
    for name, durations in ranked[: args.top]:
        share = sum(durations) / total
        rows.append(
            {"kernel": name, "calls": len(durations), "total_us": sum(durations), "share": share}
        )
        mean = np.mean(durations)
        print(f"  {share:6.1%} {len(durations):>7} calls  {mean:9.1f} µs  {name[:90]}")
    out = {
        "device": device.device_kind,
        "worlds": args.worlds,
        "vehicles_per_world": args.vehicles,
        "substeps": substeps,
        "tick_cost_per_vehicle": counted,
        "process": process,
        "events": launches,
        "kernel_time_us": total,
        "wall_s": wall,
        "top": rows,
    }
    write_atomic(args.json, json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
