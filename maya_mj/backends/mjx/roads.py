"""Where a vehicle is on the MJX backend's map (:mod:`maya_mj.world.road_tables`), in JAX.

A vehicle's ``s`` is the station on its road's reference line, which every lane of the
road shares, and ``d`` its offset from its lane's centre. The CPU backend projects onto each
lane's own centre line instead; on a curve the two stations differ by the lane's offset
times the heading change (a few per cent at the realistic highway's tightest bends, on
average nothing), and on a straight road not at all.

The reference lines are polylines, searched as
:meth:`maya_mj.world.lanes.Polyline.project_near` searches them (the same window and
segment rule, on a fixed number of segments), so a projection here agrees with the CPU's on
the same polyline to rounding. A map is a pytree: one map shared by all worlds, or a stack
of maps with a leading world axis, one per world (each episode of the realistic variant
draws its own road).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from maya_mj.world.road_tables import Roads


def window_segments(window: float, shortest_segment: float) -> int:
    """How many segments a search of ``window`` m either side of a hint can span."""
    return int(math.ceil(2.0 * window / shortest_segment)) + 2


def _search(roads: Roads, road, value, right: bool = False):
    """``np.searchsorted(stations, value, side)`` on reference line ``road`` by bisection
    of a fixed depth, reading one entry a step (a vehicle's row is never copied out)."""
    size = roads.stations.shape[-1]
    lo, hi = jnp.zeros((), jnp.int32), jnp.full((), size, jnp.int32)
    for _ in range(max(1, size).bit_length()):
        mid = (lo + hi) // 2
        entry = roads.stations[road, jnp.minimum(mid, size - 1)]
        below = entry <= value if right else entry < value
        go = lo < hi
        lo = jnp.where(go & below, mid + 1, lo)
        hi = jnp.where(go & ~below, mid, hi)
    return lo


def _segment(roads: Roads, road, s):
    """The segment that station ``s`` lies on, the end ones reaching on past the ends
    (``Polyline._segment``)."""
    last = roads.stations.shape[-1] - 2
    return jnp.clip(_search(roads, road, s, right=True) - 1, 0, last)


def project_near(roads: Roads, road, x, y, s_hint, window: float, segments: int):
    """Station and offset ``(s, e)`` of point ``(x, y)`` on reference line ``road``: the
    nearest point over the segments within ``window`` m of ``s_hint`` (``segments`` from
    :func:`window_segments`). One vehicle; ``vmap`` it over many."""
    last = roads.stations.shape[-1] - 2
    k0 = jnp.clip(_search(roads, road, s_hint - window) - 1, 0, last)
    k1 = jnp.maximum(jnp.minimum(_search(roads, road, s_hint + window), last), k0)
    best = (jnp.inf, 0.0, 0.0)
    for i in range(segments):
        k = jnp.minimum(k0 + i, last)
        ux, uy = roads.direction[road, k, 0], roads.direction[road, k, 1]
        rx, ry = x - roads.points[road, k, 0], y - roads.points[road, k, 1]
        along = rx * ux + ry * uy
        along = jnp.where((along < 0.0) & (k > 0), 0.0, along)
        length = roads.segment_length[road, k]
        along = jnp.where((along > length) & (k < last), length, along)
        gx, gy = rx - along * ux, ry - along * uy
        distance = gx * gx + gy * gy
        better = (k0 + i <= k1) & (distance < best[0])
        best = (
            jnp.where(better, distance, best[0]),
            jnp.where(better, roads.stations[road, k] + along, best[1]),
            jnp.where(better, ux * gy - uy * gx, best[2]),
        )
    return best[1], best[2]


def position(roads: Roads, road, s, e):
    """World ``(x, y)`` at station ``s`` and offset ``e`` of reference line ``road``
    (:meth:`Polyline.position`: straight on past the ends). One point."""
    k = _segment(roads, road, s)
    ux, uy = roads.direction[road, k, 0], roads.direction[road, k, 1]
    along = s - roads.stations[road, k]
    return (
        roads.points[road, k, 0] + ux * along - uy * e,
        roads.points[road, k, 1] + uy * along + ux * e,
    )


def heading(roads: Roads, road, s):
    """Tangent heading at station ``s`` (:meth:`Polyline.heading_at`: interpolated between
    the way points' headings, clamped to the line). One point."""
    s = jnp.clip(s, 0.0, roads.stations[road, -1])
    k = _segment(roads, road, s)
    s0, s1 = roads.stations[road, k], roads.stations[road, k + 1]
    h0, h1 = roads.point_heading[road, k], roads.point_heading[road, k + 1]
    return h0 + (h1 - h0) * (s - s0) / (s1 - s0)


def curvature(roads: Roads, road, s, offset):
    """Curvature at station ``s`` of the lane ``offset`` m left of reference line ``road``:
    the line's (its table, as :meth:`Polyline.curvature_near`) over ``1 - k offset``, the
    parallel curve's."""
    size = roads.curvature.shape[-1]
    k = jnp.clip(jnp.floor(s).astype(jnp.int32), 0, size - 1)
    kappa = roads.curvature[road, k]
    return kappa / (1.0 - kappa * offset)
