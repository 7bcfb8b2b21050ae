"""Streams and the control port: the format round-trips without copies, hostile bytes never
take the server down, slow readers never stall it, the shared-memory ring outlives its
readers, what clients receive is the simulator's state, and controls move the ego."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import re
import signal
import socket
import struct
import time
import uuid

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maya_mj.io.client import (
    ControlClient,
    Controls,
    Subscriber,
    control_message,
    parse_control,
    parse_url,
)
from maya_mj.io.protocol import (
    HEADER,
    LENGTH,
    MAGIC,
    MAX_MESSAGE_BYTES,
    SCHEMA_VERSION,
    Message,
    MessageType,
    ProtocolError,
    decode,
    encode,
)
from maya_mj.io.shm import RingReader, RingWriter
from maya_mj.io.streams import StreamConfig, Streams
from maya_mj.io.tcp import TcpPublisher, TcpReceiver
from maya_mj.sensors.lidar import LidarConfig
from maya_mj.sensors.suite import EgoSensors, SensorConfig
from maya_mj.sim import SimConfig, Simulation
from maya_mj.world.highway import HighwayConfig, build_highway


def body_of(frame: bytes) -> bytes:
    return frame[LENGTH.size :]


def ring_name() -> str:
    return f"maya_test_{uuid.uuid4().hex[:10]}"


# -- the format ----------------------------------------------------------------------------
def test_every_dtype_and_shape_round_trips_as_views():
    arrays = {
        "points": np.random.default_rng(0).normal(size=(7, 3)).astype(np.float32),
        "uid": np.arange(5, dtype=np.int64),
        "flags": np.array([True, False, True]),
        "image": np.zeros((4, 6, 3), np.uint8),
        "empty": np.zeros((0, 3), np.float64),
        "scalar": np.array(2.5),
        "big_endian": np.arange(3, dtype=">i4"),
    }
    body = body_of(encode(Message(MessageType.LIDAR, arrays, {"time": 1.5, "note": "ü"})))
    message = decode(body)
    assert message.type == MessageType.LIDAR and message.meta == {"time": 1.5, "note": "ü"}
    for name, array in arrays.items():
        np.testing.assert_array_equal(message.arrays[name], array)
        assert message.arrays[name].shape == array.shape
    assert np.shares_memory(message.arrays["points"], np.frombuffer(body, np.uint8)), "no copy"
    aligned = np.frombuffer(bytearray(body), np.uint8)  # as a reader's own buffer holds it
    views = decode(aligned).arrays
    assert all(v.ctypes.data % 8 == 0 for v in views.values() if v.size), "8-byte aligned"


def header(magic=MAGIC, version=SCHEMA_VERSION, kind=1, meta=b"{}") -> bytes:
    return HEADER.pack(magic, version, kind, len(meta)) + meta


@pytest.mark.parametrize(
    "body, complaint",
    [
        (b"MAY", "shorter than its header"),
        (header(magic=b"NOPE"), "not a maya_mj frame"),
        (header(version=99), "schema version 99"),
        (header(kind=77), "message type 77"),
        (HEADER.pack(MAGIC, SCHEMA_VERSION, 1, 500) + b"{}", "meta length 500"),
        (header(meta=b"{not json"), "not UTF-8 JSON"),
        (header(meta=b"[1, 2]"), "not a JSON object"),
        (header(meta=b'{"arrays": 3}'), "meta.arrays must be a list"),
        (header(meta=b'{"arrays": [{"name": "x", "dtype": "<f4", "shape": [4]}]}'), "runs past"),
        (header(meta=b'{"arrays": [{"name": "x", "dtype": "O", "shape": [1]}]}'), "dtype 'O'"),
        (header(meta=b'{"arrays": [{"name": "x", "dtype": "<f8", "shape": [-1]}]}'), "shape"),
        (
            header(
                meta=b'{"arrays": [{"name": "x", "dtype": "<f8", "shape": [1099511627776, 2]}]}'
            ),
            "runs past",
        ),
    ],
)
def test_malformed_frames_are_named_errors(body, complaint):
    with pytest.raises(ProtocolError, match=complaint):
        decode(body)


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=512))
def test_random_bytes_decode_or_fail_cleanly(data):
    for candidate in (data, header(meta=data), MAGIC + data):
        with contextlib.suppress(ProtocolError):
            decode(candidate)


# -- TCP -----------------------------------------------------------------------------------
def send_raw(address, payload: bytes, close_early: bool = False) -> None:
    with socket.create_connection(address, timeout=2) as sock:
        sock.sendall(payload)
        if close_early:
            sock.shutdown(socket.SHUT_RDWR)


def wait_for(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def receiver():
    got: list[Message] = []
    server = TcpReceiver(got.append)
    server.got = got
    yield server
    server.close()


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(garbage=st.binary(min_size=1, max_size=300))
def test_receiver_survives_garbage_and_keeps_serving(receiver, garbage):
    before = len(receiver.got)
    send_raw(receiver.address, garbage, close_early=True)
    good = encode(control_message(Controls(throttle=0.5)))
    send_raw(receiver.address, good)
    assert wait_for(lambda: len(receiver.got) > before), "a good client is still served"
    assert receiver.got[-1].meta["throttle"] == 0.5


def test_receiver_drops_oversized_cut_off_and_wrong_version_frames(receiver):
    good = encode(control_message(Controls(steering=0.25)))
    send_raw(receiver.address, LENGTH.pack(MAX_MESSAGE_BYTES + 1) + b"x" * 64)
    send_raw(receiver.address, good[: len(good) // 2], close_early=True)
    body = bytearray(body_of(good))
    struct.pack_into("<H", body, 4, SCHEMA_VERSION + 1)
    send_raw(receiver.address, LENGTH.pack(len(body)) + bytes(body))
    assert wait_for(lambda: receiver.stats.rejected >= 3)
    reasons = " | ".join(receiver.stats.rejections)
    assert "exceeds the cap" in reasons and "mid-frame" in reasons and "schema version" in reasons
    # Two frames in one write, one frame in many small writes: both arrive whole.
    with socket.create_connection(receiver.address) as sock:
        sock.sendall(good + good)
        for k in range(len(good)):
            sock.sendall(good[k : k + 1])
    assert wait_for(lambda: len(receiver.got) == 3)


def test_a_slow_reader_never_stalls_the_publisher():
    publisher = TcpPublisher(queue_frames=4)
    slow = socket.create_connection(publisher.address)  # connects, never reads
    slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    fast = Subscriber(publisher.url)
    assert wait_for(lambda: publisher.stats.clients == 2)
    frame = encode(Message(MessageType.VEHICLES, {"x": np.zeros(50_000)}, {}))
    received = []
    start = time.perf_counter()
    for k in range(200):
        publisher.publish(frame)
        if k % 10 == 0:
            received.append(fast.receive(timeout=5))
    elapsed = time.perf_counter() - start
    assert elapsed < 5.0, "publishing does not wait for anyone"
    assert publisher.stats.dropped > 100, "the slow reader's frames were dropped and counted"
    assert len(received) == 20
    fast.close()
    slow.close()
    publisher.close()


# -- shared memory -------------------------------------------------------------------------
def test_ring_readers_follow_without_copying_and_count_what_they_miss():
    name = ring_name()
    writer = RingWriter(name, slots=4, slot_bytes=1 << 16)
    reader = RingReader(name)
    for k in range(3):
        writer.publish(encode(Message(MessageType.LIDAR, {"k": np.array([k])}, {})))
    for k in range(3):
        message, frame = reader.poll()
        assert message.arrays["k"][0] == k
        assert np.shares_memory(message.arrays["k"], np.frombuffer(frame, np.uint8))
    assert reader.poll() is None
    for k in range(10):  # laps the 4-slot ring
        writer.publish(encode(Message(MessageType.LIDAR, {"k": np.array([k])}, {})))
    message, frame = reader.poll()
    assert message.arrays["k"][0] == 7 and reader.stats.missed == 7
    del message, frame  # views into the ring, before it closes
    reader.close()
    writer.close()


def _die_while_reading(name: str) -> None:
    reader = RingReader(name)
    while True:
        reader.poll()


def test_the_ring_survives_a_reader_that_dies():
    name = ring_name()
    writer = RingWriter(name, slots=8, slot_bytes=1 << 16)
    context = multiprocessing.get_context("spawn")
    victim = context.Process(target=_die_while_reading, args=(name,))
    victim.start()
    for k in range(2000):
        writer.publish(encode(Message(MessageType.LIDAR, {"k": np.array([k])}, {})))
        if k == 500:
            time.sleep(0.5)
            os.kill(victim.pid, signal.SIGKILL)
    victim.join(5)
    assert victim.exitcode == -signal.SIGKILL
    reader = RingReader(name)
    writer.publish(encode(Message(MessageType.LIDAR, {"k": np.array([2000])}, {})))
    message, frame = reader.poll()
    assert message.arrays["k"][0] == 2000
    del message, frame
    reader.close()
    writer.close()


def test_the_shm_control_port_follows_a_client_that_comes_after_another():
    """A new client of the name makes a new ring (the old one is unlinked): the port lets
    go of the one its first client left and reads the next."""
    from maya_mj.io.streams import _ShmControl

    name, got = ring_name(), []
    port = _ShmControl(name, got.append)

    def send(writer: RingWriter, k: int) -> None:
        writer.publish(encode(Message(MessageType.CONTROL, {}, {"k": k})))

    first = RingWriter(name, slots=4, slot_bytes=1 << 12)
    send(first, 1)
    port.poll()
    first.close()
    second = RingWriter(name, slots=4, slot_bytes=1 << 12)
    send(second, 2)
    for _ in range(2):  # the first poll lets go of the old ring, the next reads the new
        port.poll()
    assert [m.meta["k"] for m in got] == [1, 2]
    port.close()
    second.close()


# -- the simulator's streams -----------------------------------------------------------------
@pytest.fixture
def streamed():
    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=2))
    sensors = EgoSensors(
        sim,
        SensorConfig(lidar=LidarConfig(rays=2000, channels=10), camera_width=96, camera_height=64),
    )
    shm = ring_name()
    cfg = StreamConfig(
        log_port="tcp://127.0.0.1:0",
        log_port_lidar=f"shm://{shm}",
        log_port_image="tcp://127.0.0.1:0",
        log_port_hd_map="tcp://127.0.0.1:0",
        control_port="tcp://127.0.0.1:0",
        log_lidar_frequency=20,
        log_image_frequency=20,
    )
    streams = Streams(sim, cfg, sensors)
    yield sim, streams
    streams.close()
    sensors.close()


def test_clients_receive_the_simulators_state(streamed):
    sim, streams = streamed
    urls = streams.urls
    vehicles, images, hd_map = (Subscriber(urls[k]) for k in ("vehicles", "image", "hd_map"))
    assert wait_for(lambda: streams.publishers["vehicles"].stats.clients == 1)
    assert wait_for(lambda: streams.publishers["hd_map"].stats.clients == 1)
    lidar = Subscriber(urls["lidar"])
    sim.step()
    streams.after_step()
    message = vehicles.receive()
    frames = {f.uid: f for f in sim.readout()}
    assert message.meta["time"] == pytest.approx(sim.time)
    assert sorted(message.arrays["uid"].tolist()) == sorted(frames)
    for k, uid in enumerate(message.arrays["uid"]):
        assert message.arrays["x"][k] == frames[uid].x
        assert message.arrays["speed"][k] == pytest.approx(frames[uid].speed, rel=1e-6)
        assert message.arrays["intent"][k] == frames[uid].intent
    scan = lidar.receive()
    expected = streams.sensors.scan()
    np.testing.assert_allclose(scan.arrays["points"], expected.points, atol=1e-5)
    image = images.receive()
    assert image.arrays["dash"].shape == (64, 96, 3) and "vehicles" in image.meta
    snapshot = hd_map.receive()
    assert set(snapshot.meta["traffic_light_states"]) == set(sim.map.traffic_lights)
    assert len(snapshot.meta["lanes"]) == len(sim.map.lanes)
    for client in (vehicles, images, hd_map, lidar):
        client.close()


def test_control_messages_move_the_ego(streamed):
    sim, streams = streamed
    ego = sim.ego
    for _ in range(40):
        sim.step()
    cruising = ego.speed
    assert cruising > 10.0
    with ControlClient(streams.urls["control"]) as control:
        control.send(throttle=0.0, brake=1.0)
        assert wait_for(lambda: streams.controls_received == 1)
        for _ in range(80):
            streams.before_step()
            sim.step()
        assert ego.speed < 1.0, "full brakes from the control port stopped the ego"
        frame = encode(Message(MessageType.CONTROL, {}, {"throttle": 3.0}))
        socket_url = parse_url(streams.urls["control"])
        send_raw((socket_url.host, socket_url.port), frame)
        assert wait_for(lambda: streams.control.stats.rejected == 1)
        assert "control.throttle=3.0 is outside" in streams.control.stats.rejections[-1]
        control.send(throttle=0.6, steering=0.0)
        assert wait_for(lambda: streams.controls_received == 2)
        for _ in range(40):
            streams.before_step()
            sim.step()
        assert ego.speed > 3.0, "throttle from the control port moves it again"


def test_bad_urls_are_named():
    for url in ("tcp://localhost", "udp://x:1", "shm://", "tcp://h:99999"):
        with pytest.raises(ValueError, match="expected"):
            parse_url(url)


def test_the_example_client_keeps_the_ego_in_its_lane():
    import threading

    from examples.lane_keeping_client import drive

    sim = Simulation(build_highway(HighwayConfig()), SimConfig(seed=3))
    lane = sim.map.lanes["east_1"]
    x, y = lane.position(80.0, 1.2)  # off to the left, and turned further left
    sim.place_ego(float(x), float(y), float(lane.heading_at(80.0)) + 0.04)
    cfg = StreamConfig(
        log_port="tcp://127.0.0.1:0", control_port="tcp://127.0.0.1:0", log_frequency=5
    )
    streams = Streams(sim, cfg)
    readouts = 400  # 20 s at 20 Hz
    driver = threading.Thread(
        target=drive, args=(streams.urls["vehicles"], streams.urls["control"], readouts)
    )
    driver.start()
    assert wait_for(lambda: streams.publishers["vehicles"].stats.clients == 1)
    offsets, speeds = [], []
    for k in range(readouts):
        streams.before_step()
        sim.step()
        streams.after_step()
        answered = k + 1
        assert wait_for(lambda n=answered: streams.controls_received >= n, 5.0), "it answers"
        offsets.append(sim.ego.d)
        speeds.append(sim.ego.speed)
    driver.join(5)
    streams.close()
    assert offsets[0] > 1.0
    settled = np.abs(np.array(offsets[100:]))
    assert sim.ego_controls is not None and sim.ego.lane.road == lane.road
    assert settled.max() < 0.5, "the outside driver keeps to the middle of its lane"
    assert abs(np.mean(speeds[200:]) - 22.0) < 2.0


@pytest.mark.parametrize(
    ("ego", "complaint"),
    [(True, "control.ego=True"), (-1, "control.ego=-1"), (2.5, "control.ego=2.5"),
     ("7", "control.ego='7'")],
)  # fmt: skip
def test_a_control_message_names_its_ego_by_uid_or_not_at_all(ego, complaint):
    assert parse_control(control_message(Controls(throttle=0.5, ego=7))).ego == 7
    plain = control_message(Controls(throttle=0.5))
    assert "ego" not in plain.meta and parse_control(plain).ego is None
    with pytest.raises(ProtocolError, match=re.escape(complaint)):
        parse_control(Message(MessageType.CONTROL, {}, {"throttle": 0.5, "ego": ego}))
