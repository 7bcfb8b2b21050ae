"""Risk zones where two predicted paths claim the same spot of road at the same time, and
the near-conflicts (time to collision) that score them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from maya_mj.bridge.online.config import OnlineConfig

NEAR_CONFLICT_TTC = 1.5  # s


@dataclass(frozen=True)
class RiskZone:
    """Two vehicles' predicted paths claim the same spot ``time`` s from now."""

    uids: tuple[int, int]
    centre: tuple[float, float]
    time: float
    size: tuple[float, float]  # m, a box around the contested spot
    yaw: float  # rad, the box's heading (the first vehicle's)


def _footprints_meet(a: np.ndarray, b: np.ndarray, ha, hb, size_a, size_b, margin) -> np.ndarray:
    """(K,) whether two footprints overlap at each point: separating axes on boxes of
    ``size`` (length, width) plus ``margin`` at positions ``a``, ``b`` with headings."""
    meet = np.ones(len(a), dtype=bool)
    delta = b - a
    for axes_of in (ha, hb):
        for k in range(2):
            angle = axes_of + k * math.pi / 2
            u = np.stack([np.cos(angle), np.sin(angle)], -1)
            dist = np.abs(np.sum(delta * u, -1))
            reach = np.zeros(len(a))
            for heading, (length, width) in ((ha, size_a), (hb, size_b)):
                c = np.abs(np.cos(heading - angle))
                s = np.abs(np.sin(heading - angle))
                reach += 0.5 * (length + margin) * c + 0.5 * (width + margin) * s
            meet &= dist <= reach
    return meet


def _headings(points: np.ndarray, yaw: float) -> np.ndarray:
    step = np.diff(np.vstack([points[:1], points]), axis=0)
    heading = np.arctan2(step[:, 1], step[:, 0])
    still = np.hypot(step[:, 0], step[:, 1]) < 1e-3
    heading[still] = yaw
    return heading


def risk_zones(paths: dict, agents: dict, cfg: OnlineConfig,
               within: float | None = None) -> list[RiskZone]:  # fmt: skip
    """Every pair whose predicted paths (including where they stand now) meet within
    ``within`` s (default ``cfg.warn_within``)."""
    uids = sorted(paths)
    steps = int(round((cfg.warn_within if within is None else within) / cfg.step)) + 1
    zones = []
    for i, a in enumerate(uids):
        pa = np.vstack([[agents[a].x, agents[a].y], paths[a]])
        for b in uids[i + 1 :]:
            pb = np.vstack([[agents[b].x, agents[b].y], paths[b]])
            if np.hypot(*(pa[0] - pb[0])) > cfg.risk_range:
                continue
            meet = _footprints_meet(
                pa, pb,
                _headings(pa, agents[a].yaw), _headings(pb, agents[b].yaw),
                (agents[a].length, agents[a].width),
                (agents[b].length, agents[b].width),
                cfg.risk_margin,
            )  # fmt: skip
            if meet[:steps].any():
                k = int(np.argmax(meet))
                centre = 0.5 * (pa[k] + pb[k])
                size = (
                    max(agents[a].length, agents[b].length) + abs(pa[k][0] - pb[k][0]),
                    max(agents[a].width, agents[b].width) + abs(pa[k][1] - pb[k][1]),
                )
                zones.append(RiskZone((a, b), (float(centre[0]), float(centre[1])), k * cfg.step,
                                      (float(size[0]), float(size[1])), agents[a].yaw))  # fmt: skip
    return zones


def _overlap_times(offset: float, rate: float, reach: float) -> tuple[float, float]:
    """When ``|offset + rate t| <= reach``: an interval of t (empty when start > end)."""
    if abs(rate) < 1e-9:
        return (-math.inf, math.inf) if abs(offset) <= reach else (math.inf, -math.inf)
    t1, t2 = (-reach - offset) / rate, (reach - offset) / rate
    return min(t1, t2), max(t1, t2)


