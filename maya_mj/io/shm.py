"""Shared-memory transport: a ring of fixed-size slots that one writer fills and any number
of readers follow, without copying and without locks.

Layout of the segment ``NAME``::

    header (64 bytes): magic b"MAYARING", u32 version, u32 slots, u64 slot_bytes,
                       u64 next sequence number (written last)
    slots × slot_bytes: u64 stamp, u32 frame length, 4 pad bytes, then the frame

Each slot is a seqlock. The writer sets the slot's stamp to ``2 seq + 1`` (odd: being
written), copies the frame, then sets it to ``2 seq + 2``, then bumps the header's next
sequence. A reader of sequence ``seq`` checks the stamp is ``2 seq + 2`` before and after it
looks, so a frame overwritten under it is detected, never returned torn. Readers never
write to the segment: one that dies leaves nothing behind, and the writer never waits for
anyone. A reader that falls more than ``slots`` behind skips ahead and counts the frames it
missed.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import struct
from dataclasses import dataclass
from multiprocessing import shared_memory

from maya_mj.io.protocol import LENGTH, MAX_MESSAGE_BYTES, Message, ProtocolError, decode

RING_MAGIC = b"MAYARING"
RING_VERSION = 1
RING_HEADER = struct.Struct("<8sIIQQ")  # magic, version, slots, slot_bytes, next_seq
HEADER_BYTES = 64
SLOT_HEADER = struct.Struct("<QI4x")  # stamp, frame length
NEXT_SEQ_OFFSET = 24
WRITER_PID_OFFSET = 32  # in the header's spare bytes: the writing process, 0 once closed


class RingError(RuntimeError):
    """A segment that is not a maya_mj ring, or a frame that does not fit one."""


class _ReadOnlySegment:
    """A shared-memory segment mapped read-only, outside multiprocessing's resource
    tracker: a reader has nothing to clean up and must never unlink the writer's ring
    (``SharedMemory`` before Python 3.13 would register it, and its tracker unlink it)."""

    def __init__(self, name: str) -> None:
        import _posixshmem

        self._fd = _posixshmem.shm_open("/" + name, os.O_RDONLY, mode=0o600)
        try:
            self.size = os.fstat(self._fd).st_size
            if self.size == 0:  # made, not yet sized: shm_open comes before ftruncate
                raise RingError(f"shm://{name}: no such ring yet (an empty segment)")
            self._mmap = mmap.mmap(self._fd, self.size, mmap.MAP_SHARED, mmap.PROT_READ)
        except BaseException:
            os.close(self._fd)
            raise
        self.buf = memoryview(self._mmap)

    def intact(self) -> bool:
        """Whether the segment still has the size it was mapped with: reading a mapping
        whose segment its creator shrank would kill this process (SIGBUS)."""
        return os.fstat(self._fd).st_size >= self.size

    def close(self) -> None:
        self.buf.release()
        self._mmap.close()
        with contextlib.suppress(OSError):
            os.close(self._fd)


class RingWriter:
    """Creates the ring ``name`` (replacing a stale one) and publishes frames into it."""

    def __init__(self, name: str, slots: int = 16, slot_bytes: int = 8 << 20) -> None:
        if slots < 2:
            raise RingError(f"shm://{name}: slots={slots} must be at least 2")
        if not 64 <= slot_bytes <= MAX_MESSAGE_BYTES + SLOT_HEADER.size + LENGTH.size:
            raise RingError(f"shm://{name}: slot_bytes={slot_bytes} is out of range")
        self.name, self.slots, self.slot_bytes = name, slots, slot_bytes
        size = HEADER_BYTES + slots * slot_bytes
        try:
            self._shm = shared_memory.SharedMemory(name=name, create=True, size=size)
        except FileExistsError:
            _check_stale(name)
            stale = shared_memory.SharedMemory(name=name)  # tracked: unlink untracks it
            stale.close()
            stale.unlink()
            self._shm = shared_memory.SharedMemory(name=name, create=True, size=size)
        self._buf = self._shm.buf
        self._seq = 0
        RING_HEADER.pack_into(self._buf, 0, RING_MAGIC, RING_VERSION, slots, slot_bytes, 0)
        struct.pack_into("<Q", self._buf, WRITER_PID_OFFSET, os.getpid())
        self.written = 0

    @property
    def url(self) -> str:
        return f"shm://{self.name}"

    def publish(self, frame: bytes) -> None:
        """Put one frame (length prefix included, as :func:`protocol.encode` gives it)."""
        room = self.slot_bytes - SLOT_HEADER.size
        if len(frame) > room:
            raise RingError(
                f"shm://{self.name}: a frame of {len(frame)} bytes does not fit a slot of "
                f"{room}; make slot_bytes larger"
            )
        seq = self._seq
        base = HEADER_BYTES + (seq % self.slots) * self.slot_bytes
        SLOT_HEADER.pack_into(self._buf, base, 2 * seq + 1, len(frame))
        start = base + SLOT_HEADER.size
        self._buf[start : start + len(frame)] = frame
        SLOT_HEADER.pack_into(self._buf, base, 2 * seq + 2, len(frame))
        self._seq = seq + 1
        struct.pack_into("<Q", self._buf, NEXT_SEQ_OFFSET, self._seq)
        self.written += 1

    def close(self) -> None:
        if self._buf is not None:
            struct.pack_into("<Q", self._buf, WRITER_PID_OFFSET, 0)
        self._buf = None
        self._shm.close()
        with contextlib.suppress(FileNotFoundError):
            self._shm.unlink()


def _check_stale(name: str) -> None:
    """Refuse to replace the segment ``name`` unless it is a maya_mj ring whose writer is
    gone: another simulator's live ring (its readers would lose it) and some other
    program's segment are left alone."""
    try:
        segment = _ReadOnlySegment(name)
    except (OSError, RingError):
        return  # gone meanwhile, or an empty one that a crash left
    try:
        header = bytes(segment.buf[:HEADER_BYTES]) if segment.size >= HEADER_BYTES else b""
    finally:
        segment.close()
    if header[: len(RING_MAGIC)] != RING_MAGIC:
        raise RingError(f"shm://{name}: a shared-memory segment that is not a maya_mj ring "
                        "holds the name; choose another")  # fmt: skip
    (pid,) = struct.unpack_from("<Q", header, WRITER_PID_OFFSET)
    if pid and pid != os.getpid() and _alive(pid):
        raise RingError(
            f"shm://{name}: process {pid} writes this ring; choose another name (if no "
            f"simulator runs, the ring is stale: rm /dev/shm/{name})"
        )


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


