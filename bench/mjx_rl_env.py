"""The vectorised RL environment on the MJX backend: env steps per second as the batch grows.

    python bench/mjx_rl_env.py [--envs 1,64,1024,4096] [--steps 50] [--vehicles 20]
        [--pool-refresh N] [--precision float32,float64] [--devices N]
        [--breakdown]

Each environment is a highway world of ``--vehicles`` vehicles whose ego takes the actions
(:class:`maya_mj.backends.mjx.rl.DrivingEnv`); a step is 0.1 s (two control ticks of ten
5 ms physics substeps), ended episodes reset in the same step, as an RL loop runs it.
Actions are uniform over the action space, drawn on the host once and reused; the first
call (compilation) is not timed. The issue's target is 1 M env steps/s at 4,096
environments on one H100. ``--breakdown`` also times, at each size, one control tick of
every world alone, and the observation alone, each jitted by itself: what a step costs
beyond the ticks it runs; and a step at which every episode ends (each at its step limit),
so that all are renewed from the pool. The first call's seconds (compilation and one step)
are printed too.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from maya_mj.backends.mjx.rl import DrivingEnv, EnvConfig
from maya_mj.io.client import ACTION_HIGH, ACTION_LOW
from maya_mj.record.files import write_atomic


def measure(env: DrivingEnv, envs: int, steps: int) -> dict:
    state, _ = env.reset_batch(jax.random.split(jax.random.PRNGKey(0), envs))
    rng = np.random.default_rng(0)
    actions = env.actions_for(envs, rng.uniform(ACTION_LOW, ACTION_HIGH, (envs, len(ACTION_LOW))))
    start = time.perf_counter()
    state, obs, *_ = env.step_batch(state, actions)  # compile and warm up
    jax.block_until_ready(obs)
    first_call = time.perf_counter() - start
    ended = 0
    t0 = time.perf_counter()
    for _ in range(steps):
        state, obs, reward, terminated, truncated, _ = env.step_batch(state, actions)
        ended += terminated | truncated
    jax.block_until_ready(obs)
    wall = time.perf_counter() - t0
    return {
        "envs": envs,
        "wall_s": wall,
        "env_steps_per_s": envs * steps / wall,
        "simulated_s_per_s": envs * steps * env.step_seconds / wall,
        "episodes_ended": int(np.asarray(ended).sum()),
        "first_call_s": first_call,
    }


def breakdown(env: DrivingEnv, envs: int, reps: int = 10) -> dict:
    """Seconds of one control tick of every world (the ego driven), of the observation, of
    a whole ``step_batch`` (``frame_skip`` ticks), and of one at which every episode ends,
    each jitted alone, mean of ``reps``."""
    from maya_mj.vehicle.dynamics import Controls

    world = env.world
    batch, _ = env.reset_batch(jax.random.split(jax.random.PRNGKey(0), envs))
    rng = np.random.default_rng(0)
    actions = jnp.asarray(rng.uniform(ACTION_LOW, ACTION_HIGH, (envs, len(ACTION_LOW))))

    def ego_tick(state, a):
        return world.tick(world.map, state, Controls(a[0], a[1], a[2], a[3]))

    tick = jax.jit(jax.vmap(ego_tick))
    observe = jax.jit(jax.vmap(env.observe))
    held = {"batch": batch}

    def step():
        held["batch"], obs, *_ = env.step_batch(held["batch"], actions)
        return obs

    def timed(run) -> float:
        jax.block_until_ready(run())  # compile and warm up
        t0 = time.perf_counter()
        for _ in range(reps):
            out = run()
        jax.block_until_ready(out)
        return (time.perf_counter() - t0) / reps

    def step_all_ending():
        """A step at which every episode reaches its step limit: all are renewed."""
        envs = held["batch"].envs
        last = jnp.full_like(envs.steps, env.cfg.max_steps - 1)
        held["batch"] = held["batch"]._replace(envs=envs._replace(steps=last))
        return step()

    row = {
        "tick_s": timed(lambda: tick(batch.envs.world, actions)),
        "observe_s": timed(lambda: observe(batch.envs)),
        "step_s": timed(step),
        "step_all_ending_s": timed(step_all_ending),
    }
    row["step_over_ticks"] = row["step_s"] / (env.cfg.frame_skip * row["tick_s"])
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default="1,64,1024,4096")
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument(
        "--pool-refresh", type=int, default=None,
        help="pool entries redrawn in a step where episodes end (EnvConfig.pool_refresh)",
    )  # fmt: skip
    parser.add_argument(
        "--breakdown", action="store_true", help="time a tick and the observation alone too"
    )
    parser.add_argument(
        "--precision", default="float32",
        help="comma-separated: float32 (the environment's default) and/or float64 (EnvConfig.x64)",
    )  # fmt: skip
    parser.add_argument(
        "--devices", type=int, default=None, help="share each batch over the first N devices"
    )
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_rl_env.json"))
    args = parser.parse_args()
    devices = jax.devices()[: args.devices] if args.devices is not None else None
    precisions = args.precision.split(",")
    unknown = sorted(set(precisions) - {"float32", "float64"})
    if unknown:
        parser.error(f"--precision: {unknown} unknown; float32, float64")
    refresh = args.pool_refresh
    envs = {
        p: DrivingEnv(
            cfg=EnvConfig(args.vehicles, pool_refresh=refresh, x64=p == "float64"), devices=devices
        )
        for p in precisions
    }
    device = jax.devices()[0]
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores; JAX "
        f"{jax.__version__} on {device.device_kind} x{len(devices or jax.devices())}; "
        f"{args.vehicles} vehicles a world, "
        f"{args.steps} steps of {envs[precisions[0]].step_seconds:.2f} s"
    )
    rows = []
    for n, precision in [(int(e), p) for e in args.envs.split(",") for p in precisions]:
        env = envs[precision]
        row = {"precision": precision, "devices": len(env.batch_devices(n))}
        row.update(measure(env, n, args.steps))
        if args.breakdown:
            with env.precision():  # the jitted parts alone, traced as the batch's
                row.update(breakdown(env, n))
        rows.append(row)
        write_atomic(
            args.json,
            json.dumps(
                {
                    "device": device.device_kind,
                    "vehicles": args.vehicles,
                    "pool_refresh": args.pool_refresh,
                    "rows": rows,
                }
            ),
        )
        print(
            f"  {n:>6} envs, {precision}: {row['env_steps_per_s']:12,.0f} env steps/s, "
            f"{row['simulated_s_per_s']:12,.0f} simulated s/s, "
            f"{row['episodes_ended']} episodes ended ({row['wall_s']:.2f} s wall; first call "
            f"{row['first_call_s']:.1f} s)"
        )
        if args.breakdown:
            print(
                f"          a tick of every world {row['tick_s'] * 1e3:.2f} ms, the observation "
                f"{row['observe_s'] * 1e3:.2f} ms, a step {row['step_s'] * 1e3:.2f} ms: "
                f"{row['step_over_ticks']:.2f}x its {env.cfg.frame_skip} ticks; a step at "
                f"which every episode ends {row['step_all_ending_s'] * 1e3:.2f} ms"
            )


if __name__ == "__main__":
    main()
