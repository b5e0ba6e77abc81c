"""``python -m comc_sumo.grid``: the base and other cases over a grid of demands, and the map
of the change.

``python -m comc_sumo.grid --q-m 1600:2300:100 --q-r 200:600:200 --controller paper,where-pays
--seeds 2 --duration 3600 --out runs/grid`` runs, for every demand cell, the base case and each
case on the same arrivals (CoMC's strategies only where the cell has a feasible plan; one
batch, folders reused like any batch), then writes ``grid.csv`` (all-vehicle delay per cell
and case, change against base) and ``grid.png`` (one map per case, the study's six demands
marked).
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from comc_sumo.cli.common import (
    EXIT_RUNS_FAILED,
    OneLineParser,
    UsageError,
    check_durations,
    out_folder,
    run_main,
)
from comc_sumo.control.comc.strategy import DEFAULT_STRATEGY, STRATEGIES
from comc_sumo.model.drivers import DEFAULT_DRIVER, DRIVERS
from comc_sumo.report.grid import grid_table
from comc_sumo.report.plots import plot_demand_grid
from comc_sumo.study import folders
from comc_sumo.study.batch import exclusive, run_batch
from comc_sumo.study.cases import BASE, Case, CaseKind, case_kind_named, strategies_named
from comc_sumo.study.grid import grid_cells, study_demands
from comc_sumo.study.spec import MAX_SEEDS, RunSpec

PROG = "python -m comc_sumo.grid"
GRID_FILE, GRID_FIGURE = "grid.csv", "grid.png"
MAX_VALUES = 50  # flows per axis: a finer grid is a typo (and days of runs)


def flow_values(text: str, flag: str) -> list[float]:
    """``lo:hi:step`` (inclusive) or ``a,b,c``, in veh/h, each in (0, 6000]."""
    try:
        if ":" in text:
            lo, hi, step = (float(v) for v in text.split(":"))
            if step <= 0 or hi < lo or (hi - lo) / step + 1 > MAX_VALUES:
                raise ValueError
            values = [float(v) for v in np.round(np.arange(lo, hi + step / 2, step), 6)]
        else:
            values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(
            f"{flag} {text!r}: give lo:hi:step (at most {MAX_VALUES} values) or a comma list "
            "of veh/h"
        ) from None
    if not values or any(not (0 < v <= 6000) or v != int(v) for v in values):
        raise UsageError(f"{flag} {text!r}: every flow must be a whole number in 1-6000 veh/h")
    if len(values) > MAX_VALUES:
        raise UsageError(f"{flag} {text!r}: {len(values)} values; give at most {MAX_VALUES}")
    twice = next((v for v in values if values.count(v) > 1), None)
    if twice is not None:
        raise UsageError(f"{flag} {text!r} gives {twice:g} twice: give each flow once")
    return values


def build_parser() -> OneLineParser:
    names = ",".join(STRATEGIES)
    p = OneLineParser(
        prog=PROG,
        description="The base and other cases over a grid of demands: where each pays.",
    )
    p.add_argument("--q-m", default="1600:2300:100", help="upstream flows, veh/h/lane")
    p.add_argument("--q-r", default="200:600:200", help="ramp flows, veh/h")
    p.add_argument("--controller", default=DEFAULT_STRATEGY.name, metavar=f"{{{names}}}[,...]")
    p.add_argument(
        "--cases",
        default="comc",
        help="cases beside the base in every cell: comc (one per --controller), fifo, alinea, "
        "or a comma list (default comc)",
    )
    p.add_argument("--seeds", type=int, default=2, help="seeds 1..N per cell and case")
    p.add_argument("--duration", type=float, default=3600.0, help="demand seconds per run")
    p.add_argument(
        "--lanechange-duration",
        type=float,
        default=None,
        help="seconds a lane change takes with LC2013 (0: instantaneous; default: the "
        "driver preset's)",
    )
    p.add_argument(
        "--driver",
        default=DEFAULT_DRIVER.name,
        choices=list(DRIVERS),
        help=f"driver preset (default {DEFAULT_DRIVER.name}; docs/drivers.md)",
    )
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=out_folder, default=Path(folders.DEFAULT_OUT) / "grid")
    return p


def _cases(names: str, strategies) -> list[Case]:
    """The base, then each case named (CoMC once per strategy)."""
    cases = [BASE]
    for kind in dict.fromkeys(map(case_kind_named, filter(None, names.split(",")))):
        if kind is CaseKind.COMC:
            cases += [Case(kind, strategy=s) for s in strategies]
        elif kind is not CaseKind.BASE:
            cases.append(Case(kind))
    if len(cases) == 1:
        raise UsageError(f"--cases {names!r}: give a case beside the base, e.g. comc,fifo")
    return cases


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    strategies = strategies_named(args.controller)
    if not (1 <= args.seeds <= MAX_SEEDS) or args.workers < 1:
        raise UsageError(f"--seeds must be 1 to {MAX_SEEDS} and --workers >= 1")
    q_ms, q_rs = flow_values(args.q_m, "--q-m"), flow_values(args.q_r, "--q-r")
    check_durations(args)
    driver = DRIVERS[args.driver]
    cases = _cases(args.cases, strategies)
    wants_comc = any(c.kind is CaseKind.COMC for c in cases)
    cells, no_plan = grid_cells(q_ms, q_rs, args.duration, driver, plan_comc=wants_comc)
    only_comc = all(c.kind in (CaseKind.BASE, CaseKind.COMC) for c in cases)
    if only_comc and len(no_plan) == len(cells):
        raise UsageError(
            f"none of the {len(cells)} cells has a feasible CoMC plan "
            f"({next(iter(no_plan.values()))}): lower --q-m or --q-r, or add --cases fifo,alinea"
        )
    for name, why in no_plan.items():
        print(f"{name}: CoMC skipped, {why}; the other cases run", file=sys.stderr)

    def runs_in(cell, case: Case) -> bool:
        return case.kind is not CaseKind.COMC or cell.name not in no_plan

    specs = [
        RunSpec(s, c, k, args.duration, lanechange_duration_s=args.lanechange_duration)
        for s in cells
        for c in cases
        if runs_in(s, c)
        for k in range(1, args.seeds + 1)
    ]
    with exclusive(args.out):
        batch = run_batch(specs, args.out, workers=args.workers)
        table = grid_table(batch.summaries) if batch.summaries else None
        if table is None or table.empty:
            what = "finished" if not batch.summaries else "is valid (see the invalid runs above)"
            print(f"{PROG}: no run {what}; wrote no grid", file=sys.stderr)
            return EXIT_RUNS_FAILED
        table.to_csv(args.out / GRID_FILE, index=False)
        lc = specs[0].lanechange_duration_s
        title = (
            f"{args.seeds} seed(s) x {args.duration:g} s, driver {driver.name}"
            + (f", lane changes {lc:g} s" if specs[0].lateral_resolution_m is None else "")
            + (
                f", CoMC planned in {len(cells) - len(no_plan)} of {len(cells)} cells"
                if wants_comc
                else ""
            )
        )
        plot_demand_grid(table, study_demands(), BASE.label, title, args.out / GRID_FIGURE)
    print(f"wrote {args.out / GRID_FILE} and {args.out / GRID_FIGURE}")
    if batch.failed:
        print(f"{len(batch.failed)} run(s) failed; re-running the same command redoes them",
              file=sys.stderr)  # fmt: skip
        return EXIT_RUNS_FAILED
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout, force=True)
    return run_main(PROG, _main, argv)
