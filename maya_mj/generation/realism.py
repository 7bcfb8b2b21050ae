"""The realistic variant's ranges, calibrated on real recordings, and its measurement model.

``maya_mj/conf/realism/calibrated.yaml`` holds the same values with the real figures they were
calibrated on (``python -m maya_mj.realdata.calibration``; MONA and NGSIM as imported from
``../shared/realdata``); a test keeps the two in step. Every range is ``(low, high)`` of a
uniform draw, per episode unless its comment says otherwise.

The measurement model acts on the recorded features only, never on the physics: what a
drone's or a roadside camera's tracker adds to true motion, and what the map it is placed
on adds. Per episode (one recording, one calibration of its tracker, one survey of its
lanes) a heading bias and, per lane, the mapped centre line's offset from the painted one;
per track white jitter of position and heading.
It is drawn per track, not per window, so the overlapping windows of one vehicle agree, as
a real recording's do.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from maya_mj.record.schema import FRAME_FEATURES
from maya_mj.traffic.drivers import CAR_FOLLOWING_MODELS

_FIELDS = list(FRAME_FEATURES)


@dataclass(frozen=True)
class Realism:
    lane_width: tuple[float, float] = (3.5, 3.75)  # m
    density_factor: tuple[float, float] = (0.7, 2.0)  # of traffic.density: free flow
    # The share of highway episodes in congested traffic, and their density (vehicles a
    # km-lane, in place of the free flow's): the main road at a crawl to stop-and-go.
    congested_share: float = 0.3
    congested_density: tuple[float, float] = (25.0, 55.0)
    # m/s: below it highway drivers overtake on either side (MOBIL symmetric), as congested
    # traffic may (StVO §7(2)); in town at every speed (§7(3): free choice of lane)
    keep_right_speed: float = 16.7
    speed_factor: tuple[float, float] = (0.8, 1.15)  # drivers' desired speed / the limit
    time_headway: tuple[float, float] = (0.6, 1.8)  # s, aggressive to calm drivers
    # The drivers' car following: the improved IDM, which holds their time headway up to
    # their desired speed (plain IDM's followers hang back there; the plain presets keep it).
    car_following: str = "iidm"
    lane_change_duration: tuple[float, float] = (4.0, 11.0)  # s, aggressive to calm
    urban_lane_change_duration: tuple[float, float] = (3.0, 9.0)  # s, in town
    urban_lane_change_accel: float = 2.0  # m/s², the town's cap on a change's lateral accel
    lane_change_jitter: float = 0.25  # ± share of a driver's duration, per manoeuvre
    max_lane_change_time: float = 12.0  # s
    lane_change_abort_share: float = 0.04  # of lane changes given up before the marking
    lateral_wander: tuple[float, float] = (0.35, 1.05)  # m, per driver: std of their drift
    lane_position: float = 0.2  # m, std of the drivers' lines about the lane's centre
    wander_time: float = 10.0  # s, how long a driver's drift from the centre lasts
    position_jitter: tuple[float, float] = (0.004, 0.06)  # m, per track, log-uniform
    heading_jitter: tuple[float, float] = (0.001, 0.01)  # rad, per track, log-uniform
    heading_bias: float = 0.04  # rad, per episode: uniform in ±this, on heading and yaw
    map_offset: float = 0.45  # m, per episode and lane: uniform in ±this, on lane_offset
    # The town as an arterial grid: signal spacing, the streets past the outer signals, the
    # green of each street (its cross street's alike), and the share of episodes whose x
    # streets run a green wave at their limit.
    urban_block_length: tuple[float, float] = (160.0, 400.0)  # m between signals
    urban_approach_length: tuple[float, float] = (120.0, 400.0)  # m
    urban_green: tuple[float, float] = (20.0, 45.0)  # s
    urban_coordination: float = 0.5  # share of episodes

    @classmethod
    def from_dict(cls, values: dict | None) -> Realism:
        """From a config mapping (lists for ranges); unknown keys are errors."""
        values = dict(values or {})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f"realism: unknown keys {unknown}; have {sorted(names)}")
        realism = cls(**{k: _typed(v) for k, v in values.items()})
        realism.check()
        return realism

    def check(self) -> None:
        if self.car_following not in CAR_FOLLOWING_MODELS:
            raise ValueError(
                f"realism.car_following={self.car_following!r}: must be one of "
                f"{', '.join(CAR_FOLLOWING_MODELS)}"
            )
        if self.congested_share > 1:
            raise ValueError(f"realism.congested_share={self.congested_share}: must be in [0, 1]")
        if self.congested_share > 0 and not self.congested_density[0] > 0:
            raise ValueError(
                f"realism.congested_density={list(self.congested_density)}: must be above 0 "
                "where congested_share is"
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, str):
                continue
            pair = value if isinstance(value, tuple) else (value, value)
            if len(pair) != 2 or not all(np.isfinite(pair)) or min(pair) < 0 or pair[0] > pair[1]:
                raise ValueError(
                    f"realism.{f.name}={list(pair) if isinstance(value, tuple) else value}: "
                    "must be a number >= 0, or a range [low, high] with 0 <= low <= high"
                )

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass(frozen=True)
class MeasurementNoise:
    """One episode's tracker: the heading bias it gives every track, and the ranges of the
    jitter each track gets."""

    heading_bias: float = 0.0
    position_jitter: tuple[float, float] = (0.0, 0.0)
    heading_jitter: tuple[float, float] = (0.0, 0.0)
    # m, by lane index: how far the map's centre line of that lane lies left of the lane's
    # true centre, so that lane_offset, measured from the map's line, reads this much less.
    map_offset: tuple[float, ...] = ()

    @property
    def silent(self) -> bool:
        jitter = max(self.position_jitter + self.heading_jitter)
        return self.heading_bias == 0 and jitter == 0 and not any(self.map_offset)

    def apply(self, rows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One track's rows (frames, FRAME_FEATURES) as the tracker would record them."""
        if self.silent:
            return rows
        out = rows.copy()
        n = len(rows)
        sigma_p = _log_uniform(rng, self.position_jitter)
        sigma_h = _log_uniform(rng, self.heading_jitter)
        along, across = rng.normal(0.0, sigma_p, (2, n))
        lane_direction = rows[:, _FIELDS.index("yaw")] - rows[:, _FIELDS.index("heading")]
        cos, sin = np.cos(lane_direction), np.sin(lane_direction)
        out[:, _FIELDS.index("s")] += along
        out[:, _FIELDS.index("d")] += across
        out[:, _FIELDS.index("lane_offset")] += across
        if self.map_offset:
            lanes = rows[:, _FIELDS.index("lane_index")].astype(int)
            lane = np.clip(lanes, 0, len(self.map_offset) - 1)
            out[:, _FIELDS.index("lane_offset")] -= np.asarray(self.map_offset)[lane]
        out[:, _FIELDS.index("x")] += along * cos - across * sin
        out[:, _FIELDS.index("y")] += along * sin + across * cos
        turn = self.heading_bias + rng.normal(0.0, sigma_h, n)
        out[:, _FIELDS.index("heading")] += turn
        out[:, _FIELDS.index("yaw")] += turn
        return out


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    low, high = bounds
    if high <= 0:
        return 0.0
    low = max(low, high * 1e-3)
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


MAPPED_LANES = 8  # lane indices with a map offset of their own; wider roads share the last


def episode_noise(realism: Realism, rng: np.random.Generator) -> MeasurementNoise:
    bias = float(rng.uniform(-realism.heading_bias, realism.heading_bias))
    spread = realism.map_offset
    # Drawn only when on, so that an episode without it keeps its other draws.
    offsets = rng.uniform(-spread, spread, MAPPED_LANES).tolist() if spread > 0 else []
    return MeasurementNoise(
        heading_bias=bias,
        position_jitter=realism.position_jitter,
        heading_jitter=realism.heading_jitter,
        map_offset=tuple(offsets),
    )


def _typed(value):
    """A config value as :class:`Realism` holds it: a range as a tuple of floats, a name
    (``car_following``) as it is, a number as a float."""
    if isinstance(value, list | tuple):
        return tuple(float(x) for x in value)
    return value if isinstance(value, str) else float(value)
