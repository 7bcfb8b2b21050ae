"""A model run online over whole vehicle tracks, for the event scores of :mod:`seer.events`.

The tracks are put back together from a split's windows
(:func:`maya_mj.record.dataset.chain_windows`): real recordings imported with
``maya_mj.dataset import-commonroad`` keep every window, so their tracks come back whole; a
generated dataset samples its windows, so its tracks come back in pieces.

The online decision at a frame comes from the frames up to it only: the model's output at
the newest frame of the window that ends there (the first frames of a track, before a whole
window has passed, use the shorter window that exists). The seer net is causal, so one pass
over a window gives the outputs of all its prefixes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from maya_mj.record.dataset import Track, chain_windows, read_splits
from maya_mj.record.manifest import check_features, read_manifest
from maya_mj.record.schema import INTENT_NAMES
from seer.events import EventScores, online_decisions, score_tracks

# s of a track before a lane change may be announced. What tells a lane change from a lane
# keeper's drift is the lateral speed, measured over 1 s (the labels' smoothing,
# maya_mj.realdata.labels.LabelRules.smoothing_s); from less of a vehicle's track no
# detector knows it. Real tracks begin where a vehicle enters the camera's view, often with
# the tracker settling: on the real recordings most alarms of the cautious rule came in the
# first 3 s of a track (18 of NGSIM's 22 with the highway model).
WARMUP_S = 1.0


def online_probabilities(
    logits: Callable[[torch.Tensor], torch.Tensor],
    tracks: list[Track],
    features: list[str],
    seq_len: int,
    batch_size: int = 8192,
) -> list[np.ndarray]:
    """Each track's class probabilities (N, C) at every frame, from frames up to it only."""
    windows = []
    owners = []  # per window: its track, the first frame it decides, how many it decides
    for k, track in enumerate(tracks):
        x = np.stack([track.frames[name].astype(np.float32) for name in features], axis=-1)
        n, span = len(x), min(seq_len, len(x))
        windows.append(x[:span])  # its prefixes decide frames 0 .. span-1
        owners.append((k, 0, span))
        if n > span:
            later = np.lib.stride_tricks.sliding_window_view(x, (seq_len, x.shape[1]))[1:, 0]
            windows.extend(later)  # each decides its newest frame
            owners.extend((k, t, 1) for t in range(seq_len, n))
    by_length: dict[int, list[int]] = {}
    for j, w in enumerate(windows):
        by_length.setdefault(len(w), []).append(j)
    out = [None] * len(tracks)
    decided: dict[int, np.ndarray] = {}
    for rows in by_length.values():
        batch = np.stack([windows[j] for j in rows])
        for a in range(0, len(batch), batch_size):
            with torch.inference_mode():
                chunk = torch.softmax(logits(torch.from_numpy(batch[a : a + batch_size])), -1)
            for j, p in zip(rows[a : a + batch_size], chunk.cpu().numpy(), strict=True):
                decided[j] = p
    for j, (k, t, count) in enumerate(owners):
        p = decided[j]
        if out[k] is None:
            out[k] = np.zeros((len(tracks[k]), p.shape[-1]), np.float32)
        out[k][t : t + count] = p[-count:]
    return out


def class_intents(classes: list[str]) -> np.ndarray:
    """The intent id of each class (-1 for a class that is not one intent, such as a merge)."""
    return np.array([INTENT_NAMES.index(c) if c in INTENT_NAMES else -1 for c in classes])


@dataclass
class TrackPredictions:
    """A model's online class probabilities on every track of a split."""

    tracks: list[Track]
    probabilities: list[np.ndarray]  # per track (N, C)
    intents: np.ndarray  # the intent id of each class
    rate_hz: float

    def scores(
        self, min_hold: int = 1, threshold: float = 0.0, warmup_s: float = WARMUP_S
    ) -> EventScores | None:
        """Event scores of the decisions: the most likely class, where a lane change counts
        only at a probability of ``threshold`` or more and after ``warmup_s`` of the track,
        each new decision taking effect once it has held for ``min_hold`` frames
        (:func:`seer.events.online_decisions`). None when the tracks hold no lane change."""
        truth = [t.frames["intent"].astype(int) for t in self.tracks]
        if not any(np.isin(i, (1, 2)).any() for i in truth):
            return None
        changes = np.flatnonzero(np.isin(self.intents, (1, 2)))
        warmup = int(round(warmup_s * self.rate_hz))
        decisions = []
        for p in self.probabilities:
            if changes.size and (threshold > 0 or warmup > 0):
                p = p.copy()
                unsure = p[:, changes].max(1) < threshold
                unsure[:warmup] = True
                p[np.ix_(unsure, changes)] = 0.0
            decisions.append(self.intents[online_decisions(p, min_hold)])
        d = (t.frames["d"] for t in self.tracks)
        return score_tracks(zip(truth, d, decisions, strict=True), self.rate_hz)


def check_rate(folder: str | Path, rate_hz: float | None) -> None:
    """Refuse data whose frames are not at a model's ``rate_hz`` (None: not known): a model
    of 5 Hz windows reads 10 Hz ones as motion at half the speed, and scores them quietly."""
    recorded = float(read_manifest(folder)["rate_hz"])
    if rate_hz is not None and abs(float(rate_hz) - recorded) > 1e-6:
        raise ValueError(
            f"data={folder}: its frames are at {recorded:g} Hz, the model's at "
            f"{float(rate_hz):g} Hz; generate or import the data at rate_hz={float(rate_hz):g}"
        )


def read_tracks(folder: str | Path, split: str, features: list[str]) -> tuple[list[Track], float]:
    """The whole tracks of a split (``all``: every split) and their rate in Hz, after
    checking that the dataset records ``features``."""
    check_features(folder, features)
    return chain_windows(read_splits(folder, split)), float(read_manifest(folder)["rate_hz"])


def predict_tracks(
    logits: Callable[[torch.Tensor], torch.Tensor],
    folder: str | Path,
    split: str,
    features: list[str],
    classes: list[str],
    seq_len: int,
) -> TrackPredictions:
    """Run a model online over every track of a split (``all``: every split)."""
    tracks, rate = read_tracks(folder, split, features)
    probabilities = online_probabilities(logits, tracks, features, seq_len)
    return TrackPredictions(tracks, probabilities, class_intents(classes), rate)
