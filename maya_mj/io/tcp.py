"""TCP transport: a publisher that fans frames out to any number of readers, and a receiver
that reads frames (the control port) from any number of writers.

Neither ever blocks the simulation. The publisher hands each reader's frames to that
reader's own sender thread through a bounded queue; when a reader falls ``queue_frames``
behind, its oldest frame is dropped (the newest state is what a reader wants) and counted.
The receiver reads every client in one background thread; a client whose bytes break the
format, claim an oversized message, or stop mid-frame is logged and disconnected, and the
others carry on.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import selectors
import socket
import threading
from dataclasses import dataclass, field

from maya_mj.io.protocol import LENGTH, Message, ProtocolError, check_length, decode

log = logging.getLogger(__name__)


@dataclass
class PublisherStats:
    clients: int = 0
    sent: int = 0
    dropped: int = 0  # frames a slow reader never got
    disconnected: int = 0


class _Reader:
    def __init__(self, sock: socket.socket, queue_frames: int, stats: PublisherStats) -> None:
        self.sock = sock
        self.queue: collections.deque[bytes] = collections.deque()
        self.limit = queue_frames
        self.stats = stats
        self.cond = threading.Condition()
        self.closed = False
        self.dropped = 0
        self.thread = threading.Thread(target=self._send, daemon=True, name="maya-tcp-send")
        self.thread.start()

    def offer(self, frame: bytes) -> None:
        with self.cond:
            if len(self.queue) >= self.limit:
                self.queue.popleft()
                self.dropped += 1
                self.stats.dropped += 1
            self.queue.append(frame)
            self.cond.notify()

    def _send(self) -> None:
        try:
            while True:
                with self.cond:
                    while not self.queue and not self.closed:
                        self.cond.wait()
                    if self.closed:
                        return
                    frame = self.queue.popleft()
                self.sock.sendall(frame)
                self.stats.sent += 1
        except OSError as error:
            log.info("reader %s left: %s", _peer(self.sock), error)
            self.stats.disconnected += 1
        finally:
            self.close()

    def close(self) -> None:
        with self.cond:
            self.closed = True
            self.cond.notify()
        with contextlib.suppress(OSError):
            self.sock.close()


def _peer(sock: socket.socket) -> str:
    try:
        host, port = sock.getpeername()[:2]
        return f"{host}:{port}"
    except OSError:
        return "?"


class TcpPublisher:
    """Serves every frame published to every connected reader, dropping the oldest of a
    reader that lags ``queue_frames`` behind."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, queue_frames: int = 8) -> None:
        self.stats = PublisherStats()
        self._readers: list[_Reader] = []
        self._lock = threading.Lock()
        self.queue_frames = queue_frames
        self._server = socket.create_server((host, port), reuse_port=False)
        self._server.settimeout(0.2)
        self.address = self._server.getsockname()[:2]
        self._running = True
        self._accepting = threading.Thread(target=self._accept, daemon=True, name="maya-accept")
        self._accepting.start()

    @property
    def url(self) -> str:
        return f"tcp://{self.address[0]}:{self.address[1]}"

    def _accept(self) -> None:
        while self._running:
            try:
                sock, _ = self._server.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            with self._lock:
                self._readers.append(_Reader(sock, self.queue_frames, self.stats))
                self.stats.clients = sum(not r.closed for r in self._readers)

    def publish(self, frame: bytes) -> None:
        with self._lock:
            self._readers = [r for r in self._readers if not r.closed]
            self.stats.clients = len(self._readers)
            readers = list(self._readers)
        for reader in readers:
            reader.offer(frame)

    def close(self) -> None:
        self._running = False
        self._server.close()
        with self._lock:
            for reader in self._readers:
                reader.close()
            self._readers.clear()


@dataclass
class ReceiverStats:
    clients: int = 0
    received: int = 0
    rejected: int = 0  # malformed, oversized, wrong version, cut off mid-frame
    rejections: list[str] = field(default_factory=list)  # the last few reasons


class _Incoming:
    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.buffer = bytearray()
        self.need: int | None = None  # the body length once the prefix is in


class TcpReceiver:
    """Accepts writers and hands each valid message to ``on_message`` (from its thread)."""

    def __init__(self, on_message, host: str = "127.0.0.1", port: int = 0) -> None:
        self.on_message = on_message
        self.stats = ReceiverStats()
        self._server = socket.create_server((host, port))
        self._server.setblocking(False)
        self.address = self._server.getsockname()[:2]
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._server, selectors.EVENT_READ, None)
        self._running = True
        self._thread = threading.Thread(target=self._loop, daemon=True, name="maya-receive")
        self._thread.start()

    @property
    def url(self) -> str:
        return f"tcp://{self.address[0]}:{self.address[1]}"

    def _reject(self, client: _Incoming, reason: str) -> None:
        log.warning("dropped client %s: %s", _peer(client.sock), reason)
        self.stats.rejected += 1
        self.stats.rejections = [*self.stats.rejections[-9:], reason]
        self._drop(client)

    def _drop(self, client: _Incoming) -> None:
        with contextlib.suppress(KeyError, ValueError):
            self._selector.unregister(client.sock)
        client.sock.close()
        self.stats.clients = max(self.stats.clients - 1, 0)

    def _loop(self) -> None:
        while self._running:
            for key, _ in self._selector.select(timeout=0.2):
                if key.data is None:
                    try:
                        sock, _ = self._server.accept()
                    except OSError:
                        continue
                    sock.setblocking(False)
                    self._selector.register(sock, selectors.EVENT_READ, _Incoming(sock))
                    self.stats.clients += 1
                else:
                    self._read(key.data)

    def _read(self, client: _Incoming) -> None:
        try:
            chunk = client.sock.recv(1 << 20)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as error:
            self._reject(client, f"connection error: {error}")
            return
        if not chunk:
            if client.buffer:
                self._reject(client, f"disconnected mid-frame ({len(client.buffer)} bytes kept)")
            else:
                self._drop(client)
            return
        client.buffer += chunk
        while True:
            if client.need is None:
                if len(client.buffer) < LENGTH.size:
                    return
                (length,) = LENGTH.unpack_from(client.buffer, 0)
                try:
                    check_length(length)
                except ProtocolError as error:
                    self._reject(client, str(error))
                    return
                client.need = length
                del client.buffer[: LENGTH.size]
            if len(client.buffer) < client.need:
                return
            body = bytes(client.buffer[: client.need])
            del client.buffer[: client.need]
            client.need = None
            try:
                message = decode(body)
            except ProtocolError as error:
                self._reject(client, str(error))
                return
            self.stats.received += 1
            try:
                self.on_message(message)
            except ProtocolError as error:  # a well-formed frame with bad contents
                self.stats.rejected += 1
                self.stats.rejections = [*self.stats.rejections[-9:], str(error)]
                log.warning("dropped a message from %s: %s", _peer(client.sock), error)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=1.0)
        for key in list(self._selector.get_map().values()):
            key.fileobj.close()
        self._selector.close()


def read_frame(sock: socket.socket) -> Message:
    """One message from a blocking socket (the client side)."""
    prefix = _read_exactly(sock, LENGTH.size)
    (length,) = LENGTH.unpack(prefix)
    check_length(length)
    return decode(_read_exactly(sock, length))


def _read_exactly(sock: socket.socket, n: int) -> bytearray:
    buffer = bytearray(n)
    view = memoryview(buffer)
    got = 0
    while got < n:
        k = sock.recv_into(view[got:], n - got)
        if k == 0:
            raise ConnectionError(f"the stream closed after {got} of {n} bytes")
        got += k
    return buffer
