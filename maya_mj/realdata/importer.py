"""CommonRoad recordings into a dataset folder, with the generator's schema and manifest.

``python -m maya_mj.dataset import-commonroad DIR out=OUT [rate_hz=5] [seq_len=12] ...``

Each vehicle's track is stitched across the windows of its recording, resampled to
``rate_hz`` on the recording's own clock (no rate above the recording's is made up), placed
on the lanelet graph for its Frenet features and labelled
(:mod:`~maya_mj.realdata.labels`). Every window of ``seq_len`` consecutive frames is
written (stride 1, none sampled away), so whole tracks can be put back together from the
records for event scoring (:mod:`seer.events`): by ``episode`` (the recording),
``vehicle_id`` and ``start_frame`` (frames on the recording's clock at ``rate_hz``).

A track's windows all go to one split, chosen by a hash of recording and vehicle, and its
``seed`` is the same hash, so ``seer``'s validation split holds out whole tracks too.
Features that recordings don't carry (controls, signal lights, skid) are written as zeros
and listed as ``absent_features`` in the manifest; ``seer`` refuses to train on them.

The folder is built under a temporary name and renamed into place when complete. Reading
the files and placing each recording's tracks run in ``workers`` processes (all cores by
default); the tracks are then deduplicated and written in the recordings' order, so the
dataset does not depend on the number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import uuid
import zlib
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from maya_mj.realdata.labels import LabelRules, LaneChange, label_track
from maya_mj.realdata.lanes import LaneGraph, wrap_angle
from maya_mj.realdata.scenario import (
    Lanelet,
    NoMovingVehiclesError,
    NoTrajectoriesError,
    Recording,
    ScenarioError,
    ScenarioWindow,
    group_recordings,
    read_scenario,
)
from maya_mj.record.manifest import (
    ManifestError,
    build_manifest,
    count_labels,
    read_manifest,
    sha256_of,
    write_manifest,
)
from maya_mj.record.schema import FRAME_FEATURES, INTENT_NAMES
from maya_mj.record.sequence_example import encode_sequence_example
from maya_mj.record.tfrecord import RecordWriter

# What a trajectory recording can't carry: the vehicle's own controls and lamps.
ABSENT_FEATURES = ("steer", "throttle", "brake", "handbrake", "signal_left", "signal_right", "skid")


@dataclass
class ImportConfig:
    source: Path  # a CommonRoad file, or a folder searched for *.xml
    out: Path
    rate_hz: float = 5.0
    seq_len: int = 12
    test_fraction: float = 0.5  # of the tracks, by a hash of recording and vehicle
    name: str = ""  # the dataset's name; default: the source's
    shard_sequences: int = 4000
    max_gap_s: float = 0.5  # a track with a longer gap in its recorded states is split there
    overwrite: bool = False
    labels: LabelRules = field(default_factory=LabelRules)
    workers: int | None = None  # processes that read and place; None: the cores available

    def check(self) -> None:
        if self.rate_hz <= 0:
            raise ValueError(f"rate_hz={self.rate_hz}: must be positive")
        if self.seq_len < 1:
            raise ValueError(f"seq_len={self.seq_len}: must be at least 1")
        if not 0.0 <= self.test_fraction <= 1.0:
            raise ValueError(f"test_fraction={self.test_fraction}: must be in [0, 1]")
        if self.shard_sequences < 1:
            raise ValueError(f"shard_sequences={self.shard_sequences}: must be at least 1")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers={self.workers}: must be at least 1")
        if not self.source.exists():
            raise FileNotFoundError(f"{self.source}: no such file or folder")
        self._check_out()

    def _check_out(self) -> None:
        """``out`` is new, empty, or a dataset that ``overwrite`` lets this import replace
        whole: never a folder of other files, and never the recordings it reads."""
        out, source = self.out.resolve(), self.source.resolve()
        if out == source or out in source.parents:
            raise ValueError(
                f"out={self.out}: holds the recordings it would import ({self.source}), "
                "which replacing it would delete; choose another folder"
            )
        if out.is_file():
            raise FileExistsError(f"out={self.out}: is a file, not a folder")
        if not out.is_dir() or not any(out.iterdir()):
            return
        try:
            read_manifest(out)
        except ManifestError:
            raise FileExistsError(
                f"out={self.out}: a folder of other files, not a dataset (no maya_mj "
                "manifest.json); choose a new or empty folder"
            ) from None
        if not self.overwrite:
            raise FileExistsError(
                f"out={self.out}: already holds a dataset (overwrite=true replaces it)"
            )


@dataclass
class TrackFrames:
    """One track at the model's rate: its frames on the recording's clock and the features."""

    recording: int
    vehicle_id: int
    kind: str
    first_frame: int
    columns: dict[str, np.ndarray]
    lane_width: float
    lane_changes: list[LaneChange]

    def __len__(self) -> int:
        return len(self.columns["intent"])


def track_key(recording: str, vehicle_id: int) -> int:
    """A stable 31-bit id of a track (split, seed)."""
    return zlib.crc32(f"{recording}/{vehicle_id}".encode()) & 0x7FFFFFFF


def _resample(steps: np.ndarray, dt: float, rate_hz: float, values: dict[str, np.ndarray]):
    """The values on the recording's clock at ``rate_hz``: frame k at time k / rate_hz."""
    times = steps * dt
    first, last = int(np.ceil(times[0] * rate_hz - 1e-6)), int(np.floor(times[-1] * rate_hz + 1e-6))
    frames = np.arange(first, last + 1)
    grid = frames / rate_hz
    return frames, {name: np.interp(grid, times, v) for name, v in values.items()}


