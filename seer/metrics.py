"""Per-frame and per-sequence metrics, and the paper's binomial uncertainties."""

from __future__ import annotations

import math

import torch
from torchmetrics import MetricCollection
from torchmetrics.classification import (
    MulticlassAccuracy,
    MulticlassConfusionMatrix,
    MulticlassF1Score,
    MulticlassPrecision,
    MulticlassRecall,
)

from seer.data import IGNORE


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


def majority_vote(labels: torch.Tensor, num_classes: int) -> torch.Tensor:
    """The most frequent class of each row of ``labels`` (B, T), ignoring ``IGNORE``; a row
    with no counted frame gives ``IGNORE``. Ties go to the lower class."""
    valid = labels != IGNORE
    counts = torch.zeros(labels.shape[0], num_classes, dtype=torch.long, device=labels.device)
    counts.scatter_add_(1, labels.clamp_min(0), valid.long())
    vote = counts.argmax(1)
    return torch.where(valid.any(1), vote, torch.full_like(vote, IGNORE))


def binomial_error(rate: float, n: int) -> float:
    """Standard error of a proportion ``rate`` measured over ``n`` trials (in the same units)."""
    if n <= 0:
        return math.nan
    return math.sqrt(max(rate * (1.0 - rate), 0.0) / n)
