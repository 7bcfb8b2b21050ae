"""Calling a numba-compiled driver without numba's dispatch on every call.

numba's dispatcher types every argument of every call to choose the compiled overload. An
array is typed in C, quickly, but a tuple is typed element by element in Python: the
physics driver ``run_substeps`` takes 80 arrays in tuples (the vehicles' parameters, their
drive state and telemetry), which cost 13.5 µs a call to dispatch against 2.0 µs for the
overload's native wrapper alone (no substeps). The planner's and the controllers' drivers
take plain arrays, which numba types in C: about 1 µs of their 13-14, not worth this.

:class:`TypedCall` chooses the overload through numba once, then calls its native wrapper
directly while the arguments stay what they were typed as. The wrapper still unboxes every
argument, and refuses an argument that is not an array where an array was compiled for or
a tuple of another size; it does not check an array's dtype, dimensions or layout, so
:class:`TypedCall` does, for every argument that is not the very object of the last call.
The one rule its callers keep: an array passed again is not reshaped to other dimensions
or given another dtype in place (``a.shape = ...``), which no code of the simulator does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

# The flags of an array that numba's type of it depends on: its layout (C or Fortran
# contiguous, or any), whether it is writeable and whether it is aligned.
_TYPED_FLAGS = 0x0001 | 0x0002 | 0x0100 | 0x0400  # C, F, ALIGNED, WRITEABLE
_SCALARS = (bool, int, float, np.bool_, np.integer, np.floating)


def _same_kind(arg: Any, typed: Any) -> bool:
    """Whether numba would type ``arg`` as it typed ``typed``, as far as the native wrapper
    would not notice a difference: the same object, an array of the same dtype, dimensions
    and flags, a tuple of such, or a scalar of the same Python type."""
    if arg is typed:
        return True
    kind = type(arg)
    if kind is not type(typed):
        return False
    if kind is np.ndarray:
        return (
            arg.dtype == typed.dtype
            and arg.ndim == typed.ndim
            and arg.flags.num & _TYPED_FLAGS == typed.flags.num & _TYPED_FLAGS
        )
    if isinstance(arg, tuple):
        return len(arg) == len(typed) and all(map(_same_kind, arg, typed))
    return isinstance(arg, _SCALARS)


class TypedCall:
    """``dispatcher`` (a ``numba.njit`` function), called through the overload that numba
    chose for the last call's arguments while the arguments are of the same kinds.

    One per caller that passes its own long-lived buffers on every call (a fleet its
    physics buffers): those are then the very objects of the last call, checked by
    identity in about a tenth of a microsecond each. The last call's arguments are kept
    (so that no other object can take their identity) and replaced by each call's, so a
    caller that allocates new buffers (a reset) pays one full comparison, not one a call.
    Arguments of another kind go through numba's dispatch, compiling a new overload if need
    be, and are typed again.
    """

    def __init__(self, dispatcher: Any) -> None:
        self.dispatcher = dispatcher
        # (native entry point, the arguments it was last called with), set as one so that
        # a thread never pairs one call's entry with another's arguments.
        self.last: tuple[Callable, tuple] | None = None
        self.__doc__ = dispatcher.__doc__

    def __call__(self, *args: Any) -> Any:
        last = self.last
        if last is not None:
            entry, typed = last
            if len(args) == len(typed) and all(map(_same_kind, args, typed)):
                self.last = entry, args  # this call's objects, checked by identity next
                return entry(*args)
        result = self.dispatcher(*args)
        signature = tuple(self.dispatcher.typeof_pyval(a) for a in args)
        chosen = self.dispatcher.overloads.get(signature)
        # numba may have run an overload of other types, converting the arguments: then
        # there is no overload of exactly these to call, and each call goes through numba.
        self.last = None if chosen is None else (chosen.entry_point, args)
        return result