def _pieces(steps: np.ndarray, max_gap: int) -> list[np.ndarray]:
    """Index runs of a track without gaps over ``max_gap`` steps."""
    breaks = np.flatnonzero(np.diff(steps) > max_gap) + 1
    return np.split(np.arange(len(steps)), breaks)


def recording_tracks(recording: Recording, index: int, cfg: ImportConfig) -> list[TrackFrames]:
    """Every usable track of one recording at the model's rate, placed and labelled."""
    source_rate = 1.0 / recording.dt
    if cfg.rate_hz > source_rate + 1e-9:
        raise ValueError(
            f"rate_hz={cfg.rate_hz:g}: above the {source_rate:g} Hz of {recording.files[0]}; "
            "frames are not made up"
        )
    graph = LaneGraph(recording.lanelets)
    max_gap = max(1, int(round(cfg.max_gap_s / recording.dt)))
    out = []
    for track in recording.tracks:
        for piece in _pieces(track.steps, max_gap):
            if len(piece) < 2:
                continue
            steps, xy = track.steps[piece], track.xy[piece]
            values = {"x": xy[:, 0], "y": xy[:, 1], "yaw": np.unwrap(track.yaw[piece])}
            if track.speed is not None:
                values["speed"] = track.speed[piece]
            frames, v = _resample(steps, recording.dt, cfg.rate_hz, values)
            if len(frames) < cfg.seq_len:
                continue
            points = np.column_stack([v["x"], v["y"]])
            if "speed" not in v:  # from the positions, as a tracker would
                v["speed"] = np.linalg.norm(np.gradient(points, axis=0), axis=1) * cfg.rate_hz
            placement = graph.place(points, wrap_angle(v["yaw"]))
            placed = placement.lanelet >= 0
            edges = np.diff(np.r_[0, placed.astype(int), 0])
            for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
                if b - a < cfg.seq_len:
                    continue
                run = slice(a, b)
                side = placement.side[run].copy()
                side[0] = 0  # the run's first lanelet is where it starts, not a switch
                d, speed = placement.d[run], v["speed"][run]
                offset = placement.lane_offset[run]
                intents, changes = label_track(side, d, speed, cfg.rate_hz, cfg.labels, offset)
                columns = {name: np.zeros(b - a) for name in FRAME_FEATURES}
                columns.update(
                    s=placement.s[run],
                    d=d,
                    lane_offset=offset,
                    heading=placement.heading[run],
                    x=v["x"][run],
                    y=v["y"][run],
                    yaw=wrap_angle(v["yaw"][run]),
                    speed=speed,
                    accel=np.gradient(speed) * cfg.rate_hz,
                    lane_index=placement.lane_index[run],
                    intent=intents,
                )
                out.append(
                    TrackFrames(
                        index,
                        track.vehicle_id,
                        track.kind,
                        int(frames[a]),
                        columns,
                        float(np.nanmedian(placement.lane_width[run])),
                        changes,
                    )
                )
    return out


