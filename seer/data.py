"""Datasets for seer: TFRecord shards (CRC-checked) into tensors, with a class map.

Reads a folder written by ``python -m maya_mj.generate`` through :mod:`maya_mj.record`
(which imports no simulator, so real data in the same schema works too). The validation
set is a share of the training split's episodes, held out by seed, so that no episode is
on both sides.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, TensorDataset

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


def load_split(folder: str | Path, split: str, features: list[str], class_map: ClassMap):
    """``(x (N, T, F) float32, y (N, T) int64, seeds (N,))`` of one split (``all``: every
    split). Features that the dataset marks absent (a real recording's throttle) are refused:
    their zeros are not measurements."""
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
    return torch.from_numpy(x), torch.from_numpy(y), data.context["seed"]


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
    ) -> None:
        super().__init__()
        self.data_dir = str(data_dir)
        self.features = list(features)
        self.class_map = ClassMap.from_config(classes)
        self.batch_size = batch_size
        self.val_fraction = val_fraction
        self.num_workers = num_workers
        self.seed = seed
        self.manifest = read_manifest(self.data_dir)
        self.seq_len = int(self.manifest["seq_len"])
        self.rate_hz = float(self.manifest["rate_hz"])
        self._train = self._val = self._test = None

    def setup(self, stage: str | None = None) -> None:
        if self._train is None:
            x, y, seeds = load_split(self.data_dir, "train", self.features, self.class_map)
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
                *load_split(self.data_dir, "test", self.features, self.class_map)[:2]
            )

    def train_features(self) -> torch.Tensor:
        self.setup("fit")
        return self._train.tensors[0]

    def _loader(self, data: TensorDataset, shuffle: bool) -> DataLoader:
        return DataLoader(
            data,
            batch_size=self.batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            generator=torch.Generator().manual_seed(self.seed) if shuffle else None,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader(self._train, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self._val, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        self.setup("test")
        return self._loader(self._test, shuffle=False)
