"""Event-level scores of an intention predictor on whole vehicle tracks.

Per-frame precision and recall say little about what a driver-assistance function needs: that a
lane change is announced, in the right direction, *before* the vehicle is in the other lane, and
that lane keeping is not interrupted by alarms. So, as in the lane-change prediction literature,
this module scores events rather than frames:

* A **lane change** is a maximal run of frames whose true intent is one direction (``RIGHT`` or
  ``LEFT``; a direct switch from one to the other starts a new event). Its **crossing** is the
  first frame at which the lateral position ``d`` (metres, positive to the left) has covered half
  of the run's displacement ``d[end] - d[start]``; for a change between lane centres that is when
  the vehicle's centre crosses the marking, the moment after which "prediction" is mere
  recognition. A run whose displacement is zero or points the wrong way (a label without the
  motion) gets its middle frame as the crossing.
* It is **detected** if a predicted run of its direction has a frame in ``[start, crossing)``.
  The detection frame is the first frame of the earliest such run, which may lie before
  ``start``: announcing a change early is the point, as long as the announcement is held into
  the event. **Anticipation** is ``(crossing - detection frame) / rate_hz`` (always > 0).
* It is **wrong-direction** if the first lane-change decision that touches it (the first frame
  of ``[start, end]`` predicted ``RIGHT`` or ``LEFT``, which is the run active at ``start`` if
  any) names the other direction. Such an event still counts as detected if a correct run later
  touches ``[start, crossing)``: the two counts answer different questions (did the first
  warning mislead, did a correct warning come in time), so they are not exclusive. A decision
  that began during the track's previous labelled lane change and still holds is that one's,
  not a verdict on this one: when a driver swerves over a marking and straight back (a
  sixth of NGSIM's lane changes follow one the other way at once), the warning of the first
  still holding for the frames the online model needs to turn round is not a wrong warning
  of the second. The first decision that began after the previous event's end counts.
* A lane change that the track begins or ends inside (a vehicle that enters the recorded
  area, or a window chain of a generated dataset that breaks, mid-change) is left out and
  counted as ``cut_off``: its crossing can't be placed.
* A **false alarm** is a predicted run of lane-change frames (``RIGHT`` and ``LEFT`` together,
  so a flicker between them is one alarm) none of whose frames lies within
  ``alarm_separation_s`` of a frame labelled ``RIGHT`` or ``LEFT`` in the same track. The
  **exposure** is the lane-keeping time it can occur in: the frames at least
  ``alarm_separation_s`` from every labelled lane-change frame of their track. Alarms near a
  labelled change (early, late or wrong-direction warnings) are judged by the event scores
  instead, so neither they nor their frames count here.
* The same holds near a track's **end**: lane keeping at a frame means no lane change in
  the ``alarm_separation_s`` after it, which a track that ends sooner does not show (a
  recorded vehicle leaving the camera's view in the middle of a manoeuvre, its crossing
  beyond the recording). So the last frames of a track, those within ``alarm_separation_s``
  of the frame after it, are not exposure, and an alarm touching them is not counted. On the
  real recordings this matters: of the kinematic rule's alarms on MONA, 194 of 212 ran into a
  track's last 5 s, nearly all a smooth drift toward the marking, a lane change whose end the
  drone did not see. A track's first frames have their future in view and stay exposure:
  an alarm there, from a model that has seen the vehicle for a moment only, is a real one.

``predicted[t]`` must be the online decision at frame ``t``, made from frames up to ``t`` only
(see :func:`online_decisions`); scoring offline smoothed predictions this way would flatter them.
Pure numpy; matplotlib is imported only by :func:`plot_detection_curves`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

RIGHT, LEFT = 1, 2  # intent ids of the project's contract (0 is lane_keep)
DIRECTION_NAMES = {RIGHT: "change_lane_right", LEFT: "change_lane_left"}
QUANTILES = (10, 25, 50, 75, 90)


@dataclass(frozen=True)
class LaneChangeEvent:
    start: int  # first frame labelled as the lane change (index into the track)
    crossing: int  # frame at which the centre crosses the marking (see the module docstring)
    end: int  # last frame labelled (inclusive)
    direction: int  # RIGHT or LEFT


@dataclass
class EventScores:
    """Event-level scores over a set of tracks (definitions in the module docstring).

    ``event_anticipation_s`` and ``event_directions`` keep one entry per event, in track order
    (``None`` for an undetected event), so that :func:`detection_curve` can be computed from the
    scores alone, also after a JSON round trip of :meth:`to_dict`.
    """

    lane_changes: int
    detected: int
    detection_rate: float
    wrong_direction: int
    wrong_direction_rate: float
    anticipation_s: list[float]  # one per detected event
    anticipation_median_s: float
    anticipation_quantiles_s: dict[str, float]  # p10, p25, p50, p75, p90
    false_alarms: int
    lane_keep_hours: float
    false_alarms_per_hour: float
    by_direction: dict[str, dict]
    event_anticipation_s: list[float | None] = field(default_factory=list)
    cut_off: int = 0  # lane changes left out: the track begins or ends inside them
    event_directions: list[int] = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain, strictly JSON-serialisable values: nan becomes ``None``."""
        return _nan_to_none(asdict(self))


