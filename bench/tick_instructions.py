"""Instructions a traffic tick executes, counted by Valgrind's callgrind: a speed figure that
a noisy VM does not move.

    python bench/tick_instructions.py [--scene highway] [--vehicles 20] [--ticks 100]
        [--tree LABEL=PATH ...]

Wall-clock figures on the 2-vCPU development VM swing 2x within minutes, so a change of a
tenth does not show in them. Callgrind counts the instructions of a run exactly (the same
count, to a few hundredths of a per cent, on every run of the same code and seed), here
only over ``--ticks`` control ticks after 10 s of warm-up, readouts and paths included, as
dataset generation runs them.
Instructions are not time (a cache miss costs more than an add), but for the Python
around the compiled calls and MuJoCo's own steps they follow it closely. Each ``--tree``
is a checkout (or ``git archive``) run with ``PYTHONPATH`` set to it, so that two versions
compare in one command; the first is the baseline of the ratios. Needs ``valgrind`` and
its ``callgrind.h`` header (Debian: ``valgrind``) and a C compiler, for the two-function
helper that switches the counting on and off from Python.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

_HELPER = """#include <valgrind/callgrind.h>
void count_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void count_stop(void) { CALLGRIND_STOP_INSTRUMENTATION; }
"""
_COUNTED = re.compile(r"Collected : (\d+)")


def _helper(folder: Path) -> Path:
    """The compiled helper that starts and stops callgrind's counting."""
    if shutil.which("valgrind") is None:
        sys.exit("tick_instructions: valgrind is not installed (apt install valgrind)")
    source, library = folder / "count.c", folder / "libcount.so"
    source.write_text(_HELPER)
    built = subprocess.run(
        ["cc", "-O2", "-shared", "-fPIC", "-o", str(library), str(source)],
        capture_output=True,
        text=True,
    )
    if built.returncode != 0:
        sys.exit(f"tick_instructions: cannot build the callgrind helper: {built.stderr.strip()}")
    return library


def _count_ticks(library: str, scene: str, vehicles: int, ticks: int) -> None:
    """Inside callgrind: warm up, then count ``ticks`` ticks of the scene's traffic."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    from maya_mj.sim import SimConfig, Simulation, TrafficConfig
    from maya_mj.world.registry import build_scene_map

    count = ctypes.CDLL(library)
    sim = Simulation(
        build_scene_map(scene), SimConfig(seed=0, traffic=TrafficConfig(vehicles=vehicles))
    )
    frames: list = []
    sim.run(10.0, on_readout=frames.append)  # every compiled call compiled or loaded
    count.count_start()
    sim.run(ticks * sim.control_dt, on_readout=frames.append)
    count.count_stop()


def measure(tree: Path, library: Path, scene: str, vehicles: int, ticks: int) -> int:
    """Instructions a tick of ``tree``'s traffic."""
    with tempfile.TemporaryDirectory() as out:
        run = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                "--instr-atstart=no",
                f"--callgrind-out-file={out}/callgrind.out",
                sys.executable,
                __file__,
                "--inside",
                str(library),
                "--scene",
                scene,
                "--vehicles",
                str(vehicles),
                "--ticks",
                str(ticks),
            ],  # fmt: skip
            capture_output=True,
            text=True,
            cwd=out,
            env={**os.environ, "PYTHONPATH": str(tree), "PYTHONHASHSEED": "0"},
        )
    found = _COUNTED.search(run.stderr)
    if run.returncode != 0 or found is None:
        sys.exit(f"tick_instructions: {tree}: the counted run failed:\n{run.stderr[-2000:]}")
    return int(found.group(1)) // ticks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="highway")
    parser.add_argument("--vehicles", type=int, default=20)
    parser.add_argument("--ticks", type=int, default=100)
    parser.add_argument(
        "--tree", action="append", default=[], metavar="LABEL=PATH",
        help="a checkout to count (repeatable; default: this one)",
    )  # fmt: skip
    parser.add_argument("--inside", help=argparse.SUPPRESS)  # the run under callgrind
    args = parser.parse_args()
    if args.inside:
        _count_ticks(args.inside, args.scene, args.vehicles, args.ticks)
        return
    trees = []
    for given in args.tree or [f"this={Path(__file__).resolve().parents[1]}"]:
        label, _, path = given.partition("=")
        if not path or not (Path(path) / "maya_mj").is_dir():
            parser.error(f"--tree {given!r}: give LABEL=PATH, PATH a checkout with maya_mj/")
        trees.append((label, Path(path).resolve()))
    print(
        f"# {args.scene}, {args.vehicles} vehicles, {args.ticks} ticks after 10 s, "
        "readouts and paths included; callgrind's instruction count (Ir)"
    )
    with tempfile.TemporaryDirectory() as folder:
        library = _helper(Path(folder))
        first = None
        for label, tree in trees:
            per_tick = measure(tree, library, args.scene, args.vehicles, args.ticks)
            first = first or per_tick
            print(f"{label:>12}  {per_tick:12,d} instructions a tick  {per_tick / first:6.3f}x")


if __name__ == "__main__":
    main()
