"""One episode: a simulator thread and a recorder thread, joined by a FIFO queue.

As in the paper's pipeline, one thread reads the world, plans and controls; it puts each
readout on a queue. The other records: it appends the frames to each vehicle's track, and
when the episode ends it cuts the tracks into windows, drops and samples them, and
serialises the chosen ones.
"""

from __future__ import annotations

import queue
import threading
from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np

from maya_mj.generation.realism import MeasurementNoise, Realism
from maya_mj.generation.scenes import episode_world
from maya_mj.realdata.labels import LabelRules, trim_to_motion
from maya_mj.record.schema import FRAME_FEATURES, INTENT_NAMES
from maya_mj.record.sequence_example import encode_sequence_example
from maya_mj.sim import Simulation
from maya_mj.vehicle.fleet import PhysicsDiverged

_FIELDS = list(FRAME_FEATURES)
_INTENT = _FIELDS.index("intent")
_D = _FIELDS.index("d")
_END = object()


@dataclass
class EpisodeResult:
    records: list[bytes] = field(default_factory=list)
    labels: list[np.ndarray] = field(default_factory=list)  # each record's intents
    candidates: int = 0
    dropped: Counter = field(default_factory=Counter)  # intent name -> windows dropped
    frames: Counter = field(default_factory=Counter)  # intent name -> frames recorded
    lane_change_durations: list[float] = field(default_factory=list)
    collisions: int = 0


def _row(frame) -> list[float]:
    return [float(getattr(frame, name)) for name in _FIELDS]


def run_episode(
    *,
    dataset: str,
    scene: str,
    variant: str,
    seed: int,
    seq_len: int,
    seconds: float,
    warmup: float,
    stride: int,
    sample_fraction: float,
    rarity: float,
    drop_intents: list[str],
    density: float,
    rate_hz: float = 5.0,
    ramp_traffic: bool = True,
    realism: dict | None = None,
) -> EpisodeResult:
    world = episode_world(scene, variant, seed, density, ramp_traffic, Realism.from_dict(realism))
    world.sim_config.log_frequency = int(round(100 / rate_hz))
    sim = Simulation(world.hd_map, world.sim_config)
    frames: queue.Queue = queue.Queue(maxsize=64)
    failure: list[BaseException] = []

    def simulate() -> None:
        try:
            for at_readout in sim.steps(seconds):
                if at_readout:
                    frames.put((sim.readout_index, sim.readout()))
        except BaseException as error:  # handed to the recorder's thread, then raised
            failure.append(error)
        finally:
            frames.put(_END)

    tracks: dict[int, list] = defaultdict(list)  # uid -> [(frame index, row)]
    kinds: dict[int, str] = {}
    first_frame = int(round(warmup * rate_hz))
    simulator = threading.Thread(target=simulate, name=f"simulate-{seed}", daemon=True)
    simulator.start()
    while (item := frames.get()) is not _END:
        index, readout = item
        if index < first_frame:
            continue
        for frame in readout:
            tracks[frame.uid].append((index, _row(frame), frame.lane_width))
            kinds[frame.uid] = frame.kind
    simulator.join()
    if failure:
        if isinstance(failure[0], PhysicsDiverged):  # named, to be rerun alone
            raise PhysicsDiverged(
                f"dataset {dataset} ({scene}, {variant}), episode seed {seed}: {failure[0]}"
            ) from failure[0]
        raise failure[0]

    result = EpisodeResult(
        lane_change_durations=[
            c["end"] - c["start"]
            for c in sim.completed_lane_changes
            if not (c["aborted"] or c["returning"])
        ],
        collisions=len(sim.collisions),
    )
    return record_tracks(
        result,
        tracks,
        kinds,
        dataset=dataset,
        scene=scene,
        seed=seed,
        seq_len=seq_len,
        stride=stride,
        sample_fraction=sample_fraction,
        rarity=rarity,
        drop_intents=drop_intents,
        rate_hz=rate_hz,
        noise=world.noise,
        motion_labels=variant == "realistic",
    )


def record_tracks(
    result: EpisodeResult,
    tracks: dict[int, list],
    kinds: dict[int, str],
    *,
    dataset: str,
    scene: str,
    seed: int,
    seq_len: int,
    stride: int,
    sample_fraction: float,
    rarity: float,
    drop_intents: list[str],
    rate_hz: float,
    noise: MeasurementNoise | None = None,
    motion_labels: bool = False,
) -> EpisodeResult:
    """Cut one episode's tracks (uid -> [(readout index, row of FRAME_FEATURES, lane
    width)]) into windows, drop and sample them, and serialise the chosen ones into
    ``result``. Every backend's episodes end here, so their records are alike. ``noise``
    is the tracker's, applied to each whole track before it is cut; ``motion_labels``
    labels lane changes from the true motion by the rule of real recordings
    (:func:`maya_mj.realdata.labels.trim_to_motion`)."""
    rng = np.random.default_rng([seed, 11])
    noise_rng = np.random.default_rng([seed, 17])
    dropped_ids = {INTENT_NAMES.index(name) for name in drop_intents}
    windows = []  # (uid, start frame, rows, lane width)
    for uid, track in tracks.items():
        indices = np.array([t[0] for t in track])
        rows = np.array([t[1] for t in track], dtype=np.float64)
        if motion_labels:
            rows[:, _INTENT] = trim_to_motion(
                rows[:, _INTENT].astype(int), rows[:, _D], rate_hz, LabelRules()
            )
        if noise is not None:
            rows = noise.apply(rows, noise_rng)
        for intent in rows[:, _INTENT].astype(int):
            result.frames[INTENT_NAMES[intent]] += 1
        # Windows run over consecutive readouts only.
        breaks = np.flatnonzero(np.diff(indices) != 1) + 1
        for run in np.split(np.arange(len(track)), breaks):
            for start in range(0, len(run) - seq_len + 1, stride):
                window = rows[run[start] : run[start] + seq_len]
                result.candidates += 1
                present = set(window[:, _INTENT].astype(int).tolist())
                hit = present & dropped_ids
                if hit:
                    for intent in hit:
                        result.dropped[INTENT_NAMES[intent]] += 1
                    continue
                windows.append((uid, int(indices[run[start]]), window, track[run[start]][2]))
    if not windows:
        return result
    # Favour rare intents: weight each window by its majority class's frequency^-rarity.
    majority = np.array(
        [np.bincount(w[2][:, _INTENT].astype(int), minlength=7).argmax() for w in windows]
    )
    frequency = np.bincount(majority, minlength=7).astype(float)
    weights = frequency[majority] ** -rarity
    keep = max(1, int(round(sample_fraction * len(windows))))
    chosen = rng.choice(len(windows), size=keep, replace=False, p=weights / weights.sum())
    for k in np.sort(chosen):
        uid, start, values, lane_width = windows[k]
        columns = {
            name: values[:, j] if kind == "float" else values[:, j].astype(np.int64)
            for j, (name, kind) in enumerate(FRAME_FEATURES.items())
        }
        context = {
            "dataset": dataset,
            "scene": scene,
            "seed": seed,
            "episode": seed,
            "vehicle_id": uid,
            "vehicle_type": kinds[uid],
            "start_frame": start,
            "rate_hz": rate_hz,
            "lane_width": lane_width,
        }
        result.records.append(encode_sequence_example(context, columns))
        result.labels.append(columns["intent"])
    return result
