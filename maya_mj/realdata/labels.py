"""Intent labels of a recorded track, read off its motion with documented thresholds.

Real recordings carry no intents, so they are read off the motion afterwards, with the
whole track in view (labelling may look ahead; the model may not).

- **Lane change** (left or right): the vehicle's centre passes from its lanelet into a
  same-direction neighbour (:meth:`~maya_mj.realdata.lanes.LaneGraph.side_of`) and stays
  there for ``min_stay_s`` (or until the track ends). The label runs back from that
  crossing to the start of the lateral motion and forward to its end, at most
  ``max_half_duration_s`` each way: the motion is the frames around the crossing whose
  smoothed lateral speed toward the new lane stays at least ``keep_lateral_speed``, and
  it starts and ends at its first and last frames of at least ``onset_lateral_speed``.
  The two thresholds are a hysteresis: a slow change may dip under the onset speed on
  its way (of MONA's West arterial, vehicles that drift 2.9 m over 12 s at 0.2-0.4 m/s
  and cross the marking at 0.22 m/s), and one dip must not cut it down to nothing. The
  lateral displacement over that span must be at least ``min_lateral_displacement``
  toward the new lane: a lanelet switch with no lateral motion (a merge lane's end drawn
  across the vehicle's path, a tracked centre wobbling on the marking) is not a lane
  change. Two markings crossed in one motion (two lanes at
  once) make one lane change, whose crossing is the first.
- **A lane change the track shows in part**: a recorded vehicle may enter the view after
  its crossing, or leave it before. Where a track begins at least ``edge_offset`` off its
  lanelet's centre and moving toward it at ``onset_lateral_speed`` or more, it is finishing
  a lane change from the side it comes from; where one ends that far off and moving further
  out, it is beginning one. The motion (on to its end, or back to its onset) is labelled,
  if it covers half of ``min_lateral_displacement``; the event scores leave such a change
  out as cut off, and do not take its frames for lane keeping. A change whose crossing is
  in view but whose motion runs into the track's first or last frame is shown in part as
  well, and needs half the displacement too.
- **Stop**: standing (smoothed speed under ``stop_speed``), and the braking that ends in
  it, back to where the deceleration eases under ``stop_braking``, at most
  ``stop_horizon_s`` before. The simulator's planner calls braking for a stop ``stop``.
- **Accelerate / decelerate**: the simulator's definition, a clear change of speed: the
  smoothed acceleration passes ``speed_change_accel`` (1 m/s², the planner's
  ``speed_change_accel``) and the label holds until it falls under ``speed_change_exit``
  (0.5 m/s²).
- Everything else is lane keep. Car following can't be told from the motion alone and is
  never labelled. Where labels overlap, a lane change wins over stop, stop over a change of
  speed, as in the planner.

Smoothing (a centred moving average over ``smoothing_s``) is for the labels only; the
recorded features keep their noise.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from maya_mj.record.schema import INTENT_NAMES

LANE_KEEP, RIGHT, LEFT, DECELERATE, ACCELERATE, _, STOP = range(len(INTENT_NAMES))


@dataclass(frozen=True)
class LabelRules:
    """The thresholds of the labelling rules (see the module's docstring)."""

    smoothing_s: float = 1.0  # s, centred moving average before differentiating
    onset_lateral_speed: float = 0.25  # m/s toward the new lane: where a change starts/ends
    keep_lateral_speed: float = 0.1  # m/s toward it that a change keeps up between the two
    max_half_duration_s: float = 5.0  # s at most before and after the crossing
    min_lateral_displacement: float = 1.0  # m toward the new lane over the labelled span
    min_stay_s: float = 1.0  # s in the new lane before any lanelet switch back
    edge_offset: float = 0.75  # m off the centre at a track's end: a change shown in part
    speed_change_accel: float = 1.0  # m/s², a change of speed starts (the planner's)
    speed_change_exit: float = 0.5  # m/s², and ends
    stop_speed: float = 0.5  # m/s, standing
    stop_braking: float = 0.3  # m/s² of deceleration before standing that is a stop
    stop_horizon_s: float = 5.0  # s at most of braking labelled stop

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"labels.{name}={value!r}: must be a finite number >= 0")
        if self.keep_lateral_speed > self.onset_lateral_speed:
            raise ValueError(
                f"labels.keep_lateral_speed={self.keep_lateral_speed} is above "
                f"labels.onset_lateral_speed={self.onset_lateral_speed}"
            )
        if self.speed_change_exit > self.speed_change_accel:
            raise ValueError(
                f"labels.speed_change_exit={self.speed_change_exit} is above "
                f"labels.speed_change_accel={self.speed_change_accel}"
            )