@dataclass
class RingStats:
    received: int = 0
    missed: int = 0  # frames overwritten before this reader got to them


class RingReader:
    """Follows the ring ``name`` from its newest frame on."""

    def __init__(self, name: str) -> None:
        try:
            self._shm = _ReadOnlySegment(name)
        except FileNotFoundError:
            raise RingError(f"shm://{name}: no such ring (is the simulator running?)") from None
        self.name = name
        self._buf = self._shm.buf
        if len(self._buf) < HEADER_BYTES:
            size = len(self._buf)
            self.close()
            raise RingError(f"shm://{name}: {size} bytes, shorter than a ring's header")
        magic, version, slots, slot_bytes, next_seq = RING_HEADER.unpack_from(self._buf, 0)
        if magic != RING_MAGIC or version != RING_VERSION:
            self.close()
            raise RingError(f"shm://{name}: not a maya_mj ring (version {version})")
        # Whoever made the ring may be hostile or broken: its geometry must fit the segment.
        largest = MAX_MESSAGE_BYTES + SLOT_HEADER.size + LENGTH.size
        if slots < 2 or not SLOT_HEADER.size + LENGTH.size <= slot_bytes <= largest:
            self.close()
            raise RingError(f"shm://{name}: slots={slots}, slot_bytes={slot_bytes} make no ring")
        if HEADER_BYTES + slots * slot_bytes > len(self._buf):
            size = len(self._buf)
            self.close()
            raise RingError(
                f"shm://{name}: {slots} slots of {slot_bytes} bytes do not fit its {size} bytes"
            )
        self.slots, self.slot_bytes = slots, slot_bytes
        self.next = next_seq
        self.stats = RingStats()

    def _head(self) -> int:
        return struct.unpack_from("<Q", self._buf, NEXT_SEQ_OFFSET)[0]

    def abandoned(self) -> bool:
        """Whether this ring's writer let go of it (closed it, writing pid 0, or died): a
        new writer of the name makes a new segment, which this reader does not see."""
        (pid,) = struct.unpack_from("<Q", self._buf, WRITER_PID_OFFSET)
        return pid == 0 or not _alive(pid)

    def pending(self) -> bool:
        """Whether a message the reader has not taken is in the ring."""
        return self.next < self._head()

    def poll(self) -> tuple[Message, memoryview] | None:
        """The next message, or None if there is none yet. The message's arrays are views
        into the ring: check :meth:`valid` (or copy them) before trusting them later."""
        if not self._shm.intact():
            raise RingError(f"shm://{self.name}: the ring shrank under its reader")
        head = self._head()
        if self.next >= head:
            return None
        if head - self.next > self.slots - 1:  # lapped: skip to the oldest still whole
            skipped = head - (self.slots - 1) - self.next
            self.stats.missed += skipped
            self.next += skipped
        seq = self.next
        base = HEADER_BYTES + (seq % self.slots) * self.slot_bytes
        stamp, length = SLOT_HEADER.unpack_from(self._buf, base)
        if stamp != 2 * seq + 2:
            self.stats.missed += 1
            self.next += 1
            return None
        start = base + SLOT_HEADER.size
        frame = self._buf[start : start + length]
        self.next += 1
        if not LENGTH.size <= length <= self.slot_bytes - SLOT_HEADER.size:
            raise ProtocolError(f"shm://{self.name}: frame {seq} is {length} bytes long")
        message = decode(frame[LENGTH.size :])
        if SLOT_HEADER.unpack_from(self._buf, base)[0] != stamp:
            self.stats.missed += 1
            return None
        self.stats.received += 1
        self._last = (base, stamp)
        return message, frame

    def valid(self) -> bool:
        """Whether the views of the last message are still the frame they were."""
        base, stamp = self._last
        return SLOT_HEADER.unpack_from(self._buf, base)[0] == stamp

    def close(self) -> None:
        self._buf = None
        # Views into the ring may still be alive; the mapping then goes with them.
        with contextlib.suppress(BufferError):
            self._shm.close()
