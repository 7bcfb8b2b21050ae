"""CommonRoad scenario files into plain tracks and lanelets, and recordings stitched whole.

``commonroad-io`` parses the XML. Only its XML reader is imported: the package's protobuf
reader needs protobuf 3.20, which the rest of this project (ONNX, W&B) has left behind, so
the package is installed without its dependency pins (see the Makefile) and its protobuf
modules are never loaded.

A CommonRoad file is one window of a recording. Drone recordings such as MONA cut a
session into consecutive windows whose benchmark ids carry the window's first and last
time step (``C-DEU_MONAWest-2_1040_T-1119``: steps 1040 to 1119; the session's first,
``_1_T-79``, holds steps 0 to 79) and whose vehicles keep
their ids; :func:`group_recordings` stitches those into one long recording. Files whose id
carries no step range (NGSIM's ``USA_Lanker-1_10_T-1``) are recordings of their own.
"""

from __future__ import annotations

import logging
import math
import os
from collections import Counter, defaultdict
from dataclasses import dataclass, field, replace
from itertools import pairwise
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

# Road users that drive in lanes; pedestrians, bicycles and the like are left out (counted).
MOTOR_VEHICLES = {
    "car": "car",
    "taxi": "car",
    "priorityVehicle": "car",
    "truck": "truck",
    "bus": "truck",
    "motorcycle": "motorcycle",
}
# A vehicle whose recorded positions never spread more than this (m) is parked.
PARKED_SPREAD = 1.0
# Below this speed (m/s) the motion gives no heading (a tracker's jitter at a crawl points
# anywhere): a state without an orientation keeps the heading of the last motion.
HEADING_MIN_SPEED = 1.0


class ScenarioError(ValueError):
    """A file is not a usable CommonRoad scenario; the message names the file."""


class NoTrajectoriesError(ScenarioError):
    """The file's vehicles carry occupancy sets, not recorded trajectories (CommonRoad's
    set-based prediction benchmarks, the ``_S-`` twins of ``_T-`` files)."""


class NoMovingVehiclesError(ScenarioError):
    """The file records no vehicle that moves (only parked cars, or only pedestrians and
    bicycles): a window of a folder that an import passes over, naming it."""


@dataclass(frozen=True)
class Lanelet:
    """One lanelet: its centre line and bounds (M, 2) and its neighbours in the graph.

    ``left``/``right`` are the adjacent lanelets that run in the same direction; CommonRoad's
    opposite-direction neighbours are not places a lane change goes to.
    """

    id: int
    centre: np.ndarray
    left_bound: np.ndarray
    right_bound: np.ndarray
    successors: tuple[int, ...] = ()
    predecessors: tuple[int, ...] = ()
    left: int | None = None
    right: int | None = None


@dataclass
class VehicleTrack:
    """One vehicle's recorded states: time steps of the recording, centre positions (m),
    orientation (rad, counter-clockwise from x) and speed (m/s, None if not recorded)."""

    vehicle_id: int
    kind: str
    length: float
    width: float
    steps: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray | None


@dataclass
class ScenarioWindow:
    """What one file holds."""

    path: Path
    benchmark_id: str
    session: tuple[str, ...]  # country, map and map id: the windows of one site share it
    first_step: int | None  # what its steps add up to the session's, if the id carries a range
    dt: float
    lanelets: dict[int, Lanelet]
    tracks: list[VehicleTrack]
    skipped: Counter = field(default_factory=Counter)  # road users left out, by reason
    lanelets_without_length: tuple[int, ...] = ()  # dropped from ``lanelets``'s graph


@dataclass
class Recording:
    """One continuous recording: a site's stitched windows, or a single file."""

    name: str
    files: list[Path]
    dt: float
    lanelets: dict[int, Lanelet]
    tracks: list[VehicleTrack]
    skipped: Counter = field(default_factory=Counter)


