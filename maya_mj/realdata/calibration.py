"""Real and simulated traffic side by side: the distributions the realistic generator is
calibrated on, measured the same way on both.

``python -m maya_mj.realdata.calibration real=DIR[,DIR...] sim=DIR[,DIR...] [out=docs/calibration]``

Every quantity comes from the tracks chained back from a dataset's windows
(:func:`maya_mj.record.dataset.chain_windows`), so a generated dataset needs whole tracks:
generate it with ``window_stride=1 sample_fraction=1 rarity=0 drop_intents=[]``. Per
quantity, one picture (``out/NAME.png``) and one line of percentiles in ``out/summary.json``:

- ``lane_change_duration``: each labelled lane change's motion, from the onset of its
  lateral speed to its end (:func:`maya_mj.realdata.labels.lane_changes`, whichever labels
  the dataset has);
- ``lane_change_peak_lateral_speed``: its largest smoothed lateral speed;
- ``lateral_wander``: the standard deviation of the smoothed ``d`` over each lane-keeping
  stretch of ``WANDER_SECONDS`` (how far drivers drift from their line);
- ``lane_keep_position``: the mean ``lane_offset`` over each lane-keeping stretch of
  ``POSITION_SECONDS``, signed (left positive): the line a driver holds, as the map
  measures it (a driver's own side of the lane and the mapped centre line's error
  together);
- ``lane_keep_lateral_speed``: the size of the 1 s-smoothed lateral speed in lane keeping,
  every frame's: what a predictor must not take for a lane change;
- ``lane_keep_offset``: the size of ``lane_offset`` in lane keeping, every frame's: how near
  the marking drivers come without changing lanes (left out for a dataset that lacks it);
- ``tracking_noise``: the standard deviation of ``d`` about its 1 s moving average in
  lane keeping (the jitter of the measurement, and of the driver's fastest corrections);
- ``heading_bias``: per lane-keeping stretch, the mean recorded heading less the direction
  of the motion (``atan2(dd, ds)``, where the vehicle moves at over 2 m/s): how far the
  measured orientation is off the path;
- ``speed``: every frame's;
- ``time_headway``: every frame's of a vehicle moving at over ``HEADWAY_MIN_SPEED`` with
  another in its lane ahead (within ``HEADWAY_LANE`` of its path, ``HEADWAY_RANGE`` ahead):
  the centre-to-centre distance over its speed, as traffic engineering's headway (front to
  front) is measured. Its path is the direction of its motion, not its recorded heading,
  which a tracker may bias.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from maya_mj.paths import TOOLS_DIR
from maya_mj.realdata.labels import LabelRules, lane_changes, runs, smooth
from maya_mj.record.cli import run_tool
from maya_mj.record.dataset import chain_windows, read_splits
from maya_mj.record.files import json_text, save_figure, write_atomic
from maya_mj.record.manifest import read_manifest

WANDER_SECONDS = 10.0
POSITION_SECONDS = 5.0  # NGSIM's tracks are too short for 10 s stretches
HEADWAY_MIN_SPEED = 5.0  # m/s: moving traffic, not a queue
HEADWAY_LANE = 1.0  # m either side of the follower's path
HEADWAY_RANGE = 80.0  # m ahead
QUANTITIES = {
    "lane_change_duration": ("lane-change duration (lateral motion)", "s"),
    "lane_change_peak_lateral_speed": ("peak lateral speed of a lane change", "m/s"),
    "lateral_wander": (f"lateral wander in lane keeping (std of d over {WANDER_SECONDS:g} s)", "m"),
    "lane_keep_position": ("line held in lane keeping (mean lane_offset of a stretch)", "m"),
    "lane_keep_lateral_speed": ("lateral speed in lane keeping (1 s smoothed, |.|)", "m/s"),
    "lane_keep_offset": ("distance from the lane's centre in lane keeping (|lane_offset|)", "m"),
    "tracking_noise": ("jitter of d about its 1 s average (lane keeping)", "m"),
    "heading_bias": ("recorded heading less the direction of motion", "rad"),
    "speed": ("speed", "m/s"),
    "time_headway": (f"time headway to the vehicle ahead (over {HEADWAY_MIN_SPEED:g} m/s)", "s"),
}


PER_FRAME = (
    "speed",
    "time_headway",
    "lane_keep_lateral_speed",
    "lane_keep_offset",
)  # samples per frame, the rest per event


def track_statistics(
    tracks, rate_hz: float, rules: LabelRules | None = None, absent: tuple[str, ...] = ()
) -> dict:
    """The samples of every quantity over ``tracks`` (:class:`~maya_mj.record.dataset.Track`);
    none of those that need a feature in ``absent``."""
    rules = rules or LabelRules()
    # Whatever the labels say is a lane change is measured, however far it moves.
    relaxed = replace(rules, min_lateral_displacement=0.0)
    out = {name: [] for name in QUANTITIES}
    second = int(round(rate_hz)) | 1
    stretch = int(round(WANDER_SECONDS * rate_hz))
    held = int(round(POSITION_SECONDS * rate_hz))
    for track in tracks:
        f = track.frames
        d, s, intent = f["d"].astype(float), f["s"].astype(float), f["intent"].astype(int)
        out["speed"].append(f["speed"])
        for direction in (1, 2):
            for a, b in runs(intent == direction):
                if a == 0 or b == len(d) - 1:
                    continue  # cut off by the track: its motion is not all there
                sign = 1 if direction == 2 else -1
                run = d[a : b + 1]
                half = (run - run[0]) * sign >= 0.5 * abs(run[-1] - run[0])
                side = np.zeros(len(d), dtype=int)
                side[a + int(np.argmax(half))] = sign
                for change in lane_changes(side, d, rate_hz, relaxed):
                    out["lane_change_duration"].append(change.frames / rate_hz)
                    out["lane_change_peak_lateral_speed"].append(change.peak_lateral_speed)
        # Car following is lane keeping to a recording's labels, which can't tell it apart.
        for a, b in runs((intent == 0) | (intent == 5)):
            if b - a + 1 >= second * 3:
                keep = slice(a, b + 1)
                lateral = np.gradient(smooth(d[keep], second)) * rate_hz
                out["lane_keep_lateral_speed"].append(np.abs(lateral[second:-second]))
                if "lane_offset" not in absent:
                    out["lane_keep_offset"].append(np.abs(f["lane_offset"][keep]))
                out["tracking_noise"].append(np.std(d[keep] - smooth(d[keep], second)))
                moving = f["speed"][keep] > 2.0  # a standing vehicle has no direction
                if moving.sum() >= second * 3:
                    motion = np.arctan2(np.gradient(smooth(d[keep], second)), np.gradient(s[keep]))
                    bias = (f["heading"][keep] - motion)[moving]
                    out["heading_bias"].append(float(np.mean(bias)))
            if "lane_offset" not in absent:
                for k in range(a, b + 1 - held + 1, held):
                    out["lane_keep_position"].append(np.mean(f["lane_offset"][k : k + held]))
            for k in range(a, b + 1 - stretch + 1, stretch):
                out["lateral_wander"].append(np.std(smooth(d[k : k + stretch], second)))
    out["time_headway"] = [time_headways(tracks, rate_hz)]
    return {
        name: np.concatenate(v) if name in PER_FRAME and v else np.asarray(v, dtype=float)
        for name, v in out.items()
    }


def time_headways(tracks, rate_hz: float) -> np.ndarray:
    """Every moving vehicle's headway to the nearest vehicle ahead in its lane, per frame,
    over the vehicles seen at once (one episode's tracks, on its clock of frames)."""
    second = int(round(rate_hz)) | 1
    at: dict[tuple[int, int], list] = {}  # (episode, frame) -> [(x, y, ux, uy, speed)]
    for track in tracks:
        f = track.frames
        x, y = f["x"].astype(float), f["y"].astype(float)
        if len(x) < second:
            continue
        vx, vy = np.gradient(smooth(x, second)), np.gradient(smooth(y, second))
        norm = np.maximum(np.hypot(vx, vy), 1e-9)
        rows = np.stack([x, y, vx / norm, vy / norm, f["speed"].astype(float)], axis=1)
        for i, row in enumerate(rows):
            at.setdefault((track.episode, track.first_frame + i), []).append(row)
    headways = []
    for rows in at.values():
        if len(rows) < 2:
            continue
        v = np.asarray(rows)
        rel = v[None, :, :2] - v[:, None, :2]  # follower i -> vehicle j
        ahead = rel[..., 0] * v[:, None, 2] + rel[..., 1] * v[:, None, 3]
        across = np.abs(rel[..., 1] * v[:, None, 2] - rel[..., 0] * v[:, None, 3])
        same = (ahead > 0) & (ahead < HEADWAY_RANGE) & (across < HEADWAY_LANE)
        same &= (v[:, None, 2] * v[None, :, 2] + v[:, None, 3] * v[None, :, 3]) > 0.9
        gap = np.where(same, ahead, np.inf).min(axis=1)
        moving = (v[:, 4] > HEADWAY_MIN_SPEED) & np.isfinite(gap)
        headways.append(gap[moving] / v[moving, 4])
    return np.concatenate(headways) if headways else np.zeros(0)


def dataset_statistics(folder: str | Path) -> dict:
    manifest = read_manifest(folder)
    tracks = chain_windows(read_splits(folder, "all"))
    absent = tuple(manifest.get("absent_features", []))
    return track_statistics(tracks, float(manifest["rate_hz"]), absent=absent)


def summary(values: np.ndarray) -> dict:
    if len(values) == 0:
        return {"count": 0}
    p = np.percentile(values, [10, 25, 50, 75, 90])
    return {
        "count": int(len(values)),
        **{f"p{q}": round(float(v), 4) for q, v in zip((10, 25, 50, 75, 90), p, strict=True)},
    }


def plot_quantity(name: str, samples: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    title, unit = QUANTITIES[name]
    present = {k: v for k, v in samples.items() if len(v)}
    fig, ax = plt.subplots(figsize=(6.4, 4))
    if present:
        joined = np.concatenate(list(present.values()))
        low, high = np.percentile(joined, [0.5, 99.5])
        bins = np.linspace(low, high if high > low else low + 1, 40)
        for label, values in present.items():
            style = "--" if label.startswith("sim") else "-"
            ax.hist(
                values,
                bins=bins,
                density=True,
                histtype="step",
                lw=1.6,
                ls=style,
                label=f"{label} (n={len(values):,}, median {np.median(values):.2f})",
            )
        ax.legend(fontsize=7)
    ax.set_xlabel(f"{title} [{unit}]")
    ax.set_ylabel("density")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def compare(real: list[Path], sim: list[Path], out: Path) -> dict:
    """Pictures and percentiles of every quantity, real datasets beside simulated ones."""
    samples = {f"real {p.name}": dataset_statistics(p) for p in real}
    samples.update({f"sim {p.name}": dataset_statistics(p) for p in sim})
    result = {}
    for name in QUANTITIES:
        per_set = {label: stats[name] for label, stats in samples.items()}
        plot_quantity(name, per_set, out / f"{name}.png")
        result[name] = {label: summary(v) for label, v in per_set.items()}
    write_atomic(out / "summary.json", json_text(result))
    return result


def main(argv: list[str] | None = None) -> int:
    return run_tool(TOOLS_DIR, "calibration", _calibration, argv)


def _calibration(cfg) -> int:
    paths = {}
    for key in ("real", "sim"):
        value = cfg[key]
        paths[key] = [Path(str(p)) for p in ([value] if isinstance(value, str) else value) if p]
    if not paths["real"] and not paths["sim"]:
        print("error: real=DIR[,DIR...] or sim=DIR[,DIR...]: nothing to measure", file=sys.stderr)
        return 2
    try:
        result = compare(paths["real"], paths["sim"], Path(str(cfg.out)))
    except (OSError, ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for name, per_set in result.items():
        print(name)
        for label, s in per_set.items():
            if s["count"]:
                print(
                    f"  {label:28s} n={s['count']:>7,}  p10 {s['p10']:.3f}  "
                    f"median {s['p50']:.3f}  p90 {s['p90']:.3f}"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
