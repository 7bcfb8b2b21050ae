"""TCP transport: a publisher that fans frames out to readers, and a receiver that reads
frames (the control port) from writers.

Neither ever blocks the simulation, and neither lets a client take it down. The publisher
hands each reader's frames to that reader's own sender thread through a bounded queue; when
a reader falls ``queue_frames`` (or ``queue_bytes``) behind, its oldest frame is dropped
(the newest state is what a reader wants) and counted. The receiver reads every client in
one background thread; a client whose bytes break the format, claim an oversized message,
stop mid-frame, lack the control token or make its handler fail is logged (at WARNING,
with the peer and the reason, at most a few lines a second) and disconnected, and the
others carry on. Both cap their clients and the bytes they hold, survive a failed accept
(out of file descriptors) and warn when they listen beyond the loopback interface.
"""

from __future__ import annotations

import collections
import contextlib
import hmac
import ipaddress
import logging
import selectors
import socket
import threading
import time
from dataclasses import dataclass, field

from maya_mj.io.protocol import LENGTH, Message, ProtocolError, check_length, decode

log = logging.getLogger(__name__)

MAX_READERS = 64  # a publisher's readers at once
MAX_QUEUE_BYTES = 128 << 20  # bytes queued for one reader
# The kernel's send buffer for one reader: room for two of its frames, at least twice this
# (Linux doubles what is asked, and caps it at net.core.wmem_max). Its default grows to
# megabytes, hundreds of vehicle frames that a slow reader would get seconds late, none
# counted as dropped; kept to two frames, the rest wait in the queue, which drops the
# oldest. Two frames keep a fast reader fed.
READER_SEND_BUFFER = 32 << 10
MAX_SEND_BUFFER = 8 << 20
MAX_WRITERS = 16  # the control port's clients at once
MAX_CONTROL_FRAME = 64 << 10  # a control frame's bytes; the controls are a few numbers
MAX_BUFFERED = 16 << 20  # bytes the control port holds for all its clients together
TOKEN_WAIT = 5.0  # s a client of a port with a control token has to send it
# s without a frame after which, on a full control port, a client gives its place to a new
# one: idle connections must not lock the driver out of a port that asks no token.
IDLE_EVICT = 5.0


class RateLimitedLog:
    """Warnings at most ``per_second`` a second (the rest counted and reported with the
    next one that passes): a flood of bad clients must not flood the log too."""

    def __init__(self, logger: logging.Logger, per_second: float = 5.0) -> None:
        self.logger, self.interval = logger, 1.0 / per_second
        self._next, self._suppressed = 0.0, 0
        self._lock = threading.Lock()

    def warning(self, text: str, *args) -> None:
        with self._lock:
            now = time.monotonic()
            if now < self._next:
                self._suppressed += 1
                return
            self._next, suppressed, self._suppressed = now + self.interval, self._suppressed, 0
        more = f" ({suppressed} more suppressed)" if suppressed else ""
        self.logger.warning(text + more, *args)


def warn_if_exposed(server: socket.socket, what: str) -> None:
    """A warning when ``server`` listens beyond the loopback interface."""
    host = server.getsockname()[0]
    with contextlib.suppress(ValueError):
        if not ipaddress.ip_address(host).is_loopback:
            log.warning(
                "%s listens on %s, beyond this machine's loopback: anyone who can reach it "
                "can connect%s",
                what,
                host,
                "" if "control" not in what else " (set control_token= to require a token)",
            )


@dataclass
class PublisherStats:
    clients: int = 0
    sent: int = 0
    dropped: int = 0  # frames a slow reader never got
    disconnected: int = 0


