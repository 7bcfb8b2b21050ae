"""The dataset schema (DESIGN.md): one SequenceExample per vehicle window.

Context: who and where the window comes from. Feature lists: one value per frame. Floats
are stored as TensorFlow's FloatList (float32); flags, indices and the intent as Int64List.
"""

from __future__ import annotations

SCHEMA_VERSION = 2
# Frame features each version added; a reader fills them with zeros in older datasets and
# lists them as absent, so that a model cannot be trained on them by mistake.
ADDED_FRAME_FEATURES: dict[int, tuple[str, ...]] = {2: ("lane_offset",)}
READABLE_VERSIONS = (1, 2)

# name -> "bytes" | "float" | "int64"
CONTEXT_FEATURES: dict[str, str] = {
    "dataset": "bytes",
    "scene": "bytes",
    "seed": "int64",
    "episode": "int64",
    "vehicle_id": "int64",
    "vehicle_type": "bytes",
    "start_frame": "int64",
    "rate_hz": "float",
    "lane_width": "float",
}

FRAME_FEATURES: dict[str, str] = {
    "s": "float",  # m along the road's reference line (continuous along the route)
    "d": "float",  # m across it, positive to the left
    "heading": "float",  # rad relative to the road's tangent, positive to the left
    "x": "float",  # world, m
    "y": "float",
    "yaw": "float",  # rad
    "speed": "float",  # m/s
    "accel": "float",  # m/s², along the heading
    "steer": "float",  # rad at the road wheels (bicycle model)
    "throttle": "float",
    "brake": "float",
    "handbrake": "float",
    "signal_left": "int64",
    "signal_right": "int64",
    "lane_index": "int64",  # the lane the vehicle's centre is in: 0 the rightmost
    "lane_offset": "float",  # m from that lane's centre line, positive to the left
    "skid": "int64",
    "intent": "int64",  # 0-6, see maya_mj.traffic.intents
}

INTENT_NAMES = (
    "lane_keep",
    "change_lane_right",
    "change_lane_left",
    "decelerate",
    "accelerate",
    "car_follow",
    "stop",
)


def missing_in(version: int) -> tuple[str, ...]:
    """The frame features that datasets of schema ``version`` do not hold."""
    return tuple(name for v, names in ADDED_FRAME_FEATURES.items() if v > version for name in names)
