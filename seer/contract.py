"""The exported-model contract's light pieces: meta.json's keys, the error for a file that
is not a seer model, the ``IGNORE`` label and the majority vote. Imports torch only, so that
:mod:`seer.infer` loads neither Lightning nor the dataset reader."""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

import torch

IGNORE = -100  # frames whose intent the class map leaves out: no loss, no metric
META_FILE = "meta.json"
META_KEYS = ("features", "classes", "rate_hz", "seq_len", "config")


class SeerModelError(ValueError):
    """A file that is not a usable seer model, with what is wrong with it."""


@contextlib.contextmanager
def quiet_jit() -> Iterator[None]:
    """Silence PyTorch's deprecation warnings for ``torch.jit`` (kept for C++ users)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, message=r".*torch\.jit.*")
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch\.jit.*")
        yield


def majority_vote(labels: torch.Tensor, num_classes: int) -> torch.Tensor:
    """The most frequent class of each row of ``labels`` (B, T), ignoring ``IGNORE``; a row
    with no counted frame gives ``IGNORE``. Ties go to the lower class."""
    valid = labels != IGNORE
    counts = torch.zeros(labels.shape[0], num_classes, dtype=torch.long, device=labels.device)
    counts.scatter_add_(1, labels.clamp_min(0), valid.long())
    vote = counts.argmax(1)
    return torch.where(valid.any(1), vote, torch.full_like(vote, IGNORE))