class _Reader:
    def __init__(
        self, sock: socket.socket, queue_frames: int, stats: PublisherStats, queue_bytes: int
    ) -> None:
        self.sock = sock
        self.queue: collections.deque[bytes] = collections.deque()
        self.limit, self.byte_limit, self.queued = queue_frames, queue_bytes, 0
        self.stats = stats
        self.cond = threading.Condition()
        self.closed = False
        self.dropped = 0
        self.send_buffer = READER_SEND_BUFFER  # set on the socket when it was accepted
        self.thread = threading.Thread(target=self._send, daemon=True, name="maya-tcp-send")
        self.thread.start()

    def offer(self, frame: bytes) -> None:
        with self.cond:
            while self.queue and (
                len(self.queue) >= self.limit or self.queued + len(frame) > self.byte_limit
            ):
                self.queued -= len(self.queue.popleft())
                self.dropped += 1
                self.stats.dropped += 1
            self.queue.append(frame)
            self.queued += len(frame)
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
                    self.queued -= len(frame)
                if len(frame) > self.send_buffer:  # the kernel doubles it: two frames
                    self.send_buffer = min(len(frame), MAX_SEND_BUFFER)
                    self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.send_buffer)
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


def _refuse(warn: RateLimitedLog, url: str, sock: socket.socket, what: str, cap: int) -> None:
    """Close a connection past a port's cap of ``what`` (readers, clients), and say so."""
    warn.warning("%s: refused %s %s: already %d %ss", url, what, _peer(sock), cap, what)
    sock.close()


def _peer(sock: socket.socket) -> str:
    try:
        host, port = sock.getpeername()[:2]
        return f"{host}:{port}"
    except OSError:
        return "?"


