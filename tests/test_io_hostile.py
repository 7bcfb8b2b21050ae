"""Hostile clients against the streams and the control port: no message, connection flood,
half-sent frame, failed accept or broken ring takes a server down, and every rejection is
logged with its peer and its reason."""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import os
import socket
import struct
import time
import uuid
from multiprocessing import shared_memory

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_io import send_raw, wait_for

from maya_mj.io.client import ControlClient, Controls, control_message, parse_control
from maya_mj.io.protocol import (
    HEADER,
    LENGTH,
    MAGIC,
    SCHEMA_VERSION,
    Message,
    MessageType,
    ProtocolError,
    decode,
    encode,
)
from maya_mj.io.shm import (
    HEADER_BYTES,
    RING_HEADER,
    RING_MAGIC,
    RING_VERSION,
    RingError,
    RingReader,
    RingWriter,
)
from maya_mj.io.streams import _ShmControl
from maya_mj.io.tcp import TcpPublisher, TcpReceiver


def frame_of(meta_json: bytes, kind: int = MessageType.CONTROL) -> bytes:
    """A frame whose meta is ``meta_json`` as given (padded as the encoder pads it)."""
    meta = meta_json + b" " * (-(HEADER.size + len(meta_json)) % 8)
    body = HEADER.pack(MAGIC, SCHEMA_VERSION, kind, len(meta)) + meta
    return LENGTH.pack(len(body)) + body


def good_frame(**controls) -> bytes:
    return encode(control_message(Controls(**controls)))


@pytest.fixture
def io_log(caplog):
    """The transports' warnings: their logger may keep them from the root's handlers (the
    command line gives it its own, :func:`maya_mj.io.streams.show_transport_warnings`)."""
    logger = logging.getLogger("maya_mj.io")
    logger.addHandler(caplog.handler)
    with caplog.at_level(logging.WARNING, logger="maya_mj.io"):
        yield caplog
    logger.removeHandler(caplog.handler)


HOSTILE = {
    "a dtype that is a list": b'{"arrays":[{"name":"x","dtype":[],"shape":[1]}]}',
    "a 401-digit shape": (b'{"arrays":[{"name":"x","dtype":"<f4","shape":[' + b"9" * 401 + b"]}]}"),
    "a 5,000-digit number": b'{"throttle":' + b"1" * 5000 + b"}",
    "JSON nested 200,000 deep": b'{"a":' + b"[" * 200_000 + b"]" * 200_000 + b"}",
    "a control field that is an object": b'{"throttle":{"x":1}}',
    "a control field that is huge": b'{"throttle":' + b"9" * 400 + b"}",
}


@pytest.mark.parametrize("name", list(HOSTILE))
def test_one_hostile_message_never_stops_the_control_port(name, io_log):
    got: list[Message] = []

    def apply(message: Message) -> None:  # as Streams does: the controls are checked
        parse_control(message)
        got.append(message)

    receiver = TcpReceiver(apply)
    try:
        send_raw(receiver.address, frame_of(HOSTILE[name]))
        assert wait_for(lambda: receiver.stats.rejected == 1), name
        send_raw(receiver.address, good_frame(throttle=0.25))
        assert wait_for(lambda: len(got) == 1), "the next client is still served"
        assert got[0].meta["throttle"] == 0.25
        assert any("dropped client 127.0.0.1:" in r.getMessage() for r in io_log.records)
    finally:
        receiver.close()


@settings(max_examples=300, deadline=None)
@given(
    meta=st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
        lambda inner: (
            st.lists(inner, max_size=4)
            | st.dictionaries(
                st.sampled_from(["arrays", "name", "dtype", "shape", "throttle", "x"]) | st.text(),
                inner,
                max_size=4,
            )
        ),
        max_leaves=20,
    ),
    kind=st.integers(0, 8),
)
def test_structured_junk_decodes_or_is_a_protocol_error(meta, kind):
    """Any JSON in the meta, arrays lists included, of any message type: the decoder and
    the control parser raise ProtocolError or nothing, never anything else."""
    raw = json.dumps({"arrays": meta} if isinstance(meta, list) else meta).encode()
    try:
        message = decode(frame_of(raw, kind)[LENGTH.size :])
    except ProtocolError:
        return
    with contextlib.suppress(ProtocolError):
        parse_control(message)


