"""The controller's answer to commands that did not take effect: send them again.

:mod:`comc_sumo.controller.detections` says what looks wrong; :class:`Recovery` sends the
command again, at most once every ``RESEND_AFTER_S`` per vehicle, and counts it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from comc_sumo.controller import detections as det
from comc_sumo.controller.simulator import VehicleState
from comc_sumo.controller.state import RampBook
from comc_sumo.site import Site


class Recovery:
    def __init__(self, commands, site: Site, wp_pos_m: float, length_m: float, ramp: RampBook):
        self.commands, self.site, self.ramp = commands, site, ramp
        self.wp_pos_m, self.length_m = wp_pos_m, length_m
        self._last_sent: dict[str, float] = {}
        self.resent = {"queue": 0, "launch": 0}

    def sent(self, veh: str, t: float) -> None:
        """A command to ``veh`` went out at ``t``: no resend before RESEND_AFTER_S."""
        self._last_sent[veh] = t

    def check_ramp(
        self,
        t: float,
        ramp: Iterable[tuple[str, VehicleState]],
        launch_due: Mapping[str, float],
    ) -> None:
        """Queue vehicles creeping on as W99 get their queue command again; members standing
        at the WP after their launch time (``launch_due``: vehicle -> when it was to start)
        get their "go" again."""
        rows = list(ramp)
        skip = self.ramp.released | self.ramp.human
        for veh in det.creeping_into_queue(rows, self.length_m, self.wp_pos_m, skip):
            if self._resend(veh, t):
                self.commands.queue_at_wp(veh, self.site.ramp_edge, self.wp_pos_m)
                self.resent["queue"] += 1
        for veh in det.standing_at_wp(rows, self.wp_pos_m):
            start = launch_due.get(veh, math.inf)
            if t - start >= det.RESEND_AFTER_S and self._resend(veh, t):
                self.commands.launch(veh)
                self.resent["launch"] += 1

    def _resend(self, veh: str, t: float) -> bool:
        if not det.due_again(t, self._last_sent.get(veh, -math.inf)):
            return False
        self._last_sent[veh] = t
        return True

    def summary(self) -> dict:
        return {
            "resent_queue_commands": self.resent["queue"],
            "resent_launch_commands": self.resent["launch"],
        }
