"""The vehicle type: one CAV with SUMO's Wiedemann 99 car-following (spec 4, sumo-notes).

Every parameter we set, and why:

* ``carFollowModel="W99"``, ``minGap=1.5`` (CC0: SUMO's W99 has no cc0, the standstill
  distance is minGap), ``cc1=0.9`` s (CC1, the headway time), ``length=4.37`` m: the spec's
  values, so that h(v) = (CC0 + L + CC1 v) / v of the optimiser is the simulated headway.
* ``cc2=0`` (following variation): W99's default 4 m is a human driver's perception
  threshold that lets the gap drift by up to 4 m before reacting; an automated vehicle holds
  its gap. Measured on this machine (``benchmarks/headway_check.py``, 2026-12-13): behind a
  leader at 75 / 85 / 100 km/h followers hold h(v) within -0.3 to -0.5 % with cc2 = 0, and
  sit 4.8 to 6.3 % above it with cc2 = 4 m (1.210 s instead of 1.149 s at 85 km/h).
* ``speedDev=0``, ``speedFactor=1``: automated vehicles hold the speed limit exactly
  (120 km/h on the mainline, 60 km/h on the ramp), which is what the plan assumes of the
  outer lane (v_O = 120 km/h). SUMO's default speedDev 0.1 would spread desired speeds by 10 %.
* ``laneChangeModel="LC2013"`` with its defaults: SUMO's standard motorway lane changer
  (strategic changes to follow the route, cooperative changes to let ramp vehicles in, speed
  gain, keep-right). Nothing is tuned.
* accel / decel: W99 uses cc8 (3.5 m/s^2 from standstill) and cc9 (1.5 m/s^2 at 80 km/h) in
  place of accel; ``decel=4.5`` and ``emergencyDecel=9`` are SUMO's passenger-car defaults.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from comc_sumo.errors import ParameterError
from comc_sumo.params import checked_replace, is_number

CAV_TYPE_ID = "cav"


@dataclass(frozen=True)
class VehicleType:
    """SUMO vType attributes of the CAV (see the module docstring for the reasons)."""

    length_m: float = 4.37
    min_gap_m: float = 1.5  # W99 CC0
    cc1_s: float = 0.9
    cc2_m: float = 0.0
    speed_dev: float = 0.0
    speed_factor: float = 1.0
    decel_mps2: float = 4.5
    emergency_decel_mps2: float = 9.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            may_be_zero = f.name in ("cc2_m", "speed_dev", "min_gap_m")
            if not (is_number(value) and (value >= 0 if may_be_zero else value > 0)):
                raise ParameterError(f"vehicle.{f.name} = {value!r} is out of range")

    def replace(self, **changes: Any) -> VehicleType:
        """A copy with some attributes changed (validated like the original)."""
        return checked_replace(self, "vehicle", changes)

    def to_xml(self, type_id: str = CAV_TYPE_ID) -> str:
        return (
            f'<vType id="{type_id}" vClass="passenger" carFollowModel="W99" '
            f'laneChangeModel="LC2013" length="{self.length_m}" minGap="{self.min_gap_m}" '
            f'cc1="{self.cc1_s}" cc2="{self.cc2_m}" speedFactor="{self.speed_factor}" '
            f'speedDev="{self.speed_dev}" decel="{self.decel_mps2}" '
            f'emergencyDecel="{self.emergency_decel_mps2}"/>'
        )
