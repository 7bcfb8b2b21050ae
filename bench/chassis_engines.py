"""The chassis step on three engines, side by side: the MJX backend's closed-form free body,
JAX MJX's ``mjx.step`` and MuJoCo Warp's ``step``, on the same body.

    python bench/chassis_engines.py --engine diagonal|sparse|warp [--bodies 20480,81920,327680]
        [--steps 200] [--chunk 10] [--x64] [--json out.json]

Each vehicle of the MJX backend is one free rigid body (``maya_mj.vehicle.mjcf.free_body_spec``,
the car's mass and inertia, 5 ms Euler steps); the wheels are forces on it. This times that
body's step alone, ``--bodies`` at once (worlds × 20 vehicles), under a constant wrench: its
weight held up, a push forward and a yaw torque, so that it moves and turns as a vehicle in
a bend does. No contacts, as in the backend. The engines:

- ``diagonal``: :func:`maya_mj.backends.mjx.physics.free_body_step`, the backend's default;
- ``sparse``: ``jax.vmap(mjx.step)`` over the bodies, MJX's best layout;
- ``warp``: ``mujoco_warp.step`` with one world a body (``nworld`` = bodies), the steps of a
  chunk captured in one CUDA graph. It needs ``warp-lang`` and ``mujoco-warp`` (and their
  ``mujoco``), and none of JAX: run it in a process of its own.

A chunk is ``--chunk`` steps (10: the 200 Hz physics of one 20 Hz control tick) in one call;
the first chunk (compilation, capture) is not timed. The JAX engines compute in float32, or
with ``--x64`` in float64 as the MJX backend does (``configure_jax``); MuJoCo Warp computes in
float32 only. The JSON holds body 0's final ``qpos`` so that the engines' motions can be
compared.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from maya_mj.record.files import write_atomic
from maya_mj.vehicle.mjcf import free_body_spec
from maya_mj.vehicle.params import load_vehicle

TIMESTEP = 0.005
SPEED = 20.0  # m/s forward at the start
PUSH = 500.0  # N forward
YAW_TORQUE = 2000.0  # N m: about 0.3 rad/s² of yaw for the car


def _wrench(mass: float) -> np.ndarray:
    """The constant world-frame wrench (force, torque) on every body."""
    return np.array([PUSH, 0.0, 9.81 * mass, 0.0, 0.0, YAW_TORQUE], dtype=np.float32)


def _jax_engine(engine: str, bodies: int, chunk: int, mass: float, inertia):
    """``(run, state, qpos_of, wait, memory)`` for a JAX engine: ``run(state)`` runs a chunk,
    ``qpos_of(state)`` is body 0's ``qpos``, ``wait(state)`` blocks until it is computed and
    ``memory()`` is the device's peak bytes (None where JAX does not count them)."""
    import jax
    import jax.numpy as jnp

    from maya_mj.backends.mjx import physics

    dtype = jnp.result_type(float)  # float64 where the process runs JAX in x64
    wrench = jnp.broadcast_to(jnp.asarray(_wrench(mass), dtype), (bodies, 6))
    zeros = jnp.zeros(bodies, dtype)
    if engine == "diagonal":
        body = physics.RigidBody(
            jnp.full(bodies, mass, dtype),
            jnp.broadcast_to(jnp.asarray(inertia, dtype), (bodies, 3)),
        )
        state = physics.initial_bodies(physics.BodyModel(body, None, TIMESTEP, "diagonal"), bodies)

        def one(_, chassis):
            return physics.free_body_step(chassis, wrench, body, TIMESTEP, (0.0, 0.0, -9.81))

    else:
        from mujoco import mjx

        model = mjx.put_model(free_body_spec(mass, inertia, TIMESTEP).compile())
        state = jax.vmap(lambda _: mjx.make_data(model))(jnp.arange(bodies))
        state = state.replace(xfrc_applied=state.xfrc_applied.at[:, 1].set(wrench))
        step_one = jax.vmap(mjx.step, in_axes=(None, 0))

        def one(_, data):
            return step_one(model, data)

    state = physics.place(state, zeros, zeros, zeros, zeros + 0.5, zeros + SPEED)
    run = jax.jit(lambda s: jax.lax.fori_loop(0, chunk, one, s), donate_argnums=0)

    def peak() -> int | None:
        return (jax.devices()[0].memory_stats() or {}).get("peak_bytes_in_use")

    return run, state, lambda s: np.asarray(s.qpos[0]), lambda s: jax.block_until_ready(s), peak


