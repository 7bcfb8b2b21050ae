"""``python -m seer.real_traffic``: exported models trained on the simulator, scored on real
recordings, into the "real traffic" section of ``docs/RESULTS.md``.

    python -m seer.real_traffic models=A:a.pt,C:c.pt data=MONA:data/mona,NGSIM:data/ngsim \\
        [finetuned=MONA:tuned.pt] [about_file=about.md] [notes_file=notes.md] [out=docs]

Every model is scored on every recording's tracks (all splits: none of them was trained
on) with the lane-change event scores of :mod:`seer.events`, at two decision rules: the
plain argmax of every frame, and a cautious one (a lane change from a probability of
``CAUTIOUS[0]``, held ``CAUTIOUS[1]`` frames). A fine-tuned model (``finetuned=DATA:PATH``,
trained further on the recording's ``train`` split) is scored on its ``test`` split beside
the simulator-only model there. Each figure is set against the targets; every miss is
listed. Writes ``out/real_traffic.json``, ``out/real_detection.png`` (detection rate
against the time before the crossing), ``out/real_tradeoff.png`` (detections against false
alarms over the threshold) and the section of ``out/RESULTS.md`` between its markers.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from functools import partial
from pathlib import Path

from maya_mj.record.cli import run_tool
from maya_mj.record.files import json_text, save_figure, write_atomic
from maya_mj.record.manifest import read_manifest, whole_tracks
from seer.events import plot_detection_curves
from seer.infer import Predictor
from seer.paths import TOOLS_DIR
from seer.results import END, START
from seer.rule import LaneOffsetRule
from seer.tracks import WARMUP_S, TrackPredictions, check_rate, predict_tracks

# The targets of the transfer (issue 21), per model and recording.
TARGETS = {
    "detection_rate": (">=", 0.80, "lane changes detected before the crossing"),
    "anticipation_median_s": (">=", 1.0, "median anticipation [s]"),
    "wrong_direction_rate": ("<=", 0.05, "wrong direction"),
    "false_alarms_per_hour": ("<", 5.0, "false alarms per vehicle-hour"),
}
PLAIN, CAUTIOUS = (0.0, 1), (0.8, 3)  # (threshold, min_hold)
THRESHOLDS = (0.0, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98)
RULE = LaneOffsetRule()  # the untrained reference, scored beside the models


def _pairs(key: str, value) -> dict[str, Path]:
    """``NAME:PATH`` items (a string, a list of them, or Hydra's ``{NAME: PATH}``)."""
    if hasattr(value, "items"):
        return {str(k): Path(str(v)) for k, v in value.items()}
    out = {}
    for item in filter(None, value.split(",")) if isinstance(value, str) else list(value):
        label, sep, path = str(item).partition(":")
        if not sep or not label or not path:
            raise ValueError(f"{key}: {item!r} is not NAME:PATH")
        out[label] = Path(path)
    return out


def _predict(model: Path, data: Path, split: str) -> TrackPredictions:
    predictor = Predictor(model)
    check_rate(data, predictor.meta.get("rate_hz"))
    return predict_tracks(
        predictor.logits,
        data,
        split,
        predictor.features,
        predictor.classes,
        int(predictor.seq_len or 12),
    )


def meets(scores: dict) -> dict[str, bool]:
    verdict = {}
    for key, (op, bar, _) in TARGETS.items():
        value = scores.get(key)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            verdict[key] = False
        else:
            verdict[key] = (
                value >= bar if op == ">=" else value <= bar if op == "<=" else value < bar
            )
    return verdict


def _row(name: str, data: str, rule: str, scores: dict) -> str:
    ok = meets(scores)

    def cell(key: str) -> str:
        return f"{_figure(key, scores[key], '–')} {'✓' if ok[key] else '✗'}"

    return (
        f"| {name} | {data} | {rule} | {scores['lane_changes']} "
        f"(+{scores.get('cut_off', 0)}) | " + " | ".join(cell(key) for key in TARGETS) + " |"
    )


def _figure(key: str, value, none: str = "none", against_target: bool = True) -> str:
    """``value`` of target ``key`` as the table shows it; one digit more where the rounded
    figure would read as the target that it misses (5.1 % wrong against at most 5 %)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return none
    scale, digits, unit = (
        (100.0, 0, " %") if key.endswith("_rate") else (1.0, 1, " s") if key.endswith("_s")
        else (1.0, 0, "")
    )  # fmt: skip
    bar = TARGETS[key][1] * scale if key in TARGETS else None
    text = f"{scale * value:.{digits}f}"
    missed = against_target and not meets({key: value})[key]
    if bar is not None and float(text) == round(bar, digits) and missed:
        text = f"{scale * value:.{digits + 1}f}"
    return text + unit


def section(results: dict) -> str:
    head = (
        "| model (trained on) | recording | decision | lane changes (+ cut off by the track) "
        "| detected before the "
        "crossing (≥ 80 %) | median anticipation (≥ 1.0 s) | wrong direction (≤ 5 %) | "
        "false alarms / vehicle-hour (< 5) |\n|" + " --- |" * 8
    )
    rows, misses, met = [], [], []
    for entry in results["scores"]:
        rows.append(_row(entry["model"], entry["data"], entry["rule"], entry["events"]))
        if entry["kind"] != "simulator only" or entry["split"] != "all":
            continue
        where = f"{entry['model']} on {entry['data']} ({entry['rule']})"
        verdict = meets(entry["events"])
        if all(verdict.values()):
            met.append(where)
        for key, passed in verdict.items():
            if not passed:
                op, bar, what = TARGETS[key]
                misses.append(
                    f"- {where}: {what} is {_figure(key, entry['events'][key])} against "
                    f"{op} {_figure(key, bar, against_target=False)}"
                )
    lines = [
        START,
        "## Real traffic: trained on the simulator, scored on real drivers",
        "",
        "Generated by `python -m seer.real_traffic` from the exported models and the real "
        "recordings of `../shared/realdata/` imported with `python -m maya_mj.dataset "
        "import-commonroad`. No recording was trained on, except by the fine-tuned rows "
        "(trained further on the recording's `train` split, scored on its `test` split). "
        f"Decisions: *argmax* is each frame's most likely class; *cautious* announces a lane "
        f"change from a probability of {CAUTIOUS[0]} held {CAUTIOUS[1]} frames. Neither "
        f"announces one before {WARMUP_S:g} s of a vehicle's track: the lateral speed that "
        "tells a lane change from a drift is measured over that long. Event scores "
        "as defined in `seer/events.py`; lane changes cut off by a track's ends are left out, "
        "and so is the last 5 s of every track from the false alarms and their hours: whether "
        "a lane change follows there, the recording does not show. "
        "The *rule* rows are no model: a frame votes for a lane change where the vehicle is "
        f"{RULE.offset:g} m or more off its lane's centre and moving out at "
        f"{RULE.lateral_speed:g} m/s or more (`seer/rule.py`). They show what the recorded "
        "kinematics allow a detector without learning.",
        "",
        *([results["about"], ""] if results.get("about") else []),
        head,
        *rows,
        "",
        "![detection rate against the time before the crossing](real_detection.png)",
        "![detections against false alarms over the decision threshold](real_tradeoff.png)",
        "",
        "Against the targets, the simulator-only models on all of a recording's tracks: all "
        f"four are met by {', '.join(met) if met else 'none of them'}. The shortfalls:",
        "",
        *(misses or ["- none"]),
        *(["", results["notes"]] if results.get("notes") else []),
        END,
    ]
    return "\n".join(lines) + "\n"


def _tradeoff_png(curves: dict[str, list[tuple[float, float]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for label, points in curves.items():
        if not points:  # a recording without a lane change to score
            continue
        alarms, detected = zip(*points, strict=True)
        ax.plot(alarms, detected, "o-", ms=3, label=label)
    ax.axvline(5.0, color="gray", ls=":", lw=1)
    ax.axhline(0.8, color="gray", ls=":", lw=1)
    ax.set_xscale("symlog", linthresh=5)
    ax.set_xlim(left=0)
    ax.set_xlabel("false alarms per vehicle-hour of lane keeping")
    ax.set_ylabel("lane changes detected before the crossing")
    ax.set_title(
        f"over the lane-change threshold {THRESHOLDS[0]:g}-{THRESHOLDS[-1]:g} "
        f"(held {CAUTIOUS[1]} frames)"
    )
    if any(curves.values()):
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def report(
    models: dict[str, Path],
    data: dict[str, Path],
    finetuned: dict[str, Path],
    out: Path,
    about: str = "",
    notes: str = "",
) -> dict:
    if out.exists() and not out.is_dir():
        raise ValueError(f"out={out}: is a file; give a folder for the report")
    for label, folder in data.items():  # before any scoring
        if not whole_tracks(read_manifest(folder)):
            raise ValueError(
                f"data={label}:{folder}: its windows were sampled, so its tracks are in pieces; "
                "event scores need whole tracks (an import of recordings)"
            )
    scores, curves, detection = [], {}, {}

    def model(path: Path, folder: Path, split: str) -> Callable[[], TrackPredictions]:
        return lambda: _predict(path, folder, split)

    jobs = [
        (name, model(path, folder, "all"), label, "all", "simulator only")
        for name, path in models.items()
        for label, folder in data.items()
    ]
    jobs += [
        (f"rule ({RULE.describe()})", partial(RULE.predict_tracks, folder, "all"), label, "all",
         "reference")
        for label, folder in data.items()
        if "lane_offset" not in read_manifest(folder).get("absent_features", [])
    ]  # fmt: skip
    for label, path in finetuned.items():
        folder = data[label]
        for name, base in models.items():
            jobs.append((name, model(base, folder, "test"), label, "test", "simulator only"))
        jobs.append(
            (f"fine-tuned on {label}", model(path, folder, "test"), label, "test", "fine-tuned")
        )
    for name, predict, label, split, kind in jobs:
        predictions = predict()
        for rule, (threshold, hold) in (("argmax", PLAIN), ("cautious", CAUTIOUS)):
            events = predictions.scores(hold, threshold)
            if events is None:
                continue
            scores.append(
                {
                    "model": name,
                    "data": f"{label} ({split})",
                    "split": split,
                    "rule": rule,
                    "kind": kind,
                    "events": events.to_dict(),
                }
            )
            if rule == "cautious" and split == "all" and kind != "reference":
                detection[f"{name} on {label}"] = events
        if split == "all" and kind != "reference":
            curves[f"{name} on {label}"] = [
                (s.false_alarms_per_hour, s.detection_rate)
                for s in (predictions.scores(CAUTIOUS[1], t) for t in THRESHOLDS)
                if s
            ]
    results = {
        "targets": {k: [op, bar] for k, (op, bar, _) in TARGETS.items()},
        "decisions": {"argmax": PLAIN, "cautious": CAUTIOUS},
        "scores": scores,
        "tradeoff": curves,
        "about": about,
        "notes": notes,
    }
    write_atomic(out / "real_traffic.json", json_text(results))
    plot_detection_curves(detection, out / "real_detection.png")
    _tradeoff_png(curves, out / "real_tradeoff.png")
    page = out / "RESULTS.md"
    write_atomic(page, with_section(page.read_text() if page.exists() else "", section(results)))
    return results


def with_section(page: str, new: str) -> str:
    """``page`` with its real-traffic section replaced by ``new`` (appended if it has none)."""
    if START in page and END in page:
        return page[: page.index(START)] + new + page[page.index(END) + len(END) :].lstrip("\n")
    return page.rstrip("\n") + "\n\n" + new if page else new


def main(argv: list[str] | None = None) -> int:
    """``python -m seer.real_traffic``; its options are ``seer/conf/tools/real_traffic.yaml``'s."""
    return run_tool(TOOLS_DIR, "real_traffic", _report, argv)


def _report(cfg) -> int:
    try:
        models, data = _pairs("models", cfg.models), _pairs("data", cfg.data)
        finetuned = _pairs("finetuned", cfg.finetuned)
        unknown = sorted(set(finetuned) - set(data))
        if unknown:
            raise ValueError(f"finetuned names recordings {unknown} that data= does not")
        about, notes = (
            Path(str(file)).read_text().strip() if file is not None else str(text)
            for text, file in ((cfg.about, cfg.about_file), (cfg.notes, cfg.notes_file))
        )
        results = report(models, data, finetuned, Path(str(cfg.out)), about, notes)
    except (OSError, ValueError, KeyError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(section(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