@dataclass(frozen=True)
class LaneChange:
    """One labelled lane change, in frames of its track (``end`` inclusive)."""

    start: int
    crossing: int  # the first frame in the new lanelet
    end: int
    direction: int  # RIGHT or LEFT
    displacement: float  # m of smoothed d over the span, signed (left positive)
    peak_lateral_speed: float  # m/s, smoothed
    partial: bool = False  # the track begins or ends inside it

    @property
    def frames(self) -> int:
        return self.end - self.start + 1


def smooth(values: np.ndarray, frames: int) -> np.ndarray:
    """Centred moving average over ``frames`` (odd), the ends padded with the end values."""
    half = max(frames, 1) // 2
    if half == 0 or len(values) < 2:
        return values.astype(float)
    padded = np.pad(values.astype(float), half, mode="edge")
    return np.convolve(padded, np.ones(2 * half + 1) / (2 * half + 1), mode="valid")


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` of each run of True."""
    edges = np.diff(np.r_[0, mask.astype(int), 0])
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True))


def smoothing_frames(rate_hz: float, rules: LabelRules) -> int:
    """The (odd) window of ``rules.smoothing_s`` at ``rate_hz``."""
    return int(round(rules.smoothing_s * rate_hz)) | 1


def smoothed_rate(values: np.ndarray, rate_hz: float, rules: LabelRules):
    """``values`` smoothed over ``rules.smoothing_s`` and their rate of change per second
    (zeros for a single frame)."""
    smoothed = smooth(values, smoothing_frames(rate_hz, rules))
    rate = np.gradient(smoothed) * rate_hz if len(values) > 1 else np.zeros(len(values))
    return smoothed, rate


def lane_changes(
    side: np.ndarray, d: np.ndarray, rate_hz: float, rules: LabelRules
) -> list[LaneChange]:
    """The lane changes of a track: ``side`` marks each frame's lanelet switch into it (+1
    left, -1 right, 0 none); ``d`` is continuous across lanelets."""
    n = len(d)
    d_smooth, lateral_speed = smoothed_rate(d, rate_hz, rules)
    stay = int(round(rules.min_stay_s * rate_hz))
    reach = int(round(rules.max_half_duration_s * rate_hz))
    switches = np.flatnonzero(side != 0)
    keep = rules.keep_lateral_speed
    found = []
    for j, crossing in enumerate(switches):
        following = switches[j + 1] if j + 1 < len(switches) else n
        if following - crossing < stay and following < n:
            continue  # back (or on again) at once: a wobble on the marking
        sign = int(side[crossing])
        toward = sign * lateral_speed
        start = crossing
        while start > 0 and crossing - start < reach and toward[start - 1] >= keep:
            start -= 1
        end = crossing
        while end < n - 1 and end - crossing < reach and toward[end + 1] >= keep:
            end += 1
        onset = np.flatnonzero(toward[start : end + 1] >= rules.onset_lateral_speed)
        if not onset.size:
            continue  # never clear of lane-keeping wander
        start, end = start + int(onset[0]), start + int(onset[-1])
        start, end = min(start, crossing - 1) if crossing > 0 else 0, max(end, crossing)
        direction = LEFT if sign > 0 else RIGHT
        if found and found[-1].direction == direction and start <= found[-1].end:
            # A second marking crossed in the same motion (two lanes at once): one change.
            previous = found.pop()
            start, crossing, end = previous.start, previous.crossing, max(end, previous.end)
        displacement = float(d_smooth[end] - d_smooth[start])
        # A motion that runs into the track's first or last frame is shown in part, and
        # needs half the displacement, as the changes of partial_lane_changes do.
        cut = (start == 0 and toward[0] >= keep) or (end == n - 1 and toward[-1] >= keep)
        if sign * displacement < rules.min_lateral_displacement * (0.5 if cut else 1.0):
            continue
        found.append(
            LaneChange(
                int(start),
                int(crossing),
                int(end),
                direction,
                displacement,
                float(toward[start : end + 1].max()),
                partial=bool(cut),
            )
        )
    return found


def partial_lane_changes(
    lane_offset: np.ndarray, d: np.ndarray, rate_hz: float, rules: LabelRules
) -> list[LaneChange]:
    """The lane changes a track shows only in part (module docstring): the end of one at its
    first frame, the start of one at its last. ``crossing`` is the track's end it lies
    beyond."""
    n = len(d)
    if n < 2:
        return []
    window = smoothing_frames(rate_hz, rules)
    d_smooth, lateral_speed = smoothed_rate(d, rate_hz, rules)
    reach = int(round(rules.max_half_duration_s * rate_hz))
    keep = rules.keep_lateral_speed
    found = []
    for at, inward in ((0, True), (n - 1, False)):
        if abs(lane_offset[at]) < rules.edge_offset:
            continue
        # Toward the lane's centre at the first frame, away from it at the last.
        sign = -np.sign(lane_offset[at]) if inward else np.sign(lane_offset[at])
        toward = sign * lateral_speed
        step = 1 if inward else -1
        # The smoothing pads the ends with the end value, which damps the speed there: judge
        # the motion where the average has a whole window of the track behind it.
        probe = min(max(at + step * (window // 2), 0), n - 1)
        if toward[probe] < rules.onset_lateral_speed:
            continue
        moving = toward >= keep  # the hysteresis of lane_changes
        moving[min(at, probe) : max(at, probe) + 1] = True
        other = at
        while 0 <= other + step < n and abs(other + step - at) <= reach and moving[other + step]:
            other += step
        while other not in (at, probe) and toward[other] < rules.onset_lateral_speed:
            other -= step  # it ends where it was last clear of wander
        start, end = min(at, other), max(at, other)
        displacement = float(d_smooth[end] - d_smooth[start])
        if sign * displacement < 0.5 * rules.min_lateral_displacement:
            continue
        found.append(
            LaneChange(
                start,
                at,
                end,
                LEFT if sign > 0 else RIGHT,
                displacement,
                float((sign * lateral_speed[start : end + 1]).max()),
                partial=True,
            )
        )
    return found


def trim_to_motion(
    intents: np.ndarray, d: np.ndarray, rate_hz: float, rules: LabelRules
) -> np.ndarray:
    """A simulated track's lane-change labels cut to the rule above: from the onset of the
    lateral motion to its end, not from the planner's decision to the end of its profile
    (lane keeping before and after). What a recording's labels can see, a simulator's
    labels should say, or a model trained on them raises alarms at lateral drifts that
    only the planner knew were lane changes. A run that never reaches the onset speed is
    left as it is."""
    out = intents.copy()
    _, lateral_speed = smoothed_rate(d, rate_hz, rules)
    for direction, sign in ((LEFT, 1.0), (RIGHT, -1.0)):
        for first, last in runs(intents == direction):
            moving = np.flatnonzero(
                sign * lateral_speed[first : last + 1] >= rules.onset_lateral_speed
            )
            if moving.size:
                out[first : first + moving[0]] = LANE_KEEP
                out[first + moving[-1] + 1 : last + 1] = LANE_KEEP
    return out


def label_track(
    side: np.ndarray,
    d: np.ndarray,
    speed: np.ndarray,
    rate_hz: float,
    rules: LabelRules,
    lane_offset: np.ndarray | None = None,
) -> tuple[np.ndarray, list[LaneChange]]:
    """Each frame's intent id (N,) and the lane changes it holds; with ``lane_offset``,
    also those it shows in part (:func:`partial_lane_changes`)."""
    n = len(speed)
    speed_smooth, accel = smoothed_rate(speed, rate_hz, rules)
    intents = np.full(n, LANE_KEEP, dtype=np.int64)
    # A change of speed, with the planner's hysteresis.
    state = LANE_KEEP
    for k in range(n):
        if state == ACCELERATE and accel[k] < rules.speed_change_exit:
            state = LANE_KEEP
        if state == DECELERATE and accel[k] > -rules.speed_change_exit:
            state = LANE_KEEP
        if state == LANE_KEEP:
            if accel[k] > rules.speed_change_accel:
                state = ACCELERATE
            elif accel[k] < -rules.speed_change_accel:
                state = DECELERATE
        intents[k] = state
    standing = speed_smooth < rules.stop_speed
    horizon = int(round(rules.stop_horizon_s * rate_hz))
    for first, last in runs(standing):
        begin = first
        while begin > 0 and first - begin < horizon and accel[begin - 1] < -rules.stop_braking:
            begin -= 1
        intents[begin : last + 1] = STOP
    changes = lane_changes(side, d, rate_hz, rules)
    if lane_offset is not None:
        for part in partial_lane_changes(lane_offset, d, rate_hz, rules):
            if not any(part.start <= c.end and c.start <= part.end for c in changes):
                changes.append(part)  # unless a whole change already holds its frames
        changes.sort(key=lambda c: c.start)
    for change in changes:
        intents[change.start : change.end + 1] = change.direction
    return intents, changes
