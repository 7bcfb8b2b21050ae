"""What a planner sees of the ego vehicle's world: the observation of the Gymnasium
environments (``maya_mj.bridge.envs``) and of the scoring suite (``maya_mj.bridge.score``).

- ``ego``: speed (m/s), planned acceleration, lane offset (m, left of the lane's centre),
  heading against the lane (rad), lane width, and the planner's intent for the situation;
- ``vehicles``: the nearest others in the ego frame (x forward, y left): x, y, relative
  velocity along x and y, relative yaw, and 1 for a present row;
- ``map``: points of the centre lines of the ego's lane and its left and right neighbours,
  every ``MAP_SPACING`` m ahead, in the ego frame, with a mask;
- ``lidar``: the range of every ray of the roof LIDAR; ``camera``: the dash camera image.
"""

from __future__ import annotations

import math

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
    """The observation of the ego vehicle in ``sim`` (see the module's docstring)."""
    ego = sim.ego
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    out = {}
    if "ego" in observations:
        heading = math.remainder(ego.yaw - float(ego.lane.heading_at(ego.s)), 2 * math.pi)
        out["ego"] = np.array(
            [ego.speed, ego.planned_accel, ego.d, heading, ego.lane.width, int(ego.intent)],
            np.float32,
        )
    if "vehicles" in observations:
        rows = []
        vx, vy = ego.speed * c, ego.speed * s
        for agent in sim.agents.values():
            if agent.slot == EGO_SLOT:
                continue
            dx, dy = agent.x - ego.x, agent.y - ego.y
            ux = agent.speed * math.cos(agent.yaw) - vx
            uy = agent.speed * math.sin(agent.yaw) - vy
            rows.append(
                (
                    dx * dx + dy * dy,
                    [
                        c * dx + s * dy,
                        -s * dx + c * dy,
                        c * ux + s * uy,
                        -s * ux + c * uy,
                        math.remainder(agent.yaw - ego.yaw, 2 * math.pi),
                        1.0,
                    ],
                )
            )
        rows.sort(key=lambda r: r[0])
        table = np.zeros((num_vehicles, 6), np.float32)
        for k, (_, row) in enumerate(rows[:num_vehicles]):
            table[k] = row
        out["vehicles"] = table
    if "map" in observations:
        points = np.zeros((3, map_points, 3), np.float32)
        for row, lane_id in enumerate([ego.lane.left, ego.lane.id, ego.lane.right]):
            if lane_id is None or lane_id not in sim.map.lanes:
                continue
            lane = sim.map.lanes[lane_id]
            s0, _ = lane.centre.project_near(ego.x, ego.y, ego.s, 30.0)
            stations = s0 + MAP_SPACING * np.arange(map_points)
            inside = stations <= lane.length
            xy = lane.position(np.minimum(stations, lane.length))
            dx, dy = xy[:, 0] - ego.x, xy[:, 1] - ego.y
            points[row, :, 0] = np.where(inside, c * dx + s * dy, 0.0)
            points[row, :, 1] = np.where(inside, -s * dx + c * dy, 0.0)
            points[row, :, 2] = inside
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
