"""The CoMC controller: a pure decision core behind one narrow simulator interface.

``simulator`` (what it sees), ``state`` (phases, cycles, members), ``decisions`` (pure
functions), ``strategy`` (pluggable policies; ``paper`` is the default), ``planner`` (fixed
or adaptive plans), ``commands`` (what it tells SUMO), ``running`` (a cycle phase by phase),
``recorder`` (its tables) and ``core`` (the coordinating :class:`CoMCController`).
"""

from comc_sumo.controller.core import CoMCController, ControllerConfig
from comc_sumo.controller.planner import PLAN_MODES
from comc_sumo.controller.simulator import Simulator, VehicleState
from comc_sumo.controller.strategy import DEFAULT_STRATEGY, STRATEGIES

__all__ = [
    "DEFAULT_STRATEGY",
    "PLAN_MODES",
    "STRATEGIES",
    "CoMCController",
    "ControllerConfig",
    "Simulator",
    "VehicleState",
]