def _reader():
    try:
        from commonroad.common.reader.file_reader_xml import XMLFileReader
    except ImportError as error:
        raise ImportError(
            "reading CommonRoad files needs commonroad-io: pip install --no-deps "
            "commonroad-io==2026.1 (make install does; pyproject lists what its XML reader needs)"
        ) from error
    return XMLFileReader


def _check_root(path: Path) -> None:
    try:
        for _, element in ElementTree.iterparse(path, events=("start",)):
            if element.tag != "commonRoad":
                raise ScenarioError(
                    f"{path}: not a CommonRoad scenario (its root element is <{element.tag}>)"
                )
            return
    except ElementTree.ParseError as error:
        raise ScenarioError(f"{path}: not a CommonRoad scenario (not XML: {error})") from None
    raise ScenarioError(f"{path}: not a CommonRoad scenario (empty file)")


def _lanelets(path: Path, network) -> tuple[dict[int, Lanelet], tuple[int, ...]]:
    """The file's lanelets, and the ids of those dropped for having no length (fewer than
    two distinct centre points: converted maps carry such stubs where roads join, and
    there is no line to measure a position along)."""
    lanelets = {}
    for lanelet in network.lanelets:
        left = lanelet.adj_left if lanelet.adj_left_same_direction else None
        right = lanelet.adj_right if lanelet.adj_right_same_direction else None
        lanelets[lanelet.lanelet_id] = Lanelet(
            id=lanelet.lanelet_id,
            centre=np.asarray(lanelet.center_vertices, dtype=float),
            left_bound=np.asarray(lanelet.left_vertices, dtype=float),
            right_bound=np.asarray(lanelet.right_vertices, dtype=float),
            successors=tuple(lanelet.successor or ()),
            predecessors=tuple(lanelet.predecessor or ()),
            left=left,
            right=right,
        )
    if not lanelets:
        raise ScenarioError(f"{path}: the scenario has no lanelets: no lanes to place vehicles in")
    for lanelet in lanelets.values():
        named = {
            "successor": lanelet.successors,
            "predecessor": lanelet.predecessors,
            "left neighbour": (lanelet.left,) if lanelet.left is not None else (),
            "right neighbour": (lanelet.right,) if lanelet.right is not None else (),
        }
        for relation, ids in named.items():
            for other in ids:
                if other not in lanelets:
                    raise ScenarioError(
                        f"{path}: lanelet {lanelet.id} names {relation} {other}, "
                        "which the file does not define"
                    )
    stubs = tuple(k for k, lanelet in lanelets.items() if _has_no_length(lanelet.centre))
    if len(stubs) == len(lanelets):
        raise ScenarioError(
            f"{path}: none of its {len(stubs)} lanelets has two distinct centre points: "
            "no line to measure positions along"
        )
    for stub in stubs:
        lanelets = _contracted(lanelets, stub)
    return _symmetric(lanelets), stubs


def _has_no_length(centre: np.ndarray) -> bool:
    return len(centre) < 2 or np.linalg.norm(np.diff(centre, axis=0), axis=1).max() <= 1e-6


def _contracted(lanelets: dict[int, Lanelet], stub: int) -> dict[int, Lanelet]:
    """The graph without lanelet ``stub``: what leads into it leads on to what it leads to,
    as the road does through a point, and no lanelet keeps it as a neighbour. A link named
    from one side only counts (converted maps name some from one end)."""
    into = {k for k, x in lanelets.items() if stub in x.successors} | {*lanelets[stub].predecessors}
    onto = {k for k, x in lanelets.items() if stub in x.predecessors} | {*lanelets[stub].successors}
    into.discard(stub)
    onto.discard(stub)

    def joined(ids: tuple[int, ...], through: set[int]) -> tuple[int, ...]:
        kept = [k for k in ids if k != stub]
        return tuple(dict.fromkeys([*kept, *sorted(through)]))

    out = {}
    for k, lanelet in lanelets.items():
        if k == stub:
            continue
        if k in into or k in onto or stub in (lanelet.left, lanelet.right):
            lanelet = replace(
                lanelet,
                successors=joined(lanelet.successors, onto) if k in into else lanelet.successors,
                predecessors=(
                    joined(lanelet.predecessors, into) if k in onto else lanelet.predecessors
                ),
                left=None if lanelet.left == stub else lanelet.left,
                right=None if lanelet.right == stub else lanelet.right,
            )
        out[k] = lanelet
    return out