def _nan_to_none(value):
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_to_none(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) frames, inclusive, of the maximal runs of True in ``mask``."""
    padded = np.concatenate(([0], np.asarray(mask, dtype=np.int8), [0]))
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _is_lane_change(intents: np.ndarray) -> np.ndarray:
    return (intents == RIGHT) | (intents == LEFT)


def lane_change_events(truth: np.ndarray, d: np.ndarray) -> list[LaneChangeEvent]:
    """The lane changes of one track, in frame order.

    An event is a maximal run of frames whose true intent is one direction (a direct switch
    RIGHT -> LEFT starts a new run). ``crossing`` is the first ``k`` in ``[start, end]`` with
    ``(d[k] - d[start]) * sign >= 0.5 * |d[end] - d[start]|`` (``sign`` +1 for LEFT, -1 for
    RIGHT): half the run's lateral displacement, the marking for a change between lane centres.
    If the displacement is zero or has the wrong sign, ``crossing`` is the run's middle frame.
    """
    truth = np.asarray(truth)
    d = np.asarray(d, dtype=float)
    if truth.ndim != 1 or truth.shape != d.shape:
        raise ValueError(f"truth and d must be 1-D of one length, got {truth.shape}, {d.shape}")
    events = []
    for direction in (RIGHT, LEFT):
        sign = 1.0 if direction == LEFT else -1.0
        for start, end in _runs(truth == direction):
            displacement = (d[end] - d[start]) * sign
            if displacement > 0:
                covered = (d[start : end + 1] - d[start]) * sign >= 0.5 * displacement
                crossing = start + int(np.argmax(covered))  # covered[-1] is always True
            else:
                crossing = (start + end) // 2
            events.append(LaneChangeEvent(start, crossing, end, direction))
    return sorted(events, key=lambda e: e.start)


def _score_event(
    event: LaneChangeEvent, predicted: np.ndarray, rate_hz: float, earlier_end: int = -1
) -> tuple[float | None, bool]:
    """(anticipation in s or None if undetected, wrong direction) of one event;
    ``earlier_end`` is the last frame of the track's previous lane change (-1: none)."""
    touching = [
        first
        for first, last in _runs(predicted == event.direction)
        if first < event.crossing and last >= event.start
    ]
    anticipation = (event.crossing - touching[0]) / rate_hz if touching else None
    first_decision = None  # (frame, direction) of the event's first own decision
    for direction in (RIGHT, LEFT):
        for first, last in _runs(predicted == direction):
            if last < event.start or first > event.end or first <= earlier_end:
                continue  # outside the event, or the previous lane change's decision
            at = max(first, event.start)
            if first_decision is None or at < first_decision[0]:
                first_decision = (at, direction)
    wrong = first_decision is not None and first_decision[1] != event.direction
    return anticipation, wrong


