"""seer.events: event-level scores on hand-made tracks with known answers."""

import json
import math

import numpy as np
import pytest

from seer.events import (
    LEFT,
    RIGHT,
    LaneChangeEvent,
    detection_curve,
    lane_change_events,
    online_decisions,
    plot_detection_curves,
    score_tracks,
)

KEEP = 0
# d over frames 10..20 of a left change: half of the 3.5 m displacement (1.75) first at frame 15.
RISE = [0.0, 0.2, 0.5, 0.9, 1.4, 1.9, 2.4, 2.9, 3.2, 3.4, 3.5]


def left_change(n: int = 40, start: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """A track labelled LEFT over [start, start + 10], d rising 0 -> 3.5 m; crossing start + 5."""
    truth = np.full(n, KEEP)
    truth[start : start + 11] = LEFT
    d = np.zeros(n)
    d[start : start + 11] = RISE
    d[start + 11 :] = 3.5
    return truth, d


def predicted(n: int, *runs: tuple[int, int, int]) -> np.ndarray:
    """Lane keeping except ``(first, last, intent)`` runs, ``last`` inclusive."""
    out = np.full(n, KEEP)
    for first, last, intent in runs:
        out[first : last + 1] = intent
    return out


def test_events_and_their_crossing_come_from_labels_and_d():
    truth, d = left_change()
    assert lane_change_events(truth, d) == [LaneChangeEvent(10, 15, 20, LEFT)]
    # The mirror image: a right change moves d the other way; same crossing.
    truth_r = np.where(truth == LEFT, RIGHT, KEEP)
    assert lane_change_events(truth_r, -d) == [LaneChangeEvent(10, 15, 20, RIGHT)]
    # Displacement of the wrong sign: middle frame. A direct switch starts a new event.
    assert lane_change_events(truth_r, d)[0].crossing == 15
    switch = np.array([KEEP, RIGHT, RIGHT, RIGHT, LEFT, LEFT, LEFT, KEEP])
    d_switch = np.array([0.0, 0.0, -1.0, -2.0, -2.0, -0.5, 0.0, 0.0])
    assert lane_change_events(switch, d_switch) == [
        LaneChangeEvent(1, 2, 3, RIGHT),
        LaneChangeEvent(4, 5, 6, LEFT),
    ]


def test_a_left_change_predicted_before_the_crossing_is_detected():
    truth, d = left_change()
    s = score_tracks([(truth, d, predicted(40, (12, 22, LEFT)))], rate_hz=10.0)
    assert (s.lane_changes, s.detected, s.detection_rate) == (1, 1, 1.0)
    assert s.anticipation_s == pytest.approx([(15 - 12) / 10.0])
    assert s.anticipation_median_s == pytest.approx(0.3)
    assert s.anticipation_quantiles_s["p90"] == pytest.approx(0.3)
    assert (s.wrong_direction, s.false_alarms) == (0, 0)
    left, right = s.by_direction["change_lane_left"], s.by_direction["change_lane_right"]
    assert (left["lane_changes"], left["detected"], right["lane_changes"]) == (1, 1, 0)
    assert math.isnan(right["detection_rate"])
    assert math.isnan(s.false_alarms_per_hour)  # every frame is within 5 s of the change
    json.dumps(s.to_dict(), allow_nan=False)


def test_anticipation_counts_from_a_run_that_began_before_the_event():
    truth, d = left_change()
    # A run that ends before the event does not touch it; the one held into it does.
    pred = predicted(40, (0, 3, LEFT), (6, 12, LEFT))
    s = score_tracks([(truth, d, pred)], rate_hz=10.0)
    assert s.detected == 1
    assert s.anticipation_s == pytest.approx([(15 - 6) / 10.0])


def test_a_prediction_from_the_crossing_on_is_not_a_detection():
    truth, d = left_change()
    late = score_tracks([(truth, d, predicted(40, (15, 20, LEFT)))], rate_hz=10.0)
    assert (late.detected, late.detection_rate, late.anticipation_s) == (0, 0.0, [])
    assert math.isnan(late.anticipation_quantiles_s["p50"])
    just_in_time = score_tracks([(truth, d, predicted(40, (14, 20, LEFT)))], rate_hz=10.0)
    assert just_in_time.anticipation_s == pytest.approx([0.1])


def test_first_decision_in_the_wrong_direction_then_corrected():
    truth, d = left_change()
    pred = predicted(40, (11, 12, RIGHT), (13, 20, LEFT))
    s = score_tracks([(truth, d, pred)], rate_hz=10.0)
    assert (s.wrong_direction, s.wrong_direction_rate, s.detected) == (1, 1.0, 1)
    assert s.anticipation_s == pytest.approx([0.2])
    # Only the wrong direction: wrong, not detected; right first, then wrong: not wrong.
    only_right = score_tracks([(truth, d, predicted(40, (11, 20, RIGHT)))], rate_hz=10.0)
    assert (only_right.wrong_direction, only_right.detected) == (1, 0)
    left_first = predicted(40, (11, 12, LEFT), (13, 20, RIGHT))
    assert score_tracks([(truth, d, left_first)], rate_hz=10.0).wrong_direction == 0


def test_false_alarms_are_runs_far_from_any_change_and_exposure_is_the_far_frames():
    truth, d = left_change(n=200, start=40)  # labelled 40..50 at 5 Hz; 5 s is 25 frames
    pred = predicted(
        200,
        (2, 4, RIGHT),  # far: a false alarm
        (42, 46, LEFT),  # the detection
        (70, 72, LEFT),  # 20 frames (4 s) after the change: judged with the event, not here
        (75, 75, RIGHT),  # exactly 25 frames (5 s) after: a false alarm
        (120, 122, LEFT),  # far from everything: a false alarm
    )
    s = score_tracks([(truth, d, pred)], rate_hz=5.0)
    assert s.false_alarms == 3
    # Frames within 25 of 40..50 are 16..74, within 25 of the frame 200 after the track are
    # 176..199; the rest (0..15 and 75..175) are exposure.
    exposure = (16 + 101) / (5.0 * 3600)
    assert s.lane_keep_hours == pytest.approx(exposure)
    assert s.false_alarms_per_hour == pytest.approx(3 / exposure)
    assert score_tracks([(truth, d, pred)], 5.0, alarm_separation_s=1.0).false_alarms == 4


def test_alarms_near_a_track_end_are_censored_not_false():
    """A lane change may begin just beyond the end of a track, so an alarm there is not known
    to be false: not counted, and the frames are not exposure. The start has its future."""
    n, rate = 200, 5.0  # 5 s is 25 frames
    keep = np.full(n, KEEP)
    cases = {
        (0, 2): 1,  # in the first 5 s: the 5 s after it are in view
        (175, 175): 1,  # 25 frames before the frame after the track
        (176, 180): 0,  # 24 frames
        (190, 199): 0,  # runs into the end, as a recorded vehicle leaving the view does
    }
    for (first, last), alarms in cases.items():
        pred = predicted(n, (first, last, LEFT))
        s = score_tracks([(keep, np.zeros(n), pred)], rate_hz=rate)
        assert s.false_alarms == alarms, (first, last)
        assert s.lane_keep_hours == pytest.approx((n - 24) / rate / 3600)
    # A track shorter than the separation has no lane keeping to raise alarms in.
    short = score_tracks([(keep[:20], np.zeros(20), predicted(20, (5, 7, LEFT)))], rate)
    assert (short.false_alarms, short.lane_keep_hours) == (0, 0.0)
    assert math.isnan(short.false_alarms_per_hour)


def test_a_track_without_changes_contributes_alarms_and_exposure():
    n, rate = 360, 10.0  # the last 49 frames' truth is censored
    pred = predicted(n, (10, 12, LEFT), (100, 101, RIGHT), (102, 104, LEFT), (300, 300, RIGHT))
    s = score_tracks([(np.full(n, KEEP), np.zeros(n), pred)], rate_hz=rate)
    assert s.lane_changes == 0 and math.isnan(s.detection_rate)
    assert s.false_alarms == 3  # a RIGHT/LEFT flicker is one alarm
    assert s.false_alarms_per_hour == pytest.approx(3 / ((n - 49) / rate / 3600))


def test_detection_curve_starts_at_the_detection_rate_and_falls_to_zero():
    truth, d = left_change()
    tracks = [
        (truth, d, predicted(40, (12, 22, LEFT))),  # anticipation 0.3 s
        (truth, d, predicted(40, (5, 20, LEFT))),  # 1.0 s
        (truth, d, np.full(40, KEEP)),  # missed
        (truth, d, predicted(40, (11, 20, RIGHT))),  # wrong direction only: missed
    ]
    s = score_tracks(tracks, rate_hz=10.0)
    taus = np.array([0.0, 0.3, 0.5, 1.0, 1.01, 5.0])
    expected = [0.5, 0.5, 0.25, 0.25, 0.0, 0.0]
    np.testing.assert_allclose(detection_curve(s, taus), expected)
    # The same from the JSON-ready dict, and for one direction.
    np.testing.assert_allclose(detection_curve(s.to_dict()["event_anticipation_s"], taus), expected)
    assert np.isnan(detection_curve(s, taus, direction=RIGHT)).all()
    assert np.isnan(detection_curve([], taus)).all()


def test_online_decisions_hold_suppresses_a_one_frame_blip():
    argmax = [0, 0, 1, 0, 0, 2, 2, 2, 1, 2]
    probs = np.eye(3)[argmax] * 0.8 + 0.1
    np.testing.assert_array_equal(online_decisions(probs), argmax)
    np.testing.assert_array_equal(
        online_decisions(probs, min_hold=2), [0, 0, 0, 0, 0, 0, 2, 2, 2, 2]
    )


def test_bad_input_is_rejected():
    truth, d = left_change(n=11, start=0)
    good = (truth, d, np.zeros(11))
    with pytest.raises(ValueError, match=r"track 1.*lengths 11, 10, 11"):
        score_tracks([good, (truth, d[:10], np.zeros(11))], rate_hz=10.0)
    with pytest.raises(ValueError, match="rate_hz"):
        score_tracks([good], rate_hz=0.0)


def test_plot_detection_curves_writes_a_png(tmp_path):
    truth, d = left_change()
    s = score_tracks([(truth, d, predicted(40, (12, 22, LEFT)))], rate_hz=10.0)
    path = tmp_path / "curves" / "detection.png"
    plot_detection_curves({"lstm": s, "gru": s}, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_warning_still_held_from_the_change_before_is_not_a_wrong_direction():
    """A swerve over the marking and straight back: LEFT over 10..20, RIGHT over 22..32.
    The LEFT decision that began during the first change and holds into the second is the
    first's; a LEFT decision that begins during the second is a wrong warning of it."""
    n = 50
    truth = np.full(n, KEEP)
    truth[10:21], truth[22:33] = LEFT, RIGHT
    d = np.zeros(n)
    d[10:21] = RISE
    d[21:22] = 3.5
    d[22:33] = 3.5 - np.array(RISE)
    carried = predicted(n, (12, 24, LEFT), (25, 30, RIGHT))
    s = score_tracks([(truth, d, carried)], rate_hz=10.0)
    assert (s.lane_changes, s.detected, s.wrong_direction) == (2, 2, 0)
    fresh = predicted(n, (12, 20, LEFT), (23, 24, LEFT), (25, 30, RIGHT))
    assert score_tracks([(truth, d, fresh)], rate_hz=10.0).wrong_direction == 1
