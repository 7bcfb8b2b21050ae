"""How an exported model reads a steady drift inside its lane, at each speed and to each side.

    python -m seer.drift_response model=model.pt [out=drift.png] [json=drift.json]
        [speeds=[1,3,6,10,15,20,25,30]] [drifts=[0.2,0.3,0.5]]

A vehicle that drifts sideways at a steady rate from its lane's centre for one window is
keeping its lane, as far as a window of that drift can tell; a model that transfers to
real drivers answers it alike at every speed and on both sides. A simulator can teach the
opposite without a word: in realistic dataset A a slow drift to the left is nearly always
an on-ramp's merge, and the model trained on it calls a 0.3 m/s drift a change to the left
at town speeds but not one to the right (docs/RESULTS.md, "Why the shortfalls"). This
tool measures that for any model: windows of the model's length and rate on a straight
lane (``s`` along it at the speed, ``d`` and ``lane_offset`` from the centre at the drift,
and the other features a straight road gives), and the probability of the lane change
toward the drift at the window's last frame.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

SIDES = {"left": ("change_lane_left", 1.0), "right": ("change_lane_right", -1.0)}


def drift_windows(features: Sequence[str], seq_len: int, rate_hz: float, speed: float,
                  drift: float) -> np.ndarray:  # fmt: skip
    """(1, seq_len, F) raw features of a vehicle at ``speed`` (m/s) along a straight lane
    drifting from its centre at ``drift`` (m/s, positive to the left), in ``features``'
    order (the dataset schema's names and units)."""
    t = np.arange(seq_len) / rate_hz
    s, d = 100.0 + speed * t, drift * t
    heading = math.atan2(drift, speed)
    columns = {
        "s": s, "d": d, "lane_offset": d, "x": s, "y": d,
        "heading": np.full(seq_len, heading), "yaw": np.full(seq_len, heading),
        "speed": np.full(seq_len, math.hypot(speed, drift)), "accel": np.zeros(seq_len),
    }  # fmt: skip
    unknown = [name for name in features if name not in columns]
    if unknown:
        raise ValueError(
            f"the model's features {unknown} are not ones a drift on a straight lane gives "
            f"({', '.join(columns)})"
        )
    return np.stack([columns[name] for name in features], axis=-1)[None]


def drift_response(
    probabilities: Callable[[np.ndarray], np.ndarray],
    features: Sequence[str],
    classes: Sequence[str],
    seq_len: int,
    rate_hz: float,
    speeds: Sequence[float],
    drifts: Sequence[float],
) -> dict:
    """``{side: {drift: [P(change toward side) at each speed]}}`` at the windows' last
    frame, ``probabilities`` the model's (B, T, C) class probabilities of raw windows."""
    missing = [name for name, _ in SIDES.values() if name not in classes]
    if missing:
        raise ValueError(f"the model's classes {list(classes)} lack {missing}")
    out: dict = {}
    for side, (name, sign) in SIDES.items():
        column = list(classes).index(name)
        out[side] = {
            str(drift): [
                float(probabilities(drift_windows(features, seq_len, rate_hz, v, sign * drift))
                      [0, -1, column])
                for v in speeds
            ]
            for drift in drifts
        }  # fmt: skip
    return out


def plot(response: dict, speeds: Sequence[float], title: str, out: Path) -> Path:
    """The probabilities against the speed: a colour a drift, solid to the left, dashed
    to the right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maya_mj.record.files import atomic_path

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for k, drift in enumerate(response["left"]):
        colour = f"C{k}"
        ax.plot(speeds, response["left"][drift], "-o", color=colour, label=f"{drift} m/s left")
        ax.plot(speeds, response["right"][drift], "--s", color=colour, label=f"{drift} m/s right")
    ax.set(xlabel="speed (m/s)", ylabel="P(lane change toward the drift), last frame",
           ylim=(-0.02, 1.02), title=title)  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(out)


def main(argv: list[str] | None = None) -> int:
    """``python -m seer.drift_response``; its options are in
    ``seer/conf/tools/drift_response.yaml``."""
    from maya_mj.record.cli import run_tool
    from seer.paths import TOOLS_DIR

    return run_tool(TOOLS_DIR, "drift_response", _drift_response, argv)


def _numbers(cfg, key: str, least: float) -> list[float]:
    from maya_mj.record.cli import UsageError

    values = cfg[key]
    try:
        numbers = [float(v) for v in values]
    except (TypeError, ValueError):
        raise UsageError(f"{key}={values!r}: a list of numbers, as {key}=[1,2]") from None
    if not numbers or any(not n >= least for n in numbers):
        raise UsageError(f"{key}={values!r}: one number at least, each at least {least}")
    return numbers


def _drift_response(cfg) -> int:
    import torch

    from maya_mj.record.files import write_atomic
    from seer.infer import Predictor

    speeds, drifts = _numbers(cfg, "speeds", 0.0), _numbers(cfg, "drifts", 0.0)
    try:
        predictor = Predictor(str(cfg.model))
    except (FileNotFoundError, ValueError) as error:  # SeerModelError is a ValueError
        print(f"error: model={cfg.model}: {error}", file=sys.stderr)
        return 2
    meta = predictor.meta

    def probabilities(x: np.ndarray) -> np.ndarray:
        return torch.softmax(predictor.logits(x), -1).cpu().numpy()

    try:
        response = drift_response(
            probabilities, predictor.features, predictor.classes, int(meta["seq_len"]),
            float(meta["rate_hz"]), speeds, drifts,
        )  # fmt: skip
    except ValueError as error:
        print(f"error: model={cfg.model}: {error}", file=sys.stderr)
        return 2
    print(f"# {cfg.model}: P(lane change toward a steady drift) at the last of "
          f"{meta['seq_len']} frames at {meta['rate_hz']} Hz")  # fmt: skip
    print("drift  side  " + " ".join(f"{v:>6g}" for v in speeds) + "   (speed, m/s)")
    for drift in response["left"]:
        for side in SIDES:
            row = " ".join(f"{p:6.2f}" for p in response[side][drift])
            print(f"{float(drift):5.2f}  {side:5s} {row}")
    if cfg.json is not None:
        report = {"model": str(cfg.model), "speeds": speeds, "response": response}
        write_atomic(Path(str(cfg.json)), json.dumps(report, indent=1))
    if cfg.out is not None:
        print(f"wrote {plot(response, speeds, Path(str(cfg.model)).name, Path(str(cfg.out)))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
