"""The online scores as the run goes: lane-change detection latency and false alarms, the
paths' displacement errors, the warnings' precision and recall against near-conflicts."""

from __future__ import annotations

from collections import defaultdict, deque
from dataclasses import dataclass, field

import numpy as np

from maya_mj.bridge.online.paths import LANE_CHANGES
from maya_mj.bridge.online.risk import RiskScore, RiskZone, near_conflicts
from maya_mj.traffic.intents import Intent

WARNING_HORIZONS = (1.0, 1.5, 2.0, 2.5, 3.0)  # s, scored side by side


@dataclass
class OnlineMetrics:
    """Running scores of the online predictions (see the module docstring)."""

    readout_dt: float
    horizon_steps: int
    warn_within: float = 2.5  # s: the warnings scored in the main figures
    latencies: list[float] = field(default_factory=list)  # s, per detected lane change
    missed: int = 0  # lane changes that ended undetected
    false_alarms: int = 0
    lane_keep_seconds: float = 0.0
    ade: list[float] = field(default_factory=list)
    fde: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        window = self.horizon_steps * self.readout_dt
        horizons = sorted({*WARNING_HORIZONS, self.warn_within})
        self.risk = {
            w: RiskScore(w, window) for w in horizons if w <= window + 1e-9 or w == self.warn_within
        }
        self._open: dict[int, tuple[float, int]] = {}  # uid -> (onset, direction intent)
        self._alarm: dict[int, bool] = {}
        self._paths: dict[int, deque] = defaultdict(deque)  # uid -> [(t, path)]
        self._history: dict[int, dict[int, np.ndarray]] = defaultdict(dict)  # uid -> step -> xy
        self._in_conflict: set[tuple[int, int]] = set()

    def update(self, t: float, step: int, agents: dict, truth: dict, shown: dict, paths: dict,
               zones: list[RiskZone]) -> None:  # fmt: skip
        """One readout: ``truth`` and ``shown`` map uids to the label and the online intent."""
        dt = self.readout_dt
        # Detection latency: from the onset of a lane change to the first readout whose
        # online intent shows that change.
        for uid, label in truth.items():
            guess = shown.get(uid)
            if label in LANE_CHANGES:
                if uid not in self._open:
                    change = agents[uid].lane_change if uid in agents else None
                    self._open[uid] = (change.start_time if change is not None else t, label)
                onset, direction = self._open[uid]
                if onset is not None and guess == direction:
                    self.latencies.append(t - onset)
                    self._open[uid] = (None, direction)
            else:
                if uid in self._open:
                    if self._open[uid][0] is not None:
                        self.missed += 1
                    del self._open[uid]
                if label == int(Intent.LANE_KEEP):
                    self.lane_keep_seconds += dt
                    alarm = guess in LANE_CHANGES
                    if alarm and not self._alarm.get(uid, False):
                        self.false_alarms += 1
                    self._alarm[uid] = alarm
                    continue
            self._alarm[uid] = guess in LANE_CHANGES
        for uid in [u for u in self._open if u not in truth]:
            del self._open[uid]
        # Displacement errors: each path against where its vehicle then was.
        for uid, agent in agents.items():
            self._history[uid][step] = np.array([agent.x, agent.y])
        for uid, path in paths.items():
            self._paths[uid].append((step, path))
        for uid, queue in self._paths.items():
            while queue and queue[0][0] + self.horizon_steps <= step:
                start, path = queue.popleft()
                seen = self._history[uid]
                actual = [seen.get(start + k + 1) for k in range(self.horizon_steps)]
                if all(a is not None for a in actual):
                    error = np.hypot(*(np.array(actual) - path[: self.horizon_steps]).T)
                    self.ade.append(float(error.mean()))
                    self.fde.append(float(error[-1]))
        # Risk warnings against near-conflicts (see RiskScore), for each warning horizon.
        now = near_conflicts(agents)
        for score in self.risk.values():
            score.update(t, zones, now, self._in_conflict)
        self._in_conflict = now

    def summary(self) -> dict:
        lat = np.array(self.latencies)
        hours = self.lane_keep_seconds / 3600.0
        return {
            "lane_changes_detected": len(self.latencies),
            "lane_changes_missed": self.missed,
            "latency_median_s": float(np.median(lat)) if len(lat) else None,
            "latency_p90_s": float(np.percentile(lat, 90)) if len(lat) else None,
            "false_alarms": self.false_alarms,
            "lane_keep_hours": round(hours, 3),
            "false_alarms_per_vehicle_hour": self.false_alarms / hours if hours else None,
            "ade_m": float(np.mean(self.ade)) if self.ade else None,
            "fde_m": float(np.mean(self.fde)) if self.fde else None,
            "paths_scored": len(self.ade),
            **self.risk[self.warn_within].summary(),
            "risk_by_horizon": {str(w): r.summary() for w, r in self.risk.items()},
            "latencies_s": [round(v, 2) for v in self.latencies],
        }
