"""A compiled driver called through :class:`maya_mj.typed_call.TypedCall` gives what numba's
own dispatch gives, for arguments of the kind it typed and of every other kind: another
dtype, dimensions, layout or tuple size goes back through numba, never through an overload
compiled for other types (whose native wrapper would read the memory as those types)."""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import pytest

from maya_mj.typed_call import TypedCall


class Pair(NamedTuple):
    first: np.ndarray
    second: np.ndarray


@numba.njit
def _weighted(values, pair, scale):
    total = 0.0
    for k in range(values.shape[0]):
        total += values[k] * pair[0][k] + pair[1][k]
    return total * scale


def _reference(values, pair, scale):
    return float((np.asarray(values, float) * pair.first + pair.second).sum() * scale)


@pytest.fixture
def pair():
    return Pair(np.arange(4.0), np.full(4, 0.5))


def _remembered(call: TypedCall) -> tuple:
    assert call.last is not None, "a call of numba's own types is remembered"
    return call.last[1]


def test_fresh_arguments_of_the_typed_kind_take_the_typed_overload_and_are_remembered(pair):
    call = TypedCall(_weighted)
    values = np.array([1.0, 2.0, 3.0, 4.0])
    assert call(values, pair, 2.0) == _reference(values, pair, 2.0)
    entry = call.last[0]
    fresh, other = np.array([4.0, 3.0, 2.0, 1.0]), Pair(pair.first * 2, pair.second)
    assert call(fresh, other, 0.5) == _reference(fresh, other, 0.5)
    assert call.last[0] is entry, "the same overload"
    assert _remembered(call)[0] is fresh and _remembered(call)[1] is other


def test_two_callers_taking_turns_each_get_their_own_result(pair):
    call = TypedCall(_weighted)
    mine, theirs = (np.ones(4), pair), (np.full(4, 3.0), Pair(np.ones(4), np.zeros(4)))
    for _ in range(3):
        for values, weights in (mine, theirs):
            assert call(values, weights, 1.0) == _reference(values, weights, 1.0)
            assert _remembered(call)[0] is values


@pytest.mark.parametrize(
    "values",
    [
        np.array([1, 2, 3, 4], dtype=np.int64),  # another dtype
        np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])[::2],  # not contiguous
        np.array([1.0, 2.0, 3.0, 4.0], dtype=np.float32),
    ],
    ids=["int64", "strided", "float32"],
)
def test_an_argument_of_another_kind_goes_back_through_numba(pair, values):
    call = TypedCall(_weighted)
    call(np.ones(4), pair, 1.0)
    first = call.last[0]
    assert call(values, pair, 1.0) == _reference(values, pair, 1.0)
    assert call.last[0] is not first, "typed again: another overload"
    assert call(values, pair, 2.0) == _reference(values, pair, 2.0)


def test_a_scalar_of_another_type_is_typed_again(pair):
    call = TypedCall(_weighted)
    values = np.ones(4)
    assert call(values, pair, 2.0) == _reference(values, pair, 2.0)
    first = call.last[0]
    assert call(values, pair, 2) == _reference(values, pair, 2)  # an int: typed as int64
    assert call.last[0] is not first


def test_a_tuple_of_another_size_or_kind_is_typed_again(pair):
    call = TypedCall(_weighted)
    values = np.ones(4)
    call(values, pair, 1.0)
    plain = (pair.first, pair.second)  # a tuple, not the named one
    assert call(values, plain, 1.0) == _reference(values, pair, 1.0)
    assert type(_remembered(call)[1]) is tuple


def test_arguments_numba_converts_are_not_remembered():
    @numba.njit
    def twice(x):
        return 2.0 * x

    twice(1.5)
    twice.disable_compile()  # an int now runs the float overload, converted
    call = TypedCall(twice)
    assert call(3) == 6.0
    assert call.last is None
    assert call(4) == 8.0


def test_a_compile_error_is_numbas_own():
    call = TypedCall(_weighted)
    with pytest.raises(numba.core.errors.TypingError):
        call("not an array", None, 1.0)
    assert call.last is None