def _source_files(source: Path) -> list[Path]:
    files = sorted(p for p in source.rglob("*.xml") if p.is_file()) if source.is_dir() else [source]
    if not files:
        raise ScenarioError(f"{source}: no CommonRoad files (*.xml) in it")
    return files


def _file_name(path: Path, source: Path) -> str:
    """How the manifest names one of ``source``'s files: by its path in the folder."""
    return str(path.relative_to(source)) if source.is_dir() else path.name


class _SplitWriter:
    """One split's shards, each closed (renamed into place) when full."""

    def __init__(self, folder: Path, split: str, per_shard: int) -> None:
        self.folder, self.split, self.per_shard = folder, split, per_shard
        self.shards: list[dict] = []
        self._writer = None

    def _open(self) -> None:
        index = len(self.shards)
        path = self.folder / self.split / f"shard-{index:05d}.tfrecord"
        self._writer = RecordWriter(path)
        self.shards.append(
            {
                "file": str(path.relative_to(self.folder)),
                "split": self.split,
                "index": index,
                "sequences": 0,
                "episodes": 0,
                "seeds": [],
                "candidate_windows": 0,
                "sequences_by_intent": Counter(),
                "frames_by_intent_in_sequences": Counter(),
                "transitions": Counter(),
                "frames_by_intent_recorded": Counter(),
                "lane_change_durations": [],
            }
        )

    def write(self, record: bytes, labels: np.ndarray, seed: int) -> None:
        if self._writer is None:
            self._open()
        shard = self.shards[-1]
        self._writer.write(record)
        shard["sequences"] += 1
        shard["candidate_windows"] += 1
        shard["seeds"].append(seed)
        count_labels(
            labels,
            shard["sequences_by_intent"],
            shard["frames_by_intent_in_sequences"],
            shard["transitions"],
        )
        if shard["sequences"] >= self.per_shard:
            self.close()

    def add_track(self, track: TrackFrames, rate_hz: float) -> None:
        """What the manifest says of a whole track (counted in the shard being written)."""
        if self._writer is None:
            self._open()
        shard = self.shards[-1]
        shard["episodes"] += 1
        shard["frames_by_intent_recorded"].update(
            INTENT_NAMES[int(i)] for i in track.columns["intent"]
        )
        shard["lane_change_durations"] += [
            c.frames / rate_hz for c in track.lane_changes if not c.partial
        ]

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            shard = self.shards[-1]
            path = self.folder / shard["file"]
            seeds = shard["seeds"]
            shard["seeds"] = [min(seeds), max(seeds)] if seeds else []
            shard["sha256"], shard["bytes"] = sha256_of(path), path.stat().st_size

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.abort()


def _summary(values: list[float]) -> dict:
    if not values:
        return {"count": 0}
    a = np.asarray(values)
    return {
        "count": len(a),
        "mean": round(float(a.mean()), 3),
        **{f"p{q}": round(float(np.percentile(a, q)), 3) for q in (10, 50, 90)},
    }


