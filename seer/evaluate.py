"""``python -m seer.evaluate ckpt=... data=...`` (or ``model=model.pt``): the paper's Table 3.

Precision and recall per intent class, per time step, in percent with the binomial
standard error, plus the classes the paper left out, the confusion matrix (also a PNG) and
the majority-vote sequence accuracy. For a dataset with lane changes whose tracks can be
put back together (real recordings keep every window), the lane-change event scores of
:mod:`seer.events` come beside it: detection before the crossing, anticipation, wrong
direction and false alarms per vehicle-hour, with a plot of the detection rate against the
time before the crossing. Markdown, JSON and PNGs go next to the checkpoint (or to
``out=PATH.json``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from maya_mj.record.cli import option, run_tool
from maya_mj.record.files import check_writable, json_text, save_figure, write_atomic
from maya_mj.record.manifest import read_manifest, whole_tracks
from seer.contract import refuse_model_as_checkpoint
from seer.data import IGNORE, ClassMap, load_split
from seer.events import plot_detection_curves
from seer.infer import Predictor
from seer.metrics import binomial_error, majority_vote
from seer.paths import TOOLS_DIR
from seer.tracks import WARMUP_S, check_rate, predict_tracks


def predict(net: torch.nn.Module, x: torch.Tensor, batch_size: int = 4096) -> torch.Tensor:
    net.eval()
    out = []
    with torch.no_grad():
        for k in range(0, len(x), batch_size):
            out.append(net(x[k : k + batch_size]).argmax(-1))
    return torch.cat(out)


# From this frame of a window on (0-based), the net has seen two changes of position: a
# speed and its change. The paper saw its predictions settle about 3 frames in.
SETTLED_FRAME = 2


def per_class_rates(confusion: np.ndarray, classes: list[str]) -> dict:
    """Precision and recall (percent, ± binomial error) per class of a confusion matrix
    (rows: labels, columns: predictions)."""
    per_class = {}
    for k, name in enumerate(classes):
        predicted_k, actual_k, hit = confusion[:, k].sum(), confusion[k].sum(), confusion[k, k]
        precision = hit / predicted_k if predicted_k else float("nan")
        recall = hit / actual_k if actual_k else float("nan")
        per_class[name] = {
            "precision": 100 * precision,
            "precision_error": 100 * binomial_error(precision, int(predicted_k)),
            "recall": 100 * recall,
            "recall_error": 100 * binomial_error(recall, int(actual_k)),
            "predicted_frames": int(predicted_k),
            "labelled_frames": int(actual_k),
        }
    return per_class


def scores(predicted: torch.Tensor, labels: torch.Tensor, classes: list[str]) -> dict:
    """Counts and rates per class over frames, also per frame of the window (the first
    frames of a window carry no motion yet), and the sequence accuracy."""
    n = len(classes)
    valid = labels != IGNORE
    frame = torch.arange(labels.shape[1]).expand_as(labels)
    p, y, t = predicted[valid].numpy(), labels[valid].numpy(), frame[valid].numpy()
    by_frame = np.zeros((labels.shape[1], n, n), dtype=np.int64)
    np.add.at(by_frame, (t, y, p), 1)
    confusion = by_frame.sum(0)
    per_class = per_class_rates(confusion, classes)
    vote_true = majority_vote(labels, n)
    vote_pred = majority_vote(predicted.masked_fill(labels == IGNORE, IGNORE), n)
    counted = vote_true != IGNORE
    accuracy = (vote_true[counted] == vote_pred[counted]).float().mean().item()
    return {
        "classes": classes,
        "per_class": per_class,
        "confusion": confusion.tolist(),
        "confusion_by_frame": by_frame.tolist(),
        "settled_frame": SETTLED_FRAME,
        "per_class_settled": per_class_rates(by_frame[SETTLED_FRAME:].sum(0), classes),
        "frame_accuracy": float(np.trace(confusion) / max(confusion.sum(), 1) * 100),
        "sequence_accuracy": 100 * accuracy,
        "sequences": int(counted.sum()),
        "frames": int(valid.sum()),
    }


def _percent(value: float) -> str:
    return f"{value:.2f}" if np.isfinite(value) else "–"


def table_markdown(results: dict[str, dict], title: str) -> str:
    """The paper's layout: one row per class, precision then recall, one column per cell."""
    cells = list(results)
    classes = results[cells[0]]["classes"]
    head = [
        "intent",
        *[f"P {c.upper()} [%]" for c in cells],
        *[f"R {c.upper()} [%]" for c in cells],
    ]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for k, name in enumerate(classes):
        row = [f"{k} {name}"]
        for key in ("precision", "recall"):
            for c in cells:
                m = results[c]["per_class"][name]
                row.append(
                    f"{m[key]:.2f} ± {m[key + '_error']:.2f}" if np.isfinite(m[key]) else "–"
                )
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    settled = [c for c in cells if "per_class_settled" in results[c]]
    if settled:
        frame = results[settled[0]]["settled_frame"]
        lines.append(
            f"From frame {frame + 1} of each window on (once two position changes are "
            "seen), precision / recall: "
            + "; ".join(
                f"{c.upper()} "
                + ", ".join(
                    f"{name} {_percent(m['precision'])} / {_percent(m['recall'])}"
                    for name, m in results[c]["per_class_settled"].items()
                )
                for c in settled
            )
        )
        lines.append("")
    lines.append(
        "Sequence accuracy (majority vote): "
        + ", ".join(f"{c.upper()} {results[c]['sequence_accuracy']:.2f} %" for c in cells)
    )
    return "\n".join(lines) + "\n"


