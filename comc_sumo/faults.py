"""Communication faults between the controller and the vehicles, as scenario data (issue 16).

``[faults]`` in a scenario file (all off by default):

* ``command_delay_s``: every command reaches its vehicle this much later (V2I latency);
* ``command_loss``: each command message is lost with this probability (the vehicle keeps
  its previous command; the controller learns it only from what it observes);
* ``noncompliant``: each vehicle the controller commands ignores all its commands with this
  probability (it drives on its own models), drawn once per vehicle.

:class:`FaultyLink` stands between the controller and the simulator: reading passes straight
through, commands to vehicles go through the faults. The lane-change ban is infrastructure
(the road's markings), not a message to a vehicle, and is not affected. Faults are drawn from
a stream of their own, seeded by the run's seed, so base and CoMC still see the same arrivals.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from comc_sumo.errors import ParameterError
from comc_sumo.params import is_number

FAULT_STREAM = 16  # the seed sequence's second word for the fault stream
MAX_DELAY_S = 10.0
# the Simulator's commands to a vehicle (its first argument is the vehicle's id)
VEHICLE_COMMANDS = (
    "stop_at",
    "cancel_stop",
    "command_speed",
    "release_speed",
    "set_lane_change_mode",
    "set_accel",
    "set_speed_factor",
    "set_type",
    "set_lc_parameter",
)


@dataclass(frozen=True)
class FaultSettings:
    command_delay_s: float = 0.0
    command_loss: float = 0.0
    noncompliant: float = 0.0

    def __post_init__(self) -> None:
        if not (is_number(self.command_delay_s) and 0 <= self.command_delay_s <= MAX_DELAY_S):
            raise ParameterError(
                f"faults.command_delay_s = {self.command_delay_s!r}: give seconds in "
                f"[0, {MAX_DELAY_S:g}]"
            )
        for name in ("command_loss", "noncompliant"):
            v = getattr(self, name)
            if not (is_number(v) and 0 <= v <= 1):
                raise ParameterError(f"faults.{name} = {v!r}: give a probability in [0, 1]")

    @property
    def any(self) -> bool:
        return bool(self.command_delay_s or self.command_loss or self.noncompliant)

    @classmethod
    def from_table(cls, table: dict[str, Any], where: str) -> FaultSettings:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ParameterError(
                f"{where}: [faults] has no key {unknown[0]!r}; known: {', '.join(sorted(known))}"
            )
        try:
            return cls(**table)
        except (ParameterError, TypeError) as exc:
            raise ParameterError(f"{where}: {exc}") from None


NO_FAULTS = FaultSettings()


class FaultyLink:
    """The controller's simulator, with its commands to vehicles sent over a faulty link.

    Call :meth:`deliver` once a step, before the controller's step: commands whose delay
    has run out reach their vehicles then (in the order they were sent)."""

    def __init__(self, sim, faults: FaultSettings, seed: int) -> None:
        self._sim, self.faults = sim, faults
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, FAULT_STREAM]))
        self._compliant: dict[str, bool] = {}
        self._queue: list[tuple[float, int, str, tuple]] = []
        self._order = itertools.count()
        self.counts = {"sent": 0, "lost": 0, "ignored": 0, "delayed": 0}
        self.noncompliant: set[str] = set()

    def __getattr__(self, name: str):
        attr = getattr(self._sim, name)
        if name not in VEHICLE_COMMANDS:
            return attr  # reading, the ban, showing: straight through
        return lambda *args: self._send(name, args)

    @property
    def time_s(self) -> float:
        return self._sim.time_s

    def _send(self, name: str, args: tuple) -> None:
        self.counts["sent"] += 1
        veh = args[0]
        if not self._complies(veh):
            self.counts["ignored"] += 1
            return
        if self.faults.command_loss and self._rng.random() < self.faults.command_loss:
            self.counts["lost"] += 1
            return
        if self.faults.command_delay_s > 0:
            self.counts["delayed"] += 1
            due = self._sim.time_s + self.faults.command_delay_s
            heapq.heappush(self._queue, (due, next(self._order), name, args))
            return
        self._apply(name, args)

    def _complies(self, veh: str) -> bool:
        if veh not in self._compliant:
            ok = not (self.faults.noncompliant and self._rng.random() < self.faults.noncompliant)
            self._compliant[veh] = ok
            if not ok:
                self.noncompliant.add(veh)
        return self._compliant[veh]

    def deliver(self) -> None:
        """Apply the delayed commands that are due (a vehicle gone by then gets nothing)."""
        t = self._sim.time_s
        while self._queue and self._queue[0][0] <= t + 1e-9:
            _, _, name, args = heapq.heappop(self._queue)
            if self._sim.state(args[0]) is not None:
                self._apply(name, args)

    def _apply(self, name: str, args: tuple) -> None:
        getattr(self._sim, name)(*args)

    def summary(self) -> dict:
        return {
            "fault_commands_sent": self.counts["sent"],
            "fault_commands_lost": self.counts["lost"],
            "fault_commands_ignored": self.counts["ignored"],
            "fault_commands_delayed": self.counts["delayed"],
            "fault_noncompliant_vehicles": len(self.noncompliant),
        }
