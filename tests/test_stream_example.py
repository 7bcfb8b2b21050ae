"""The streaming example workflow: the ego spawns where it can drive the whole road, a
handover (the ego leaving the map) is announced on the vehicle stream and the control port
forgets the old ego's controls, and the shipped lane keeper drives 120 s through it all."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import time

import pytest

from examples.lane_keeping_client import Drive, EgoFollower, LaneKeeper, drive
from maya_mj.io.client import ControlClient, Subscriber
from maya_mj.io.streams import StreamConfig, Streams, vehicles_message
from maya_mj.sim import SimConfig, Simulation
from maya_mj.world.highway import HighwayConfig, build_highway
from maya_mj.world.lanes import LaneKind
from maya_mj.world.urban import UrbanConfig, build_urban


def wait_for(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


@pytest.mark.parametrize("seed", range(6))
def test_the_ego_spawns_at_the_start_of_the_carriageway(seed):
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=seed))
    ego = sim.ego
    assert ego.lane.kind == LaneKind.DRIVING and not ego.lane.predecessors
    assert ego.s == 15.0 and not ego.exiting, "the whole road ahead, and no exit planned"


def test_the_ego_spawns_in_town_on_a_street_whose_routes_go_on():
    sim = Simulation(build_urban(UrbanConfig()), SimConfig(seed=1))
    assert sim.ego.lane.kind == LaneKind.DRIVING
    assert math.isinf(sim.road_ahead[sim.ego.lane.id])


def _step(sim, streams, seconds: float, until=None) -> None:
    """Step with the streams, as the runner does, for ``seconds`` or until ``until()``."""
    for _ in sim.steps(seconds, streams.before_step):
        streams.after_step()
        if until is not None and until():
            return
    assert until is None, f"not within {seconds} s"


def test_a_handover_is_announced_and_the_port_forgets_the_old_egos_controls():
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=4))
    lane = sim.map.lanes["east_1"]
    x, y = lane.position(lane.length - 30.0)
    sim.place_ego(float(x), float(y), float(lane.heading_at(lane.length - 30.0)))
    streams = Streams(
        sim, StreamConfig(log_port="tcp://127.0.0.1:0", control_port="tcp://127.0.0.1:0")
    )
    old, record = sim.ego, Drive()
    follower = EgoFollower(record)
    try:
        with (
            Subscriber(streams.urls["vehicles"]) as client,
            ControlClient(streams.urls["control"]) as control,
        ):
            assert wait_for(lambda: streams.publishers["vehicles"].stats.clients == 1)
            control.send(throttle=0.4, handbrake=0.02, signal_left=True, ego=old.uid)
            assert wait_for(lambda: streams.controls_received == 1)
            _step(sim, streams, 20.0, lambda: sim.ego is not old)
            assert old.driven_from_outside, "the port drove the old ego to the end"
            assert sim.ego_controls is None, "the old ego's controls are forgotten"
            meta = vehicles_message(sim, streams.ego).meta
            assert meta["ego_handovers"] == 1 and meta["ego_previous"] == old.uid
            assert meta["ego_left"] == "end_of_road" and meta["ego_left_at"] == sim.time
            # The client reads the frames in turn: the old ego, then the announcement (in
            # the next frame due, within one readout).
            _step(sim, streams, 0.2)
            while not follower.follow(client.receive(timeout=2.0).meta):
                pass
            assert record.egos[0] == old.uid and record.handovers[0]["previous"] == old.uid
            _step(sim, streams, 2.0, lambda: sim.ego is not None)
            new = sim.ego
            assert new.uid != old.uid, "a new ego at the next respawn"
            assert new.lane.kind == LaneKind.DRIVING and not new.lane.predecessors
            assert new.s < 15.0 and not new.exiting, "at the start of the carriageway"
            assert sim.ego_controls is None and not new.driven_from_outside
            slot = new.slot
            assert sim.fleet.handbrake[slot] == 0.0 and not sim.fleet.signal_left[slot], (
                "the old ego's hand brake and signal are not the new one's"
            )
            # An answer to a frame of the old ego, arriving after the change: dropped.
            control.send(throttle=1.0, ego=old.uid)
            assert wait_for(lambda: streams.controls_received == 2)
            _step(sim, streams, 0.05, lambda: True)
            assert not new.driven_from_outside and streams.controls_stale == 1
            control.send(throttle=0.0, brake=1.0, ego=new.uid)
            assert wait_for(lambda: streams.controls_received == 3)
            _step(sim, streams, 0.05, lambda: True)
            assert new.driven_from_outside, "a control message for the new ego drives it"
            while new.uid not in record.egos:
                follower.follow(client.receive(timeout=2.0).meta)
    finally:
        streams.close()
    assert record.unannounced == 0 and len(record.handovers) == 1


def test_an_unannounced_ego_change_is_counted_by_the_client():
    record = Drive()
    follower = EgoFollower(record)
    base = {"time": 0.0, "ego_handovers": 0}
    assert not follower.follow({**base, "ego": 3})
    assert not follower.follow({**base, "ego": 4})  # a server that does not announce
    assert record.unannounced == 1
    assert follower.follow({**base, "ego": None, "ego_handovers": 1, "ego_left": "off_road"})
    assert not follower.follow({**base, "ego": 9, "ego_handovers": 1})
    assert record.unannounced == 1 and record.egos == [3, 4, 9]


REALTIME_FACTOR = 4  # 120 simulated seconds in 30 s; the client answers in milliseconds
CURVE_AMPLITUDE = 30.0  # m: a road that bends, so that keeping the lane takes steering


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _drive_when_up(
    sim: subprocess.Popen, vehicles: str, control: str, timeout: float = 120.0
) -> Drive:
    """The example's drive(), connecting as soon as the simulator's ports listen."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return drive(vehicles, control, keeper=LaneKeeper())
        except ConnectionRefusedError:
            if sim.poll() is not None:
                pytest.fail(f"the simulator ended before it listened: {sim.stderr.read()}")
            if time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def _example_run(seconds: float, seed: int) -> tuple[Drive, dict]:
    """``python -m maya_mj`` with the vehicle stream and the control port, and the example
    client on them, as docs/STREAMS.md runs them: paced to the wall clock, here at
    ``REALTIME_FACTOR`` times its speed (unpaced, the simulator runs ahead of any client,
    whose stale frames the drop policy throws away)."""
    vehicles, control = (f"tcp://127.0.0.1:{_free_port()}" for _ in range(2))
    command = [
        sys.executable, "-m", "maya_mj", "scene=highway", f"duration={seconds}",
        f"seed={seed}", "nographics=true", "progress=false",
        f"curve_amplitude={CURVE_AMPLITUDE}",
        f"log_port={vehicles}", f"control_port={control}",
        "realtime=true", f"realtime_factor={REALTIME_FACTOR}",
    ]  # fmt: skip
    sim = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        record = _drive_when_up(sim, vehicles, control)
        out, err = sim.communicate(timeout=300)
    finally:
        sim.kill()
    assert sim.returncode == 0, err
    return record, json.loads(out.strip().splitlines()[-1])


