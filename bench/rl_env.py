"""RL environment speed on one core: ``maya_mj/Highway-v0`` beside highway-env's
``highway-fast-v0``, in one run on the same pinned core.

    taskset -c 0 python bench/rl_env.py [--steps 300] [--policy straight|random]

An RL loop's throughput is what an agent's trainer sees: env steps per wall-clock second
and simulated seconds per wall-clock second, resets of ended episodes included (they are
part of the loop). Ours: the default observations (ego, vehicles, map; no camera, no
LIDAR), 10 Hz steps (``frame_skip`` 2 of the 20 Hz control), the highway scene's full
traffic (its density: 36 vehicles), physics at 200 Hz. highway-env's fast variant: 20
vehicles, its kinematics observation and discrete meta-actions, 1 Hz steps of a 5 Hz
simulation. ``straight`` holds 0.3 throttle (ours) or IDLE (theirs); ``random`` samples
each env's own action space. Also prints the median time of a reset (20 of them, seeds 0-19,
the first env build excluded). highway-env installs from the registry:
``pip install highway-env``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

STRAIGHT = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0], np.float32)
HIGHWAY_IDLE = 1  # DiscreteMetaAction's IDLE


def _loop(env: gymnasium.Env, steps: int, action, vehicles) -> dict:
    """``steps`` env steps (and the resets of the episodes that end), timed, with the mean
    of ``vehicles()`` (how many are simulated); then 20 resets, timed one by one."""
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(5):  # warm-up outside the clock: compiled kernels, caches
        env.step(action() if callable(action) else action)
    env.reset(seed=0)
    episodes, on_map, start = 0, 0, time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action() if callable(action) else action)
        on_map += vehicles()
        if terminated or truncated:
            episodes += 1
            env.reset()
    wall = time.perf_counter() - start
    resets = []
    for seed in range(20):
        begin = time.perf_counter()
        env.reset(seed=seed)
        resets.append(time.perf_counter() - begin)
    env.close()
    return {
        "steps_per_s": steps / wall,
        "vehicles": on_map / steps,
        "episodes": episodes,
        "reset_ms": 1e3 * statistics.median(resets),
    }


def ours(steps: int, policy: str) -> dict:
    import maya_mj.bridge.envs  # noqa: F401  (registers the environments)

    env = gymnasium.make("maya_mj/Highway-v0", max_steps=10**9)
    action = env.action_space.sample if policy == "random" else STRAIGHT
    result = _loop(env, steps, action, lambda: len(env.unwrapped.sim.agents))
    result["step_s"] = env.unwrapped.step_seconds
    return result


def highway_fast(steps: int, policy: str) -> dict:
    import highway_env  # noqa: F401  (registers the environments)

    env = gymnasium.make("highway-fast-v0")
    action = env.action_space.sample if policy == "random" else HIGHWAY_IDLE
    result = _loop(env, steps, action, lambda: len(env.unwrapped.road.vehicles))
    result["step_s"] = 1.0 / env.unwrapped.config["policy_frequency"]
    return result


def main() -> None:
    from traffic import pin_to_one_core  # bench/traffic.py

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="env steps timed for each")
    parser.add_argument("--policy", choices=["straight", "random"], default="straight")
    parser.add_argument("--repeats", type=int, default=3, help="alternate runs; medians kept")
    args = parser.parse_args()
    print(
        f"# {pin_to_one_core()}; {args.steps} steps each, {args.policy} actions, median of "
        f"{args.repeats} alternating runs"
    )
    runs: dict[str, list[dict]] = {"maya_mj/Highway-v0": [], "highway-fast-v0": []}
    for _ in range(args.repeats):  # alternating: a load that drifts weighs on both alike
        runs["maya_mj/Highway-v0"].append(ours(args.steps, args.policy))
        runs["highway-fast-v0"].append(highway_fast(args.steps, args.policy))
    rows = {
        name: {key: statistics.median(r[key] for r in results) for key in results[0]}
        for name, results in runs.items()
    }
    base = rows["maya_mj/Highway-v0"]
    base_rate = base["steps_per_s"] * base["step_s"]
    print(
        f"{'env':<20} {'step (s)':>8} {'steps/s':>9} {'sim s/s':>8} {'ratio to ours':>14} "
        f"{'vehicles':>8} {'vehicle-s/s':>11} {'episodes':>9} {'reset ms':>9}"
    )
    for name, r in rows.items():
        rate = r["steps_per_s"] * r["step_s"]
        print(
            f"{name:<20} {r['step_s']:>8.2f} {r['steps_per_s']:>9.1f} {rate:>8.2f} "
            f"{rate / base_rate:>14.2f} {r['vehicles']:>8.1f} {rate * r['vehicles']:>11.0f} "
            f"{r['episodes']:>9g} {r['reset_ms']:>9.1f}"
        )


if __name__ == "__main__":
    main()