class RecordedOnce:
    """Tracks already imported, by vehicle id, to leave out a vehicle recorded twice: files
    of one archive may be windows of one recording that overlap (of the development NGSIM
    archive's 1,078 tracks, 498 repeat another file's, in pairs of
    Lankershim files such as 2_8 and 2_25), and a copy would count its lane changes twice
    and could land in the other split. A track is a copy where at least
    ``DUPLICATE_SHARE`` of its positions lie within ``DUPLICATE_DISTANCE`` of an earlier
    track's of the same vehicle id. Half, not all: the later file may see the vehicle for
    longer (Lankershim 2_14 follows vehicle 2896 for 31 frames of 2_13's and 9 more), and
    the first file's track is kept. Half a track within 5 cm of another's is no chance.

    Overlapping files need not share an origin: NGSIM's Lankershim 2_13 and 2_14 hold the
    same map, lanelet for lanelet, shifted by 8.9 m. So positions are compared in the frame
    of the map: where the two recordings share lanelet ids, the earlier one's positions are
    moved by the shift between those lanelets' first centre vertices (the median over the
    shared ids, so that one lanelet redrawn does not move it)."""

    DUPLICATE_DISTANCE = 0.05  # m
    DUPLICATE_SHARE = 0.5

    def __init__(self) -> None:
        self._seen: dict[int, list[tuple[np.ndarray, dict[int, np.ndarray]]]] = {}

    @staticmethod
    def anchors(lanelets: Mapping[int, Lanelet]) -> dict[int, np.ndarray]:
        """Each lanelet's first centre vertex: where a recording's map lies in its frame."""
        return {k: lanelet.centre[0] for k, lanelet in lanelets.items()}

    def copies_earlier(self, track: TrackFrames, anchors: dict[int, np.ndarray]) -> bool:
        """Whether ``track`` (on a map of these :meth:`anchors`, one dict a recording)
        repeats one seen before; if not, it is remembered."""
        xy = np.column_stack([track.columns["x"], track.columns["y"]])
        for earlier, earlier_anchors in self._seen.get(track.vehicle_id, []):
            shared = anchors.keys() & earlier_anchors.keys()
            shift = (
                np.median([anchors[k] - earlier_anchors[k] for k in shared], axis=0)
                if shared
                else np.zeros(2)
            )
            gaps = np.linalg.norm(xy[:, None, :] - (earlier + shift)[None], axis=-1).min(axis=1)
            if np.mean(gaps < self.DUPLICATE_DISTANCE) >= self.DUPLICATE_SHARE:
                return True
        self._seen.setdefault(track.vehicle_id, []).append((xy, anchors))
        return False


# What makes a file of a folder one to pass over (named in the manifest), not a failure.
_NOTHING_TO_IMPORT = (NoTrajectoriesError, NoMovingVehiclesError)


def _read(path: Path) -> ScenarioWindow | ScenarioError:
    """One file's window, or the error that says it holds nothing to import (no recorded
    trajectories, no moving vehicle: a file to skip, returned so that the files after it
    are still read)."""
    try:
        return read_scenario(path)
    except _NOTHING_TO_IMPORT as error:
        return error


def _in_order(function: Callable, items: list, workers: int) -> Iterator:
    """``function`` of each of ``items``, in their order: in ``workers`` spawned processes
    (as the generator's), or here for one worker or one item. An error raised for an item
    is raised here when its turn comes."""
    if workers <= 1 or len(items) <= 1:
        yield from map(function, items)
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(workers, len(items)), mp_context=context) as pool:
        futures = [pool.submit(function, item) for item in items]
        try:
            for future in futures:
                yield future.result()
        finally:
            for future in futures:
                future.cancel()


def _placed(cfg: ImportConfig, job: tuple[int, Recording]) -> list[TrackFrames]:
    index, recording = job
    return recording_tracks(recording, index, cfg)


