"""What a driver sees, for every vehicle at once: the vehicles on each lane, the leader
ahead and the follower behind, and the stops ahead (red lights, junctions without a gap,
lane ends).

The planner asks this of every vehicle every control tick, so it is compiled code over
flat arrays: the map's lanes as :class:`~maya_mj.world.packed.PackedLanes` rows, the
vehicles as rows of :data:`SEEN` columns (where each is, as sensed) and the lanes' occupants
as an :class:`Occupancy` (each lane's vehicles sorted by station, in the order the vehicles
come where two share a station). A vehicle changing lanes is on both lanes until its body
has left the source lane (and, with ``lane_change_notice="body"``, on the target lane only
once its body is in it).
"""

from __future__ import annotations

import math

import numpy as np

from maya_mj.numba_cache import njit_cached_by_sources
from maya_mj.traffic.agent import Agent
from maya_mj.traffic.planner import config
from maya_mj.traffic.planner.config import FORK_LENGTH, STOP_LINE_MARGIN, Obstacle, PlannerConfig
from maya_mj.world import packed as packed_module
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane
from maya_mj.world.packed import (
    APPROACH,
    CONFLICTS,
    LENGTH,
    LIGHT,
    PREDECESSORS,
    SINK,
    STOP_LINE,
    SUCCESSORS,
    TURNS_LEFT,
    WIDTH,
    YIELDS_TO,
    PackedLanes,
)  # fmt: skip
from maya_mj.world.road_tables import RED, YELLOW

# Compiled with the constants of the planner's options and the packed lanes inlined: an edit
# of either file recompiles these too.
_compiled = njit_cached_by_sources(__file__, config.__file__, packed_module.__file__)

# The columns of the rows of vehicles as sensed (:func:`occupancy_entries`): the lane's row,
# the station and offset on it, the chassis's length and width, the speed, whether a lane
# change runs, its source lane's row and the station there (where the body is over it).
(SEEN_LANE, SEEN_S, SEEN_D, SEEN_LENGTH, SEEN_WIDTH, SEEN_SPEED, SEEN_CHANGING, SEEN_SOURCE,
 SEEN_S_SOURCE) = range(9)  # fmt: skip
SEEN = 9


@_compiled
def occupancy_entries(seen, lane_width, notice_body):
    """(lane, station, vehicle) of every vehicle on every lane it occupies, as the
    vehicles come (each one's own lane first)."""
    n = seen.shape[0]
    lane = np.empty(2 * n, dtype=np.int64)
    station = np.empty(2 * n)
    vehicle = np.empty(2 * n, dtype=np.int64)
    count = 0
    for v in range(n):
        row = seen[v]
        changing = row[SEEN_CHANGING] != 0.0
        own = int(row[SEEN_LANE])
        d = abs(row[SEEN_D])
        if not changing or not notice_body or d < 0.5 * (lane_width[own] + row[SEEN_WIDTH]):
            lane[count], station[count], vehicle[count] = own, row[SEEN_S], v
            count += 1
        if changing and d > 0.5 * row[SEEN_WIDTH]:
            lane[count], station[count] = int(row[SEEN_SOURCE]), row[SEEN_S_SOURCE]
            vehicle[count] = v
            count += 1
    return lane[:count], station[:count], vehicle[:count]


@_compiled
def sort_by_lane(lane, station, vehicle, lanes):
    """(start, station, vehicle): lane ``k``'s occupants are ``start[k]:start[k + 1]``,
    by station, in the order given where stations are equal (a stable sort, as Python's)."""
    order = np.argsort(station, kind="mergesort")
    start = np.zeros(lanes + 1, dtype=np.int64)
    for e in range(lane.shape[0]):
        start[lane[e] + 1] += 1
    for k in range(lanes):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    sorted_station = np.empty(station.shape[0])
    sorted_vehicle = np.empty(station.shape[0], dtype=np.int64)
    for e in order:
        k = lane[e]
        sorted_station[fill[k]], sorted_vehicle[fill[k]] = station[e], vehicle[e]
        fill[k] += 1
    return start, sorted_station, sorted_vehicle


