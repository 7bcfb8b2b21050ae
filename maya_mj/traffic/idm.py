"""Car following (the Intelligent Driver Model) for one driver: the CPU planner's calls of
:mod:`maya_mj.traffic.kernels`, which the MJX backend maps over its vehicles.

Treiber, Hennecke and Helbing, "Congested traffic states in empirical observations and
microscopic simulations", Phys. Rev. E 62 (2000); Treiber and Kesting, "Traffic Flow
Dynamics" (2013), 11.3.7, for the improved IDM.
"""

from __future__ import annotations

import math

from maya_mj.traffic.drivers import DriverProfile
from maya_mj.traffic.kernels import CPU

FREE_ROAD_GAP = math.inf


def idm_acceleration(
    driver: DriverProfile,
    speed: float,
    desired_speed: float,
    gap: float = FREE_ROAD_GAP,
    leader_speed: float = 0.0,
) -> float:
    """IDM acceleration (the IIDM's, for a driver who follows by it) for ``speed`` toward
    ``desired_speed`` behind a leader ``gap`` m ahead (bumper to bumper) moving at
    ``leader_speed``."""
    return CPU.idm(
        float(speed), float(desired_speed), float(gap), float(leader_speed), *driver.idm_terms,
        float(driver.improved_idm),
    )  # fmt: skip
