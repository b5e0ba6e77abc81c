"""What a run is: :class:`RunSpec` (scenario x case x seed and the simulation settings), and the
expansion of a sweep into scenario variants.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from comc_sumo import layout
from comc_sumo.cases import Case
from comc_sumo.errors import ParameterError
from comc_sumo.scenario import Scenario

DEFAULT_STEP_LENGTH_S = 0.1
DEFAULT_DRAIN_S = 1800.0


def package_version() -> str:
    try:
        return version("comc_sumo")
    except PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run's results."""

    scenario: Scenario
    case: Case
    seed: int
    duration_s: float
    step_length_s: float = DEFAULT_STEP_LENGTH_S
    # After the demand stops, the simulation goes on until the network is empty (at most
    # drain_s): every vehicle of the demand is measured, the slowest included.
    drain_s: float = DEFAULT_DRAIN_S

    def __post_init__(self) -> None:
        if not isinstance(self.case, Case):
            raise ParameterError(f"case {self.case!r} must be a Case (comc_sumo.cases)")
        if not (self.duration_s > 0 and math.isfinite(self.duration_s)):
            raise ParameterError(f"duration {self.duration_s!r} s must be > 0")
        if not (0 < self.step_length_s <= 1.0):
            raise ParameterError(f"step length {self.step_length_s!r} s must be in (0, 1]")
        if not (self.drain_s >= 0):
            raise ParameterError(f"drain {self.drain_s!r} s must be >= 0")
        if self.seed < 0:
            raise ParameterError(f"seed {self.seed} must be >= 0")

    def folder(self, out_root: Path) -> Path:
        return layout.run_folder(out_root, self.scenario.name, self.case.label, self.seed)


def sweep_variants(
    scenarios: Sequence[Scenario],
    cases: Sequence[Case],
    penetrations: Sequence[float | None] = (None,),
    rhos: Sequence[float | None] = (None,),
) -> list[tuple[Scenario, Case]]:
    """(scenario variant, case) pairs of a sweep, in run order.

    Each penetration gets its own variant for every case; rho changes only the CoMC plan, so
    the base case runs once per penetration and is shared by every rho.
    """
    out = []
    for s in scenarios:
        for p in penetrations:
            at_p = s.variant(cav_penetration=p)
            for c in cases:
                if c.is_controlled:
                    out += [(at_p.variant(rho=r), c) for r in rhos]
                else:
                    out.append((at_p, c))
    return out