def events_markdown(events: dict | None, why_none: str | None = None) -> str:
    """The lane-change event scores as a few lines; without them, ``why_none`` as a line
    (or nothing)."""
    if not events:
        return f"No lane-change event scores: {why_none}.\n" if why_none else ""
    q = events["anticipation_quantiles_s"]

    def seconds(value) -> str:
        return "–" if value is None else f"{value:.2f} s"

    def share(value) -> str:
        return "–" if value is None else f"{100 * value:.1f} %"

    def rate(value) -> str:
        return "–" if value is None else f"{value:.1f}"

    per_direction = "; ".join(
        f"{name.replace('change_lane_', '')}: {m['detected']}/{m['lane_changes']} detected"
        for name, m in events["by_direction"].items()
    )
    return (
        f"Lane-change events ({events['lane_changes']} lane changes, "
        f"{events['lane_keep_hours']:.2f} vehicle-hours of lane keeping; decisions held "
        f"{events.get('min_hold', 1)} frame(s), {_decision(events.get('threshold', 0.0))} "
        f"after {events.get('warmup_s', 0.0):g} s of a track):\n\n"
        f"- detected in the right direction before the crossing: "
        f"{share(events['detection_rate'])} ({per_direction})\n"
        f"- anticipation: median {seconds(events['anticipation_median_s'])} "
        f"(p10 {seconds(q['p10'])}, p25 {seconds(q['p25'])}, p75 {seconds(q['p75'])}, "
        f"p90 {seconds(q['p90'])})\n"
        f"- wrong direction first: {share(events['wrong_direction_rate'])}\n"
        f"- false alarms: {events['false_alarms']} "
        f"({rate(events['false_alarms_per_hour'])} per vehicle-hour of lane keeping)\n"
    )


def _decision(threshold: float) -> str:
    if threshold == 0:
        return "each frame's most likely class"
    return f"lane changes from a probability of {threshold:g}"


def write_evaluation(result: dict, json_path: Path, title: str) -> None:
    """The JSON, Markdown and PNGs of one evaluation: ``X.evaluation.json`` beside
    ``X.evaluation.md``, ``X.confusion.png`` and, with events, ``X.detection.png``."""
    stem = json_path.parent / json_path.name.removesuffix(".json").removesuffix(".evaluation")
    write_atomic(json_path, json_text(result))
    write_atomic(
        stem.parent / f"{stem.name}.evaluation.md",
        table_markdown({result["cell"]: result}, title)
        + "\n"
        + events_markdown(result["events"], result.get("no_events")),
    )
    confusion_png(result, stem.parent / f"{stem.name}.confusion.png", title)
    if result["events"]:
        from seer.events import EventScores

        decision = ("min_hold", "threshold", "warmup_s")
        scores = EventScores(**{k: v for k, v in result["events"].items() if k not in decision})
        plot_detection_curves({title: scores}, stem.parent / f"{stem.name}.detection.png")


