"""Online prediction in the loop: seer's intents, predicted paths and risk zones, live.

At every readout :class:`OnlinePredictor` feeds each vehicle's frame (the exported model's
features; no signal lights, as in the paper) to a :class:`seer.infer.StreamingPredictor`,
batched over all vehicles. A vehicle's *online intent* is the net's prediction at its
newest frame, which the recurrent net makes from the vehicle's whole window so far; it must
hold for ``confirm`` readouts before it replaces the last one (a debounce against one-frame
flickers). The majority vote over a window labels a stored sequence; in a stream it would
lag by half a window.

From the online intent and the vehicle's kinematics, :func:`predict_path` extends the path
``horizon`` s ahead along the lane (the paper's blue dots): a lane change moves across to
the next lane's centre over a typical duration, acceleration and deceleration take the
class's typical rate, and the vehicle brakes (up to a comfortable limit) for the vehicle
ahead in line with it. The predictor reads only what a perception stack would
(:class:`Perceived`: the vehicles' frames, placed on the map), never the planner's route,
lane or decisions; only the scoring reads the ground truth. Two predicted paths that
claim the same spot of road at the same time (their footprints overlap) raise a
:class:`RiskZone` (the skeleton view's yellow box).

:class:`OnlineMetrics` scores all three as the run goes: lane-change detection latency and
false alarms, the paths' average and final displacement errors, and the warnings'
precision and recall against real near-conflicts (time to collision under 1.5 s), both
counted as events. :class:`StressTraffic` is random traffic where such conflicts happen.

One module a concern: :mod:`~maya_mj.bridge.online.config` (the options),
:mod:`~maya_mj.bridge.online.paths` (perception and the predicted paths),
:mod:`~maya_mj.bridge.online.risk` (risk zones and near-conflicts),
:mod:`~maya_mj.bridge.online.metrics` (the scores), :mod:`~maya_mj.bridge.online.predictor`
(seer in the loop), :mod:`~maya_mj.bridge.online.scenarios` (stress traffic, scripted
conflicts, the evaluation) and :mod:`~maya_mj.bridge.online.cli` (``python -m
maya_mj.bridge.online``).
"""

from maya_mj.bridge.online.cli import main
from maya_mj.bridge.online.config import OnlineConfig
from maya_mj.bridge.online.metrics import WARNING_HORIZONS, OnlineMetrics
from maya_mj.bridge.online.paths import (
    LANE_CHANGES,
    STANDSTILL_GAP,
    Leader,
    Perceived,
    leaders,
    perceive,
    predict_path,
    travel_behind,
)
from maya_mj.bridge.online.predictor import OnlinePredictor, from_config, run
from maya_mj.bridge.online.risk import (
    NEAR_CONFLICT_TTC,
    RiskScore,
    RiskZone,
    near_conflicts,
    risk_zones,
    time_to_collision,
)
from maya_mj.bridge.online.scenarios import (
    SCRIPTS,
    StressTraffic,
    build_scripted,
    evaluate,
    run_episode,
    scripted_warning,
)

__all__ = [
    "LANE_CHANGES",
    "NEAR_CONFLICT_TTC",
    "SCRIPTS",
    "STANDSTILL_GAP",
    "WARNING_HORIZONS",
    "Leader",
    "OnlineConfig",
    "OnlineMetrics",
    "OnlinePredictor",
    "Perceived",
    "RiskScore",
    "RiskZone",
    "StressTraffic",
    "build_scripted",
    "evaluate",
    "from_config",
    "leaders",
    "main",
    "near_conflicts",
    "perceive",
    "predict_path",
    "risk_zones",
    "run",
    "run_episode",
    "scripted_warning",
    "time_to_collision",
    "travel_behind",
]
