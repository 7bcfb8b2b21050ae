"""Car following (the Intelligent Driver Model) and lane-change incentive (MOBIL).

Treiber, Hennecke and Helbing, "Congested traffic states in empirical observations and
microscopic simulations", Phys. Rev. E 62 (2000); Kesting, Treiber and Helbing, "General
lane-changing model MOBIL for car-following models", TRR 1999 (2007).
"""

from __future__ import annotations

import math

from maya_mj.traffic.drivers import DriverProfile

FREE_ROAD_GAP = math.inf


def idm_acceleration(
    driver: DriverProfile,
    speed: float,
    desired_speed: float,
    gap: float = FREE_ROAD_GAP,
    leader_speed: float = 0.0,
) -> float:
    """IDM acceleration for ``speed`` toward ``desired_speed`` behind a leader ``gap`` m ahead
    (bumper to bumper) moving at ``leader_speed``."""
    a, b = driver.comfort_accel, driver.comfort_decel
    free = 1.0 - (max(speed, 0.0) / max(desired_speed, 0.1)) ** 4
    if desired_speed < speed:
        # Above the desired speed (a lower limit ahead): brake comfortably, not at -inf.
        free = max(free, -b / a)
    if not math.isfinite(gap):
        return a * free
    dv = speed - leader_speed
    wanted = driver.min_gap + max(
        0.0, speed * driver.time_headway + speed * dv / (2 * math.sqrt(a * b))
    )
    return a * (free - (wanted / max(gap, 0.1)) ** 2)


def interaction_share(
    driver: DriverProfile, speed: float, gap: float, leader_speed: float
) -> float:
    """How much of IDM's braking term the leader causes, 0 (free road) to 1 and beyond: the
    planner's test for "car follow"."""
    if not math.isfinite(gap):
        return 0.0
    a, b = driver.comfort_accel, driver.comfort_decel
    dv = speed - leader_speed
    wanted = driver.min_gap + max(
        0.0, speed * driver.time_headway + speed * dv / (2 * math.sqrt(a * b))
    )
    return (wanted / max(gap, 0.1)) ** 2