def confusion_png(result: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    matrix = np.asarray(result["confusion"], dtype=float)
    share = matrix / np.maximum(matrix.sum(1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(6, 5))
    image = ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
    names = result["classes"]
    ax.set_xticks(range(len(names)), names, rotation=35, ha="right")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("predicted")
    ax.set_ylabel("labelled")
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(
                j,
                i,
                f"{share[i, j]:.2f}",
                ha="center",
                va="center",
                color="white" if share[i, j] > 0.5 else "black",
                fontsize=8,
            )
    fig.colorbar(image, ax=ax, fraction=0.046)
    ax.set_title(title)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def evaluate(
    logits: Callable[[torch.Tensor], torch.Tensor],
    data_dir: str | Path,
    split: str,
    features: list[str],
    classes: list[str],
    seq_len: int,
    min_hold: int = 1,
    threshold: float = 0.0,
    rate_hz: float | None = None,
) -> dict:
    """Table 3's scores and, where the data has lane changes on whole tracks, the event
    scores (``result["events"]``, None otherwise) of any model given by its ``logits``;
    ``min_hold`` and ``threshold`` shape the online decisions
    (:meth:`seer.tracks.TrackPredictions.scores`). ``rate_hz``, the model's frame rate if
    known, must be the data's: a model of 5 Hz windows reads 10 Hz ones as half the speed."""
    check_rate(data_dir, rate_hz)
    # A model trained on the last frames of longer windows is scored on the same frames.
    frames = load_seq_len(data_dir)
    cut = seq_len if seq_len < frames else None
    x, y, _ = load_split(data_dir, split, features, ClassMap.from_config(classes), cut)
    with torch.inference_mode():
        predicted = torch.cat(
            [logits(x[k : k + 8192]).argmax(-1).cpu() for k in range(0, len(x), 8192)]
        )
    result = scores(predicted, y, classes)
    events, why = None, "its windows were sampled, which leaves its tracks in pieces"
    if whole_tracks(read_manifest(data_dir)):
        tracks = predict_tracks(logits, data_dir, split, features, classes, seq_len)
        events, why = tracks.scores(min_hold, threshold), "its tracks hold no lane change"
    decision = {"min_hold": min_hold, "threshold": threshold, "warmup_s": WARMUP_S}
    result["events"] = None if events is None else {**events.to_dict(), **decision}
    result["no_events"] = None if events is not None else why
    result.update({"data": str(data_dir), "split": split, "features": features})
    return result


def evaluate_checkpoint(
    ckpt: str | Path,
    data_dir: str | Path,
    split: str = "test",
    out: str | Path | None = None,
    min_hold: int = 1,
    threshold: float = 0.0,
) -> dict:
    from seer.module import IntentModule

    ckpt = Path(ckpt)
    if not ckpt.is_file():
        raise FileNotFoundError(f"ckpt={ckpt}: no such checkpoint")
    refuse_model_as_checkpoint(ckpt)
    module = IntentModule.load_from_checkpoint(ckpt, map_location="cpu", weights_only=True)
    module.net.eval()
    features, classes = list(module.hparams.features), list(module.hparams.classes)
    seq_len = int(module.hparams.get("seq_len") or load_seq_len(data_dir))
    result = evaluate(
        module.net, data_dir, split, features, classes, seq_len, min_hold, threshold,
        module.hparams.get("rate_hz"),
    )  # fmt: skip
    result.update({"checkpoint": str(ckpt), "cell": module.hparams.cell})
    title = f"{Path(data_dir).name} ({split}), {', '.join(features)}"
    stem = ckpt.with_suffix("")
    write_evaluation(result, Path(out or stem.parent / f"{stem.name}.evaluation.json"), title)
    return result


def evaluate_exported(
    model: str | Path,
    data_dir: str | Path,
    split: str = "test",
    device: str = "cpu",
    min_hold: int = 1,
    threshold: float = 0.0,
) -> dict:
    """The ``seer.evaluate`` result (the event scores included) for an exported model."""
    predictor = Predictor(model, device)
    seq_len = int(predictor.seq_len or 12)
    result = evaluate(
        predictor.logits,
        data_dir,
        split,
        predictor.features,
        predictor.classes,
        seq_len,
        min_hold,
        threshold,
        predictor.meta.get("rate_hz"),
    )
    result.update(
        {
            "model": str(model),
            "cell": predictor.meta["config"].get("model", {}).get("cell")
            or predictor.meta["config"].get("cell", "model"),
        }
    )
    return result


def load_seq_len(data_dir: str | Path) -> int:
    return int(read_manifest(data_dir)["seq_len"])


def print_table(evaluation: Callable[[], dict], data: str) -> int:
    """Run ``evaluation`` and print its table: the exit code of a command line, where bad
    input is one line on stderr and code 2, not a traceback."""
    try:
        result = evaluation()
    except (OSError, ValueError, KeyError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table_markdown({result["cell"]: result}, f"{data} ({result['split']})"))
    print(events_markdown(result.get("events"), result.get("no_events")))
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m seer.evaluate``; its options are ``seer/conf/tools/evaluate.yaml``'s."""
    return run_tool(TOOLS_DIR, "evaluate", _evaluate, argv)


def _evaluate(cfg) -> int:
    if (cfg.ckpt is None) == (cfg.model is None):
        print("error: give one of ckpt=PATH (a checkpoint) or model=PATH (an exported model)",
              file=sys.stderr)  # fmt: skip
        return 2
    data, split, out = str(cfg.data), str(cfg.split), cfg.out
    min_hold = option(cfg, "min_hold", int, least=1)
    threshold = option(cfg, "threshold", float, least=0.0, most=1.0)
    if out:
        try:  # before the work, not after it
            check_writable("out", str(out))
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    if cfg.model is not None:
        model = str(cfg.model)

        def run() -> dict:
            result = evaluate_exported(model, data, split, str(cfg.device), min_hold, threshold)
            if out:
                title = f"{Path(data).name} ({split}), {Path(model).name}"
                write_evaluation(result, Path(str(out)), title)
            return result

        return print_table(run, data)
    return print_table(
        lambda: evaluate_checkpoint(
            str(cfg.ckpt), data, split, None if out is None else str(out), min_hold, threshold
        ),
        data,
    )


if __name__ == "__main__":
    sys.exit(main())
