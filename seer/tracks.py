"""Whole vehicle tracks put back together from a split's windows, and a model run over them
online, for the event scores of :mod:`seer.events`.

A dataset stores windows; a window's context says whose they are (``episode``,
``vehicle_id``) and where they start (``start_frame``). Windows of one vehicle that overlap
or touch chain into one track, frame by frame. Real recordings imported with
``maya_mj.dataset import-commonroad`` keep every window, so their tracks come back whole;
a generated dataset samples its windows, so its tracks come back in pieces, as long as its
windows happen to chain.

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

from maya_mj.record.dataset import Sequences, read_split
from maya_mj.record.manifest import read_manifest
from maya_mj.record.schema import INTENT_NAMES
from seer.events import EventScores, online_decisions, score_tracks


@dataclass
class Track:
    """One vehicle's consecutive frames: every schema feature, (N,) each."""

    episode: int
    vehicle_id: int
    first_frame: int
    frames: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.frames["intent"])


def read_splits(folder: str | Path, split: str) -> Sequences:
    """One split, or every split of the dataset for ``split="all"``."""
    if split != "all":
        return read_split(folder, split)
    parts = [read_split(folder, name) for name in read_manifest(folder)["splits"]]
    return Sequences(
        frames={k: np.concatenate([p.frames[k] for p in parts]) for k in parts[0].frames},
        context={k: np.concatenate([p.context[k] for p in parts]) for k in parts[0].context},
    )


def chain_windows(data: Sequences) -> list[Track]:
    """The tracks that a split's windows make up (earlier windows win a shared frame)."""
    context = data.context
    if len(data) == 0:
        return []
    length = data.frames["intent"].shape[1]
    order = np.lexsort((context["start_frame"], context["vehicle_id"], context["episode"]))
    tracks: list[Track] = []
    group: list[int] = []

    def close() -> None:
        if not group:
            return
        first = int(context["start_frame"][group[0]])
        last = int(context["start_frame"][group[-1]]) + length
        frames = {}
        for name, values in data.frames.items():
            column = np.empty(last - first, dtype=values.dtype)
            for row in reversed(group):  # earlier windows written last, so they win
                at = int(context["start_frame"][row]) - first
                column[at : at + length] = values[row]
            frames[name] = column
        row = group[0]
        tracks.append(
            Track(int(context["episode"][row]), int(context["vehicle_id"][row]), first, frames)
        )

    end = None
    key = None
    for row in order:
        this_key = (context["episode"][row], context["vehicle_id"][row])
        start = int(context["start_frame"][row])
        if this_key != key or end is None or start > end:
            close()
            group = []
        group.append(int(row))
        key, end = this_key, start + length
    close()
    return tracks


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


def event_scores(
    logits: Callable[[torch.Tensor], torch.Tensor],
    folder: str | Path,
    split: str,
    features: list[str],
    classes: list[str],
    seq_len: int,
    min_hold: int = 1,
) -> EventScores | None:
    """Lane-change event scores of a model on a split's tracks; None without lane changes."""
    tracks = chain_windows(read_splits(folder, split))
    truth = [t.frames["intent"].astype(int) for t in tracks]
    if not any(np.isin(i, (1, 2)).any() for i in truth):
        return None
    rate_hz = float(read_manifest(folder)["rate_hz"])
    intents = class_intents(classes)
    probabilities = online_probabilities(logits, tracks, features, seq_len)
    decisions = [intents[online_decisions(p, min_hold)] for p in probabilities]
    return score_tracks(
        zip(truth, (t.frames["d"] for t in tracks), decisions, strict=True), rate_hz
    )
