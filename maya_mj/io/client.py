"""The Python client of maya_mj's streams and control port.

    from maya_mj.io.client import Subscriber, ControlClient
    with Subscriber("tcp://127.0.0.1:5555") as vehicles:
        message = vehicles.receive()          # Message(type, arrays, meta)
    ControlClient("tcp://127.0.0.1:5560").send(throttle=0.3, steering=-0.1)

Both take ``tcp://HOST:PORT`` or ``shm://NAME``, as the simulator's ``log_port*`` and
``control_port`` options do.
"""

from __future__ import annotations

import fcntl
import math
import numbers
import socket
import struct
import termios
import time
from dataclasses import dataclass

import numpy as np

from maya_mj.io.protocol import LENGTH, Message, MessageType, ProtocolError, encode
from maya_mj.io.shm import RingError, RingReader, RingWriter
from maya_mj.io.tcp import read_frame


@dataclass(frozen=True)
class Endpoint:
    scheme: str  # "tcp" or "shm"
    host: str = ""
    port: int = 0
    name: str = ""

    @property
    def url(self) -> str:
        return f"tcp://{self.host}:{self.port}" if self.scheme == "tcp" else f"shm://{self.name}"


def parse_url(url: str) -> Endpoint:
    """``tcp://HOST:PORT`` or ``shm://NAME``; anything else is an error naming the URL."""
    if not isinstance(url, str):
        raise ValueError(f"{url!r}: an endpoint is a string, tcp://HOST:PORT or shm://NAME")
    if url.startswith("tcp://"):
        host, _, port = url[len("tcp://") :].rpartition(":")
        if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise ValueError(f"{url!r}: expected tcp://HOST:PORT with a port in 0..65535")
        return Endpoint("tcp", host=host, port=int(port))
    if url.startswith("shm://"):
        name = url[len("shm://") :]
        if not name or "/" in name or len(name) > 200:
            raise ValueError(f"{url!r}: expected shm://NAME, a plain name")
        return Endpoint("shm", name=name)
    raise ValueError(f"{url!r}: expected tcp://HOST:PORT or shm://NAME")


class Subscriber:
    """Receives the messages of one stream."""

    def __init__(self, url: str, timeout: float = 10.0) -> None:
        self.endpoint = parse_url(url)
        self.timeout = timeout
        self._sock: socket.socket | None = None
        self._ring: RingReader | None = None
        self.skipped = 0  # messages receive_latest passed over
        if self.endpoint.scheme == "tcp":
            self._sock = socket.create_connection(
                (self.endpoint.host, self.endpoint.port), timeout=timeout
            )
        else:
            deadline = time.monotonic() + timeout
            while True:
                try:
                    self._ring = RingReader(self.endpoint.name)
                    break
                except RingError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.01)

    def receive(self, timeout: float | None = None) -> Message:
        """The next message; TimeoutError if none comes within ``timeout`` s."""
        timeout = self.timeout if timeout is None else timeout
        if self._sock is not None:
            self._sock.settimeout(timeout)
            try:
                return read_frame(self._sock)
            except TimeoutError:
                raise TimeoutError(f"{self.endpoint.url}: nothing within {timeout} s") from None
        deadline = time.monotonic() + timeout
        while True:
            taken, message = self._from_ring()
            if message is not None:
                return message
            if taken:
                continue
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.endpoint.url}: nothing within {timeout} s")
            time.sleep(0.0001)  # a wake-up every ~0.1 ms: latency over idle CPU

    def _from_ring(self) -> tuple[bool, Message | None]:
        """Whether the ring gave a frame, and its message if it stayed whole while copied
        out (a caller may keep a message as long as it likes; the ring's slot will not)."""
        got = self._ring.poll()
        if got is None:
            return False, None
        message, _ = got
        message.arrays = {k: v.copy() for k, v in message.arrays.items()}
        return True, message if self._ring.valid() else None

    def receive_latest(self, timeout: float | None = None, most: int = 10_000) -> Message:
        """The newest message: the next one as :meth:`receive` waits for it, then every
        one already arrived whole behind it, of which the last is returned (the others,
        at most ``most``, count in :attr:`skipped`). For a reader slower than the stream:
        the connection's buffers hold some frames whatever the publisher drops, and
        :meth:`receive` would return them in order, ever later. It never waits past the
        first message: a frame still arriving, or the stream's end, is left to the next
        call."""
        message = self.receive(timeout)
        for _ in range(most):
            newer = self._arrived_message()
            if newer is None:
                break
            message = newer
            self.skipped += 1
        return message

    def _arrived_message(self) -> Message | None:
        """The next message if it has arrived whole, else None (without waiting)."""
        if self._sock is not None:
            waited = self._sock.gettimeout()
            self._sock.settimeout(0.0)  # a socket with a timeout waits for data, flags or not
            try:
                prefix = self._sock.recv(LENGTH.size, socket.MSG_PEEK)
            except (BlockingIOError, InterruptedError):
                return None
            finally:
                self._sock.settimeout(waited)
            if len(prefix) < LENGTH.size:
                return None  # nothing, part of a prefix, or the end of the stream
            (length,) = LENGTH.unpack(prefix)
            waiting = struct.unpack("i", fcntl.ioctl(self._sock, termios.FIONREAD, b"\0" * 4))
            if waiting[0] < LENGTH.size + length:
                return None
            return read_frame(self._sock)
        while self._ring.pending():
            _, message = self._from_ring()
            if message is not None:
                return message
        return None

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
        if self._ring is not None:
            self._ring.close()

    def __enter__(self) -> Subscriber:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


