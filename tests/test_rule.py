"""The kinematic reference rule: it announces a lane change from the lane offset and the
lateral speed, causally, and goes through the same decisions and scores as a model."""

from __future__ import annotations

import numpy as np
import pytest

from maya_mj.record.dataset import Track
from seer.events import LEFT, RIGHT
from seer.rule import INTENTS, LaneOffsetRule
from seer.tracks import TrackPredictions

RATE, WIDTH = 5.0, 3.5


def track(d: np.ndarray, intent: np.ndarray) -> Track:
    """A track whose lane offset follows d across lanes of ``WIDTH`` centred on 0, W, ..."""
    offset = d - WIDTH * np.round(d / WIDTH)
    return Track(0, 1, 0, {"d": d, "lane_offset": offset, "intent": intent})


def lane_change(direction: int, seconds: float = 5.0, before: float = 20.0) -> Track:
    t = np.arange(0, before + seconds + 20.0, 1 / RATE)
    u = np.clip((t - before) / seconds, 0, 1)
    d = direction * WIDTH * (10 * u**3 - 15 * u**4 + 6 * u**5)  # the quintic
    intent = np.where((u > 0) & (u < 1), LEFT if direction > 0 else RIGHT, 0)
    return track(d, intent)


def test_a_lane_change_is_announced_before_the_crossing_in_its_direction():
    rule = LaneOffsetRule()
    for direction, intent in ((1, LEFT), (-1, RIGHT)):
        change = lane_change(direction)
        votes = rule.votes(change.frames["d"], change.frames["lane_offset"], RATE)
        assert set(INTENTS[votes.argmax(1)]) == {0, intent}
        events = TrackPredictions([change], [votes], INTENTS, RATE).scores(min_hold=2)
        assert events.detection_rate == 1.0 and events.wrong_direction_rate == 0.0
        # 0.9 m of 1.75 is reached 1 s before the crossing of a 5 s quintic, less the hold.
        assert 0.4 <= events.anticipation_median_s <= 1.2
        assert events.false_alarms == 0


def test_wander_inside_the_lane_and_a_slow_drift_raise_no_alarm():
    rule = LaneOffsetRule()
    t = np.arange(0, 600, 1 / RATE)
    wander = 0.6 * np.sin(2 * np.pi * t / 8.0)  # fast (0.47 m/s peak) but never near the marking
    drift = np.minimum(t * 0.01, 1.5)  # to 1.5 m off centre, at 0.01 m/s
    votes = [rule.votes(d, d, RATE) for d in (wander, drift)]
    assert not any(v[:, 1:].any() for v in votes)
    # The same wander 0.5 m further out does vote, every time it swings outward.
    off_centre = rule.votes(wander + 0.5, wander + 0.5, RATE)
    assert off_centre[:, 2].any() and not off_centre[:, 1].any()


def test_the_rule_reads_no_later_frame():
    rule = LaneOffsetRule()
    change = lane_change(1)
    d, offset = change.frames["d"], change.frames["lane_offset"]
    full = rule.votes(d, offset, RATE)
    for end in (3, 60, 110, 120, 130):
        assert np.array_equal(rule.votes(d[:end], offset[:end], RATE), full[:end])


def test_mismatched_inputs_are_refused():
    with pytest.raises(ValueError, match="one length"):
        LaneOffsetRule().votes(np.zeros(5), np.zeros(4), RATE)
