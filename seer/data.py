"""Datasets for seer: TFRecord shards (CRC-checked) into tensors, with a class map.

Reads a folder written by ``python -m maya_mj.generate`` through :mod:`maya_mj.record`
(which imports no simulator, so real data in the same schema works too). The validation
set is a share of the training split's episodes, held out by seed, so that no episode is
on both sides.

``seq_len`` shorter than the dataset's windows keeps the last ``seq_len`` frames of each,
so that one dataset sweeps sequence lengths (the paper's 6 and 12 frames, and between).
The training order is a function of the seed and the epoch alone (:class:`EpochShuffle`),
so a run resumed from its last checkpoint sees the batches the uninterrupted run saw.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Sampler, TensorDataset

from maya_mj.record.dataset import read_splits
from maya_mj.record.manifest import check_features, read_manifest
from maya_mj.record.schema import FRAME_FEATURES, INTENT_NAMES
from seer.contract import IGNORE  # noqa: E402


@dataclass
class ClassMap:
    """Which intents are classes, in output order; the rest map to ``IGNORE``.

    ``classes`` lists class names; each may be an intent name or ``name: [intents]`` to merge.
    """

    names: list[str]
    table: np.ndarray  # intent id -> class id or IGNORE

    @classmethod
    def from_config(cls, classes) -> ClassMap:
        table = np.full(len(INTENT_NAMES), IGNORE, dtype=np.int64)
        names = []
        for k, entry in enumerate(classes):
            if isinstance(entry, str):
                name, members = entry, [entry]
            else:
                ((name, members),) = dict(entry).items()
            for member in members:
                if member not in INTENT_NAMES:
                    raise ValueError(
                        f"class map: {member!r} is not an intent; have {list(INTENT_NAMES)}"
                    )
                table[INTENT_NAMES.index(member)] = k
            names.append(str(name))
        return cls(names, table)


def load_split(
    folder: str | Path,
    split: str,
    features: list[str],
    class_map: ClassMap,
    seq_len: int | None = None,
):
    """``(x (N, T, F) float32, y (N, T) int64, seeds (N,))`` of one split (``all``: every
    split); ``seq_len`` keeps the last ``seq_len`` frames of each window. Features that the
    dataset marks absent (a real recording's throttle) are refused: their zeros are not
    measurements."""
    unknown = [f for f in features if f not in FRAME_FEATURES or f == "intent"]
    if unknown:
        raise ValueError(
            f"features {unknown} are not in the dataset schema; have {list(FRAME_FEATURES)}"
        )
    check_features(folder, features)
    data = read_splits(folder, split)
    if len(data) == 0:
        raise ValueError(f"{folder}: split {split!r} is empty")
    x = np.stack([data.frames[name].astype(np.float32) for name in features], axis=-1)
    y = class_map.table[data.frames["intent"].astype(np.int64)]
    if seq_len is not None:
        check_seq_len(folder, seq_len, x.shape[1])
        x, y = x[:, -seq_len:], y[:, -seq_len:]
    return (
        torch.from_numpy(np.ascontiguousarray(x)),
        torch.from_numpy(y.copy()),
        data.context["seed"],
    )


def check_seq_len(folder: str | Path, seq_len: int, frames: int) -> None:
    """A window of ``seq_len`` frames can be cut from the dataset's windows of ``frames``."""
    if not 1 <= seq_len <= frames:
        raise ValueError(
            f"data.seq_len={seq_len}: {folder} holds windows of {frames} frames; "
            f"choose 1 to {frames} (the last frames of each window are kept)"
        )


class EpochShuffle(Sampler[int]):
    """A fresh permutation each epoch, drawn from ``(seed, epoch)`` alone.

    Lightning calls :meth:`set_epoch` before each epoch, with the epoch a resumed run
    restores, so the resumed run shuffles as the uninterrupted one did (a loader's own
    generator starts over on resume and repeats the first epoch's order).
    """

    def __init__(self, size: int, seed: int) -> None:
        self.size, self.seed, self.epoch = size, seed, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.size

    def __iter__(self) -> Iterator[int]:
        (state,) = np.random.SeedSequence([self.seed, self.epoch]).generate_state(1, np.uint64)
        generator = torch.Generator().manual_seed(int(state) >> 1)
        return iter(torch.randperm(self.size, generator=generator).tolist())


class IntentDataModule(L.LightningDataModule):
    def __init__(
        self,
        data_dir: str,
        features: list[str],
        classes: list,
        batch_size: int = 256,
        val_fraction: float = 0.1,
        num_workers: int = 0,
        seed: int = 0,
        seq_len: int | None = None,
    ) -> None:
        super().__init__()
        if not isinstance(batch_size, int) or batch_size < 1:
            raise ValueError(f"data.batch_size={batch_size!r}: must be a whole number, at least 1")
        if not 0 <= val_fraction < 1:
            raise ValueError(f"data.val_fraction={val_fraction}: must be in [0, 1)")
        self.data_dir = str(data_dir)
        self.features = list(features)
        self.class_map = ClassMap.from_config(classes)
        self.batch_size = batch_size
        self.val_fraction = val_fraction
        self.num_workers = num_workers
        self.seed = seed
        self.manifest = read_manifest(self.data_dir)
        frames = int(self.manifest["seq_len"])
        if seq_len is not None:
            check_seq_len(self.data_dir, int(seq_len), frames)
        self.seq_len = frames if seq_len is None else int(seq_len)
        self.rate_hz = float(self.manifest["rate_hz"])
        self._train = self._val = self._test = None

    def setup(self, stage: str | None = None) -> None:
        if self._train is None:
            x, y, seeds = load_split(
                self.data_dir, "train", self.features, self.class_map, self.seq_len
            )
            episodes = np.unique(seeds)
            rng = np.random.default_rng(self.seed)
            held = rng.choice(
                episodes, size=max(1, round(self.val_fraction * len(episodes))), replace=False
            )
            val = torch.from_numpy(np.isin(seeds, held))
            if val.all():  # a single episode: hold out a share of its windows instead
                val = torch.from_numpy(rng.random(len(seeds)) < self.val_fraction)
            self._train = TensorDataset(x[~val], y[~val])
            self._val = TensorDataset(x[val], y[val])
        if stage in (None, "test") and self._test is None:
            self._test = TensorDataset(
                *load_split(self.data_dir, "test", self.features, self.class_map, self.seq_len)[:2]
            )

    def train_features(self) -> torch.Tensor:
        self.setup("fit")
        return self._train.tensors[0]

    def _loader(self, data: TensorDataset, shuffle: bool) -> DataLoader:
        # The loader's own generator seeds its workers; given one, it leaves the global RNG
        # alone (a resumed run's restored state then meets the same draws).
        return DataLoader(
            data,
            batch_size=self.batch_size,
            sampler=EpochShuffle(len(data), self.seed) if shuffle else None,
            num_workers=self.num_workers,
            generator=torch.Generator().manual_seed(self.seed),
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader(self._train, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self._val, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        self.setup("test")
        return self._loader(self._test, shuffle=False)
