"""Test drive of each vehicle type, plotted: ``python -m maya_mj.vehicle.demo``.

Runs the full-throttle ``accel`` manoeuvre and the ``brake`` stop for the car, SUV and
truck, prints their figures as a table and writes ``docs/testdrive.png`` (speed, engine
rpm, gear and slip over time).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from maya_mj.record.files import save_figure  # noqa: E402
from maya_mj.vehicle.params import VEHICLE_TYPES, load_vehicle  # noqa: E402
from maya_mj.vehicle.testdrive import run_maneuver  # noqa: E402

PANELS = [
    ("speed_kmh", "speed [km/h]"),
    ("engine_rpm", "engine [rpm]"),
    ("gear", "gear"),
    ("forward_slip", "forward slip (max wheel)"),
]


def main(argv: list[str] | None = None) -> int:
    """``python -m maya_mj.vehicle.demo [out=PNG]``: its options are
    ``maya_mj/conf/tools/vehicle_demo.yaml``'s."""
    from maya_mj.paths import TOOLS_DIR
    from maya_mj.record.cli import run_tool

    return run_tool(TOOLS_DIR, "vehicle_demo", _drive, argv)


def _drive(cfg) -> int:
    out = Path(str(cfg.out))

    console = Console()
    table = Table(title="Test drive (traction 0.5, slip limits 0.1)")
    for column in (
        "vehicle",
        "0-80 km/h [s]",
        "0-100 km/h [s]",
        "top speed [km/h]",
        "100-0 km/h [m]",
        "launch slip",
    ):
        table.add_column(column, justify="right")
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(9, 10), sharex=True)
    with console.status("driving..."):
        for vehicle in VEHICLE_TYPES:
            params = load_vehicle(vehicle)
            accel, trace = run_maneuver("accel", params)
            brake, _ = run_maneuver("brake", params)
            t100 = accel["t_0_100_kmh_s"]
            table.add_row(
                vehicle,
                f"{accel['t_0_80_kmh_s']:.1f}",
                f"{t100:.1f}" if t100 is not None else "-",
                f"{accel['top_speed_kmh']:.0f}",
                f"{brake['stopping_distance_m']:.1f}",
                f"{accel['launch_mean_forward_slip']:.3f}",
            )
            time = trace.array("time")
            keep = time <= 60.0
            for ax, (key, label) in zip(axes, PANELS, strict=True):
                ax.plot(time[keep], trace.array(key)[keep], label=vehicle, lw=1.2)
                ax.set_ylabel(label)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right")
    axes[0].set_title("Full-throttle test drive from standstill")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    save_figure(fig, out)
    console.print(table)
    console.print(f"plot written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
