"""Training speed on dataset A: wall time to the paper's bar, and where it stops.

    python bench/train.py [--data data/A] [--max-epochs 30] [--cell lstm]

Trains SeerNet (xy_heading) on the dataset, evaluating the test split after every epoch
in the paper's per-frame precision/recall, and prints the time at which each of the
paper's Table 3 cells (dataset A, xy_heading) was first reached. Run on the GPU with
``--accelerator gpu``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, TensorDataset

from maya_mj.record.files import json_text, write_atomic
from seer.data import IntentDataModule
from seer.evaluate import predict, scores
from seer.module import IntentModule

# The paper's Table 3, dataset A, xy_heading, LSTM: (precision, recall) in percent.
PAPER_A = {
    "lane_keep": (99.36, 98.36),
    "change_lane_right": (92.24, 96.73),
    "change_lane_left": (91.65, 96.46),
}


class BarClock(L.Callback):
    """Scores the test split after each epoch and notes when each bar is first met."""

    def __init__(self, x: torch.Tensor, y: torch.Tensor, classes: list[str]) -> None:
        self.x, self.y, self.classes = x, y, classes
        self.start = time.perf_counter()
        self.reached: dict[str, float] = {}
        self.history: list[dict] = []

    def on_train_epoch_end(self, trainer, module) -> None:
        predicted = predict(module.net, self.x.to(module.device)).cpu()
        result = scores(predicted, self.y, self.classes)
        module.train()
        elapsed = time.perf_counter() - self.start
        row = {"epoch": trainer.current_epoch, "seconds": elapsed}
        for name, (p_bar, r_bar) in PAPER_A.items():
            m = result["per_class"][name]
            row[name] = (m["precision"], m["recall"])
            if m["precision"] >= p_bar and m["recall"] >= r_bar and name not in self.reached:
                self.reached[name] = elapsed
        self.history.append(row)
        cells = "  ".join(
            f"{n}: P {p:.2f} R {r:.2f}" for n, (p, r) in ((k, row[k]) for k in PAPER_A)
        )
        print(f"epoch {row['epoch']:>3}  {elapsed:7.1f} s  {cells}", flush=True)
        if len(self.reached) == len(PAPER_A):
            trainer.should_stop = True


class PackedData(L.LightningDataModule):
    """The splits of a ``bench/pack_dataset.py`` file, served as IntentDataModule does."""

    def __init__(self, path: Path, batch_size: int) -> None:
        super().__init__()
        packed = np.load(path)
        self.meta = json.loads(str(packed["meta"]))
        self.seq_len, self.rate_hz = self.meta["seq_len"], self.meta["rate_hz"]
        self.batch_size = batch_size

        def split(name: str) -> TensorDataset:
            x = torch.from_numpy(packed[f"x_{name}"])
            return TensorDataset(x, torch.from_numpy(packed[f"y_{name}"].astype(np.int64)))

        self._train, self._test = split("train"), split("test")

    def train_features(self) -> torch.Tensor:
        return self._train.tensors[0]

    def train_dataloader(self) -> DataLoader:
        generator = torch.Generator().manual_seed(0)
        return DataLoader(self._train, self.batch_size, shuffle=True, generator=generator)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/A")
    parser.add_argument("--max-epochs", type=int, default=30)
    parser.add_argument("--cell", default="lstm")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--accelerator", default="auto")
    parser.add_argument(
        "--packed", type=Path, help="an .npz from bench/pack_dataset.py instead of --data"
    )
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    L.seed_everything(0)
    features = ["s", "d", "heading"]
    classes = ["lane_keep", "change_lane_right", "change_lane_left", "decelerate", "accelerate"]
    if args.packed:
        data = PackedData(args.packed, args.batch_size)
        args.data = data.meta["data"]
    else:
        data = IntentDataModule(args.data, features, classes, batch_size=args.batch_size)
        data.setup()
    x_test, y_test = data._test.tensors
    module = IntentModule(
        features, classes, cell=args.cell, seq_len=data.seq_len, rate_hz=data.rate_hz
    )
    module.net.normalizer.fit(data.train_features())
    clock = BarClock(x_test, y_test, classes)
    trainer = L.Trainer(
        max_epochs=args.max_epochs,
        accelerator=args.accelerator,
        devices=1,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        gradient_clip_val=1.0,
        callbacks=[clock],
        num_sanity_val_steps=0,
        limit_val_batches=0,
    )
    device = "GPU " + torch.cuda.get_device_name() if torch.cuda.is_available() else "CPU"
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, {device}; "
        f"{len(data._train):,} train / {len(x_test):,} test sequences"
    )
    clock.start = time.perf_counter()
    trainer.fit(module, datamodule=data)
    for name in PAPER_A:
        when = clock.reached.get(name)
        status = f"reached at {when:.1f} s" if when else "not reached"
        print(f"{name}: bar {status}")
    print(f"total {time.perf_counter() - clock.start:.1f} s for {trainer.current_epoch} epochs")
    # The final scores, in the evaluation format of `maya_mj.bridge.report pictures=false`.
    result = scores(predict(module.net, x_test.to(module.device)).cpu(), y_test, classes)
    result.update(
        {
            "data": args.data,
            "split": "test",
            "cell": args.cell,
            "features": features,
            "checkpoint": None,
            "epochs": trainer.current_epoch,
            "seconds": time.perf_counter() - clock.start,
            "device": device,
        }
    )
    out = Path("outputs/train") / f"bench_{Path(args.data).name}_{args.cell}_xy_heading"
    write_atomic(out / "final.evaluation.json", json_text(result))
    print(f"scores written to {out / 'final.evaluation.json'}")


if __name__ == "__main__":
    main()
