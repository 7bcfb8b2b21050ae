"""Per-frame and per-sequence metrics, and the paper's binomial uncertainties."""

from __future__ import annotations

import math

from torchmetrics import MetricCollection
from torchmetrics.classification import (
    MulticlassAccuracy,
    MulticlassConfusionMatrix,
    MulticlassF1Score,
    MulticlassPrecision,
    MulticlassRecall,
)

from seer.contract import IGNORE, majority_vote  # noqa: F401


def frame_metrics(num_classes: int) -> MetricCollection:
    """Per-class precision and recall at each time step, macro-F1, and the confusion matrix."""
    common = {"num_classes": num_classes, "ignore_index": IGNORE}
    return MetricCollection(
        {
            "precision": MulticlassPrecision(average="none", **common),
            "recall": MulticlassRecall(average="none", **common),
            "macro_f1": MulticlassF1Score(average="macro", **common),
            "confusion": MulticlassConfusionMatrix(**common),
        }
    )


def sequence_accuracy(num_classes: int) -> MulticlassAccuracy:
    return MulticlassAccuracy(num_classes=num_classes, average="micro", ignore_index=IGNORE)


def binomial_error(rate: float, n: int) -> float:
    """Standard error of a proportion ``rate`` measured over ``n`` trials (in the same units)."""
    if n <= 0:
        return math.nan
    return math.sqrt(max(rate * (1.0 - rate), 0.0) / n)
