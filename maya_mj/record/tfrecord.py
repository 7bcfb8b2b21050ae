"""TFRecord framing: each record is a uint64 length, the masked CRC32C of the length, the
data, and the masked CRC32C of the data (little-endian), as TensorFlow writes it.

Readers check both CRCs; a corrupt or truncated record is a :class:`CorruptRecordError`
that names the file and the byte offset where the record starts.
"""

from __future__ import annotations

import os
import re
import struct
import tempfile
from collections.abc import Iterator
from pathlib import Path

import crc32c

_MASK_DELTA = 0xA282EAD8
_HEADER = struct.Struct("<Q")
_CRC = struct.Struct("<I")


def masked_crc(data: bytes) -> int:
    """TensorFlow's masked CRC32C: rotated right by 15 bits, plus a constant."""
    crc = crc32c.crc32c(data)
    return (((crc >> 15) | (crc << 17)) + _MASK_DELTA) & 0xFFFFFFFF


def frame(data: bytes) -> bytes:
    """One record's bytes on disk."""
    length = _HEADER.pack(len(data))
    return length + _CRC.pack(masked_crc(length)) + data + _CRC.pack(masked_crc(data))


class CorruptRecordError(ValueError):
    """A record failed its length or data check; says which file and where."""

    def __init__(self, path: str | os.PathLike, offset: int, reason: str) -> None:
        super().__init__(f"{path}: corrupt record at byte offset {offset}: {reason}")
        self.path = str(path)
        self.offset = offset
        self.reason = reason


def read_records(path: str | os.PathLike, verify: bool = True) -> Iterator[tuple[int, bytes]]:
    """``(offset, data)`` of every record in ``path``, checking the CRCs."""
    with open(path, "rb") as f:
        buffer = f.read()
    offset, size = 0, len(buffer)
    while offset < size:
        record = _parse(buffer, offset, size, path, verify)
        yield offset, record[0]
        offset = record[1]


def _parse(buffer: bytes, offset: int, size: int, path, verify: bool) -> tuple[bytes, int]:
    if offset + 12 > size:
        raise CorruptRecordError(path, offset, f"truncated header ({size - offset} of 12 bytes)")
    header = buffer[offset : offset + 8]
    (length,) = _HEADER.unpack(header)
    (header_crc,) = _CRC.unpack_from(buffer, offset + 8)
    if verify and header_crc != masked_crc(header):
        raise CorruptRecordError(path, offset, "length CRC mismatch")
    start, end = offset + 12, offset + 12 + length
    if end + 4 > size:
        raise CorruptRecordError(
            path, offset, f"truncated data ({max(size - start, 0)} of {length + 4} bytes)"
        )
    data = buffer[start:end]
    (data_crc,) = _CRC.unpack_from(buffer, end)
    if verify and data_crc != masked_crc(data):
        raise CorruptRecordError(path, offset, "data CRC mismatch")
    return data, end + 4


def scan(path: str | os.PathLike) -> tuple[list[bytes], list[CorruptRecordError]]:
    """Every good record of ``path`` and every problem found, for ``verify repair=true``.

    After a damaged record reading goes on where its length says the next one starts, if
    a whole record checks out there (both CRCs); else (a damaged length, a record cut off,
    bytes gone missing from its data) it resynchronises at the next offset, from inside the
    damaged record, where one does. Only damaged records are lost.
    """
    with open(path, "rb") as f:
        buffer = f.read()
    good, problems = [], []
    offset, size = 0, len(buffer)
    while offset < size:
        try:
            data, offset = _parse(buffer, offset, size, path, verify=True)
            good.append(data)
        except CorruptRecordError as error:
            problems.append(error)
            offset = _next_record(buffer, offset, error, path)
    return good, problems


# Where a record can start: a length below 2**32 (its high four bytes zero) and, past its
# length CRC, the first byte of a SequenceExample or Example (field 1 or 2, length-delimited).
_CANDIDATE = re.compile(rb"(?=[\s\S]{4}\x00\x00\x00\x00[\s\S]{4}[\x0a\x12])")


def _next_record(buffer: bytes, offset: int, error: CorruptRecordError, path) -> int:
    """Where reading goes on after the damaged record at ``offset``: where its length says
    the next one starts, if a whole record checks out there (a flipped data byte), else
    the next offset where one does (a damaged length, bytes gone missing)."""
    if error.reason == "data CRC mismatch":
        (length,) = _HEADER.unpack_from(buffer, offset)
        following = offset + 16 + length
        if following == len(buffer):
            return following
        try:
            _parse(buffer, following, len(buffer), path, verify=True)
            return following
        except CorruptRecordError:
            pass
    return _resynchronise(buffer, offset + 1, path)


def _resynchronise(buffer: bytes, start: int, path) -> int:
    """The first offset from ``start`` where a record parses with both CRCs, else the end."""
    for match in _CANDIDATE.finditer(buffer, start):
        offset = match.start()
        try:
            _parse(buffer, offset, len(buffer), path, verify=True)
        except CorruptRecordError:
            continue
        return offset
    return len(buffer)


class RecordWriter:
    """Writes records to ``path`` through a temporary file in the same folder; the final
    name appears only on :meth:`close`, so a shard is never seen half written."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp"
        )
        self._file = os.fdopen(handle, "wb")
        self._temp = Path(name)
        self.count = 0

    def write(self, data: bytes) -> None:
        self._file.write(frame(data))
        self.count += 1

    def close(self) -> Path:
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.chmod(self._temp, 0o644)  # mkstemp makes it private; a dataset is for reading
        os.replace(self._temp, self.path)
        return self.path

    def abort(self) -> None:
        """Delete the temporary file, whatever closing it says (a full disk fails the
        buffer's last flush again: the partial file must go all the same)."""
        try:
            self._file.close()
        except OSError:
            pass
        finally:
            self._temp.unlink(missing_ok=True)

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