CONTROL_FIELDS = {
    "throttle": (-1.0, 1.0),  # negative: reverse
    "brake": (0.0, 1.0),
    "handbrake": (0.0, 1.0),
    "steering": (-1.0, 1.0),  # positive: left
}
SIGNAL_FIELDS = ("signal_left", "signal_right")
# The controls as one vector, an RL agent's action (maya_mj.bridge.envs, the MJX batch):
# CONTROL_FIELDS in their order, then the signals (on above 0.5).
ACTION_LOW = np.array([low for low, _ in CONTROL_FIELDS.values()] + [0.0, 0.0], np.float32)
ACTION_HIGH = np.array([high for _, high in CONTROL_FIELDS.values()] + [1.0, 1.0], np.float32)
ADDRESS_FIELD = "ego"  # the uid of the ego that controls are meant for


@dataclass
class Controls:
    throttle: float = 0.0
    brake: float = 0.0
    handbrake: float = 0.0
    steering: float = 0.0
    signal_left: bool = False
    signal_right: bool = False
    # The uid of the ego these controls are for (a VEHICLES frame's meta.ego): the control
    # port applies them to no other vehicle, so that an answer to a frame of the ego
    # before a handover never drives the next one. None: whoever holds the ego slot.
    ego: int | None = None


def control_message(controls: Controls) -> Message:
    meta = dict(controls.__dict__)
    if meta[ADDRESS_FIELD] is None:
        del meta[ADDRESS_FIELD]
    return Message(MessageType.CONTROL, {}, meta)


def parse_control(message: Message) -> Controls:
    """The controls of a CONTROL message; a field missing, not a number, out of range or
    unknown is a ProtocolError naming it."""
    if message.type != MessageType.CONTROL:
        raise ProtocolError(f"the control port takes CONTROL messages, not {message.type.name}")
    return checked_controls(message.meta)


def checked_controls(meta: dict) -> Controls:
    """:class:`Controls` from a dict of their fields (a CONTROL message's, or what an
    in-process planner returns); a field missing, not a number, out of range or unknown is
    a ProtocolError naming it."""
    if not isinstance(meta, dict):
        raise ProtocolError(f"controls: {meta!r} is not a dict of their fields")
    unknown = sorted(set(meta) - set(CONTROL_FIELDS) - set(SIGNAL_FIELDS) - {ADDRESS_FIELD})
    if unknown:
        raise ProtocolError(f"control: unknown fields {unknown}")
    values = {}
    for name, (low, high) in CONTROL_FIELDS.items():
        value = meta.get(name, 0.0)
        if (
            isinstance(value, bool | np.bool_)
            or not isinstance(value, numbers.Real)
            or not math.isfinite(value)
        ):
            raise ProtocolError(f"control.{name}={value!r} is not a finite number")
        if not low <= value <= high:
            raise ProtocolError(f"control.{name}={value} is outside [{low}, {high}]")
        values[name] = float(value)
    for name in SIGNAL_FIELDS:
        value = meta.get(name, False)
        if not isinstance(value, bool | np.bool_):
            raise ProtocolError(f"control.{name}={value!r} must be true or false")
        values[name] = bool(value)
    ego = meta.get(ADDRESS_FIELD)
    if ego is not None and (isinstance(ego, bool) or not isinstance(ego, int) or ego < 0):
        raise ProtocolError(f"control.{ADDRESS_FIELD}={ego!r} must be a vehicle's uid or null")
    return Controls(**values, ego=ego)


class ControlClient:
    """Sends the ego vehicle's controls to the simulator's control port."""

    def __init__(self, url: str, timeout: float = 10.0, token: str | None = None) -> None:
        """``token``: the control port's ``control_token``, if it asks for one (TCP)."""
        self.endpoint = parse_url(url)
        self.token = token
        self._sock: socket.socket | None = None
        self._ring: RingWriter | None = None
        if self.endpoint.scheme == "tcp":
            self._sock = socket.create_connection(
                (self.endpoint.host, self.endpoint.port), timeout=timeout
            )
            self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        else:
            self._ring = RingWriter(self.endpoint.name, slots=4, slot_bytes=4096)

    def send(self, **controls) -> None:
        message = control_message(Controls(**controls))
        if self.token is not None:
            message.meta["token"] = self.token
        frame = encode(message)
        if self._sock is not None:
            self._sock.sendall(frame)
        else:
            self._ring.publish(frame)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
        if self._ring is not None:
            self._ring.close()

    def __enter__(self) -> ControlClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