def test_the_control_port_caps_clients_and_buffered_bytes():
    got: list[Message] = []
    receiver = TcpReceiver(got.append, max_clients=3, max_buffered=40_000)
    try:
        idle = [socket.create_connection(receiver.address) for _ in range(3)]
        assert wait_for(lambda: receiver.stats.clients == 3)
        extra = socket.create_connection(receiver.address, timeout=2)
        assert extra.recv(1) == b"", "a client past the cap is closed"
        extra.close()
        for sock in idle:  # unfinished frames of 30 kB each, 90 kB in all
            sock.sendall(LENGTH.pack(30_000) + b"x" * 29_000)
        assert wait_for(lambda: receiver.stats.rejected >= 1)
        assert any("for all clients" in r for r in receiver.stats.rejections)
        for sock in idle:
            sock.close()
        assert wait_for(lambda: receiver.stats.clients == 0)
        send_raw(receiver.address, good_frame(brake=1.0))
        assert wait_for(lambda: len(got) == 1), "served again once the others left"
        send_raw(receiver.address, LENGTH.pack(1 << 20) + b"x" * 64)  # past max_frame
        assert wait_for(lambda: any("exceeds 65536" in r for r in receiver.stats.rejections))
    finally:
        receiver.close()


def test_a_client_that_never_shows_the_token_loses_its_place():
    receiver = TcpReceiver(lambda m: None, token=1234, max_clients=2, token_wait=0.3)
    url = f"tcp://{receiver.address[0]}:{receiver.address[1]}"
    try:
        idle = [socket.create_connection(receiver.address) for _ in range(2)]
        assert wait_for(lambda: receiver.stats.rejected == 2), "the idle ones are dropped"
        assert "no control token within 0.3 s" in receiver.stats.rejections[-1]
        with ControlClient(url, token="1234") as client:  # a number on the command line
            client.send(throttle=0.5)
            assert wait_for(lambda: receiver.stats.received == 1)
        for sock in idle:
            sock.close()
    finally:
        receiver.close()


def test_a_control_token_is_required_when_set():
    got: list[Message] = []
    receiver = TcpReceiver(got.append, token="s3cret")
    url = f"tcp://{receiver.address[0]}:{receiver.address[1]}"
    try:
        send_raw(receiver.address, good_frame(throttle=0.5))
        assert wait_for(lambda: receiver.stats.rejected == 1)
        assert "lacks the control token" in receiver.stats.rejections[-1]
        with ControlClient(url, token="wrong") as client:
            client.send(throttle=0.5)
            assert wait_for(lambda: receiver.stats.rejected == 2)
        with ControlClient(url, token="s3cret") as client:
            client.send(throttle=0.5)
            client.send(throttle=0.75)
            assert wait_for(lambda: len(got) == 2)
        assert [m.meta["throttle"] for m in got] == [0.5, 0.75]
        assert all("token" not in m.meta for m in got), "the token is not a control"
    finally:
        receiver.close()


class _FlakyServer:
    """A listening socket whose first ``failures`` accepts fail as out of descriptors."""

    def __init__(self, server: socket.socket, failures: int) -> None:
        self._server, self.failures = server, failures

    def accept(self):
        if self.failures > 0:
            self.failures -= 1
            raise OSError(errno.EMFILE, "Too many open files")
        return self._server.accept()

    def __getattr__(self, name):
        return getattr(self._server, name)


def test_both_servers_keep_accepting_after_running_out_of_descriptors():
    got: list[Message] = []
    receiver = TcpReceiver(got.append)
    publisher = TcpPublisher()
    try:
        receiver._server = _FlakyServer(receiver._server, 3)
        publisher._server = _FlakyServer(publisher._server, 3)
        send_raw(receiver.address, good_frame(throttle=0.2))  # waits in the backlog meanwhile
        assert wait_for(lambda: len(got) == 1), "the control port accepts again"
        assert receiver._server.failures == 0
        time.sleep(0.3)  # the accept under way (0.2 s timeout) ends; the next is flaky
        reader = socket.create_connection(publisher.address)
        assert wait_for(lambda: publisher.stats.clients == 1), "the publisher accepts again"
        assert publisher._server.failures == 0
        reader.close()
    finally:
        receiver.close()
        publisher.close()