@_compiled
def light_state(light, t, offset, duration, state):
    """:meth:`~maya_mj.world.traffic_lights.TrafficLight.phase_at`'s state of light row
    ``light`` at ``t``, as a :mod:`~maya_mj.world.road_tables` code, from its padded plan
    (phases of no duration never show)."""
    cycle, last = 0.0, 0
    for k in range(duration.shape[1]):
        cycle += duration[light, k]
        if duration[light, k] > 0.0:
            last = k
    into = (t + offset[light]) % cycle
    for k in range(last + 1):
        if into < duration[light, k]:
            return state[light, k]
        into -= duration[light, k]
    return state[light, last]


@_compiled
def leader_along(v, own_length, route, offsets, count, length, speed, start, station,
                 occupant, lists, starts, items):  # fmt: skip
    """(gap, speed, vehicle) of the nearest vehicle ahead of vehicle ``v`` (``own_length``
    long; -1 for one that is none of the occupants) along the lanes
    ``route[:count]`` (each with the distance from ``v`` to its start); ``(inf, 0, -1)``
    where there is none. Where the route forks, a vehicle that has just taken another
    branch is still in the way until the branches part (``FORK_LENGTH`` m)."""
    for k in range(count):
        lane, offset = route[k], offsets[k]
        best_gap, best_speed, best = math.inf, 0.0, -1
        for e in range(start[lane], start[lane + 1]):
            other = occupant[e]
            distance = offset + station[e]
            if other == v or (k == 0 and distance <= 0.0):
                continue
            gap = distance - 0.5 * (own_length + length[other])
            if best < 0 or gap < best_gap:
                best_gap, best_speed, best = gap, speed[other], other
        if k > 0:
            r = lists[route[k - 1], SUCCESSORS]
            for q in range(starts[r], starts[r + 1]):
                sibling = items[q]
                if sibling == lane:
                    continue
                for e in range(start[sibling], start[sibling + 1]):
                    other = occupant[e]
                    if station[e] >= FORK_LENGTH or other == v:
                        continue
                    gap = offset + station[e] - 0.5 * (own_length + length[other])
                    if best < 0 or gap < best_gap:
                        best_gap, best_speed, best = gap, speed[other], other
        if best >= 0:
            return best_gap, best_speed, best
    return math.inf, 0.0, -1


@_compiled
def follower_at(v, own_length, lane, s, length, speed, start, station, occupant, numbers,
                lists, starts, items):  # fmt: skip
    """(gap, speed, vehicle) of the nearest vehicle behind station ``s`` of ``lane`` (and on
    its predecessors), for vehicle ``v``; ``(inf, 0, -1)`` where there is none. One exactly
    abreast counts, with a negative gap: a car beside must not be invisible to a lane
    change's gap check (the initial spawn puts cars on adjacent lanes at the same
    stations)."""
    best_gap, best_speed, best = math.inf, 0.0, -1
    for e in range(start[lane], start[lane + 1]):
        other = occupant[e]
        if other == v or station[e] > s:
            continue
        best = other
        best_gap, best_speed = s - station[e] - 0.5 * (own_length + length[other]), speed[other]
    if best < 0:
        r = lists[lane, PREDECESSORS]
        for q in range(starts[r], starts[r + 1]):
            previous = items[q]
            last = -1  # the previous lane's last occupant other than v
            for e in range(start[previous], start[previous + 1]):
                if occupant[e] != v:
                    last = e
            if last < 0:
                continue
            other = occupant[last]
            distance = s + numbers[previous, LENGTH] - station[last]
            gap = distance - 0.5 * (own_length + length[other])
            if best < 0 or gap < best_gap:
                best_gap, best_speed, best = gap, speed[other], other
    return best_gap, best_speed, best


