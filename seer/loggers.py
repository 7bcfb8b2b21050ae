"""The training run's logger: TensorBoard (the default), CSV or Weights & Biases (offline
unless told otherwise), chosen by ``logger=...``."""

from __future__ import annotations

import csv
import io
import os
import warnings
from pathlib import Path

from lightning.pytorch.loggers import CSVLogger, TensorBoardLogger, WandbLogger
from omegaconf import DictConfig

from maya_mj.record.files import write_atomic


class ResumableCSVLogger(CSVLogger):
    """Lightning's CSV logger empties ``metrics.csv`` when it opens a run folder, so a
    resumed run would lose the epochs its killed part logged. This one keeps the rows
    logged before ``resume_step`` (the checkpoint's global step; later rows belong to the
    epoch that was cut short, which runs again) and appends to them."""

    def __init__(self, *args, resume_step: int | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._resume_step = resume_step

    @property
    def experiment(self):
        if self._experiment is not None or self._resume_step is None:
            return super().experiment
        path = Path(self.log_dir) / "metrics.csv"
        fields, kept = [], []
        if path.is_file():
            with open(path, newline="") as f:
                reader = csv.DictReader(f)
                fields = list(reader.fieldnames or [])
                kept = [row for row in reader if float(row["step"]) < self._resume_step]
        with warnings.catch_warnings():  # its "will be deleted" is not so here: kept below
            warnings.filterwarnings("ignore", ".*Previous log files in this directory.*")
            writer = super().experiment  # removes metrics.csv
        if fields:
            text = io.StringIO(newline="")
            out = csv.DictWriter(text, fieldnames=fields)
            out.writeheader()
            out.writerows(kept)
            write_atomic(path, text.getvalue())
            writer.metrics_keys = fields
        return writer


def make_logger(cfg: DictConfig, run_dir: Path, resume_step: int | None = None):
    """The logger ``cfg.logger.kind`` names, writing under ``run_dir``; ``resume_step`` is
    the global step a resumed run continues from (None for a fresh run)."""
    kind = cfg.logger.kind
    if kind == "tensorboard":  # appends event files: a resumed run adds to them
        return TensorBoardLogger(save_dir=str(run_dir), name="tensorboard", version="")
    if kind == "csv":
        return ResumableCSVLogger(
            save_dir=str(run_dir), name="csv", version="", resume_step=resume_step
        )
    if kind == "wandb":
        os.environ.setdefault("WANDB_MODE", cfg.logger.get("mode", "offline"))
        return WandbLogger(
            project=cfg.logger.project, save_dir=str(run_dir), mode=os.environ["WANDB_MODE"]
        )
    raise ValueError(f"logger.kind={kind!r} must be tensorboard, csv or wandb")