def test_a_publisher_caps_its_readers():
    publisher = TcpPublisher(max_readers=2)
    try:
        readers = [socket.create_connection(publisher.address) for _ in range(2)]
        assert wait_for(lambda: publisher.stats.clients == 2)
        extra = socket.create_connection(publisher.address, timeout=2)
        assert extra.recv(1) == b"", "a reader past the cap is closed"
        publisher.publish(good_frame())
        for sock in readers:
            sock.settimeout(2)
            assert sock.recv(4), "the readers within the cap are served"
            sock.close()
        extra.close()
    finally:
        publisher.close()


def test_listening_beyond_the_loopback_is_a_warning(io_log):
    receiver = TcpReceiver(lambda m: None, host="0.0.0.0")
    receiver.close()
    assert any("beyond this machine's loopback" in r.getMessage() for r in io_log.records)
    assert any("control_token" in r.getMessage() for r in io_log.records)


@pytest.mark.parametrize(
    ("slots", "slot_bytes", "size", "complaint"),
    [
        (0, 4096, 1 << 16, "make no ring"),
        (4, 8, 1 << 16, "make no ring"),
        (1 << 20, 4096, 1 << 16, "do not fit"),
    ],
)
def test_a_hostile_control_ring_is_refused_on_attach(slots, slot_bytes, size, complaint):
    name = f"maya_test_{uuid.uuid4().hex[:10]}"
    segment = shared_memory.SharedMemory(name=name, create=True, size=size)
    try:
        RING_HEADER.pack_into(segment.buf, 0, RING_MAGIC, RING_VERSION, slots, slot_bytes, 5)
        with pytest.raises(RingError, match=complaint):
            RingReader(name)
        control = _ShmControl(name, lambda m: None)
        control.poll()  # the simulator's side: refused, not a crash
        assert control.reader is None
    finally:
        segment.close()
        segment.unlink()


def test_a_frame_longer_than_its_slot_is_a_protocol_error():
    name = f"maya_test_{uuid.uuid4().hex[:10]}"
    writer = RingWriter(name, slots=4, slot_bytes=4096)
    try:
        reader = RingReader(name)
        writer.publish(good_frame())
        struct.pack_into("<I", writer._buf, HEADER_BYTES + 8, 1 << 30)  # its length field
        with pytest.raises(ProtocolError, match="bytes long"):
            reader.poll()
        reader.close()
    finally:
        writer.close()


