"""The RL batch's step as the device's compiler optimised it (HLO text), for reading off the
device: which fusions, copies and library calls a step holds.

    python bench/device/rl_step_hlo.py OUT.txt [--envs 4096] [--x64]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import numpy as np

from maya_mj.backends.mjx.rl import DrivingEnv, EnvConfig
from maya_mj.record.files import write_atomic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--envs", type=int, default=4096)
    parser.add_argument("--x64", action="store_true", help="the step in double precision")
    args = parser.parse_args()
    env = DrivingEnv(cfg=EnvConfig(x64=args.x64))
    batch, _ = env.reset_batch(jax.random.split(jax.random.PRNGKey(0), args.envs))
    actions = np.zeros((args.envs, 6))
    text = env.lower_step(batch, actions).compile().as_text()  # the step the batch runs
    write_atomic(args.out, text)
    print(f"{args.out}: {len(text):,} characters of HLO on {jax.devices()[0].device_kind}")


if __name__ == "__main__":
    main()