def _warp_engine(bodies: int, chunk: int, mass: float, inertia):
    """The same for MuJoCo Warp: one world a body, a chunk's steps in one CUDA graph."""
    import mujoco
    import mujoco_warp as mjw
    import warp as wp

    wp.init()
    device = wp.get_device()
    mjm = free_body_spec(mass, inertia, TIMESTEP).compile()
    mjd = mujoco.MjData(mjm)
    mjd.qpos[:] = (0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0)
    mjd.qvel[0] = SPEED
    mjd.xfrc_applied[1] = _wrench(mass)
    m = mjw.put_model(mjm)
    # No contacts and no constraints: one slot of each a world (the defaults hold hundreds).
    sizes = {"nworld": bodies, "nconmax": 1, "njmax": 1}
    warm = mjw.put_data(mjm, mjd, **sizes)
    for _ in range(chunk):  # compile the kernels before the capture, on a scratch copy
        mjw.step(m, warm)
    wp.synchronize()
    free_before = device.free_memory if device.is_cuda else 0  # the scratch copy kept
    d = mjw.put_data(mjm, mjd, **sizes)
    with wp.ScopedCapture() as capture:
        for _ in range(chunk):
            mjw.step(m, d)

    graph = capture.graph

    def run(state):
        # The graph holds the model's and the data's device pointers, not the objects:
        # ``m`` must outlive it (garbage-collected, its arrays' memory is freed under it).
        wp.capture_launch(graph)
        return state

    run.model = m

    used = {"bytes": (free_before - device.free_memory) if device.is_cuda else None}
    return (
        run,
        d,
        lambda s: s.qpos.numpy()[0].copy(),
        lambda s: wp.synchronize(),
        lambda: used["bytes"],
    )


def measure(engine: str, bodies: int, steps: int, chunk: int) -> dict:
    car = load_vehicle("car")
    mass, inertia = car.chassis.mass, tuple(car.chassis.inertia)
    if engine == "warp":
        run, state, qpos_of, wait, memory = _warp_engine(bodies, chunk, mass, inertia)
    else:
        run, state, qpos_of, wait, memory = _jax_engine(engine, bodies, chunk, mass, inertia)
    t = time.perf_counter()
    state = run(state)  # compile (JAX) or the graph's first launch (Warp)
    wait(state)
    first = time.perf_counter() - t
    chunks = max(1, steps // chunk)
    t = time.perf_counter()
    for _ in range(chunks):
        state = run(state)
    wait(state)
    wall = time.perf_counter() - t
    done = chunk * (chunks + 1)
    return {
        "engine": engine,
        "bodies": bodies,
        "steps": done,
        "wall_s": wall,
        "first_chunk_s": first,
        "body_steps_per_s": bodies * chunks * chunk / wall,
        "memory_bytes": memory(),
        "qpos_body0": [float(v) for v in qpos_of(state)],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", choices=("diagonal", "sparse", "warp"), required=True)
    parser.add_argument("--bodies", default="20480,81920,327680", help="comma-separated")
    parser.add_argument("--steps", type=int, default=200, help="timed steps a size")
    parser.add_argument("--chunk", type=int, default=10, help="steps in one call or graph")
    parser.add_argument("--x64", action="store_true", help="JAX in float64, as the backend")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    if args.x64:
        if args.engine == "warp":
            raise SystemExit("--x64: MuJoCo Warp computes in float32 only")
        import jax

        jax.config.update("jax_enable_x64", True)
    rows = []
    precision = "float64" if args.x64 else "float32"
    print(f"# {platform.machine()}, engine {args.engine} in {precision}, {args.chunk} steps a call")
    print(f"{'bodies':>8}  {'body-steps/s':>14}  {'memory MiB':>10}  first chunk s")
    for bodies in (int(b) for b in args.bodies.split(",")):
        row = measure(args.engine, bodies, args.steps, args.chunk)
        rows.append(row)
        memory = row["memory_bytes"]
        shown = f"{memory / 2**20:10.1f}" if memory is not None else f"{'-':>10}"
        print(f"{bodies:8d}  {row['body_steps_per_s']:14,.0f}  {shown}  {row['first_chunk_s']:.2f}")
    if args.json:
        write_atomic(
            args.json,
            json.dumps(
                {"machine": platform.node(), "precision": precision, "rows": rows}, indent=1
            ),
        )


if __name__ == "__main__":
    main()
