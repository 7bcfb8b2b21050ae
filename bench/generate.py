"""Dataset generation speed: dataset A at a small scale, extrapolated to its full size.

    python bench/generate.py [--scale 0.05] [--workers N] [--full]

Writes into a temporary folder and deletes it. ``--full`` also generates the whole of
dataset A (258k + 33k sequences) once and reports that time.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time

from maya_mj.generate import config_from, generate

FULL = 258_000 + 33_000


def run(scale: float, workers: int | None, out: str) -> tuple[float, int]:
    cfg = config_from(
        {
            "dataset": {
                "name": "A",
                "scene": "highway",
                "seq_len": 12,
                "train_sequences": 258_000,
                "test_sequences": 33_000,
            },
            "out": out,
            "scale": scale,
            "workers": workers,
            "variant": "plain",  # the figures in docs/BENCHMARKS.md are the paper's preset
        }
    )
    start = time.perf_counter()
    manifest = generate(cfg, progress=True)
    wall = time.perf_counter() - start
    return wall, sum(split["sequences"] for split in manifest["splits"].values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=0.05)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--full", action="store_true")
    args = parser.parse_args()
    workers = args.workers or os.cpu_count()
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {workers} workers"
    )
    scales = [args.scale] + ([1.0] if args.full else [])
    for scale in scales:
        out = tempfile.mkdtemp(prefix="maya_bench_")
        try:
            wall, sequences = run(scale, workers, out)
        finally:
            shutil.rmtree(out, ignore_errors=True)
        rate = sequences / wall
        print(
            f"scale {scale:g}: {sequences:,} sequences in {wall:,.1f} s = {rate:,.0f} seq/s; "
            f"all of dataset A ({FULL:,}) at this rate: {FULL / rate / 60:,.1f} min"
        )


if __name__ == "__main__":
    main()
