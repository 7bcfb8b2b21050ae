"""The options of online prediction in the loop."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class OnlineConfig:
    confirm: int = 2  # readouts an intent must hold before it is shown...
    sure: float = 0.9  # ...unless the net gives it at least this probability
    horizon: float = 3.0  # s of predicted path
    step: float = 0.2  # s between the path's points (the readout period)
    risk_margin: float = 0.5  # m added around each footprint in the conflict test
    risk_range: float = 80.0  # m: pairs farther apart are not tested
    # s: a meeting further ahead than this raises no warning. 2.5 s balances precision
    # and recall in stress traffic, a near-conflict warned 1 s ahead (median; docs/RESULTS.md).
    warn_within: float = 2.5
    # m/s²: the hardest a predicted path brakes for the vehicle ahead. A conflict that
    # only harder braking avoids is a risk (a deceleration rate to avoid a crash above
    # 3 m/s², the usual threshold of traffic-conflict studies and MOBIL's safe limit).
    brake: float = 3.0