class TcpPublisher:
    """Serves every frame published to every connected reader (at most ``max_readers``),
    dropping the oldest of a reader that lags ``queue_frames`` or ``queue_bytes`` behind."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        queue_frames: int = 8,
        max_readers: int = MAX_READERS,
        queue_bytes: int = MAX_QUEUE_BYTES,
    ) -> None:
        self.stats = PublisherStats()
        self._warn = RateLimitedLog(log)  # this port's: one port's flood hides no other's
        self._readers: list[_Reader] = []
        self._lock = threading.Lock()
        self.queue_frames, self.queue_bytes, self.max_readers = (
            queue_frames,
            queue_bytes,
            max_readers,
        )
        self._server = socket.create_server((host, port), reuse_port=False)
        self._server.settimeout(0.2)
        self.address = self._server.getsockname()[:2]
        warn_if_exposed(self._server, f"the stream {self.url}")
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
            except OSError as error:  # out of descriptors, a reset: the port stays open
                if not self._running:
                    return
                self._warn.warning("%s: accept failed: %s", self.url, error)
                time.sleep(0.1)
                continue
            with self._lock:
                self._readers = [r for r in self._readers if not r.closed]
                full = len(self._readers) >= self.max_readers
            if full:
                _refuse(self._warn, self.url, sock, "reader", self.max_readers)
                continue
            try:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, READER_SEND_BUFFER)
                reader = _Reader(sock, self.queue_frames, self.stats, self.queue_bytes)
            except (OSError, RuntimeError) as error:  # no thread to spare, a reset socket
                self._warn.warning("%s: dropped reader %s: %s", self.url, _peer(sock), error)
                sock.close()
                continue
            with self._lock:
                self._readers.append(reader)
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
    def __init__(self, sock: socket.socket, authorised: bool) -> None:
        self.sock = sock
        self.since = self.last = time.monotonic()  # connected; its last whole frame
        self.buffer = bytearray()
        self.need: int | None = None  # the body length once the prefix is in
        self.authorised = authorised  # has shown the control token (or none is needed)


class TcpReceiver:
    """Accepts writers (at most ``max_clients``) and hands each valid message to
    ``on_message`` (from its thread). A frame may hold ``max_frame`` bytes, and all clients
    together ``max_buffered`` bytes of unfinished frames. With a ``token``, a client's first
    frame must carry it (meta ``"token"``, compared in constant time), or the client is
    dropped; the field is taken out of every message before ``on_message`` sees it."""

    def __init__(
        self,
        on_message,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        max_clients: int = MAX_WRITERS,
        max_frame: int = MAX_CONTROL_FRAME,
        max_buffered: int = MAX_BUFFERED,
        token_wait: float = TOKEN_WAIT,
    ) -> None:
        self.on_message = on_message
        self.token_wait = token_wait
        self.stats = ReceiverStats()
        self._warn = RateLimitedLog(log)  # this port's: one port's flood hides no other's
        self.token = None if token is None else str(token)
        self.max_clients, self.max_frame, self.max_buffered = max_clients, max_frame, max_buffered
        self._clients: set[_Incoming] = set()
        self._server = socket.create_server((host, port))
        self._server.setblocking(False)
        self.address = self._server.getsockname()[:2]
        warn_if_exposed(self._server, f"the control port {self.url}")
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._server, selectors.EVENT_READ, None)
        self._running = True
        self._thread = threading.Thread(target=self._loop, daemon=True, name="maya-receive")
        self._thread.start()

    @property
    def url(self) -> str:
        return f"tcp://{self.address[0]}:{self.address[1]}"

    def _reject(self, client: _Incoming, reason: str) -> None:
        self._warn.warning("%s: dropped client %s: %s", self.url, _peer(client.sock), reason)
        self.stats.rejected += 1
        self.stats.rejections = [*self.stats.rejections[-9:], reason]
        self._drop(client)

    def _drop(self, client: _Incoming) -> None:
        with contextlib.suppress(KeyError, ValueError):
            self._selector.unregister(client.sock)
        client.sock.close()
        self._clients.discard(client)
        self.stats.clients = len(self._clients)

    def _loop(self) -> None:
        while self._running:
            try:
                events = self._selector.select(timeout=0.2)
            except (OSError, ValueError):  # closed under us
                return
            if self.token is not None:  # a client that never shows the token holds no place
                now = time.monotonic()
                for client in [c for c in self._clients if not c.authorised]:
                    if now - client.since > self.token_wait:
                        self._reject(client, f"no control token within {self.token_wait:g} s")
            for key, _ in events:
                if key.data is None:
                    self._accept()
                    continue
                if key.data not in self._clients:  # dropped earlier in this round
                    continue
                try:
                    self._read(key.data)
                except Exception as error:  # noqa: BLE001 - whatever a client did, the port stays
                    self._reject(key.data, f"{type(error).__name__}: {error}")

    def _accept(self) -> None:
        try:
            sock, _ = self._server.accept()
        except BlockingIOError:
            return
        except OSError as error:  # out of descriptors: keep listening, and give it a moment
            self._warn.warning("%s: accept failed: %s", self.url, error)
            time.sleep(0.05)
            return
        if len(self._clients) >= self.max_clients:
            # Only where no token is asked: behind one, a driver that holds its controls
            # and sends nothing keeps its place (the ones without the token leave in 5 s).
            now = time.monotonic()
            idlest = min(self._clients, key=lambda c: c.last)
            if self.token is not None or now - idlest.last <= IDLE_EVICT:
                _refuse(self._warn, self.url, sock, "client", self.max_clients)
                return
            self._reject(idlest, f"no frame for {now - idlest.last:.0f} s; its place is taken")
        sock.setblocking(False)
        client = _Incoming(sock, authorised=self.token is None)
        self._selector.register(sock, selectors.EVENT_READ, client)
        self._clients.add(client)
        self.stats.clients = len(self._clients)

    def _buffered(self) -> int:
        return sum(len(c.buffer) for c in self._clients)

    def _read(self, client: _Incoming) -> None:
        try:
            chunk = client.sock.recv(min(1 << 16, self.max_frame + LENGTH.size))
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
        if self._buffered() > self.max_buffered:
            self._reject(client, f"the port holds {self.max_buffered} bytes for all clients")
            return
        while True:
            if client.need is None:
                if len(client.buffer) < LENGTH.size:
                    return
                (length,) = LENGTH.unpack_from(client.buffer, 0)
                try:
                    check_length(length)
                    if length > self.max_frame:
                        raise ProtocolError(f"length {length} exceeds {self.max_frame} bytes")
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
            offered = message.meta.pop("token", None)
            if not client.authorised:
                if not (
                    isinstance(offered, str)
                    and hmac.compare_digest(offered.encode(), self.token.encode())
                ):
                    self._reject(client, "its first frame lacks the control token")
                    return
                client.authorised = True
            self.stats.received += 1
            client.last = time.monotonic()
            try:
                self.on_message(message)
            except ProtocolError as error:  # a well-formed frame with bad contents
                self._reject(client, str(error))
                return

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
