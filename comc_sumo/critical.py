"""``python -m comc_sumo.critical``: measure the site's critical occupancy for ALINEA's o_target.

Runs the ALINEA case with the meter held green (so traffic is the base case's, on the metered
network) for a scenario whose base case breaks down, reads the meter's loops per control
interval, and takes the occupancy (1 % bins) at which the mean downstream flow peaks. For
the study's site the answer is stored per lane-change duration in
``networks/critical_occupancy.json`` with the command that measured it, which
``[alinea] o_target_pct = "auto"`` (the default) reads; for any other site it is written
into ``--out`` and printed as the ``[alinea]`` line to put in that site's scenario.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from comc_sumo import layout
from comc_sumo.batch import exclusive, run_batch
from comc_sumo.cases import ALINEA
from comc_sumo.cli import OneLineParser, UsageError, exit_process, run_main
from comc_sumo.errors import ComcError
from comc_sumo.experiment import DEFAULT_LANECHANGE_DURATION_S, RunSpec
from comc_sumo.grid import check_durations
from comc_sumo.metering import (
    CRITICAL_FILE,
    critical_from_log,
    critical_occupancy,
    write_critical,
)
from comc_sumo.scenario import load_scenario

PROG = "python -m comc_sumo.critical"


def build_parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="2C", help="a demand whose base case breaks down")
    p.add_argument("--seeds", type=int, default=3, help="seeds 1..N (default 3)")
    p.add_argument("--duration", type=float, default=7200.0)
    p.add_argument("--lanechange-duration", type=float, default=DEFAULT_LANECHANGE_DURATION_S)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path(layout.DEFAULT_OUT) / "critical")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    if args.seeds < 1 or args.workers < 1:
        raise UsageError("--seeds and --workers must be >= 1")
    check_durations(args)
    if args.scenario == "all" or "," in args.scenario:
        raise UsageError(f"--scenario {args.scenario!r}: give one scenario, whose base breaks down")
    s = load_scenario(args.scenario)
    if s.site.net_file is not None:
        raise UsageError(
            f"--scenario {args.scenario!r}: site {s.site.name!r} was found in your network, "
            "and the metered network is built for the project's own sites only"
        )
    open_meter = dataclasses.replace(s.alinea, hold_green=True)
    s = dataclasses.replace(s, name=f"{s.name}-meter-open", alinea=open_meter)
    specs = [
        RunSpec(s, ALINEA, k, args.duration, lanechange_duration_s=args.lanechange_duration)
        for k in range(1, args.seeds + 1)
    ]
    with exclusive(args.out):
        batch = run_batch(specs, args.out, workers=args.workers)
    if batch.failed or not batch.summaries:
        raise ComcError("not every run finished (see the logs named above): run it again")
    rows = []
    for spec in specs:
        rows += pd.read_csv(spec.folder(args.out) / layout.METER_FILE).to_dict("records")
    found = critical_from_log(rows)
    found.update(
        site=s.site.name,
        measured=time.strftime("%Y-%m-%d"),
        command=" ".join([PROG, *(argv if argv is not None else sys.argv[1:])]),
        scenario=args.scenario,
        seeds=args.seeds,
        duration_s=args.duration,
    )
    said = (
        f"critical occupancy {found['o_crit_pct']:.1f} % (downstream flow "
        f"{found['q_max_vph']:.0f} veh/h) for {args.lanechange_duration:g} s lane changes"
    )
    if not s.site.is_study:  # the shipped file holds the study site's only
        path = args.out / CRITICAL_FILE.name
        write_critical(args.lanechange_duration, found, path)
        print(f"{said} on site {s.site.name!r}; wrote {path}; put in its scenario's [alinea]:")
        print(f"o_target_pct = {found['o_crit_pct']:.1f}")
        return 0
    try:
        before = critical_occupancy(args.lanechange_duration)
        print(f"replacing the entry measured by: {before.get('command')}", file=sys.stderr)
    except ComcError:
        pass  # the first measurement for this duration
    write_critical(args.lanechange_duration, found)
    print(f"{said}; wrote {CRITICAL_FILE}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout, force=True)
    return run_main(PROG, _main, argv)


if __name__ == "__main__":
    exit_process(main())