def _false_alarms(
    truth: np.ndarray, predicted: np.ndarray, separation_frames: float
) -> tuple[int, int]:
    """(false alarms, exposure frames) of one track: frames near a labelled lane change or
    the track's end (the frame n, which may begin one unseen) are not lane keeping."""
    n = truth.size
    frames = np.arange(n)
    labelled = np.concatenate(([-n - 1], np.flatnonzero(_is_lane_change(truth)), [n]))
    pos = np.searchsorted(labelled, frames)
    distance = np.minimum(frames - labelled[pos - 1], labelled[pos] - frames)
    near = distance < separation_frames - 1e-9  # tolerance: 5 s * 5 Hz is 25 frames, not 24
    alarms = sum(
        not near[first : last + 1].any() for first, last in _runs(_is_lane_change(predicted))
    )
    return int(alarms), int(n - near.sum())


def _rate(count: int, total: int) -> float:
    return count / total if total else math.nan


def _summary(anticipations: Sequence[float | None], wrong: Sequence[bool]) -> dict:
    detected = [a for a in anticipations if a is not None]
    n = len(anticipations)
    quantiles = np.quantile(detected, [q / 100 for q in QUANTILES]) if detected else None
    return {
        "lane_changes": n,
        "detected": len(detected),
        "detection_rate": _rate(len(detected), n),
        "wrong_direction": int(sum(wrong)),
        "wrong_direction_rate": _rate(int(sum(wrong)), n),
        "anticipation_s": detected,
        "anticipation_median_s": float(np.median(detected)) if detected else math.nan,
        "anticipation_quantiles_s": {
            f"p{q}": float(quantiles[i]) if quantiles is not None else math.nan
            for i, q in enumerate(QUANTILES)
        },
    }


def score_tracks(
    tracks: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]],
    rate_hz: float,
    alarm_separation_s: float = 5.0,
) -> EventScores:
    """Event-level scores (module docstring) of ``(truth, d, predicted)`` vehicle tracks.

    ``truth`` and ``predicted`` are intent ids per frame, ``d`` the lateral position in metres
    (positive to the left), all at ``rate_hz``. ``predicted[t]`` is the online decision at frame
    ``t``, made from frames up to ``t`` only. Tracks without lane changes still contribute false
    alarms and exposure.
    """
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    if not alarm_separation_s >= 0:
        raise ValueError(f"alarm_separation_s must be >= 0, got {alarm_separation_s}")
    anticipations: list[float | None] = []
    wrong: list[bool] = []
    directions: list[int] = []
    false_alarms = exposure_frames = cut_off = 0
    for index, track in enumerate(tracks):
        truth, d, predicted = (np.asarray(a) for a in track)
        if not truth.ndim == d.ndim == predicted.ndim == 1:
            raise ValueError(
                f"track {index}: truth, d and predicted must be 1-D, "
                f"got shapes {truth.shape}, {d.shape}, {predicted.shape}"
            )
        if not truth.size == d.size == predicted.size:
            raise ValueError(
                f"track {index}: truth, d and predicted must have one length, "
                f"got lengths {truth.size}, {d.size}, {predicted.size}"
            )
        earlier_end = -1
        for event in lane_change_events(truth, d):
            if event.start == 0 or event.end == truth.size - 1:
                cut_off += 1  # its start or its end is not in the track
                earlier_end = event.end
                continue
            anticipation, is_wrong = _score_event(event, predicted, rate_hz, earlier_end)
            earlier_end = event.end
            anticipations.append(anticipation)
            wrong.append(is_wrong)
            directions.append(event.direction)
        alarms, far = _false_alarms(truth, predicted, alarm_separation_s * rate_hz)
        false_alarms += alarms
        exposure_frames += far
    hours = exposure_frames / (rate_hz * 3600.0)
    by_direction = {}
    for direction, name in DIRECTION_NAMES.items():
        mine = [i for i, x in enumerate(directions) if x == direction]
        part = _summary([anticipations[i] for i in mine], [wrong[i] for i in mine])
        del part["anticipation_s"]
        by_direction[name] = part
    return EventScores(
        **_summary(anticipations, wrong),
        false_alarms=false_alarms,
        lane_keep_hours=hours,
        false_alarms_per_hour=false_alarms / hours if hours > 0 else math.nan,
        by_direction=by_direction,
        event_anticipation_s=anticipations,
        event_directions=directions,
        cut_off=cut_off,
    )


