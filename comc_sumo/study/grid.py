"""Where CoMC pays: a grid of demands, each cell a scenario of the study's site.

The grid command (``python -m comc_sumo.grid``) runs base and each case on the same arrivals
in every cell; CoMC only where it has a feasible plan (elsewhere it is skipped with the
reason), and ``report.grid`` makes the map of the change.
"""

from __future__ import annotations

from collections.abc import Sequence

from comc_sumo.errors import ComcError
from comc_sumo.model.drivers import DEFAULT_DRIVER, DriverModel
from comc_sumo.study.controls import comc_plan
from comc_sumo.study.scenario import Scenario, load_scenario, parse_scenario

STUDY = ("1A", "1B", "1C", "2A", "2B", "2C")


def cell_scenario(
    q_m: float, q_r: float, duration_s: float, driver: DriverModel = DEFAULT_DRIVER
) -> Scenario:
    """One cell's scenario; a driver other than the default is named in it."""
    suffix = "" if driver is DEFAULT_DRIVER else f"-{driver.name}"
    return parse_scenario(
        {
            "name": f"grid-qm{q_m:g}-qr{q_r:g}{suffix}",
            "description": f"demand grid cell: {q_m:g} veh/h/lane upstream, {q_r:g} veh/h ramp",
            "duration_s": duration_s,
            "driver": driver.name,
            "demand": {"q_m_vph_per_lane": q_m, "q_r_vph": q_r},
        }
    )


def grid_cells(
    q_ms: Sequence[float],
    q_rs: Sequence[float],
    duration_s: float,
    driver: DriverModel = DEFAULT_DRIVER,
    plan_comc: bool = True,
) -> tuple[list[Scenario], dict[str, str]]:
    """Every cell, and (``plan_comc``) for those without a CoMC plan the site can run, why,
    by cell name: their base and non-CoMC cases still run, so that the grid reaches the
    base's breakdown."""
    cells, no_plan = [], {}
    for q_m in q_ms:
        for q_r in q_rs:
            s = cell_scenario(q_m, q_r, duration_s, driver)
            if plan_comc:
                try:
                    comc_plan(s)
                except ComcError as exc:
                    no_plan[s.name] = str(exc)
            cells.append(s)
    return cells, no_plan


def study_demands() -> dict[str, tuple[float, float]]:
    out = {}
    for name in STUDY:
        s = load_scenario(name)
        out[name] = (s.q_m_vph_per_lane, s.q_r_vph)
    return out