def test_the_command_line_shows_the_transports_warnings_under_hydras_logging():
    """Hydra's logging config (disabled: ``disable_existing_loggers`` and the root at ERROR)
    switched off the transports' loggers, made at import: a refused control frame or a port
    open beyond the loopback printed nothing, though STREAMS.md promises a warning."""
    import subprocess
    import sys

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    run = subprocess.run(
        [sys.executable, "-m", "maya_mj", "duration=0.5", f"control_port=tcp://0.0.0.0:{port}"],
        capture_output=True, text=True, timeout=300, env={**os.environ, "MUJOCO_GL": "egl"},
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "beyond this machine's loopback" in run.stderr


def test_a_slow_reader_that_asks_for_the_latest_frame_gets_a_recent_one():
    """A reader slower than the stream, reading in order, gets frames ever older: the
    connection's buffers hold some whatever the publisher's queue drops (before the
    publisher kept its send buffer to two frames they held hundreds, seconds of them).
    ``receive_latest`` skips to the newest that has arrived."""
    from maya_mj.io.client import Subscriber

    publisher = TcpPublisher()
    try:
        with Subscriber(publisher.url) as reader:
            assert wait_for(lambda: publisher.stats.clients == 1)
            newest = 0
            for k in range(600):  # 4 kB frames at 200 Hz for 3 s, read at 20 Hz
                message = Message(MessageType.VEHICLES, meta={"k": k, "pad": "x" * 4000})
                publisher.publish(encode(message))
                if k % 10 == 9:
                    newest = reader.receive_latest(timeout=5.0).meta["k"]
                time.sleep(0.005)
            assert newest > 600 - 60, f"read frame {newest} of 600: the stream fell behind"
            assert reader.skipped > 300, reader.skipped
    finally:
        publisher.close()


def test_a_ring_of_another_live_writer_or_program_is_not_taken_over():
    """A second simulator on the same shm:// name unlinked the first one's ring (its readers
    lost it) and any other program's segment of that name went too."""
    name = f"maya_test_{uuid.uuid4().hex[:8]}"
    other = shared_memory.SharedMemory(name=f"{name}_other", create=True, size=4096)
    try:
        with pytest.raises(RingError, match="not a maya_mj ring holds the name"):
            RingWriter(f"{name}_other", slots=2, slot_bytes=4096)
        assert bytes(other.buf[:4]) == b"\0\0\0\0"  # left as it was
    finally:
        other.close()
        other.unlink()
    first = RingWriter(name, slots=2, slot_bytes=4096)
    try:
        import subprocess
        import sys

        code = (
            "from maya_mj.io.shm import RingWriter, RingError\n"
            f"try:\n    RingWriter({name!r}, slots=2, slot_bytes=4096)\n"
            "except RingError as e:\n    print(e)\n"
        )
        second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert f"process {os.getpid()} writes this ring" in second.stdout, second
    finally:
        first.close()
    again = RingWriter(name, slots=2, slot_bytes=4096)  # a closed ring's name is free
    again.close()


def test_two_ports_on_one_endpoint_are_refused():
    from maya_mj.io.streams import StreamConfig

    with pytest.raises(ValueError, match="control_port=shm://same: log_port_lidar is there"):
        StreamConfig(log_port_lidar="shm://same", control_port="shm://same")
    with pytest.raises(ValueError, match="log_port_image=tcp://127.0.0.1:5557: log_port is"):
        StreamConfig(log_port="tcp://127.0.0.1:5557", log_port_image="tcp://127.0.0.1:5557")
    StreamConfig(log_port="tcp://127.0.0.1:0", log_port_image="tcp://127.0.0.1:0")


def test_a_control_token_without_a_tcp_control_port_is_refused():
    from maya_mj.io.streams import StreamConfig

    for port in (None, "shm://ctl"):
        with pytest.raises(ValueError, match="control_token: only a tcp:// control_port"):
            StreamConfig(control_port=port, control_token="secret")


def test_idle_clients_give_their_places_to_a_new_one_on_a_full_control_port(monkeypatch):
    """Without a token idle clients never time out: 16 of them locked the driver out."""
    import maya_mj.io.tcp as tcp

    monkeypatch.setattr(tcp, "IDLE_EVICT", 0.3)
    got: list[Message] = []
    receiver = TcpReceiver(got.append, max_clients=2)
    try:
        idle = [socket.create_connection(receiver.address) for _ in range(2)]
        assert wait_for(lambda: receiver.stats.clients == 2)
        time.sleep(0.5)
        send_raw(receiver.address, good_frame(brake=1.0))  # the driver, late
        assert wait_for(lambda: len(got) == 1), "the new client was served"
        assert any("its place is taken" in r for r in receiver.stats.rejections)
        for sock in idle:
            sock.close()
    finally:
        receiver.close()


def test_behind_a_token_a_quiet_driver_keeps_its_place(monkeypatch):
    """Clients without the token could take an authorised driver's place on a full port: a
    driver that holds its controls sends nothing for long stretches."""
    import maya_mj.io.tcp as tcp

    monkeypatch.setattr(tcp, "IDLE_EVICT", 0.2)
    receiver = TcpReceiver(lambda m: None, max_clients=2, token="secret")
    try:
        driver = ControlClient(receiver.url, token="secret")
        driver.send(brake=1.0)
        assert wait_for(lambda: receiver.stats.received == 1)
        time.sleep(0.4)
        others = [socket.create_connection(receiver.address) for _ in range(2)]
        time.sleep(0.4)
        driver.send(brake=0.5)
        assert wait_for(lambda: receiver.stats.received == 2), "the driver was dropped"
        for sock in others:
            sock.close()
        driver.close()
    finally:
        receiver.close()


def test_the_latest_of_a_stream_never_waits_past_its_first_message():
    """A frame still arriving, or the stream's end, is left to the next call: the message
    in hand is not lost to it."""
    from maya_mj.io.client import Subscriber

    publisher = TcpPublisher()
    try:
        with Subscriber(publisher.url) as reader:
            assert wait_for(lambda: publisher.stats.clients == 1)
            publisher.publish(encode(Message(MessageType.VEHICLES, meta={"k": 1})))
            assert reader.receive_latest(timeout=5.0).meta["k"] == 1
            publisher.publish(encode(Message(MessageType.VEHICLES, meta={"k": 2})))
            assert wait_for(lambda: publisher.stats.sent == 2)
            publisher.close()  # the last frame sent, then the end
            time.sleep(0.2)
            assert reader.receive_latest(timeout=5.0).meta["k"] == 2
    finally:
        publisher.close()