def detection_curve(
    scores: EventScores | Sequence[float | None],
    horizons_s: np.ndarray,
    direction: int | None = None,
) -> np.ndarray:
    """Share of lane changes detected in the right direction at least ``tau`` s before the
    crossing, for each ``tau`` in ``horizons_s``: ``mean(anticipation >= tau)`` over all events,
    an undetected one (``None`` or nan) counting as never detected. At ``tau = 0`` this is the
    detection rate; all nan if there is no event.

    ``scores`` is an :class:`EventScores` or its per-event anticipations (such as
    ``to_dict()["event_anticipation_s"]``); ``direction`` (RIGHT or LEFT, only with
    :class:`EventScores`) keeps the events of that direction.
    """
    if isinstance(scores, EventScores):
        pairs = zip(scores.event_anticipation_s, scores.event_directions, strict=True)
        values = [a for a, x in pairs if direction is None or x == direction]
    elif direction is not None:
        raise ValueError("direction needs EventScores, which keep each event's direction")
    else:
        values = list(scores)
    horizons = np.asarray(horizons_s, dtype=float)
    if not values:
        return np.full(horizons.shape, math.nan)
    anticipation = np.array([math.nan if a is None else a for a in values], dtype=float)
    return (anticipation[None, :] >= horizons.reshape(-1, 1)).mean(axis=1).reshape(horizons.shape)


def plot_detection_curves(
    curves: Mapping[str, EventScores],
    path: str | os.PathLike,
    horizons_s: np.ndarray | None = None,
) -> None:
    """Detection rate against time before the crossing, one line per label (model, dataset),
    written atomically to ``path`` (format from its suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maya_mj.record.files import save_figure

    horizons = np.linspace(0.0, 5.0, 101) if horizons_s is None else np.asarray(horizons_s)
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    for label, scores in curves.items():
        ax.plot(
            horizons, detection_curve(scores, horizons), label=f"{label} (n={scores.lane_changes})"
        )
    ax.set_xlabel("time before crossing the marking, s")
    ax.set_ylabel("lane changes detected")
    ax.set_xlim(horizons.min(), horizons.max())
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3)
    if curves:
        ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def online_decisions(probabilities: np.ndarray, min_hold: int = 1) -> np.ndarray:
    """Online class decision per frame of one track from per-frame probabilities ``(N, C)``.

    The decision is the argmax, but a change of decided class takes effect only once the new
    argmax has held for ``min_hold`` consecutive frames (at its ``min_hold``-th frame), so that a
    short blip raises no alarm; ``min_hold=1`` is the plain argmax. The first frame takes its
    argmax at once (there is no earlier decision to hold). Causal: frame ``t`` uses frames up
    to ``t`` only. Returns class indices; the caller maps them to intent ids.
    """
    probabilities = np.asarray(probabilities)
    if probabilities.ndim != 2:
        raise ValueError(f"probabilities must be (N, C), got shape {probabilities.shape}")
    if min_hold < 1:
        raise ValueError(f"min_hold must be >= 1, got {min_hold}")
    best = probabilities.argmax(axis=1)
    decided = best.copy()
    held = 0  # consecutive frames the current argmax has differed from the decision
    for t in range(1, best.size):
        decided[t] = decided[t - 1]
        if best[t] == decided[t]:
            held = 0
            continue
        held = held + 1 if best[t] == best[t - 1] else 1
        if held >= min_hold:
            decided[t] = best[t]
            held = 0
    return decided
