"""What a planner sees of the ego vehicle's world: the observation of the Gymnasium
environments (``maya_mj.bridge.envs``) and of the scoring suite (``maya_mj.bridge.score``).

- ``ego``: speed (m/s), planned acceleration, lane offset (m, left of the lane's centre),
  heading against the lane (rad), lane width, and the planner's intent for the situation;
- ``vehicles``: the nearest others in the ego frame (x forward, y left): x, y, relative
  velocity along x and y, relative yaw, and 1 for a present row;
- ``map``: points of the centre lines of the ego's left neighbour, its lane and its right
  neighbour (rows in that order), every ``MAP_SPACING`` m ahead, in the ego frame, with a
  mask that is 1 where the lane is there beside and ahead of the ego;
- ``lidar``: the range of every ray of the roof LIDAR; ``camera``: the dash camera image.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from maya_mj.sim import EGO_SLOT, Simulation

OBSERVATIONS = ("ego", "vehicles", "map", "lidar", "camera")
MAP_SPACING = 5.0  # m between the map observation's points


def observe(
    sim: Simulation,
    num_vehicles: int = 8,
    map_points: int = 12,
    observations: tuple[str, ...] = ("ego", "vehicles", "map"),
    sensors=None,
) -> dict:
    """The observation of the ego vehicle in ``sim`` (see the module's docstring).

    Built at every step of an RL loop: the map's points come from one compiled call a lane
    and only the nearest others become rows, a quarter of the time of numpy calls per
    lane and rows for every vehicle (0.12-0.16 ms against 0.46-0.78 ms, 36 vehicles,
    a 2-core VM), the same values bit for bit."""
    ego = sim.ego
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    out = {}
    if "ego" in observations:
        heading = math.remainder(ego.yaw - ego.lane.centre.heading_near(ego.s), 2 * math.pi)
        out["ego"] = np.array(
            [ego.speed, ego.planned_accel, ego.d, heading, ego.lane.width, int(ego.intent)],
            np.float32,
        )
    if "vehicles" in observations:
        out["vehicles"] = _vehicle_table(sim, ego, c, s, num_vehicles)
    if "map" in observations:
        points = np.zeros((3, map_points, 3), np.float32)
        lanes = sim.map.lanes
        for row, lane_id in enumerate([ego.lane.left, ego.lane.id, ego.lane.right]):
            if lane_id is None or lane_id not in lanes:
                continue
            lane = lanes[lane_id]
            centre = lane.centre
            # Beside the ego by the road's stations: a neighbour may run along only part of
            # the lane (the exit's deceleration lane), and its stations start where it does.
            s0 = ego.s + ego.lane.road_station - lane.road_station
            if 0.0 <= s0 <= lane.length:
                s0, _ = centre.project_near(ego.x, ego.y, s0, 30.0)
            _lane_points(
                centre.points, centre.direction, centre.stations, centre.length, s0,
                MAP_SPACING, ego.x, ego.y, c, s, points[row],
            )  # fmt: skip
        out["map"] = points
    if "lidar" in observations:
        scan = sensors.scan()
        ranges = np.full(len(sensors.lidar.directions), sensors.lidar.cfg.range, np.float32)
        ranges[scan.ray] = scan.distance
        out["lidar"] = ranges
    if "camera" in observations:
        frames, _ = sensors.cameras.render(sim.view_data(), sensors.body)
        out["camera"] = frames["dash"]
    return out


def _vehicle_table(sim: Simulation, ego, c: float, s: float, rows: int) -> np.ndarray:
    """The ``rows`` others nearest the ego in its frame: x, y, relative velocity along x
    and y, relative yaw, and 1 for a present row (zeros below). Only the nearest are
    turned into rows: the distances of all cost a tenth of the rows of all."""
    ex, ey = ego.x, ego.y
    others = [a for a in sim.agents.values() if a.slot != EGO_SLOT]
    distance = [(a.x - ex) ** 2 + (a.y - ey) ** 2 for a in others]
    nearest = sorted(range(len(others)), key=distance.__getitem__)[:rows]  # stable: ties
    vx, vy = ego.speed * c, ego.speed * s
    table = np.zeros((rows, 6), np.float32)
    for k, i in enumerate(nearest):
        agent = others[i]
        dx, dy = agent.x - ex, agent.y - ey
        ux = agent.speed * math.cos(agent.yaw) - vx
        uy = agent.speed * math.sin(agent.yaw) - vy
        table[k] = (
            c * dx + s * dy,
            -s * dx + c * dy,
            c * ux + s * uy,
            -s * ux + c * uy,
            math.remainder(agent.yaw - ego.yaw, 2 * math.pi),
            1.0,
        )
    return table


@numba.njit(cache=True)
def _lane_points(points, direction, stations, length, s0, spacing, x, y, c, s, out):
    """Into ``out`` (n, 3), zeros: the centre line's points every ``spacing`` m from
    station ``s0``, in the frame at (x, y) with heading (c, s), and 1 where the line has
    them (:meth:`~maya_mj.world.lanes.Polyline.position`'s arithmetic, point by point)."""
    last = direction.shape[0] - 1
    for i in range(out.shape[0]):
        station = s0 + spacing * i
        if station < 0.0 or station > length:  # before the lane begins or past its end
            continue
        k = min(max(np.searchsorted(stations, station, side="right") - 1, 0), last)
        along = station - stations[k]
        dx = points[k, 0] + direction[k, 0] * along - x
        dy = points[k, 1] + direction[k, 1] * along - y
        out[i, 0] = c * dx + s * dy
        out[i, 1] = -s * dx + c * dy
        out[i, 2] = 1.0