def time_to_collision(va, vb) -> float:
    """Seconds until the footprints of ``va`` and ``vb`` (0.3 m to spare sideways) first
    overlap if both hold their velocities, in ``va``'s frame: the later of the times they
    come level along and across, while both overlaps last (0 if they overlap now,
    infinite if never). Across counts: a car cutting in closes sideways as well."""
    ca, sa = math.cos(va.yaw), math.sin(va.yaw)
    dx, dy = vb.x - va.x, vb.y - va.y
    ux = vb.speed * math.cos(vb.yaw) - va.speed * ca
    uy = vb.speed * math.sin(vb.yaw) - va.speed * sa
    along = _overlap_times(dx * ca + dy * sa, ux * ca + uy * sa, 0.5 * (va.length + vb.length))
    across = _overlap_times(
        -dx * sa + dy * ca,
        -ux * sa + uy * ca,
        0.5 * (va.width + vb.width) + 0.3,
    )
    start, end = max(along[0], across[0], 0.0), min(along[1], across[1])
    return start if start <= end else math.inf


def near_conflicts(agents: dict, reach: float = 60.0) -> set[tuple[int, int]]:
    """Pairs whose time to collision is under ``NEAR_CONFLICT_TTC``, seen from each of
    the two (a vehicle turned across its lane, a lane change stalled in a queue, does not
    line up with the traffic beside it in its own frame)."""
    out = set()
    items = sorted(agents.items())
    for i, (a, va) in enumerate(items):
        for b, vb in items[i + 1 :]:
            if math.hypot(vb.x - va.x, vb.y - va.y) > reach:
                continue
            if max(time_to_collision(va, vb), time_to_collision(vb, va)) < NEAR_CONFLICT_TTC:
                out.add((a, b))
    return out


@dataclass
class RiskScore:
    """Risk warnings against near-conflicts, both counted as events, for the warnings of
    one horizon (``within`` s: zones whose paths meet later are left out).

    A warning event opens when a pair is warned with no warning for it in the last
    ``window`` s, and lasts until ``window`` s have passed since its last warning; it is
    confirmed if the pair comes into near-conflict meanwhile. A near-conflict's onset is
    warned if it falls in a warning event of its pair; its lead is the time since that
    event opened.
    """

    within: float  # s
    window: float  # s
    warnings: int = 0
    warnings_confirmed: int = 0
    conflicts: int = 0  # near-conflict onsets
    conflicts_warned: int = 0
    leads: list[float] = field(default_factory=list)  # s, warned conflicts

    def __post_init__(self) -> None:
        self._open: dict[tuple[int, int], list] = {}  # pair -> [onset, last, confirmed]

    def update(self, t: float, zones: list[RiskZone], now: set, before: set) -> None:
        """One readout: its zones, and the pairs in near-conflict ``now`` and ``before``."""
        for pair in {z.uids for z in zones if z.time <= self.within + 1e-9}:
            event = self._open.get(pair)
            if event is None or t - event[1] > self.window:
                self._close(pair)
                self._open[pair] = [t, t, False]
                self.warnings += 1
            else:
                event[1] = t
        for pair in now:
            event = self._open.get(pair)
            if event is not None and t - event[1] <= self.window:
                event[2] = True
                if pair not in before:
                    self.conflicts_warned += 1
                    self.leads.append(t - event[0])
        self.conflicts += len(now - before)
        for pair in [p for p, e in self._open.items() if t - e[1] > self.window]:
            self._close(pair)

    def _close(self, pair: tuple[int, int]) -> None:
        event = self._open.pop(pair, None)
        if event is not None and event[2]:
            self.warnings_confirmed += 1

    def summary(self) -> dict:
        # Events still open count as what they are so far (confirmed or not).
        confirmed = self.warnings_confirmed + sum(e[2] for e in self._open.values())
        return {
            "warnings": self.warnings,
            "warnings_confirmed": confirmed,
            "warning_precision": confirmed / self.warnings if self.warnings else None,
            "near_conflicts": self.conflicts,
            "near_conflicts_warned": self.conflicts_warned,
            "warning_recall": self.conflicts_warned / self.conflicts if self.conflicts else None,
            "warning_leads_s": [round(v, 2) for v in self.leads],
        }