@_compiled
def junction_blocked(connector, gap_acceptance, lane_of, next_of, speed, start, station,
                     occupant, numbers, lists, starts, items):  # fmt: skip
    """Whether entering ``connector`` now would cross a vehicle with right of way: one on a
    connector that crosses it, or, where it yields (an unprotected left turn), one oncoming
    on the connector it yields to or headed for it and due within ``gap_acceptance`` s. A
    vehicle standing at the line counts: it may go the moment it has green."""
    r = lists[connector, CONFLICTS]
    for q in range(starts[r], starts[r + 1]):
        other_lane = items[q]
        if start[other_lane + 1] > start[other_lane]:
            return True
    r = lists[connector, YIELDS_TO]
    for q in range(starts[r], starts[r + 1]):
        other_lane = items[q]
        if start[other_lane + 1] > start[other_lane]:
            return True
        approach = lists[other_lane, APPROACH]
        for e in range(start[approach], start[approach + 1]):
            other = occupant[e]
            if lane_of[other] != approach or next_of[other] != other_lane:
                continue
            time_to_junction = (numbers[approach, LENGTH] - station[e]) / max(speed[other], 2.0)
            if time_to_junction < gap_acceptance:
                return True
    return False


@_compiled
def stop_ahead(v, route, offsets, count, comfort_decel, gap_acceptance, t, lane_of, next_of,
               length, speed, start, station, occupant, numbers, lists, starts, items,
               light_offset, phase_duration, phase_state):  # fmt: skip
    """(gap, True) to a stop line vehicle ``v`` must not pass (a red or stoppable yellow
    light, an unprotected left turn without a gap, a busy junction) or a lane end it must
    stop at, along ``route[:count]``; ``(0, False)`` where there is none. A lane that ends
    (a merge, a dead end without a turn) is a stop only once it is time to brake
    comfortably for it; until then a lane change may still come."""
    own = max(speed[v], 0.0)
    for k in range(count):
        lane = route[k]
        end = offsets[k] + numbers[lane, LENGTH]  # distance to this lane's end
        if end < -1.0:
            continue
        has_next = k + 1 < count
        if lists[lane, STOP_LINE] != 0 and has_next:
            following = route[k + 1]
            must_stop = False
            light = lists[lane, LIGHT]
            if light >= 0:
                state = light_state(light, t, light_offset, phase_duration, phase_state)
                comfortable = own * own / (2.0 * comfort_decel * 1.5)
                if state == RED and end > -0.5:
                    must_stop = True
                elif state == YELLOW and (end > comfortable or lists[following, TURNS_LEFT] != 0):
                    must_stop = end > -0.5
            if not must_stop and end > -0.5 and end < 40.0:
                must_stop = junction_blocked(
                    following, gap_acceptance, lane_of, next_of, speed, start, station,
                    occupant, numbers, lists, starts, items,
                )  # fmt: skip
            if must_stop:
                return end - 0.5 * length[v] - STOP_LINE_MARGIN, True
        if not has_next and lists[lane, SINK] == 0:
            braking = own * own / (2.0 * comfort_decel)
            if end < max(30.0, braking + 10.0):
                return end - 0.5 * length[v] - STOP_LINE_MARGIN, True
            return 0.0, False
    return 0.0, False


