"""``python -m seer.evaluate ckpt=... data=...``: the paper's Table 3 for a checkpoint.

Precision and recall per intent class, per time step, in percent with the binomial
standard error, plus the classes the paper left out, the confusion matrix (also a PNG) and
the majority-vote sequence accuracy. Markdown and JSON go next to the checkpoint.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from maya_mj.files import save_figure, write_atomic
from seer.data import IGNORE, ClassMap, load_split
from seer.metrics import binomial_error, majority_vote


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


def evaluate_checkpoint(ckpt: str | Path, data_dir: str | Path, split: str = "test") -> dict:
    from seer.module import IntentModule

    ckpt = Path(ckpt)
    if not ckpt.is_file():
        raise FileNotFoundError(f"ckpt={ckpt}: no such checkpoint")
    module = IntentModule.load_from_checkpoint(ckpt, map_location="cpu")
    features, classes = list(module.hparams.features), list(module.hparams.classes)
    x, y, _ = load_split(data_dir, split, features, ClassMap.from_config(classes))
    result = scores(predict(module.net, x), y, classes)
    result.update(
        {
            "checkpoint": str(ckpt),
            "data": str(data_dir),
            "split": split,
            "cell": module.hparams.cell,
            "features": features,
        }
    )
    stem = ckpt.with_suffix("")
    title = f"{Path(data_dir).name} ({split}), {', '.join(features)}"
    write_atomic(stem.parent / f"{stem.name}.evaluation.json", json.dumps(result, indent=1))
    write_atomic(
        stem.parent / f"{stem.name}.evaluation.md",
        table_markdown({module.hparams.cell: result}, title),
    )
    confusion_png(result, stem.parent / f"{stem.name}.confusion.png", title)
    return result


def print_table(evaluation: Callable[[], dict], data: str) -> int:
    """Run ``evaluation`` and print its table: the exit code of a command line, where bad
    input is one line on stderr and code 2, not a traceback."""
    try:
        result = evaluation()
    except (FileNotFoundError, ValueError, KeyError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table_markdown({result["cell"]: result}, f"{data} ({result['split']})"))
    return 0


def main(argv: list[str] | None = None) -> int:
    args = dict(a.split("=", 1) for a in (argv if argv is not None else sys.argv[1:]) if "=" in a)
    if "ckpt" not in args or "data" not in args:
        print("usage: python -m seer.evaluate ckpt=PATH data=DIR [split=test]", file=sys.stderr)
        return 2
    split = args.get("split", "test")
    return print_table(lambda: evaluate_checkpoint(args["ckpt"], args["data"], split), args["data"])


if __name__ == "__main__":
    sys.exit(main())
