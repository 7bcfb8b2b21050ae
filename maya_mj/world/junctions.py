"""Who may not enter a junction while whom is in it: the crossings of its connectors."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from maya_mj.world.hd_map import HDMap
from maya_mj.world.lanes import LaneKind


def connector_conflicts(hd_map: HDMap) -> dict[str, list[str]]:
    """Connectors whose paths cross, other than a left turn and the oncoming traffic it
    yields to (handled by gap acceptance): a vehicle may not enter while another is on one.
    Both backends' planners read it: the CPU's by lane id, the MJX tables by index."""
    connectors = [lane for lane in hd_map.lanes.values() if lane.kind == LaneKind.CONNECTOR]
    conflicts: dict[str, list[str]] = defaultdict(list)
    for i, a in enumerate(connectors):
        for b in connectors[i + 1 :]:
            if a.predecessors == b.predecessors or a.successors == b.successors:
                continue
            if b.id in a.yields_to or a.id in b.yields_to:
                continue
            pa, pb = a.centre.points, b.centre.points
            if np.linalg.norm(pa.mean(0) - pb.mean(0)) > 60:
                continue
            gaps = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=-1)
            if gaps.min() < 2.5:
                conflicts[a.id].append(b.id)
                conflicts[b.id].append(a.id)
    return dict(conflicts)
