"""What a run compares: the uncontrolled base case, or CoMC with a plan mode and a strategy.

A :class:`Case` is data with a ``label``, the name results use for it (``base``, ``comc``,
``comc-adaptive``, ``comc-<strategy>[-adaptive]``); code asks ``is_controlled`` instead of
comparing labels, and :func:`Case.parse` reads a label back.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from comc_sumo.controller.planner import PLAN_MODES
from comc_sumo.controller.strategy import DEFAULT_STRATEGY, STRATEGIES
from comc_sumo.errors import ComcError


class CaseKind(Enum):
    BASE = "base"
    COMC = "comc"
    ALINEA = "alinea"  # ALINEA ramp metering (comc_sumo.metering): no CoMC controller


KINDS = tuple(k.value for k in CaseKind)


class CaseError(ComcError):
    """An unknown case, plan mode or strategy; the message lists the known ones."""


@dataclass(frozen=True)
class Case:
    kind: CaseKind
    plan_mode: str = "fixed"  # CoMC only
    strategy: str = DEFAULT_STRATEGY  # CoMC only

    def __post_init__(self) -> None:
        if self.plan_mode not in PLAN_MODES:
            raise CaseError(
                f"unknown plan mode {self.plan_mode!r}: give one of {', '.join(PLAN_MODES)}"
            )
        if self.strategy not in STRATEGIES:
            raise CaseError(
                f"unknown strategy {self.strategy!r}: give one of {', '.join(STRATEGIES)}"
            )
        if self.kind is not CaseKind.COMC and (
            self.plan_mode != "fixed" or self.strategy != DEFAULT_STRATEGY
        ):
            raise CaseError(
                f"the {self.kind.value} case has no plan mode or strategy: it runs no CoMC"
            )

    @classmethod
    def named(cls, kind: str, plan_mode: str = "fixed", strategy: str = DEFAULT_STRATEGY) -> Case:
        """The case a user asks for by kind (``base`` or ``comc``); the base case ignores
        plan mode and strategy."""
        try:
            k = CaseKind(kind)
        except ValueError:
            raise CaseError(f"unknown case {kind!r}: give one of {', '.join(KINDS)}") from None
        return cls(k) if k is not CaseKind.COMC else cls(k, plan_mode, strategy)

    @classmethod
    def parse(cls, label: str) -> Case:
        """The case a results label names (the inverse of :attr:`label`)."""
        kind, *rest = label.split("-")
        mode = "fixed"
        if rest and rest[-1] in PLAN_MODES:
            mode = rest.pop()
        strategy = "-".join(rest) or DEFAULT_STRATEGY
        case = cls.named(kind, mode, strategy)
        if case.label != label:
            raise CaseError(f"case label {label!r} is not one this version writes")
        return case

    @property
    def is_controlled(self) -> bool:
        """The CoMC controller runs."""
        return self.kind is CaseKind.COMC

    @property
    def is_metered(self) -> bool:
        """The ramp meter runs (on the metered network)."""
        return self.kind is CaseKind.ALINEA

    @property
    def label(self) -> str:
        if not self.is_controlled:
            return self.kind.value
        parts = [self.kind.value]
        if self.strategy != DEFAULT_STRATEGY:
            parts.append(self.strategy)
        if self.plan_mode != "fixed":
            parts.append(self.plan_mode)
        return "-".join(parts)

    @property
    def study_reference(self) -> str | None:
        """Which of the study's published result sets this case is compared with."""
        if self.kind is CaseKind.BASE:
            return "base"
        if self.kind is CaseKind.ALINEA:
            return None  # the study has no metering
        return "comc" if (self.plan_mode, self.strategy) == ("fixed", DEFAULT_STRATEGY) else None


BASE = Case(CaseKind.BASE)
COMC = Case(CaseKind.COMC)
ALINEA = Case(CaseKind.ALINEA)


def kind_of(label: str) -> CaseKind | None:
    """The kind of case a results label names; None for a label this version does not write."""
    try:
        return Case.parse(label).kind
    except ComcError:
        return None


def strategy_names(text: str) -> list[str]:
    """The strategies of a ``--controller`` list, each known and named once."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    for name in names or [text]:
        if name not in STRATEGIES:
            raise CaseError(f"--controller {name!r}: give one or more of {', '.join(STRATEGIES)}")
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise CaseError(f"--controller {text!r} names {twice} twice: give each once")
    return names
