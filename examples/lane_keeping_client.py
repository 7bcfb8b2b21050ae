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

The ego is whichever vehicle holds the ego slot. On a finite road it reaches the map's end
(the highway's 1000 m take some 45 s at 22 m/s) and another vehicle takes the slot: a
handover, which each frame announces (``meta.ego_handovers`` counts them; ``ego_previous``
and ``ego_left`` say who left and why; ``meta.ego`` is None until the new ego comes). This
client logs each one and drives the new ego (``--stop-at-handover``: it stops there
instead). A change of ``meta.ego`` that no handover announced is logged as an error and
counted in what :func:`drive` returns.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass, field

import numpy as np

from maya_mj.io.client import ControlClient, Subscriber
from maya_mj.io.protocol import Message

log = logging.getLogger("lane_keeping_client")
COAST = {"steering": 0.0, "throttle": 0.0, "brake": 0.0}  # the answer to a frame without ego


@dataclass
class LaneKeeper:
    target_speed: float = 22.0  # m/s
    preview_time: float = 1.0  # s ahead where the arc meets the centre line
    min_preview: float = 8.0  # m
    wheelbase: float = 2.85  # m, the car's (maya_mj/conf/vehicle/car.yaml)
    max_steer: float = 0.61  # rad at the road wheels for steering = 1
    speed_gain: float = 0.1  # pedal per m/s of speed error

    def controls(self, message: Message) -> dict:
        """The ego's controls for one vehicle-stream message that has an ego in it."""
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


@dataclass
class Drive:
    """What one drive saw: the frames answered, the egos driven and the handovers."""

    readouts: int = 0
    first_time: float | None = None  # s, the simulation time of the first frame answered
    last_time: float | None = None  # and of the last
    egos: list[int] = field(default_factory=list)  # uids, in the order driven
    handovers: list[dict] = field(default_factory=list)  # as meta announced each one
    unannounced: int = 0  # changes of meta.ego with no handover announced: a broken stream
    stopped_at_handover: bool = False
    lanes: dict[int, list[str]] = field(default_factory=dict)  # each ego's lanes, in turn
    worst_offset: float = 0.0  # m, the largest |lane_offset| of an ego this client drove

    def note(self, message: Message) -> None:
        """Keep the lane and the offset of the ego in this frame (one it drives)."""
        a = message.arrays
        ego = int(np.flatnonzero(a["uid"] == message.meta["ego"])[0])
        lanes = self.lanes.setdefault(int(a["uid"][ego]), [])
        lane = message.meta["lane_ids"][ego]
        if not lanes or lanes[-1] != lane:
            lanes.append(lane)
        self.worst_offset = max(self.worst_offset, abs(float(a["lane_offset"][ego])))


class EgoFollower:
    """Tells, frame by frame, whether the ego is still the one being driven, and when the
    stream announced that it changed hands."""

    def __init__(self, record: Drive) -> None:
        self.record = record
        self.ego: int | None = None
        self.handovers: int | None = None  # meta.ego_handovers at the last frame

    def follow(self, meta: dict) -> bool:
        """Take one frame's meta; True if a handover came with it (logged, recorded)."""
        count, ego = meta.get("ego_handovers", 0), meta.get("ego")
        announced = self.handovers is not None and count > self.handovers
        if announced:
            handover = {
                "time": meta["time"],
                "previous": meta.get("ego_previous"),
                "reason": meta.get("ego_left"),
                "left_at": meta.get("ego_left_at"),
                "count": count,
                # More than 1 where the drop policy took the frames between: an ego that
                # came and went unseen.
                "handovers": count - self.handovers,
            }
            self.record.handovers.append(handover)
            log.info(
                "t=%.1f s: handover %d: ego %s left (%s)",
                meta["time"],
                count,
                handover["previous"],
                handover["reason"],
            )
        elif ego is not None and self.ego is not None and ego != self.ego:
            self.record.unannounced += 1
            log.error(
                "t=%.1f s: the ego changed from %s to %s unannounced", meta["time"], self.ego, ego
            )
        if ego is not None and ego != self.ego:
            self.record.egos.append(ego)
            log.info("t=%.1f s: driving ego %s", meta["time"], ego)
        self.ego = ego if ego is not None or announced else self.ego
        self.handovers = count
        return announced


def drive(
    vehicles_url: str,
    control_url: str,
    readouts: int | None = None,
    keeper: LaneKeeper | None = None,
    stop_at_handover: bool = False,
) -> Drive:
    """Drive until the stream ends (or for ``readouts`` messages), following handovers;
    ``stop_at_handover``: end at the first one instead. Every frame is answered, so that
    a lockstep server (``maya_mj.io.lockstep``) never waits, and every answer names the
    ego it is for (``ego``), so that the port never applies it to another: a frame
    without an ego gets no pedals, addressed to the ego that left."""
    keeper = keeper or LaneKeeper()
    record = Drive()
    follower = EgoFollower(record)
    with Subscriber(vehicles_url) as vehicles, ControlClient(control_url) as control:
        while readouts is None or record.readouts < readouts:
            try:
                message = vehicles.receive()
            except (ConnectionError, TimeoutError):
                break
            if follower.follow(message.meta) and stop_at_handover:
                log.info("stopping at the handover, as asked (--stop-at-handover)")
                record.stopped_at_handover = True
                break
            meta = message.meta
            if meta.get("ego") is None:
                # Addressed to the ego that left: the port drops it, and it can never
                # reach the next one.
                answer = {**COAST, "ego": meta.get("ego_previous")}
            else:
                if record.readouts:  # the first frame's ego was still its planner's
                    record.note(message)
                answer = {**keeper.controls(message), "ego": meta["ego"]}
            try:
                control.send(**answer)
            except (ConnectionError, TimeoutError):  # the simulator ended
                break
            record.readouts += 1
            record.last_time = message.meta["time"]
            if record.first_time is None:
                record.first_time = record.last_time
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", default="tcp://127.0.0.1:5555")
    parser.add_argument("--control", default="tcp://127.0.0.1:5556")
    parser.add_argument(
        "--stop-at-handover",
        action="store_true",
        help="stop when the ego leaves the map instead of driving the next one",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        record = drive(args.vehicles, args.control, stop_at_handover=args.stop_at_handover)
    except ConnectionRefusedError:
        raise SystemExit(
            f"error: nothing listens at {args.vehicles} or {args.control}: start the "
            "simulator first (docs/STREAMS.md)"
        ) from None
    print(
        f"drove for {record.readouts} readouts: egos {record.egos}, "
        f"{len(record.handovers)} handovers, {record.unannounced} unannounced ego changes"
    )


if __name__ == "__main__":
    main()
