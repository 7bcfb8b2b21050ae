"""Driver profiles: who is at the wheel, sampled per vehicle from a seeded generator."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

CAR_FOLLOWING_MODELS = ("idm", "iidm")


@dataclass(frozen=True)
class DriverProfile:
    """Parameters of the car-following (IDM) and lane-change (MOBIL) models for one driver.

    ``aggressiveness`` in [0, 1] scales toward shorter headways, harder acceleration and
    quicker lane changes; ``politeness`` is MOBIL's weight on the other drivers' loss.
    """

    speed_factor: float  # desired speed over the speed limit
    aggressiveness: float
    politeness: float
    time_headway: float  # s
    min_gap: float  # m at standstill
    comfort_accel: float  # m/s²
    comfort_decel: float  # m/s², positive
    lane_change_threshold: float  # m/s² of advantage that makes a change worth it
    lane_change_duration: float  # s, the nominal duration before kinematic limits
    gap_acceptance: float  # s of oncoming time gap needed for an unprotected left turn
    lateral_wander: float = 0.0  # m, std of the driver's drift off the lane's centre
    # m, the line the driver holds, off the lane's centre (left positive): drivers keep to
    # one side of their lane, and the drift wanders about that line, not the centre.
    lane_position: float = 0.0
    # Car following by the improved IDM (IIDM), which holds the time headway up to the
    # desired speed, not plain IDM (:func:`maya_mj.traffic.kernels.make_traffic_kernels`).
    improved_idm: bool = False

    @cached_property
    def idm_terms(self) -> tuple[float, float, float, float]:
        """``(comfort_accel, comfort_decel, time_headway, min_gap)``: IDM's parameters in the
        traffic kernels' order (:mod:`maya_mj.traffic.kernels`), read once a driver."""
        return self.comfort_accel, self.comfort_decel, self.time_headway, self.min_gap

    @cached_property
    def planner_terms(self) -> tuple[float, ...]:
        """What the compiled planner reads of a driver, in its columns' order
        (:mod:`maya_mj.traffic.planner.plan`): the speed factor, the comfortable braking,
        the accepted gap at a junction, the drift's spread and line, then :attr:`idm_terms`
        and whether the IIDM is the car following."""
        return (
            self.speed_factor, self.comfort_decel, self.gap_acceptance, self.lateral_wander,
            self.lane_position, *self.idm_terms, float(self.improved_idm),
        )  # fmt: skip


@dataclass
class DriverConfig:
    speed_factor: tuple[float, float] = (0.85, 1.1)
    time_headway: tuple[float, float] = (1.2, 2.0)  # at aggressiveness 1 and 0
    politeness: tuple[float, float] = (0.1, 0.6)
    lane_change_duration: tuple[float, float] = (3.5, 5.5)  # at aggressiveness 1 and 0
    lateral_wander: tuple[float, float] = (0.0, 0.0)  # m, uniform per driver
    lane_position: float = 0.0  # m, std of the drivers' lines about the centre (normal)
    # "idm" (the paper's drivers) or "iidm", the improved IDM (Treiber and Kesting), whose
    # followers close up to their time headway near their desired speed, as real ones do.
    car_following: str = "idm"

    def __post_init__(self) -> None:
        if self.car_following not in CAR_FOLLOWING_MODELS:
            raise ValueError(
                f"drivers.car_following: {self.car_following!r} is not one of "
                f"{', '.join(CAR_FOLLOWING_MODELS)}"
            )

    @property
    def improved_idm(self) -> bool:
        """Whether the drivers follow by the IIDM."""
        return self.car_following == "iidm"


def sample_driver(rng: np.random.Generator, cfg: DriverConfig | None = None) -> DriverProfile:
    cfg = cfg or DriverConfig()
    a = float(rng.beta(2.0, 2.0))
    speed_draw = rng.random()
    politeness = float(rng.uniform(*cfg.politeness))
    # Drawn only when wander is on, so that the plain presets' drivers stay as they were.
    wander = float(rng.uniform(*cfg.lateral_wander)) if max(cfg.lateral_wander) > 0 else 0.0
    line = float(rng.normal(0.0, cfg.lane_position)) if cfg.lane_position > 0 else 0.0
    return DriverProfile(
        **{k: float(v) for k, v in profile_from_draws(a, speed_draw, politeness, cfg).items()},
        lateral_wander=wander,
        lane_position=line,
        improved_idm=cfg.improved_idm,
    )


def profile_from_draws(aggressiveness, speed_draw, politeness, cfg: DriverConfig) -> dict:
    """A driver's fields from their draws (an aggressiveness from Beta(2, 2), a uniform
    draw for the speed factor, and a politeness), as plain arithmetic: the same formulas
    serve numpy scalars here and JAX arrays in :mod:`maya_mj.backends.mjx`."""
    a = aggressiveness
    lo, hi = cfg.speed_factor
    fast, slow = cfg.time_headway
    quick, calm = cfg.lane_change_duration
    return {
        "speed_factor": lo + (hi - lo) * (0.5 * a + 0.5 * speed_draw),
        "aggressiveness": a,
        "politeness": politeness,
        "time_headway": slow + (fast - slow) * a,
        "min_gap": 2.5 - a,
        "comfort_accel": 1.2 + 1.0 * a,
        "comfort_decel": 2.0 + 1.0 * a,
        "lane_change_threshold": 0.4 - 0.25 * a,
        "lane_change_duration": calm + (quick - calm) * a,
        "gap_acceptance": 8.0 - 2.0 * a,
    }