def import_commonroad(cfg: ImportConfig, progress=None) -> dict:
    """Import ``cfg.source`` into ``cfg.out``; returns the manifest.

    ``progress``, if given, is called with (files read, files in all) as files are read.
    """
    cfg.check()
    files = _source_files(cfg.source)
    workers = cfg.workers or os.cpu_count() or 1  # as the generator's
    windows, skipped_files = [], {}
    read = _in_order(_read, files, workers)
    for k, (path, window) in enumerate(zip(files, read, strict=True)):
        if isinstance(window, _NOTHING_TO_IMPORT):
            if len(files) == 1:
                raise window
            skipped_files[_file_name(path, cfg.source)] = str(window).split(": ", 1)[1]
        else:
            windows.append(window)
        if progress is not None:
            progress(k + 1, len(files))
    if not windows:
        raise ScenarioError(
            f"{cfg.source}: none of its {len(files)} files holds a moving vehicle's "
            f"trajectory (the first: {next(iter(skipped_files.values()))})"
        )
    recordings = group_recordings(windows)
    name = cfg.name or cfg.source.stem
    cfg.out.parent.mkdir(parents=True, exist_ok=True)
    # A folder of the user's umask (mkdtemp's 0700 would hide the dataset from the others).
    staging = cfg.out.parent / f".{cfg.out.name}.partial-{uuid.uuid4().hex[:12]}"
    staging.mkdir()
    writers = {s: _SplitWriter(staging, s, cfg.shard_sequences) for s in ("train", "test")}
    changes, skipped_users, tracks_by_split = [], Counter(), Counter()
    frames, recorded, copies = 0, RecordedOnce(), 0
    placed: Iterator[list[TrackFrames]] = _in_order(
        partial(_placed, cfg), list(enumerate(recordings)), workers
    )
    try:
        for index, (recording, tracks) in enumerate(zip(recordings, placed, strict=True)):
            skipped_users.update(recording.skipped)
            anchors = RecordedOnce.anchors(recording.lanelets)
            for track in tracks:
                if recorded.copies_earlier(track, anchors):
                    copies += 1
                    continue
                key = track_key(recording.name, track.vehicle_id)
                split = "test" if (key % 10_000) / 10_000 < cfg.test_fraction else "train"
                writer = writers[split]
                writer.add_track(track, cfg.rate_hz)
                tracks_by_split[split] += 1
                frames += len(track)
                changes += [(c, recording.name) for c in track.lane_changes]
                for start in range(len(track) - cfg.seq_len + 1):
                    columns = {n: v[start : start + cfg.seq_len] for n, v in track.columns.items()}
                    columns = {
                        n: v.astype(np.int64) if FRAME_FEATURES[n] == "int64" else v
                        for n, v in columns.items()
                    }
                    context = {
                        "dataset": name,
                        "scene": recording.name,
                        "seed": key,
                        "episode": index,
                        "vehicle_id": track.vehicle_id,
                        "vehicle_type": track.kind,
                        "start_frame": track.first_frame + start,
                        "rate_hz": cfg.rate_hz,
                        "lane_width": track.lane_width,
                    }
                    writer.write(encode_sequence_example(context, columns), columns["intent"], key)
        for writer in writers.values():
            writer.close()
        shards = [s for w in writers.values() for s in w.shards]
        if not shards:
            raise ScenarioError(
                f"{cfg.source}: no track of {cfg.seq_len} frames at {cfg.rate_hz:g} Hz"
            )
        config = {
            "name": name,
            "scene": "recorded",
            "variant": "real",
            "seq_len": cfg.seq_len,
            "rate_hz": cfg.rate_hz,
            "window_stride": 1,
            "sample_fraction": 1.0,
            "rarity": 0.0,
            "drop_intents": [],
            "source": str(cfg.source),
            "test_fraction": cfg.test_fraction,
            "max_gap_s": cfg.max_gap_s,
            "labels": asdict(cfg.labels),
        }
        manifest = build_manifest(config, shards)
        manifest["absent_features"] = list(ABSENT_FEATURES)
        manifest["source"] = {
            "format": "commonroad",
            "files": len(files),
            "skipped_files": skipped_files,
            "recordings": [
                {"episode": k, "name": r.name, "files": len(r.files), "dt": r.dt}
                for k, r in enumerate(recordings)
            ],
            "road_users_left_out": dict(skipped_users),
            "lanelets_without_length": {  # left out of the lane graph, by map
                "{}_{}-{}".format(*w.session): list(w.lanelets_without_length)
                for w in windows
                if w.lanelets_without_length
            },
            "tracks_recorded_twice": copies,
        }
        manifest["tracks"] = {
            "count": sum(tracks_by_split.values()),
            "by_split": dict(tracks_by_split),
            "frames": frames,
            "vehicle_hours": round(frames / cfg.rate_hz / 3600, 3),
        }
        whole = [c for c, _ in changes if not c.partial]
        manifest["lane_changes"] = {
            name: {
                "count": len(mine),
                "duration_s": _summary([c.frames / cfg.rate_hz for c in mine]),
                "peak_lateral_speed": _summary([c.peak_lateral_speed for c in mine]),
                "displacement": _summary([abs(c.displacement) for c in mine]),
            }
            for name, mine in (
                ("all", whole),
                (INTENT_NAMES[1], [c for c in whole if c.direction == 1]),
                (INTENT_NAMES[2], [c for c in whole if c.direction == 2]),
            )
        }
        # Shown in part by their tracks: labelled, but their durations are not whole.
        manifest["lane_changes"]["partial"] = {"count": len(changes) - len(whole)}
        write_manifest(staging, manifest)
        if cfg.out.exists():
            shutil.rmtree(cfg.out)
        staging.rename(cfg.out)
        return manifest
    except BaseException:
        placed.close()  # the placing processes, if any are still at work
        for writer in writers.values():
            writer.abort()
        shutil.rmtree(staging, ignore_errors=True)
        raise
