"""Watching the merge for an obstacle: a vehicle standing on the acceleration lane, or on the
outer lane along the merging area, with the road clear ahead of it (a breakdown, an incident,
a vehicle waiting at the acceleration lane's end).

While there is one the controller starts no cycle and ends a cycle whose platoon has not
launched yet: a platoon sent towards it would stop behind it, or merge beside a lane that does
not move (``docs/faults.md``, "A stalled vehicle").
"""

from __future__ import annotations

from collections.abc import Container
from dataclasses import dataclass

from comc_sumo.controller import detections as det
from comc_sumo.controller.decisions import MERGE_GUARD_REACH_M
from comc_sumo.controller.simulator import Simulator
from comc_sumo.controller.state import Abort
from comc_sumo.site import Site

Rows = list[tuple[str, float, float]]  # (id, x, speed) on one lane


@dataclass(frozen=True)
class Obstacle:
    abort: Abort  # which lane it blocks, as a cycle's abort reason names it
    veh: str
    x_m: float

    @property
    def reason(self) -> str:
        return f"{self.abort.value} ({self.veh} standing at x = {self.x_m:.0f} m)"


class ObstacleWatch:
    """Reads both lanes at each queue check and remembers who stands since when."""

    def __init__(self, sim: Simulator, site: Site) -> None:
        self.sim, self.site = sim, site
        merge = [s for s in site.sections if s.is_merge_area]
        outer = site.sections_overlapping(
            site.mp_x - MERGE_GUARD_REACH_M, site.merge_end_x + MERGE_GUARD_REACH_M
        )
        self._lanes = (
            (Abort.ACCELERATION_LANE_BLOCKED, [(s, 0) for s in merge]),
            (Abort.OUTER_LANE_BLOCKED, [(s, s.outer_lane) for s in outer]),
        )
        self._since: dict[Abort, dict[str, float]] = {abort: {} for abort, _ in self._lanes}
        self.seen: set[str] = set()  # every vehicle judged an obstacle
        self.paused_s = 0.0  # time requests were held back for one

    def update(self, t: float, steered: Container[str] = ()) -> Obstacle | None:
        """The obstacle now, if any (the acceleration lane's first); ``steered``: vehicles the
        controller commands itself (a member the guard holds is not an obstacle)."""
        found = None
        for abort, lanes in self._lanes:
            rows = self._rows(lanes)
            since = self._since[abort] = det.standing_since(rows, self._since[abort], t)
            hit = det.obstacle(rows, since, t, steered)
            if hit is not None and found is None:
                found = Obstacle(abort, *hit)
                self.seen.add(hit[0])
        return found

    def _rows(self, lanes) -> Rows:
        return [
            (veh, s.x0 + st.pos_m, st.speed_mps)
            for s, index in lanes
            for veh, st in self.sim.lane_states(s.lane_id(index))
        ]

    def summary(self) -> dict:
        return {"obstacles_seen": len(self.seen), "paused_for_obstacle_s": self.paused_s}
