"""What a driver sees: the vehicles on each lane, the leader ahead and the follower behind,
and the stops ahead (red lights, junctions without a gap, lane ends)."""

from __future__ import annotations

from collections import defaultdict

from maya_mj.traffic.agent import Agent
from maya_mj.traffic.planner.config import FORK_LENGTH, STOP_LINE_MARGIN, Obstacle, PlannerConfig
from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import Lane, LaneKind, Turn
from maya_mj.world.traffic_lights import LightState


class Perception:
    """The vehicles and stops around each agent (a mixin of :class:`Planner`)."""

    map: HDMap
    cfg: PlannerConfig
    _conflicts: dict[str, list[str]]

    def occupancy(self, agents: list[Agent]) -> dict[str, list[tuple[float, Agent]]]:
        """Which agents are on which lane, at which station. A vehicle changing lanes is on
        both lanes until its body has left the source lane (and, with
        ``lane_change_notice="body"``, on the target lane only once its body is in it)."""
        lanes: dict[str, list[tuple[float, Agent]]] = defaultdict(list)
        for agent in agents:
            change = agent.lane_change
            if (
                change is None
                or self.cfg.lane_change_notice == "decision"
                or abs(agent.d) < 0.5 * (agent.lane.width + agent.params.chassis.width)
            ):
                lanes[agent.lane.id].append((agent.s, agent))
            if change is not None and abs(agent.d) > 0.5 * agent.params.chassis.width:
                source = self.map.lanes[change.source]
                hint = agent.s + agent.lane.road_station - source.road_station
                s, _ = source.centre.project_near(agent.x, agent.y, hint, 30.0)
                lanes[source.id].append((s, agent))
        for entries in lanes.values():
            entries.sort(key=lambda e: e[0])
        return lanes

    def leader(
        self,
        agent: Agent,
        occupancy: dict[str, list[tuple[float, Agent]]],
        lanes: list[tuple[Lane, float]],
    ) -> Obstacle | None:
        """The nearest vehicle ahead along ``lanes``.

        Where the route forks, a vehicle that has just taken another branch is still in the
        way until the branches part (``FORK_LENGTH`` m).
        """
        best = None
        for k, (lane, offset) in enumerate(lanes):
            entries = list(occupancy.get(lane.id, ()))
            if k > 0:
                for sibling in lanes[k - 1][0].successors:
                    if sibling != lane.id:
                        entries += [e for e in occupancy.get(sibling, ()) if e[0] < FORK_LENGTH]
            for s, other in entries:
                if other is agent:
                    continue
                distance = offset + s
                if k == 0 and distance <= 0.0:
                    continue
                gap = distance - 0.5 * (agent.length + other.length)
                if best is None or gap < best.gap:
                    best = Obstacle(gap, other.speed, other)
            if best is not None:
                return best
        return None

    def follower(
        self, agent: Agent, lane: Lane, s: float, occupancy: dict[str, list[tuple[float, Agent]]]
    ) -> Obstacle | None:
        """The nearest vehicle behind station ``s`` of ``lane`` (and on its predecessors).
        One exactly abreast counts, with a negative gap: :meth:`leader` takes only those
        ahead, and a car beside must not be invisible to a lane change's gap check (the
        initial spawn puts cars on adjacent lanes at the same stations)."""
        best = None
        for other_s, other in occupancy.get(lane.id, ()):
            if other is agent or other_s > s:
                continue
            best = Obstacle(s - other_s - 0.5 * (agent.length + other.length), other.speed, other)
        if best is None:
            for previous in lane.predecessors:
                entries = [e for e in occupancy.get(previous, ()) if e[1] is not agent]
                if entries:
                    other_s, other = entries[-1]
                    distance = s + self.map.lanes[previous].length - other_s
                    gap = distance - 0.5 * (agent.length + other.length)
                    if best is None or gap < best.gap:
                        best = Obstacle(gap, other.speed, other)
        return best

    def _leader_on(self, agent: Agent, lane: Lane, s: float, occupancy) -> Obstacle | None:
        lanes = [(lane, -s)]
        offset = lane.length - s
        for nxt in lane.successors[:1]:
            lanes.append((self.map.lanes[nxt], offset))
        return self.leader(agent, occupancy, lanes)

    def stop_ahead(
        self, agent: Agent, lanes: list[tuple[Lane, float]], agents_on: dict, t: float
    ) -> Obstacle | None:
        """A stop line the vehicle must not pass (a red or stoppable yellow light, an
        unprotected left turn without a gap, a busy junction) or a lane end it must stop at."""
        speed = max(agent.speed, 0.0)
        for k, (lane, offset) in enumerate(lanes):
            end = offset + lane.length  # distance to this lane's end
            if end < -1.0:
                continue
            following = lanes[k + 1][0] if k + 1 < len(lanes) else None
            if lane.stop_line is not None and following is not None:
                state = self.map.light_state(lane, t)
                must_stop = False
                if state is not None:
                    light, _ = state
                    comfortable = speed * speed / (2.0 * agent.driver.comfort_decel * 1.5)
                    if light == LightState.RED and end > -0.5:
                        must_stop = True
                    elif light == LightState.YELLOW and (
                        end > comfortable or following.turn == Turn.LEFT
                    ):
                        must_stop = end > -0.5
                if not must_stop and end > -0.5 and end < 40.0:
                    must_stop = self._junction_blocked(agent, following, agents_on, t)
                if must_stop:
                    return Obstacle(end - 0.5 * agent.length - STOP_LINE_MARGIN, 0.0, None)
            if following is None and not self._is_sink(lane):
                # A lane that ends (a merge, a dead end without a turn): plan to stop only
                # once it is time to brake comfortably for it; until then a lane change may
                # still come.
                braking = speed * speed / (2.0 * agent.driver.comfort_decel)
                if end < max(30.0, braking + 10.0):
                    return Obstacle(end - 0.5 * agent.length - STOP_LINE_MARGIN, 0.0, None)
                return None
        return None

    def _is_sink(self, lane: Lane) -> bool:
        """Lanes whose end leaves the map (the highway's ends, the exit ramp)."""
        return not lane.successors and lane.kind in (LaneKind.DRIVING, LaneKind.EXIT_RAMP)

    def _junction_blocked(self, agent: Agent, connector: Lane, agents_on: dict, t: float) -> bool:
        """Whether entering ``connector`` now would cross a vehicle with right of way."""
        for other_id in self._conflicts.get(connector.id, ()):
            if agents_on.get(other_id):
                return True
        for other_id in connector.yields_to:
            # Oncoming vehicles on the connector, or headed for it and due within the gap.
            # A vehicle standing at the line counts: it may go the moment it has green.
            if agents_on.get(other_id):
                return True
            approach = self.map.lanes[self.map.lanes[other_id].predecessors[0]]
            for s, other in agents_on.get(approach.id, ()):
                if other.lane is not approach or other.route[:1] != [other_id]:
                    continue
                time_to_junction = (approach.length - s) / max(other.speed, 2.0)
                if time_to_junction < agent.driver.gap_acceptance:
                    return True
        return False
