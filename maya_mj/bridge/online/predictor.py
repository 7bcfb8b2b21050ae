"""seer in the loop of a simulation: :class:`OnlinePredictor` and the runner's hook."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from maya_mj.bridge.online.config import OnlineConfig
from maya_mj.bridge.online.metrics import OnlineMetrics
from maya_mj.bridge.online.paths import (
    LANE_CHANGES,
    lateral_target,
    leaders,
    perceive,
    predict_path,
)
from maya_mj.bridge.online.risk import RiskZone, risk_zones
from maya_mj.traffic.intents import Intent
from seer.infer import StreamingPredictor


class OnlinePredictor:
    """seer in the loop of a :class:`maya_mj.sim.Simulation` (call :meth:`update` at every
    readout)."""

    def __init__(self, sim, model: str | Path, cfg: OnlineConfig | None = None,
                 device: str = "cpu") -> None:  # fmt: skip
        # The batches are small (one window per vehicle): a second intra-op thread only
        # spins against the simulation for the core (150 ms a call instead of 1). Batch sizes
        # and window lengths change every readout: TorchScript's optimiser would
        # re-specialise the graph for each new shape, which costs more than it saves.
        self.sim, self.cfg = sim, cfg or OnlineConfig()
        self.stream = StreamingPredictor(
            model, device=device, threads=1 if device == "cpu" else None, specialise=False
        )
        self.features = list(self.stream.predictor.features)
        if any(f.startswith("signal") for f in self.features):
            raise ValueError(
                f"model {model}: its features {self.features} include the signal lights; "
                "online prediction takes none, as in the paper"
            )
        self._classes = [int(Intent[c.upper()]) for c in self.stream.predictor.classes]
        self._candidate: dict[int, tuple[int, int]] = {}  # uid -> (intent, readouts held)
        self._origin: dict[int, tuple[int, str]] = {}  # uid -> (shown change, lane it began)
        self.shown: dict[int, int] = {}
        self.paths: dict[int, np.ndarray] = {}
        self.zones: list[RiskZone] = []
        readout_dt = sim.control_dt * sim.ticks_per_readout
        self.metrics = OnlineMetrics(
            readout_dt,
            int(round(self.cfg.horizon / self.cfg.step)),
            warn_within=self.cfg.warn_within,
        )

    def update(self) -> None:
        sim = self.sim
        frames = sim.readout()
        uids = [f.uid for f in frames]
        x = np.array([[getattr(f, name) for name in self.features] for f in frames], np.float32)
        state = self.stream.update(uids, x.reshape(len(uids), len(self.features)))
        newest = {uid: self._classes[k] for uid, k in zip(uids, state.frame_intent, strict=True)}
        sure = dict(zip(uids, state.probabilities.max(axis=1) >= self.cfg.sure, strict=True))
        for uid in [u for u in self._candidate if u not in newest]:
            del self._candidate[uid]
            self.shown.pop(uid, None)
            self._origin.pop(uid, None)
        for uid, intent in newest.items():
            held = self._candidate.get(uid)
            count = held[1] + 1 if held is not None and held[0] == intent else 1
            self._candidate[uid] = (intent, count)
            if count >= self.cfg.confirm or sure[uid] or uid not in self.shown:
                self.shown[uid] = intent
        seen = perceive(frames, sim.map)  # what prediction reads: frames and the map
        accel = {f.uid: f.accel for f in frames}
        # Where each shown lane change began: its target stays the lane beside that one
        # after the vehicle has crossed the line.
        for uid in uids:
            if self.shown[uid] not in LANE_CHANGES:
                self._origin.pop(uid, None)
            elif self._origin.get(uid, (None, None))[0] != self.shown[uid]:
                self._origin[uid] = (self.shown[uid], seen[uid].lane.id)
        origin = {uid: lane for uid, (_, lane) in self._origin.items()}
        shifts = {
            uid: lateral_target(seen[uid], self.shown[uid], sim.map, origin.get(uid))
            - seen[uid].offset
            for uid in origin
        }
        ahead = leaders(seen, accel, shifts)
        self.paths = {
            uid: predict_path(
                seen[uid],
                self.shown[uid],
                sim.map,
                self.cfg,
                accel[uid],
                ahead.get(uid),
                origin.get(uid),
            )
            for uid in uids
        }
        # Meetings over the whole horizon are scored (each warning horizon apart); those
        # within warn_within are the warnings shown.
        every = risk_zones(self.paths, seen, self.cfg, within=self.cfg.horizon)
        self.zones = [z for z in every if z.time <= self.cfg.warn_within + 1e-9]
        # Scoring against the ground truth (labels, the planner's lane-change onsets) is
        # the one place the simulation's own state is read.
        truth = {f.uid: f.intent for f in frames}
        agents = {a.uid: a for a in sim.agents.values()}
        self.metrics.update(sim.time, sim.readout_index, agents, truth,
                            self.shown, self.paths, every)  # fmt: skip

    def drawn_vehicles(self) -> list:
        """The simulation's vehicles with their online intents and predicted paths."""
        return [
            dataclasses.replace(
                v, predicted=self.shown.get(v.uid), path=self.paths.get(v.uid, v.path)
            )
            for v in self.sim.drawn_vehicles()
        ]


# -- evaluation: python -m maya_mj.bridge.online model=... --------------------------------------
def from_config(cfg):
    """The runner's ``online`` argument for ``predict=model.pt`` (None without one)."""
    from maya_mj.runner import RunConfigError

    model = cfg.get("predict")
    if not model:
        return None

    def make(sim):
        try:
            return OnlinePredictor(sim, model, device=str(cfg.get("predict_device", "cpu")))
        except (OSError, RuntimeError) as error:
            raise RunConfigError(f"predict={model}: {error}") from error

    return make


def run(cfg) -> dict:
    """:func:`maya_mj.runner.run` with seer in the loop if ``predict`` is set."""
    from maya_mj.runner import run as run_scene

    return run_scene(cfg, from_config(cfg))
