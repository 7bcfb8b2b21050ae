"""Files written whole or not at all: a reader never finds half of one under its name.

Part of the dataset format, which writes its shards and manifest this way, and so open to
seer as well (DESIGN: seer imports only ``maya_mj.record``)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` that becomes ``path`` only if the block succeeds;
    for writers that want a file name (``torch.jit.save``, ``savefig``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide the file from other users
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def check_writable(key: str, path: str | os.PathLike) -> Path:
    """``path`` as an output that can be written: its folder made, and writable, and the
    path itself not a folder. A ValueError naming ``key`` otherwise, for a command to give
    before its work rather than after it."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{key}={path}: is a folder; give a file's path")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"{key}={path}: cannot make its folder ({error})") from None
    if not os.access(path.parent, os.W_OK):
        raise ValueError(f"{key}={path}: its folder is not writable")
    return path


def json_text(value) -> str:
    """``value`` as strict JSON (indented): a nan or infinite float becomes ``null``, which
    every JSON reader takes (``NaN`` is Python's extension, refused by strict parsers)."""

    def strict(v):
        if isinstance(v, dict):
            return {k: strict(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [strict(x) for x in v]
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    return json.dumps(strict(value), indent=1, allow_nan=False)


def write_atomic(path: str | os.PathLike, payload: bytes | str) -> Path:
    """Write ``payload`` (text as UTF-8) to ``path`` through a temporary file."""
    data = payload.encode() if isinstance(payload, str) else payload
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def save_figure(figure, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Save a matplotlib figure through a temporary file, in the format its suffix names
    (the temporary name's ``.tmp`` would otherwise decide it)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    return path
