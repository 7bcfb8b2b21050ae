"""Do the MJX and CPU backends make the same traffic? Distributions over many seeds.

    python bench/mjx_equivalence.py [--scene highway|urban] [--seeds 100] [--seconds 60]
        [--vehicles N] [--json F] [--plot F]

Both backends run the paper's highway with its ramps' traffic (the CPU backend's defaults),
or the default town with its lights and junctions, with the same vehicle count, from
``--seeds`` seeds each, readouts at 5 Hz after a 10 s warm-up. Each seed's random streams
differ between the backends (numpy's against JAX's), so the comparison is of distributions,
with two-sample Kolmogorov-Smirnov tests on samples that are independent: each vehicle's
mean speed, each lane change's duration (its run of lane-change frames), each vehicle's
median time headway, and each episode's share of every intent and its lane changes per
vehicle-hour; and the shares of vehicles that came in by the entrance ramp and left by the
exit, over all episodes; in the town, each episode's quarter turns to the left and right per
vehicle-hour (:mod:`maya_mj.backends.agreement`). ``--plot`` draws where the merges cross
into the carriageway and how long the lane changes last, both backends over each other (in
the town: the vehicles' speeds, the lane changes' durations and the intent mix).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

from maya_mj.backends.agreement import cpu_readouts, mjx_readouts, samples
from maya_mj.record.files import write_atomic
from maya_mj.record.schema import INTENT_NAMES

WARMUP = 10.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=("highway", "urban"), default="highway")
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--vehicles", type=int, default=36)
    parser.add_argument("--json", type=Path, default=Path("outputs/bench/mjx_equivalence.json"))
    parser.add_argument("--plot", type=Path, help="a PNG of the merges and lane changes")
    args = parser.parse_args()
    seeds = list(range(args.seeds))
    # The MJX rollout first: XLA's thread pool deadlocked here (every thread in a futex
    # wait) when it started after 100 CPU-backend episodes in the same process.
    t0 = time.time()
    run = (seeds, args.seconds, args.vehicles, WARMUP, True, args.scene)
    mjx = samples(mjx_readouts(*run), args.scene)
    t1 = time.time()
    cpu = samples(cpu_readouts(*run), args.scene)
    t2 = time.time()
    print(
        f"# {args.scene}, {args.seeds} seeds x {args.seconds:g} s; MJX {t1 - t0:.0f} s, "
        f"CPU {t2 - t1:.0f} s"
    )
    print("| quantity | CPU | MJX | KS statistic | p |\n| --- | --- | --- | --- | --- |")
    rows = {}

    def row(name, a, b):
        test = ks_2samp(a, b)
        rows[name] = {
            "cpu_mean": float(np.mean(a)),
            "mjx_mean": float(np.mean(b)),
            "n": [len(a), len(b)],
            "ks": float(test.statistic),
            "p": float(test.pvalue),
        }
        print(
            f"| {name} | {np.mean(a):.3f} (n={len(a)}) | {np.mean(b):.3f} (n={len(b)}) | "
            f"{test.statistic:.3f} | {test.pvalue:.3f} |"
        )

    row("vehicle mean speed, m/s", cpu.mean_speed, mjx.mean_speed)
    row("lane change duration, s", cpu.lane_change_s, mjx.lane_change_s)
    row("vehicle median time headway, s", cpu.headway_s, mjx.headway_s)
    row("episode's lane changes per vehicle-hour", cpu.lane_changes_per_hour,
        mjx.lane_changes_per_hour)  # fmt: skip
    for name in INTENT_NAMES:
        row(f"episode share of {name}", cpu.shares[name], mjx.shares[name])
    if args.scene == "urban":
        for side in ("left", "right"):
            part = f"{side}_turns_per_hour"
            row(f"episode's quarter turns to the {side} per vehicle-hour",
                getattr(cpu, part), getattr(mjx, part))  # fmt: skip
    else:
        row("where a merge crosses into the carriageway, m", cpu.merge_x, mjx.merge_x)
        for part, label in (("by_ramp", "came in by the ramp"), ("by_exit", "left by the exit")):
            a, b = getattr(cpu, part), getattr(mjx, part)
            rows[f"vehicles that {label}"] = {"cpu": [a, cpu.vehicles], "mjx": [b, mjx.vehicles]}
            print(f"| vehicles that {label} | {a} of {cpu.vehicles} | {b} of {mjx.vehicles} | | |")
    write_atomic(args.json, json.dumps(rows, indent=1))
    if args.plot:
        run = f"{args.seeds} seeds of {args.seconds:g} s, {args.vehicles} vehicles"
        (plot_town if args.scene == "urban" else plot)(cpu, mjx, args.plot, run)


def _overlaid(cpu, mjx, panels) -> None:
    """Each panel's histogram of a sample, each backend's over the other's; ``panels`` of
    (axes, the samples' field, bins, label)."""
    for ax, field, bins, label in panels:
        for backend, name, style in ((cpu, "CPU", "step"), (mjx, "MJX", "stepfilled")):
            values = getattr(backend, field)
            alpha = 0.5 if style == "stepfilled" else 1.0
            ax.hist(values, bins=bins, density=True, histtype=style, alpha=alpha,
                    label=f"{name} (n={len(values)})")  # fmt: skip
        ax.set_xlabel(label)
        ax.legend()


def plot(cpu, mjx, path: Path, title: str) -> None:
    """Two histograms, each backend's over the other's: the merges' crossing points along
    the acceleration lane, and the lane changes' durations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maya_mj.backends.agreement import HIGHWAY
    from maya_mj.record.files import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    start = HIGHWAY.entrance_at
    panels = (
        (axes[0], "merge_x", np.arange(start, start + HIGHWAY.entrance_length + 10, 10),
         "x where a merge crosses into the carriageway, m"),
        (axes[1], "lane_change_s", np.arange(2.0, 8.01, 0.2), "lane change duration, s"),
    )  # fmt: skip
    _overlaid(cpu, mjx, panels)
    axes[0].set_ylabel("density")
    fig.suptitle(f"CPU and MJX backends, the highway with its ramps' traffic: {title}")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    print(f"wrote {path}")


def plot_town(cpu, mjx, path: Path, title: str) -> None:
    """The town: each vehicle's mean speed and each lane change's duration, each backend's
    histogram over the other's, and the intent mix (the episodes' mean shares)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maya_mj.record.files import save_figure

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    panels = (
        (axes[0], "mean_speed", np.arange(0.0, 14.01, 0.5), "vehicle's mean speed, m/s"),
        # bins centred on the readouts' 0.2 s grid, which the durations lie on
        (axes[1], "lane_change_s", np.arange(1.9, 10.0, 0.2), "lane change duration, s"),
    )
    _overlaid(cpu, mjx, panels)
    axes[0].set_ylabel("density")
    x = np.arange(len(INTENT_NAMES))
    for offset, backend, name in ((-0.2, cpu, "CPU"), (0.2, mjx, "MJX")):
        axes[2].bar(x + offset, [np.mean(backend.shares[k]) for k in INTENT_NAMES], 0.4,
                    label=name)  # fmt: skip
    axes[2].set_xticks(x, [k.replace("change_lane_", "lane ") for k in INTENT_NAMES],
                       rotation=30, ha="right")  # fmt: skip
    axes[2].set_ylabel("share of the frames")
    axes[2].legend()
    fig.suptitle(f"CPU and MJX backends, the town with its lights and junctions: {title}")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
