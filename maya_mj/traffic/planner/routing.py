"""Routes: the lanes ahead of each vehicle, the movement it takes at each junction, the
lanes its route needs it in, and positions along a route."""

from __future__ import annotations

import numpy as np

from maya_mj.numba_cache import njit_cached_by_sources
from maya_mj.traffic import kernels
from maya_mj.traffic.agent import Agent
from maya_mj.traffic.kernels import CPU, MIN_PACE_SPEED
from maya_mj.traffic.planner.config import LOOKAHEAD
from maya_mj.vehicle import scalar_math
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind


class Routing:
    """Each agent's route (a mixin of :class:`Planner`)."""

    map: HDMap
    rng: np.random.Generator

    def route_lanes(self, agent: Agent) -> list[tuple[Lane, float]]:
        """The lanes ahead with the distance from the agent to each one's start."""
        lanes = [(agent.lane, -agent.s)]
        offset = agent.lane.length - agent.s
        for lane_id in agent.route:
            if offset > LOOKAHEAD:
                break
            lane = self.map.lanes[lane_id]
            lanes.append((lane, offset))
            offset += lane.length
        return lanes

    def _update_route(self, agent: Agent) -> None:
        """Keep the route one or two lanes ahead, choosing each junction's movement."""
        lane = agent.lane
        if agent.route and agent.route[0] not in lane.successors:
            agent.route = []
        if not agent.route and lane.successors:
            agent.route = [self._choose_successor(agent, lane)]
        if agent.route:
            nxt = self.map.lanes[agent.route[0]]
            if len(agent.route) < 2 and nxt.successors:
                agent.route.append(
                    nxt.successors[0]
                    if len(nxt.successors) == 1
                    else self._choose_successor(agent, nxt)
                )

    def _choose_successor(self, agent: Agent, lane: Lane) -> str:
        options = [self.map.lanes[s] for s in lane.successors]
        if agent.turn is not None:
            for option in options:
                if option.turn.value == agent.turn:
                    return option.id
        return options[int(self.rng.integers(len(options)))].id

    def exit_lanes(self, road: str) -> list[Lane]:
        """The lanes of ``road`` that lead off it (deceleration lanes of an exit ramp)."""
        return [
            self.map.lanes[i]
            for i in self.map.roads[road].lanes
            if self.map.lanes[i].kind == LaneKind.EXIT_RAMP
        ]

    def wanted_lanes(self, agent: Agent) -> set[str] | None:
        """The lanes of this road from which the route can go on, if the route demands a
        lane change (None: any lane will do)."""
        lane = agent.lane
        if lane.kind == LaneKind.ENTRANCE_RAMP and lane.left and not lane.successors:
            return {lane.left}
        if agent.exiting:
            exits = self.exit_lanes(lane.road)
            if exits:
                if lane in exits:
                    return {lane.id}
                # Into the exit lane from the lane beside it; toward that lane from further.
                beside = {e.id for e in exits if e.left == lane.id}
                return beside or {e.left for e in exits if e.left}
        if agent.turn is None:
            return None
        able = {
            x.id
            for x in self.map.link(lane)
            if any(self.map.lanes[c].turn.value == agent.turn for c in x.successors)
        }
        return able or None


def distance_ahead(speed: float, accel: float, times: np.ndarray) -> np.ndarray:
    """Metres travelled after ``times`` s from ``speed`` at a constant ``accel``; when
    braking, the distance stops growing where the vehicle would stop."""
    travelled = speed * times + 0.5 * accel * times * times
    if accel < 0.0:
        stop_time = speed / -accel
        travelled = np.where(times > stop_time, speed * stop_time / 2, travelled)
    return np.maximum(travelled, 0.0)


def route_positions(
    lanes: list[tuple[Lane, float]], distances: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """Points ``distances`` m ahead along route ``lanes`` (each paired with the distance
    from the vehicle to its start), at lateral ``offsets``."""
    starts = np.array([start for _, start in lanes])
    which = np.clip(np.searchsorted(starts, distances, side="right") - 1, 0, len(lanes) - 1)
    points = np.empty((len(distances), 2))
    for k in np.unique(which):
        lane, start = lanes[k]
        mask = which == k
        points[mask] = lane.position(distances[mask] - start, offsets[mask])
    return points


def moves_toward(hd_map: HDMap, lane: Lane, target: Lane, wanted: set[str]) -> bool:
    """Whether moving from ``lane`` into ``target`` gets closer to a ``wanted`` lane."""
    if target.id in wanted:
        return True
    indices = [hd_map.lanes[w].index for w in wanted]
    return min(abs(target.index - i) for i in indices) < min(abs(lane.index - i) for i in indices)


_quintic = CPU.quintic


@njit_cached_by_sources(__file__, kernels.__file__, scalar_math.__file__)  # the quintic inlined
def planned_travel(times, speed, accel, changing, start_offset, elapsed, duration, wander):
    """(distances, offsets), each (vehicles, len(times)): how far each vehicle gets in
    ``times`` at its planned acceleration (:func:`distance_ahead`), and its planned offset
    on its lane there (:meth:`maya_mj.traffic.agent.Agent.planned_offset`: the lane
    change's quintic, or the driver's drift)."""
    n, m = speed.shape[0], times.shape[0]
    distances, offsets = np.empty((n, m)), np.empty((n, m))
    for v in range(n):
        v0, a = max(speed[v], 0.0), accel[v]
        pace = max(speed[v], MIN_PACE_SPEED)
        for j in range(m):
            t = times[j]
            travelled = v0 * t + 0.5 * a * t * t
            if a < 0.0 and t > v0 / -a:
                travelled = v0 * (v0 / -a) / 2
            travelled = max(travelled, 0.0)
            distances[v, j] = travelled
            if changing[v]:
                u = (elapsed[v] + travelled / pace) / duration[v]
                offsets[v, j] = start_offset[v] * (1.0 - _quintic(u))
            else:
                offsets[v, j] = wander[v]
    return distances, offsets
