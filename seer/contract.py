"""The exported-model contract's light pieces: meta.json's keys, the error for a file that
is not a seer model, the ``IGNORE`` label and the majority vote. Imports torch only, so that
:mod:`seer.infer` loads neither Lightning nor the dataset reader."""

from __future__ import annotations

import contextlib
import hashlib
import warnings
import zipfile
from collections.abc import Iterator

import torch

IGNORE = -100  # frames whose intent the class map leaves out: no loss, no metric
META_FILE = "meta.json"
META_KEYS = ("features", "classes", "rate_hz", "seq_len", "config")


class SeerModelError(ValueError):
    """A file that is not a usable seer model, with what is wrong with it."""


WEIGHTS_KEY = "weights_sha256"


def weights_digest(state: dict[str, torch.Tensor]) -> str:
    """SHA-256 of a model's tensors (names, dtypes, shapes and bytes, in name order): what
    ``meta.json``'s ``weights_sha256`` holds, so that a damaged archive is refused on load
    instead of predicting something else without a word."""
    digest = hashlib.sha256()
    for name in sorted(state):
        tensor = state[name].detach().cpu().contiguous()
        digest.update(f"{name}:{tensor.dtype}:{tuple(tensor.shape)};".encode())
        digest.update(tensor.numpy().tobytes())
    return digest.hexdigest()


def archive_kind(path) -> str | None:
    """``"model"`` for an exported model (a TorchScript archive with seer's ``meta.json``),
    ``"checkpoint"`` for a pickled training checkpoint, None for neither: read from the zip's
    entries, before a loader's own error would hide which of the two was given."""
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
    except (OSError, zipfile.BadZipFile):
        return None
    if any(name.endswith(f"/extra/{META_FILE}") for name in names):
        return "model"
    return "checkpoint" if any(name.endswith("/data.pkl") for name in names) else None


def refuse_model_as_checkpoint(path) -> None:
    """A one-line error for an exported model given where a checkpoint is wanted."""
    if archive_kind(path) == "model":
        raise SeerModelError(
            f"{path}: an exported model, not a training checkpoint (seer.evaluate takes it "
            "as model=PATH)"
        )


def read_checkpoint(path) -> dict:
    """A training checkpoint's contents, unpickled with ``weights_only=True``: tensors and
    plain types only, so that a crafted file cannot run code on load. Every load of a
    checkpoint (resume, fine-tuning, export) goes through a weights-only unpickler."""
    refuse_model_as_checkpoint(path)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - the unpickler's refusals come as several types
        first = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise SeerModelError(
            f"{path}: not a checkpoint that a weights-only load accepts ({first})"
        ) from None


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
