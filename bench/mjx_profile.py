"""Where the MJX backend's time goes: the device kernels of one rollout chunk, by time.

    python bench/mjx_profile.py [--worlds 16384] [--vehicles 20] [--readouts 5]
        [--scene highway|urban] [--rl [--rl-warmup STEPS]] [--json outputs/bench/mjx_profile.json]

Prints XLA's cost analysis of one control tick as this device's build compiles it (FLOPs
and bytes accessed after its fusion, per vehicle; XLA counts the body of the tick's
10-substep ``scan`` once), then runs one rollout chunk of ``--readouts`` readouts under
``jax.profiler`` and sums the GPU kernels' time by kernel name from the Perfetto trace
(on CPU JAX there are no kernel rows, so only the cost analysis is printed), and the
bytes a vehicle of the chunk's buffers as XLA assigns them (``memory_analysis``). It answers
the question that bench/mjx_rollout.py leaves open: which kernels move the bytes, and how
many kernels a substep launches. With ``--rl`` it profiles the RL batch's step
(:class:`maya_mj.backends.mjx.rl.DrivingEnv`) the same way, per env step.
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

from maya_mj.backends.mjx.physics import DEFAULT_MASS_MATRIX, LAYOUTS
from maya_mj.backends.mjx.world import World, WorldConfig
from maya_mj.record.files import write_atomic
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.urban import UrbanConfig, build_urban


def cost(compiled) -> dict:
    """FLOPs and bytes accessed of one call of the compiled program, as XLA counts them."""
    analysis = compiled.cost_analysis()
    if isinstance(analysis, list):  # older JAX returns one dict per device
        analysis = analysis[0]
    return {key: float(analysis.get(key, 0.0)) for key in ("flops", "bytes accessed")}


def memory(compiled, vehicles: int) -> dict:
    """The bytes a vehicle of the compiled program's buffers, as XLA assigns them: its
    arguments (the worlds' state), outputs (the state and the chunk's frames) and
    temporaries; ``total`` is their sum, before donation lets the output reuse the input."""
    analysis = compiled.memory_analysis()
    sizes = {
        "state": analysis.argument_size_in_bytes,
        "outputs": analysis.output_size_in_bytes,
        "temporaries": analysis.temp_size_in_bytes,
    }
    sizes["total"] = sum(sizes.values())
    return {key: value / vehicles for key, value in sizes.items()}


def gpu_kernels(trace: dict) -> tuple[str, dict[str, list[float]]] | None:
    """Durations (µs) of the GPU's kernels by name, from its streams' rows of the trace;
    None where the trace has no GPU (CPU JAX, whose rows are nested host events, so
    their times do not add up to a kernel time)."""
    meta = [e for e in trace["traceEvents"] if e.get("ph") == "M"]
    gpus = {
        e["pid"]: e["args"]["name"]
        for e in meta
        if e.get("name") == "process_name" and "GPU" in e.get("args", {}).get("name", "")
    }
    if not gpus:
        return None
    pid = min(gpus)
    streams = {
        e["tid"]
        for e in meta
        if e.get("name") == "thread_name"
        and e["pid"] == pid
        and e.get("args", {}).get("name", "").startswith("Stream")
    }
    kernels: dict[str, list[float]] = defaultdict(list)
    for e in trace["traceEvents"]:
        if e.get("ph") == "X" and e.get("pid") == pid and (not streams or e.get("tid") in streams):
            kernels[e["name"]].append(float(e["dur"]))
    return gpus[pid], kernels


def kernel_table(kernels: dict[str, list[float]], wall: float, top: int) -> dict:
    """The kernel count, total kernel time and the ``top`` kernels by time."""
    total = sum(sum(d) for d in kernels.values())
    ranked = sorted(kernels.items(), key=lambda kv: -sum(kv[1]))[:top]
    rows = [
        {"kernel": name, "calls": len(d), "total_us": sum(d), "share": sum(d) / total}
        for name, d in ranked
    ]
    return {
        "kernels": sum(len(d) for d in kernels.values()),
        "kernel_time_us": total,
        "wall_s": wall,
        "top": rows,
    }


def read_trace(log_dir: Path) -> dict:
    found = sorted(log_dir.rglob("*.trace.json.gz"))
    if not found:
        raise SystemExit(f"no Perfetto trace under {log_dir}: is the profiler plugin there?")
    with gzip.open(found[-1], "rt") as f:
        return json.load(f)


def traced_kernels(run, wall_label: str, top: int, per: int, unit: str) -> dict:
    """Run ``run()`` under ``jax.profiler`` and print the GPU kernels' time by name, per
    ``unit`` (``per`` of them in the run); the table (empty on CPU JAX)."""
    with tempfile.TemporaryDirectory() as log_dir:
        t0 = time.perf_counter()
        with jax.profiler.trace(log_dir, create_perfetto_trace=True):
            jax.block_until_ready(run())
        wall = time.perf_counter() - t0
        found = gpu_kernels(read_trace(Path(log_dir)))
    if found is None:
        print(f"no GPU in the profiler trace ({wall * 1e3:.0f} ms wall): no kernel times")
        return {}
    process, kernels = found
    out = {**kernel_table(kernels, wall, top), "process": process}
    print(
        f"{process}: {out['kernels']:,} kernels, {out['kernels'] / per:.0f} a {unit}; "
        f"{out['kernel_time_us'] / 1e3:.1f} ms of kernel time in {wall * 1e3:.0f} ms wall "
        f"({out['kernel_time_us'] / per:.0f} µs a {unit}) {wall_label}"
    )
    for row in out["top"]:
        print(
            f"  {row['share']:6.1%} {row['calls']:>7} calls  "
            f"{row['total_us'] / row['calls']:9.1f} µs  {row['kernel'][:90]}"
        )
    return out


def profile_rollout(args, device) -> dict:
    config = WorldConfig(vehicles=args.vehicles, mass_matrix=args.mass_matrix)
    hd_map = build_urban(UrbanConfig()) if args.scene == "urban" else build_highway(HighwayConfig())
    world = World(hd_map, config)
    step = world.make_rollout(args.readouts)
    states = world.init_many(np.arange(args.worlds))
    vehicles = args.worlds * args.vehicles
    tick = jax.jit(jax.vmap(lambda st: world.tick(world.map, st))).lower(states).compile()
    counted = {key: value / vehicles for key, value in cost(tick).items()}
    substeps = args.readouts * world.cfg.ticks_per_readout * world.cfg.substeps
    print(
        f"# {args.scene}; {device.device_kind}, JAX {jax.__version__}: {args.worlds} worlds x "
        f"{args.vehicles}, "
        f"{world.body.mass_matrix} mass matrix"
    )
    print(
        f"cost analysis of one control tick, per vehicle (substep counted once): "
        f"{counted['flops']:,.0f} FLOPs, {counted['bytes accessed']:,.0f} bytes accessed"
    )
    buffers = memory(step.lower(states).compile(), vehicles)
    print(
        f"buffers of a {args.readouts}-readout rollout chunk, bytes a vehicle: "
        + ", ".join(f"{key} {value:,.0f}" for key, value in buffers.items())
    )
    states, frames = step(states)  # compile and warm up outside the trace
    jax.block_until_ready(frames)
    out = {
        "device": device.device_kind,
        "worlds": args.worlds,
        "vehicles_per_world": args.vehicles,
        "mass_matrix": world.body.mass_matrix,
        "substeps": substeps,
        "tick_cost_per_vehicle": counted,
        "chunk_buffers_per_vehicle": buffers,
    }
    out.update(traced_kernels(lambda: step(states)[1], "(rollout chunk)", args.top, substeps,
                              "substep"))  # fmt: skip
    return out


def profile_rl(args, device) -> dict:
    """The same for one step of the RL batch (:class:`DrivingEnv`, ``--worlds``
    environments): what an env step costs beyond the rollout's ticks."""
    from maya_mj.backends.mjx.rl import DrivingEnv, EnvConfig
    from maya_mj.io.client import ACTION_HIGH, ACTION_LOW

    env = DrivingEnv(cfg=EnvConfig(vehicles=args.vehicles))
    batch, _ = env.reset_batch(jax.random.split(jax.random.PRNGKey(0), args.worlds))
    rng = np.random.default_rng(0)
    drawn = rng.uniform(ACTION_LOW, ACTION_HIGH, (args.worlds, len(ACTION_LOW)))
    actions = env.actions_for(args.worlds, drawn)  # on the device once, as the batch's
    compiled = env.lower_step(batch, actions).compile()  # the step the batch runs
    vehicles = args.worlds * args.vehicles
    counted = {key: value / vehicles for key, value in cost(compiled).items()}
    ticks = env.cfg.frame_skip
    print(
        f"# {device.device_kind}, JAX {jax.__version__}: RL batch of {args.worlds} envs x "
        f"{args.vehicles}, {ticks} control ticks a step"
    )
    print(
        f"cost analysis of one env step, per vehicle (loop bodies counted once): "
        f"{counted['flops']:,.0f} FLOPs, {counted['bytes accessed']:,.0f} bytes accessed"
    )
    buffers = memory(compiled, vehicles)
    print(
        "buffers of one env step, bytes a vehicle: "
        + ", ".join(f"{key} {value:,.0f}" for key, value in buffers.items())
    )
    state = {"batch": env.step_batch(batch, actions)[0]}  # warm up outside the trace
    for _ in range(args.rl_warmup):  # into the steady state, where episodes end every step
        state["batch"] = env.step_batch(state["batch"], actions)[0]
    jax.block_until_ready(state["batch"])

    def steps():
        for _ in range(args.readouts):
            state["batch"], obs, *_ = env.step_batch(state["batch"], actions)
        return obs

    out = {
        "device": device.device_kind,
        "envs": args.worlds,
        "vehicles_per_world": args.vehicles,
        "steps": args.readouts,
        "warmup_steps": args.rl_warmup,
        "step_cost_per_vehicle": counted,
        "step_buffers_per_vehicle": buffers,
    }
    out.update(traced_kernels(steps, "(env steps)", args.top, args.readouts, "env step"))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=16384, help="worlds, or envs with --rl")
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument("--mass-matrix", choices=LAYOUTS, help=f"default: {DEFAULT_MASS_MATRIX}")
    parser.add_argument(
        "--readouts", type=int, default=5, help="readouts in the profiled chunk (--rl: steps)"
    )
    parser.add_argument("--scene", choices=("highway", "urban"), default="highway")
    parser.add_argument("--rl", action="store_true", help="profile the RL batch's step instead")
    parser.add_argument(
        "--rl-warmup", type=int, default=0,
        help="--rl: steps run before the trace (a fresh batch's first steps end few episodes)",
    )  # fmt: skip
    parser.add_argument("--top", type=int, default=15)
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_profile.json"))
    args = parser.parse_args()
    if args.readouts < 1:
        parser.error(f"--readouts {args.readouts}: must be at least 1")
    if args.rl and args.mass_matrix:
        parser.error("--mass-matrix: the RL batch's worlds take the default layout")
    if args.rl and args.scene != "highway":
        parser.error(f"--scene {args.scene}: the RL batch drives the highway")
    device = jax.devices()[0]
    out = profile_rl(args, device) if args.rl else profile_rollout(args, device)
    write_atomic(args.json, json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
