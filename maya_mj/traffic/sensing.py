"""What the traffic senses of every vehicle at the start of a control tick, in one call.

Each vehicle's pose and forward speed are read off MuJoCo's data, and its Frenet ``(s, d)``
found on the lane the planner has it on, near where its last station and speed put it
(:meth:`~maya_mj.world.lanes.Polyline.project_near`'s search, on the lanes' packed arrays).
A vehicle read and projected in Python costs about a microsecond and a half in attribute
reads, conversions and numba's dispatch; here all of them share one dispatch.
"""

from __future__ import annotations

import math

import numpy as np

from maya_mj.numba_cache import njit_cached_by_sources
from maya_mj.world import lanes, packed
from maya_mj.world.packed import PackedCentres, project_on_line

# The columns of :func:`sense`'s rows in (slot, lane row, last station) and out.
SLOT, LANE, LAST_S = range(3)
X, Y, YAW, SPEED, S, D, UP = range(7)
SENSED = 7
# How far from its predicted station a vehicle's projection looks (m): a tick's error in
# the prediction is centimetres.
WINDOW = 6.0


@njit_cached_by_sources(__file__, packed.__file__, lanes.__file__)
def _sense(
    vehicles, dt, xpos, xmat, qvel, body_id, dof_adr, points, stations, direction,
    segment_length, point_start, out,
):  # fmt: skip
    for i in range(vehicles.shape[0]):
        v = int(vehicles[i, SLOT])
        body, dof = body_id[v], dof_adr[v]
        x, y = xpos[body, 0], xpos[body, 1]
        cos_yaw, sin_yaw = xmat[body, 0], xmat[body, 3]
        speed = qvel[dof] * cos_yaw + qvel[dof + 1] * sin_yaw
        s, d = project_on_line(
            points, stations, direction, segment_length, point_start, int(vehicles[i, LANE]),
            x, y, vehicles[i, LAST_S] + speed * dt, WINDOW,
        )  # fmt: skip
        out[i, X], out[i, Y], out[i, YAW] = x, y, math.atan2(sin_yaw, cos_yaw)
        out[i, SPEED], out[i, S], out[i, D] = speed, s, d
        out[i, UP] = xmat[body, 8]  # the body's z axis, upwards: below a limit it overturned


def sense(
    vehicles: np.ndarray,
    dt: float,
    xpos: np.ndarray,
    xmat: np.ndarray,
    qvel: np.ndarray,
    body_id: np.ndarray,
    dof_adr: np.ndarray,
    centres: PackedCentres,
) -> np.ndarray:
    """Rows of ``X, Y, YAW, SPEED, S, D, UP`` for the ``vehicles`` rows (``SLOT``, ``LANE``
    a row of ``centres``, ``LAST_S``), ``dt`` s after their last station: the slot's body
    ``body_id[slot]`` and first velocity ``dof_adr[slot]`` in MuJoCo's ``xpos``, ``xmat``
    and ``qvel``."""
    out = np.empty((vehicles.shape[0], SENSED))
    _sense(
        vehicles, float(dt), xpos, xmat, qvel, body_id, dof_adr, centres.points,
        centres.stations, centres.direction, centres.segment_length, centres.point_start, out,
    )  # fmt: skip
    return out