def _check_the_drive(record: Drive, summary: dict, seconds: float) -> None:
    assert record.first_time < 2.0 and record.last_time > seconds - 0.5, "to the run's end"
    missed = round((record.last_time - record.first_time) / 0.2) + 1 - record.readouts
    assert missed == 0, "paced, the client answers every frame"
    control = summary["streams"]["control"]
    assert control["received"] == record.readouts and control["rejected"] == 0
    assert record.unannounced == 0, "every change of ego was announced"
    assert len(record.egos) == len(record.handovers) + 1
    assert all(h["reason"] == "end_of_road" for h in record.handovers)
    # Each ego keeps the lane it started on, near its centre line.
    assert all(len(lanes) == 1 for lanes in record.lanes.values()), record.lanes
    assert 0.01 < record.worst_offset < 1.0, "steered through the bends, near the centre"


def test_the_example_client_drives_through_a_handover():
    """The default run's share: 60 s, one handover (the full 120 s is the slow test)."""
    record, summary = _example_run(60.0, seed=3)
    _check_the_drive(record, summary, 60.0)
    assert len(record.handovers) == 1


@pytest.mark.slow
def test_the_example_client_drives_120_s_through_the_handovers():
    record, summary = _example_run(120.0, seed=3)
    _check_the_drive(record, summary, 120.0)
    # 1000 m of road at 22 m/s: about 45 s an ego, from the start of the carriageway.
    assert len(record.handovers) == 2
