"""The LightningModule: softmax cross entropy over every time step, AdamW with a cosine
schedule, and torchmetrics for per-class precision/recall, macro-F1 and the majority-vote
sequence accuracy."""

from __future__ import annotations

import lightning as L
import torch
from torch import nn

from seer.data import IGNORE
from seer.metrics import frame_metrics, majority_vote, sequence_accuracy
from seer.model import SeerNet


class IntentModule(L.LightningModule):
    def __init__(
        self,
        features: list[str],
        classes: list[str],
        cell: str = "lstm",
        hidden_size: int = 128,
        embedding_size: int = 64,
        num_layers: int = 1,
        dropout: float = 0.0,
        lr: float = 3e-3,
        weight_decay: float = 1e-4,
        warmup_epochs: float = 0.5,
        class_weights: list[float] | None = None,
        seq_len: int | None = None,
        rate_hz: float | None = None,
        config: dict | None = None,
        class_frequencies: dict | None = None,
    ) -> None:
        """``seq_len``, ``rate_hz``, ``config`` (the training config) and
        ``class_frequencies`` (the training set's, :mod:`seer.priors`) ride along in the
        checkpoint for the exported model."""
        super().__init__()
        self.save_hyperparameters()
        self._unscheduled = False  # a resumed run that began without a schedule
        self.classes = list(classes)
        self.net = SeerNet(
            features, len(classes), cell, hidden_size, embedding_size, num_layers, dropout
        )
        weights = torch.tensor(class_weights, dtype=torch.float32) if class_weights else None
        self.loss = nn.CrossEntropyLoss(weight=weights, ignore_index=IGNORE)
        n = len(classes)
        self.val_frames = frame_metrics(n)
        self.test_frames = frame_metrics(n)
        self.val_sequences = sequence_accuracy(n)
        self.test_sequences = sequence_accuracy(n)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)

    def _step(self, batch):
        x, y = batch
        logits = self(x)
        loss = self.loss(logits.reshape(-1, logits.shape[-1]), y.reshape(-1))
        return loss, logits, y

    def training_step(self, batch, batch_idx):
        loss, _, _ = self._step(batch)
        self.log("train/loss", loss, prog_bar=True, on_step=True, on_epoch=True)
        return loss

    def _evaluate(self, batch, frames, sequences, prefix: str) -> None:
        loss, logits, y = self._step(batch)
        predicted = logits.argmax(-1)
        frames.update(predicted.reshape(-1), y.reshape(-1))
        n = len(self.classes)
        sequences.update(
            majority_vote(predicted.masked_fill(y == IGNORE, IGNORE), n), majority_vote(y, n)
        )
        self.log(f"{prefix}/loss", loss, prog_bar=prefix == "val")

    def _log_epoch(self, frames, sequences, prefix: str) -> dict:
        values = frames.compute()
        self.log(f"{prefix}/macro_f1", values["macro_f1"], prog_bar=True)
        self.log(f"{prefix}/sequence_accuracy", sequences.compute())
        for k, name in enumerate(self.classes):
            self.log(f"{prefix}/precision/{name}", values["precision"][k])
            self.log(f"{prefix}/recall/{name}", values["recall"][k])
        frames.reset()
        sequences.reset()
        return values

    def validation_step(self, batch, batch_idx):
        self._evaluate(batch, self.val_frames, self.val_sequences, "val")

    def on_validation_epoch_end(self) -> None:
        self._log_epoch(self.val_frames, self.val_sequences, "val")

    def test_step(self, batch, batch_idx):
        self._evaluate(batch, self.test_frames, self.test_sequences, "test")

    def on_test_epoch_end(self) -> None:
        self._log_epoch(self.test_frames, self.test_sequences, "test")

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """The global RNG's state (dropout draws from it), so that a resumed run goes on
        with the draws the uninterrupted one made; a tensor, for weights-only loading."""
        checkpoint["torch_rng_state"] = torch.get_rng_state()

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        # Only a run that continues restores it; loading weights to evaluate leaves the
        # caller's RNG alone.
        if self._trainer is not None and "torch_rng_state" in checkpoint:
            torch.set_rng_state(checkpoint["torch_rng_state"])
        # A run that began too short for a schedule goes on without one: a schedule made
        # now would find the restored optimizer without the state it keeps (a crash).
        self._unscheduled = self._trainer is not None and not checkpoint.get("lr_schedulers")

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(
            self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay
        )
        if self._unscheduled:
            return optimizer
        total = int(self.trainer.estimated_stepping_batches)
        epochs = max(self.trainer.max_epochs or 1, 1)
        warmup = max(2, int(total * self.hparams.warmup_epochs / epochs))
        if total < warmup + 2:  # a smoke run of a few steps: no schedule to speak of
            return optimizer
        scheduler = torch.optim.lr_scheduler.OneCycleLR(
            optimizer,
            max_lr=self.hparams.lr,
            total_steps=total,
            pct_start=warmup / total,
            anneal_strategy="cos",
        )
        return {
            "optimizer": optimizer,
            "lr_scheduler": {"scheduler": scheduler, "interval": "step"},
        }

    def lr_scheduler_step(self, scheduler, metric=None) -> None:
        """Step the schedule, which ends where it ends: a run resumed with more epochs than
        it began with restores its one-cycle schedule (its length included) and goes on at
        that schedule's last, lowest rate, instead of stepping past its end (an error)."""
        if (
            isinstance(scheduler, torch.optim.lr_scheduler.OneCycleLR)
            and scheduler.last_epoch >= scheduler.total_steps
        ):
            return
        scheduler.step()
