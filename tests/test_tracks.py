"""Tracks put back together from windows, and a model run over them online: each frame's
decision comes from the window that ends there, never from later frames."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from maya_mj.record.dataset import Sequences, chain_windows
from maya_mj.record.schema import FRAME_FEATURES
from seer.events import score_tracks
from seer.tracks import online_probabilities

T = 4


def windows_of(tracks: dict[tuple[int, int], np.ndarray], stride: int = 1) -> Sequences:
    """Windows of T frames of each (episode, vehicle)'s track, whose ``s`` counts frames."""
    frames = {name: [] for name in FRAME_FEATURES}
    context = {"episode": [], "vehicle_id": [], "start_frame": []}
    for (episode, vehicle), (first, values) in tracks.items():
        for start in range(0, len(values) - T + 1, stride):
            for name in FRAME_FEATURES:
                frames[name].append(values[start : start + T] if name == "s" else np.zeros(T))
            context["episode"].append(episode)
            context["vehicle_id"].append(vehicle)
            context["start_frame"].append(first + start)
    return Sequences(
        {k: np.array(v) for k, v in frames.items()}, {k: np.array(v) for k, v in context.items()}
    )


def test_windows_chain_into_their_tracks_and_gaps_split_them():
    data = windows_of(
        {
            (0, 7): (10, np.arange(10.0, 22.0)),  # frames 10..21
            (0, 8): (0, np.arange(0.0, 6.0)),
            (1, 7): (30, np.arange(30.0, 36.0)),  # the same vehicle id in another episode
        },
        stride=2,
    )
    tracks = chain_windows(data)
    assert [(t.episode, t.vehicle_id, t.first_frame, len(t)) for t in tracks] == [
        (0, 7, 10, 12),
        (0, 8, 0, 6),
        (1, 7, 30, 6),
    ]
    assert tracks[0].frames["s"] == pytest.approx(np.arange(10.0, 22.0))
    # Windows that neither overlap nor touch make two tracks: frames 16 and 17 are missing.
    keep = data.context["start_frame"] != 14
    keep &= data.context["start_frame"] != 16
    apart = Sequences(
        {k: v[keep] for k, v in data.frames.items()}, {k: v[keep] for k, v in data.context.items()}
    )
    firsts = [(t.first_frame, len(t)) for t in chain_windows(apart) if t.vehicle_id == 7]
    assert firsts[:2] == [(10, 6), (18, 4)]


def first_frame_model(x: torch.Tensor) -> torch.Tensor:
    """Logits whose class 1 grows with the window's first frame's ``s``: a decision that
    would see later frames, or the wrong window, shows."""
    first = x[:, :1, 0].expand(-1, x.shape[1])
    return torch.stack([torch.zeros_like(first), first], -1)


def test_each_frame_is_decided_by_the_window_that_ends_there():
    data = windows_of({(0, 1): (0, np.arange(9.0))})
    (track,) = chain_windows(data)
    (probabilities,) = online_probabilities(first_frame_model, [track], ["s"], T)
    first_of_window = torch.sigmoid(torch.tensor([0, 0, 0, 0, 1, 2, 3, 4, 5.0])).numpy()
    assert probabilities[:, 1] == pytest.approx(first_of_window, abs=1e-6)


def test_lane_changes_cut_off_by_the_track_are_not_scored():
    truth = np.r_[np.full(5, 2), np.zeros(40, int), np.full(10, 1), np.zeros(40, int)]
    d = np.r_[np.linspace(1, 3.5, 5), np.full(40, 3.5), np.linspace(3.5, 0, 10), np.zeros(40)]
    predicted = np.where(np.arange(len(truth)) >= 43, 1, 0) * (np.arange(len(truth)) < 55)
    scores = score_tracks([(truth, d, predicted)], 5.0)
    assert scores.cut_off == 1 and scores.lane_changes == 1 and scores.detected == 1


def test_no_lane_change_is_announced_in_a_tracks_first_second():
    """The same confident vote for a lane change is an alarm from 1 s of the track on, and
    nothing before: the decision needs the lateral speed's 1 s of history."""
    from maya_mj.record.dataset import Track
    from seer.tracks import WARMUP_S, TrackPredictions, class_intents

    rate, n = 5.0, 120
    frames = {name: np.zeros(n) for name in FRAME_FEATURES}
    intents = class_intents(["lane_keep", "change_lane_right", "change_lane_left"])
    truth = np.zeros(n, int)
    truth[60:80] = 2  # a lane change left, far from both votes
    frames["intent"], frames["d"] = truth, np.r_[np.zeros(70), np.full(50, 3.5)]
    track = Track(0, 1, 0, frames)

    def votes_at(frames_voting: range) -> TrackPredictions:
        p = np.tile([0.9, 0.05, 0.05], (n, 1))
        p[list(frames_voting)] = [0.05, 0.9, 0.05]
        return TrackPredictions([track], [p], intents, rate)

    early = range(0, int(WARMUP_S * rate))  # its first second only
    assert votes_at(early).scores(warmup_s=0.0).false_alarms == 1
    assert votes_at(early).scores().false_alarms == 0
    later = range(int(WARMUP_S * rate), int(WARMUP_S * rate) + 3)
    assert votes_at(later).scores().false_alarms == 1
    assert votes_at(later).scores(min_hold=3, threshold=0.8).false_alarms == 1