def _symmetric(lanelets: dict[int, Lanelet]) -> dict[int, Lanelet]:
    """The same-direction neighbours named from either side: a map that names lanelet 2
    the left neighbour of 1 but not 1 the right of 2 (hand-drawn and converted maps do)
    would otherwise hide the lane changes from 2 into 1."""
    out = dict(lanelets)
    for lanelet in lanelets.values():
        for other, side in ((lanelet.left, "right"), (lanelet.right, "left")):
            if other is not None and getattr(out[other], side) is None:
                out[other] = replace(out[other], **{side: lanelet.id})
    return out


class _NotPoints(ValueError):
    """A vehicle's states are not a trajectory of points (positions given as shapes or
    lanelets, times as intervals): the reason it is left out."""


def _exact(value, what: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _NotPoints(f"{what} not exact ({type(value).__name__})") from None


def _track(obstacle, dt: float) -> VehicleTrack | None:
    states = [obstacle.initial_state, *obstacle.prediction.trajectory.state_list]
    states = [s for s in states if getattr(s, "position", None) is not None]
    if len(states) < 2:
        return None
    xy = np.array([_exact(s.position, "positions").reshape(-1)[:2] for s in states])
    steps = np.array([_exact(s.time_step, "time steps") for s in states])
    if xy.shape[1] != 2 or steps.ndim != 1 or not np.all(steps == np.round(steps)):
        raise _NotPoints("positions or time steps not exact")
    # MONA gives many vehicles that enter mid-window an initial state off their trajectory
    # (a first step of 1.4 m, then 3.4 m a step at a steady 17 m/s): dropped when its step
    # disagrees with the speed.
    speed = _exact_or_none(getattr(states[1], "velocity", None))
    if speed is not None and len(states) > 2:
        step = np.linalg.norm(xy[1] - xy[0])
        expected = abs(speed) * dt * (steps[1] - steps[0])
        if abs(step - expected) > max(0.5, 0.25 * expected):
            states, xy, steps = states[1:], xy[1:], steps[1:]
    speeds = [_exact_or_none(getattr(s, "velocity", None)) for s in states]
    yaws = np.array([_exact_or_none(getattr(s, "orientation", None)) for s in states], float)
    missing = np.isnan(yaws)  # none recorded, or only an interval
    # commonroad-io fills an initial state's missing fields with 0: where the trajectory has
    # no orientation, the initial state's is that filler, not a measurement.
    missing[0] |= bool(missing[1:].any())
    if missing.any():
        yaws[missing] = _headings_of_motion(xy, steps * dt)[missing]
    shape = obstacle.obstacle_shape
    return VehicleTrack(
        vehicle_id=int(obstacle.obstacle_id),
        kind=MOTOR_VEHICLES[obstacle.obstacle_type.value],
        length=float(getattr(shape, "length", 4.5)),
        width=float(getattr(shape, "width", 1.8)),
        steps=steps.astype(np.int64),
        xy=xy,
        yaw=yaws,
        speed=None if any(v is None for v in speeds) else np.array(speeds, dtype=float),
    )


def _headings_of_motion(xy: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Each state's direction of motion, which a vehicle's heading follows but for its slip
    angle; where it moves slower than ``HEADING_MIN_SPEED`` (standing at a light), the
    heading of its last motion, and before any, of its first."""
    motion = np.gradient(xy, times, axis=0)
    heading = np.arctan2(motion[:, 1], motion[:, 0])
    moving = np.hypot(motion[:, 0], motion[:, 1]) >= HEADING_MIN_SPEED
    if not moving.any():
        return np.zeros(len(xy))
    last = np.maximum.accumulate(np.where(moving, np.arange(len(xy)), -1))
    last[last < 0] = np.flatnonzero(moving)[0]
    return heading[last]


def _exact_or_none(value) -> float | None:
    """A state's scalar as a float; None where it is missing or a set (an interval)."""
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def _session_offset(scenario_id, tracks: list[VehicleTrack]) -> int | None:
    """What the window's time steps add up to the session's, where the benchmark id's
    numbers are the steps the window spans (``_1040_T-1119``: 1040 to 1119); None where
    they are not.

    The steps in a file are either counted from the window's start (MONA's: 0 to 79; the
    session's first, ``_1_T-79``, holds steps 0 to 79), or already the session's own, which
    fall inside the id's range and add nothing. Where both readings fit, the one whose last
    step lies nearer the window's end is taken (a window's last vehicles leave at its end).
    A pair of numbers that fits the file's steps in neither reading (``_1_T-5`` over 100
    steps: a configuration and a prediction id) is no range, and the file a recording of
    its own; so are windows whose ranges overlap (:func:`group_recordings`)."""
    first, last = scenario_id.configuration_id, scenario_id.prediction_id
    if not isinstance(first, int) or not isinstance(last, int) or last <= first:
        return None  # also the interactive and cooperative ids (_I-1-1, _T-1-2): lists
    low = min(int(t.steps.min()) for t in tracks)
    high = max(int(t.steps.max()) for t in tracks)
    readings = []  # (how far the last step falls short of the window's end, the offset)
    if low >= first - 1 and high <= last:
        readings.append((last - high, 0))  # the session's own steps
    if high <= last - first + 1:  # counted from the window's start
        start = last - high  # by its last step: the first is off by one in the first window
        offset = first if abs(start - first) > 1 else start  # no vehicle at the window's end
        readings.append((abs(last - first - high), offset))
    return min(readings)[1] if readings else None


def read_scenario(path: str | os.PathLike) -> ScenarioWindow:
    """One CommonRoad file's lanelets and moving vehicles.

    Raises :class:`ScenarioError`, naming the file, for a file that is not CommonRoad, a
    lanelet graph that refers to a lanelet it lacks, or a scenario with no moving vehicle.
    A lanelet with no length is left out of the graph and named in the window.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such file")
    _check_root(path)
    # commonroad-io warns of every deprecated intersection field of the 2020a format.
    reader = _reader()
    log = logging.getLogger("commonroad.common.reader.file_reader_xml")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        scenario, _ = reader(str(path)).open()
    except Exception as error:  # commonroad-io's own failures, whatever their type
        # Some are bare (an obstacle's position given as lanelets raises Exception()).
        detail = str(error) or f"{type(error).__name__} with no message"
        raise ScenarioError(f"{path}: commonroad-io could not read it: {detail}") from error
    finally:
        log.setLevel(level)
    dt = _exact_or_none(scenario.dt)
    if dt is None or not math.isfinite(dt) or dt <= 0:
        raise ScenarioError(f"{path}: timeStepSize={scenario.dt}: must be a positive number of s")
    lanelets, stubs = _lanelets(path, scenario.lanelet_network)
    tracks, skipped, set_based = [], Counter(), 0
    for obstacle in scenario.dynamic_obstacles:
        kind = obstacle.obstacle_type.value
        if obstacle.prediction is None:
            skipped["initial state only"] += 1
            continue
        if not hasattr(obstacle.prediction, "trajectory"):
            set_based += 1
            continue
        if kind not in MOTOR_VEHICLES:
            skipped[f"not a motor vehicle ({kind})"] += 1
            continue
        try:
            track = _track(obstacle, dt)
        except _NotPoints as reason:
            skipped[f"not a trajectory of points ({reason})"] += 1
            continue
        except (AttributeError, TypeError, ValueError) as error:  # a state of another form
            raise ScenarioError(
                f"{path}: obstacle {obstacle.obstacle_id}: its states cannot be read as a "
                f"recorded trajectory ({type(error).__name__}: {error})"
            ) from error
        if track is None:
            skipped["fewer than two recorded states"] += 1
        elif np.ptp(track.xy, axis=0).max() < PARKED_SPREAD:
            skipped["parked (never moves)"] += 1
        else:
            tracks.append(track)
    if not tracks:
        if set_based:
            raise NoTrajectoriesError(
                f"{path}: its {set_based} vehicles carry set-based predictions, "
                "not recorded trajectories"
            )
        left_out = ", ".join(f"{n} {why}" for why, n in sorted(skipped.items()))
        raise NoMovingVehiclesError(f"{path}: no moving vehicles ({left_out or 'none at all'})")
    sid = scenario.scenario_id
    return ScenarioWindow(
        path=path,
        benchmark_id=str(sid),
        session=(str(sid.country_id), str(sid.map_name), str(sid.map_id)),
        first_step=_session_offset(sid, tracks),
        dt=dt,
        lanelets=lanelets,
        tracks=tracks,
        skipped=skipped,
        lanelets_without_length=stubs,
    )


def _stitch(tracks: list[VehicleTrack]) -> VehicleTrack:
    """One vehicle's pieces from consecutive windows, by time step (first piece wins a step
    recorded twice)."""
    tracks = sorted(tracks, key=lambda t: t.steps[0])
    steps = np.concatenate([t.steps for t in tracks])
    _, first = np.unique(steps, return_index=True)
    keep = np.sort(first)

    def joined(name: str) -> np.ndarray | None:
        parts = [getattr(t, name) for t in tracks]
        return None if any(p is None for p in parts) else np.concatenate(parts)[keep]

    head = tracks[0]
    return VehicleTrack(
        head.vehicle_id,
        head.kind,
        head.length,
        head.width,
        steps[keep],
        joined("xy"),
        joined("yaw"),
        joined("speed"),
    )


def group_recordings(windows: list[ScenarioWindow]) -> list[Recording]:
    """Stitch the windows of each session into one recording; the rest stand alone.

    Windows stitch when their ids carry step ranges, they share the site and the time step,
    their lanelet graphs name the same lanelets, and no two of them cover the same steps
    (consecutive windows meet; ids whose numbers only look like ranges, ``_1_T-200`` and
    ``_2_T-200`` over 100 steps each, overlap, and stitched they would lose the second's
    vehicles under the first's ids).
    """
    sessions: dict[tuple, list[ScenarioWindow]] = defaultdict(list)
    alone = [w for w in windows if w.first_step is None]
    for window in windows:
        if window.first_step is not None:
            key = (*window.session, window.dt, tuple(sorted(window.lanelets)))
            sessions[key].append(window)
    recordings = []
    for key, members in sessions.items():
        members.sort(key=lambda w: w.first_step)
        if _overlap(members):
            alone += members
            continue
        pieces: dict[int, list[VehicleTrack]] = defaultdict(list)
        skipped = Counter()
        for window in members:
            skipped.update(window.skipped)
            for track in window.tracks:
                shifted = VehicleTrack(
                    **{**track.__dict__, "steps": track.steps + window.first_step}
                )
                pieces[track.vehicle_id].append(shifted)
        name = "_".join(key[:3])
        recordings.append(
            Recording(
                name,
                [w.path for w in members],
                members[0].dt,
                members[0].lanelets,
                [_stitch(p) for _, p in sorted(pieces.items())],
                skipped,
            )
        )
    recordings += [
        Recording(w.benchmark_id, [w.path], w.dt, w.lanelets, w.tracks, w.skipped) for w in alone
    ]
    return sorted(recordings, key=lambda r: r.name)


def _overlap(members: list[ScenarioWindow]) -> bool:
    """Whether two of a session's windows (in order) cover more than one common step."""
    spans = [
        (w.first_step + min(int(t.steps.min()) for t in w.tracks),
         w.first_step + max(int(t.steps.max()) for t in w.tracks))
        for w in members
    ]  # fmt: skip
    return any(later[0] < earlier[1] for earlier, later in pairwise(spans))