class Occupancy:
    """Which vehicles are on which lane, at which station, for one control tick: the
    compiled planner's arrays, and a lane's occupants by lane id for Python callers."""

    def __init__(self, agents: list[Agent], seen: np.ndarray, start, station, occupant,
                 index: dict[str, int]) -> None:  # fmt: skip
        self.agents = agents
        self.length = np.ascontiguousarray(seen[:, SEEN_LENGTH])
        self.speed = np.ascontiguousarray(seen[:, SEEN_SPEED])
        self.start, self.station, self.occupant = start, station, occupant
        self._index = index
        self._rows: dict[int, int] | None = None
        self._lists: dict[str, list[tuple[float, Agent]]] = {}

    def __getitem__(self, lane_id: str) -> list[tuple[float, Agent]]:
        """The occupants of lane ``lane_id`` as (station, agent), by station: one list a
        lane, which a caller may add to (a spawn), as to a dict of lists. What is added
        there is for that caller's reading only: the compiled queries
        (:meth:`Perception.follower`, :meth:`Perception.leader_on`) read the arrays."""
        entries = self._lists.get(lane_id)
        if entries is None:
            k = self._index[lane_id]
            entries = self._lists[lane_id] = [
                (float(self.station[e]), self.agents[self.occupant[e]])
                for e in range(self.start[k], self.start[k + 1])
            ]
        return entries

    def get(self, lane_id: str, default=()) -> list[tuple[float, Agent]]:
        """:meth:`__getitem__`'s list, or ``default`` where the lane has no occupant."""
        return (self[lane_id] if lane_id in self._index else None) or default

    def row(self, agent: Agent) -> int:
        """``agent``'s row in the arrays, -1 if it is none of the occupants."""
        if self._rows is None:
            self._rows = {id(a): v for v, a in enumerate(self.agents)}
        return self._rows.get(id(agent), -1)

    def obstacle(self, found: tuple[float, float, int]) -> Obstacle | None:
        """A compiled query's (gap, speed, vehicle row) as an :class:`Obstacle`, or None."""
        gap, speed, other = found
        return Obstacle(gap, speed, self.agents[other]) if other >= 0 else None


class Perception:
    """The vehicles around each agent, for Python callers (a mixin of :class:`Planner`; the
    planner's own tick asks the compiled functions above directly)."""

    map: HDMap
    cfg: PlannerConfig
    lanes: PackedLanes
    index: dict[str, int]

    def seen_row(self, agent: Agent) -> list:
        """``agent`` as sensed, in :data:`SEEN` columns."""
        change = agent.lane_change
        chassis = agent.params.chassis
        row = [self.index[agent.lane.id], agent.s, agent.d, chassis.length, chassis.width,
               agent.speed, 0.0, 0.0, 0.0]  # fmt: skip
        if change is not None:
            row[SEEN_CHANGING], row[SEEN_SOURCE] = 1.0, self.index[change.source]
            if abs(agent.d) > 0.5 * chassis.width:
                row[SEEN_S_SOURCE] = agent.frenet_on(self.map.lanes[change.source], 30.0)[0]
        return row

    def occupancy(self, agents: list[Agent]) -> Occupancy:
        """Which agents are on which lane, at which station (see the module's notes)."""
        seen = np.array([self.seen_row(agent) for agent in agents]).reshape(-1, SEEN)
        notice_body = self.cfg.lane_change_notice == "body"
        lane, station, vehicle = occupancy_entries(seen, self.lanes.numbers[:, WIDTH], notice_body)
        start, station, occupant = sort_by_lane(lane, station, vehicle, len(self.index))
        return Occupancy(agents, seen, start, station, occupant, self.index)

    def follower(self, agent: Agent, lane: Lane, s: float, occupancy: Occupancy) -> Obstacle | None:
        """The nearest vehicle behind station ``s`` of ``lane`` (and on its predecessors);
        one exactly abreast counts, with a negative gap (:func:`follower_at`)."""
        packed = self.lanes
        return occupancy.obstacle(follower_at(
            occupancy.row(agent), agent.length, self.index[lane.id], s, occupancy.length,
            occupancy.speed, occupancy.start, occupancy.station, occupancy.occupant,
            packed.numbers, packed.lists, packed.starts, packed.items,
        ))  # fmt: skip

    def leader_on(
        self, agent: Agent, lane: Lane, s: float, occupancy: Occupancy
    ) -> Obstacle | None:
        """The nearest vehicle ahead of station ``s`` of ``lane`` and on its first
        successor (with :func:`leader_along`'s rule for a fork's other branch)."""
        packed = self.lanes
        k = self.index[lane.id]
        route, offsets, count = np.array([k, -1]), np.array([-s, lane.length - s]), 1
        if lane.successors:
            route[1], count = self.index[lane.successors[0]], 2
        return occupancy.obstacle(leader_along(
            occupancy.row(agent), agent.length, route, offsets, count, occupancy.length,
            occupancy.speed, occupancy.start, occupancy.station, occupancy.occupant,
            packed.lists, packed.starts, packed.items,
        ))  # fmt: skip
