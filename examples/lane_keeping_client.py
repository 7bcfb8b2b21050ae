"""An outside planner that closes the loop through the streams: it keeps the ego vehicle in
the middle of its lane at a steady speed.

    python -m maya_mj scene=highway duration=120 realtime=true \\
        log_port=tcp://127.0.0.1:5555 control_port=tcp://127.0.0.1:5556
    python examples/lane_keeping_client.py --vehicles tcp://127.0.0.1:5555 \\
        --control tcp://127.0.0.1:5556

Each readout of the vehicle stream gives the ego's offset from its lane's centre line, its
heading against the road and its speed. Pure pursuit steers: the offset that the vehicle
would have a preview distance ahead is turned into the curvature of the arc that meets
the centre line there. A proportional law on the speed error works the pedals.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from maya_mj.io.client import ControlClient, Subscriber
from maya_mj.io.protocol import Message


@dataclass
class LaneKeeper:
    target_speed: float = 22.0  # m/s
    preview_time: float = 1.0  # s ahead where the arc meets the centre line
    min_preview: float = 8.0  # m
    wheelbase: float = 2.85  # m, the car's (maya_mj/conf/vehicle/car.yaml)
    max_steer: float = 0.61  # rad at the road wheels for steering = 1
    speed_gain: float = 0.1  # pedal per m/s of speed error

    def controls(self, message: Message) -> dict:
        """The ego's controls for one vehicle-stream message."""
        a = message.arrays
        ego = int(np.flatnonzero(a["uid"] == message.meta["ego"])[0])
        speed = float(a["speed"][ego])
        preview = max(self.min_preview, self.preview_time * speed)
        ahead = float(a["lane_offset"][ego]) + preview * np.sin(float(a["heading"][ego]))
        curvature = -2.0 * ahead / (preview * preview)
        steering = np.arctan(self.wheelbase * curvature) / self.max_steer
        effort = self.speed_gain * (self.target_speed - speed)
        return {
            "steering": float(np.clip(steering, -1.0, 1.0)),
            "throttle": float(np.clip(effort, 0.0, 1.0)),
            "brake": float(np.clip(-effort, 0.0, 1.0)),
        }


def drive(vehicles_url: str, control_url: str, readouts: int | None = None) -> int:
    """Drive until the stream ends (or for ``readouts`` messages); returns the count."""
    keeper = LaneKeeper()
    count = 0
    with Subscriber(vehicles_url) as vehicles, ControlClient(control_url) as control:
        while readouts is None or count < readouts:
            try:
                message = vehicles.receive()
            except (ConnectionError, TimeoutError):
                break
            control.send(**keeper.controls(message))
            count += 1
    return count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", default="tcp://127.0.0.1:5555")
    parser.add_argument("--control", default="tcp://127.0.0.1:5556")
    args = parser.parse_args()
    print(f"drove for {drive(args.vehicles, args.control)} readouts")


if __name__ == "__main__":
    main()
