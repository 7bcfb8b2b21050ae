"""Where numba keeps the simulator's compiled kernels: one folder per digest of the sources
a set of kernels is built from.

numba checks only a function's own file before it reuses a cached compile, so a kernel
built from another file (the vehicle's force kernels inlined into the fleet's drivers, the
scalar maths under the traffic kernels) would stay stale after an edit of that file.
Naming the folder after a digest of all those sources makes any edit recompile into a fresh
folder, instead of reusing stale code or growing an old index.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Iterator
from pathlib import Path

import numba


@contextlib.contextmanager
def cached_by_sources(*sources: str | Path) -> Iterator[None]:
    """While functions are decorated with ``cache=True`` (numba picks the folder then), route
    numba's cache to ``numba-<digest of sources>``: under ``NUMBA_CACHE_DIR`` where the user
    set one (an installed package's folder may not be writable), else in ``__pycache__``
    beside the first source."""
    paths = [Path(source) for source in sources]
    digest = hashlib.sha1(b"".join(path.read_bytes() for path in paths)).hexdigest()[:12]
    previous = numba.config.CACHE_DIR
    base = Path(previous) if previous else paths[0].parent / "__pycache__"
    numba.config.CACHE_DIR = str(base / f"numba-{digest}")
    try:
        yield
    finally:
        numba.config.CACHE_DIR = previous


def njit_cached_by_sources(*sources: str | Path):
    """A decorator: ``numba.njit(cache=True)`` with its cache in :func:`cached_by_sources`'s
    folder, for a compiled function that inlines compiled code or reads constants of other
    files (name them all, its own first): an edit of any of them recompiles it."""

    def decorate(function):
        with cached_by_sources(*sources):
            return numba.njit(cache=True)(function)

    return decorate
