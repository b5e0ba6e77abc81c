"""One simulation run (scenario x case x seed -> a results folder) and the ``run`` command line.

A run is a pure function of (scenario, case, seed, duration, step length, package version):
its folder ``<out>/<scenario>/<case>/seed-<k>/`` records all of them in ``summary.json`` beside
the per-vehicle table (``vehicles.csv``), the speed cells (``speed_cells.csv``) and the
collisions (``collisions.csv``). The folder is built under a temporary name and renamed into
place only when complete, so an interrupted run never leaves a folder that looks finished.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sys
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from multiprocessing import get_context
from pathlib import Path

import pandas as pd

from comc_sumo import measure, site
from comc_sumo.cli import OneLineParser, UsageError, run_main
from comc_sumo.controller import PLAN_MODES, CoMCController, ControllerConfig
from comc_sumo.demand import Arrival, make_arrivals, write_routes
from comc_sumo.errors import ComcError
from comc_sumo.plan import NoPlan, Plan
from comc_sumo.report import markdown_table, study_table, write_report
from comc_sumo.scenario import Scenario, load_scenarios
from comc_sumo.session import LibsumoSimulator, SumoConfig, SumoSession, sumo_version

PROG = "python -m comc_sumo.run"
CASES = ("base", "comc")
SUMMARY_FILE = "summary.json"
DRAIN_CHUNK_S = 60.0


def package_version() -> str:
    try:
        return version("comc_sumo")
    except PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run's results."""

    scenario: Scenario
    case: str
    seed: int
    duration_s: float
    step_length_s: float = 0.1
    # After the demand stops, the simulation goes on until the network is empty (at most
    # drain_s): every vehicle of the demand is measured, the slowest included.
    drain_s: float = 1800.0
    plan_mode: str = "fixed"  # CoMC only: "adaptive" re-plans online (ControllerConfig)

    def __post_init__(self) -> None:
        if self.case not in CASES:
            raise UsageError(f"unknown case {self.case!r}: give one of {', '.join(CASES)}")
        if not (self.duration_s > 0 and math.isfinite(self.duration_s)):
            raise UsageError(f"duration {self.duration_s!r} s must be > 0")
        if not (0 < self.step_length_s <= 1.0):
            raise UsageError(f"step length {self.step_length_s!r} s must be in (0, 1]")
        if not (self.drain_s >= 0):
            raise UsageError(f"drain {self.drain_s!r} s must be >= 0")
        if self.seed < 0:
            raise UsageError(f"seed {self.seed} must be >= 0")
        if self.plan_mode not in PLAN_MODES:
            raise UsageError(
                f"unknown plan mode {self.plan_mode!r}: give one of {', '.join(PLAN_MODES)}"
            )

    @property
    def label(self) -> str:
        """The case as results name it: base, comc, or comc-adaptive."""
        return (
            f"{self.case}-adaptive"
            if self.case == "comc" and self.plan_mode == "adaptive"
            else self.case
        )

    def folder(self, out_root: Path) -> Path:
        return out_root / self.scenario.name / self.label / f"seed-{self.seed}"


def prepare_run_files(spec: RunSpec, folder: Path) -> tuple[Path, list[Arrival]]:
    """Routes, detectors and the ``run.sumocfg`` of a run (``sumo-gui -c`` opens it).

    Returns the configuration file and the demand written into the routes.
    """
    folder.mkdir(parents=True, exist_ok=True)
    if not site.NET_FILE.is_file():
        raise ComcError(
            f"network {site.NET_FILE} is missing: rebuild it with python -m comc_sumo.site"
        )
    s = spec.scenario
    arrivals = make_arrivals(s.demand_profile, spec.duration_s, spec.seed, s.cav_penetration)
    routes = write_routes(arrivals, s.vehicle, folder / "routes.rou.xml.gz", human=s.human)
    detectors = folder / "detectors.add.xml"
    detectors.write_text(measure.detectors_xml(spec.duration_s), encoding="utf-8")
    config = SumoConfig(
        net_file=site.NET_FILE,
        route_file=routes,
        additional_files=(detectors,),
        end_s=spec.duration_s + spec.drain_s,
        step_length_s=spec.step_length_s,
        seed=spec.seed,
        tripinfo_file=folder / "tripinfo.xml",
        statistics_file=folder / "statistics.xml",
        collision_file=folder / "collisions.xml",
    )
    return config.write(folder / "run.sumocfg"), arrivals


def comc_plan(scenario: Scenario) -> Plan:
    """The scenario's plan, or a one-line error saying what to do when none exists."""
    result = scenario.plan()
    if isinstance(result, NoPlan):
        raise ComcError(
            f"scenario {scenario.name} has no feasible CoMC plan ({result.reason}); lower the "
            f"ramp volume to at most {result.max_ramp_flow_vph} veh/h or run --case base"
        )
    return result


@dataclass
class SimResult:
    wall_s: float
    end_s: float
    controller: CoMCController | None = None


def simulate(spec: RunSpec, config_file: Path) -> SimResult:
    """Run SUMO over the demand and the drain (with the controller for ``comc``)."""
    end = spec.duration_s + spec.drain_s
    t0 = time.perf_counter()
    with SumoSession(config_file, console_log=config_file.parent / "sumo.log") as session:
        if spec.case == "base":
            # no Python in the loop: SUMO runs each stretch in one call
            session.run_until(spec.duration_s)
            while session.vehicles_expected() > 0 and session.time_s < end - 1e-9:
                session.run_until(min(session.time_s + DRAIN_CHUNK_S, end))
            return SimResult(time.perf_counter() - t0, session.time_s)
        controller = CoMCController(
            LibsumoSimulator(session),
            comc_plan(spec.scenario),
            spec.scenario.params,
            ControllerConfig(
                demand_end_s=spec.duration_s,
                plan_mode=spec.plan_mode,
                stop_decel_mps2=spec.scenario.vehicle.decel_mps2,
            ),
        )
        while session.time_s < spec.duration_s - 1e-9 or (
            session.vehicles_expected() > 0 and session.time_s < end - 1e-9
        ):
            session.step()
            controller.step()
        controller.close()
        return SimResult(time.perf_counter() - t0, session.time_s, controller)


def run_one(spec: RunSpec, out_root: Path, *, keep_sumo_output: bool = False) -> dict:
    """Simulate and measure one run into ``spec.folder(out_root)``; returns its summary."""
    final = spec.folder(out_root)
    tmp = final.parent / f".{final.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        config_file, arrivals = prepare_run_files(spec, tmp)
        result = simulate(spec, config_file)
        vehicles = measure.per_vehicle_table(
            arrivals,
            measure.read_crossings(tmp / measure.CROSSINGS_FILE),
            measure.read_tripinfo(tmp / "tripinfo.xml"),
        )
        cells = measure.read_speed_cells(tmp / measure.EDGEDATA_FILE, spec.duration_s)
        collisions = measure.read_collisions(tmp / "collisions.xml")
        vehicles.to_csv(tmp / "vehicles.csv", index=False)
        cells.to_csv(tmp / "speed_cells.csv", index=False)
        collisions.to_csv(tmp / "collisions.csv", index=False)
        summary = {
            "scenario": spec.scenario.name,
            "scenario_family": spec.scenario.family,
            "cav_penetration": spec.scenario.cav_penetration,
            "case": spec.label,
            "seed": spec.seed,
            "duration_s": spec.duration_s,
            "step_length_s": spec.step_length_s,
            "drain_s": spec.drain_s,
            "end_s": result.end_s,
            **measure.travel_time_summary(vehicles),
            "collisions": len(collisions),
            "accel_lane_halts": measure.read_accel_lane_halts(tmp / measure.HALTS_FILE),
            **measure.read_statistics(tmp / "statistics.xml"),
            **_controller_outputs(result.controller, spec, tmp),
            "wall_s": round(result.wall_s, 3),
            "sumo_version": sumo_version(),
            "package_version": package_version(),
            "vehicle": dataclasses.asdict(spec.scenario.vehicle),
            "human_vehicle": dataclasses.asdict(spec.scenario.human),
            "scenario_file": str(spec.scenario.source) if spec.scenario.source else None,
            "scenario_toml": (
                spec.scenario.source.read_text(encoding="utf-8") if spec.scenario.source else None
            ),
        }
        # every vehicle accounted for, by our table and by SUMO's own counts alike
        summary["conservation_ok"] = bool(
            summary["sumo_loaded"] == summary["loaded"]
            and summary["sumo_inserted"] == summary["loaded"] - summary["not_inserted"]
            and summary["sumo_running"] == summary["unfinished"]
        )
        if not keep_sumo_output:
            for name in (
                measure.CROSSINGS_FILE,
                measure.EDGEDATA_FILE,
                measure.HALTS_FILE,
                measure.CONTROL_FILE,
                measure.LANE_CHANGE_FILE,
                "tripinfo.xml",
                "collisions.xml",
            ):
                (tmp / name).unlink(missing_ok=True)
        (tmp / SUMMARY_FILE).write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
        shutil.rmtree(_failed_folder(final), ignore_errors=True)  # an earlier failure is redone
        return summary
    except Exception:
        # keep what the failed run wrote (SUMO's log above all) and say why it failed
        failed = _failed_folder(final)
        shutil.rmtree(failed, ignore_errors=True)
        if tmp.exists():
            (tmp / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
            os.replace(tmp, failed)
        raise
    except BaseException:  # interrupted: leave nothing that looks like a result
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _controller_outputs(controller: CoMCController | None, spec: RunSpec, folder: Path) -> dict:
    """Write the cycle log, member and trace tables; the summary's controller keys."""
    if controller is None:
        return {}
    controller.cycle_table().to_csv(folder / "cycles.csv", index=False)
    controller.member_table().to_csv(folder / "members.csv", index=False)
    controller.trace_table().to_csv(folder / "trace.csv", index=False)
    controller.plan_table().to_csv(folder / "plans.csv", index=False)
    changes = measure.read_outer_lane_changes(folder / measure.LANE_CHANGE_FILE)
    rho = measure.realised_rho(
        changes,
        controller.cycle_table(),
        spec.scenario.q_m_vph_per_lane,
        spec.scenario.params.capacity_inner_vph,
    )
    return {
        **controller.summary(),
        "rho_planned": spec.scenario.params.rho,
        "rho_realised": rho,
        "expected_cycles": spec.scenario.q_r_vph * spec.duration_s / 3600.0 / controller.plan.n,
    }


def read_summary(folder: Path) -> dict | None:
    """The summary of a complete run folder, or None if missing or unreadable."""
    try:
        data = json.loads((folder / SUMMARY_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) and "all_delay_s" in data else None


def _run_task(spec: RunSpec, out_root: Path, keep: bool) -> dict:
    try:
        return run_one(spec, out_root, keep_sumo_output=keep)
    except Exception as exc:
        # libsumo's exceptions do not pickle: pass the message back from a worker process
        raise RuntimeError(f"{type(exc).__name__}: {exc}") from None


@dataclass(frozen=True)
class RunFailure:
    """A run that raised: which one, why, and where its logs were kept."""

    scenario: str
    case: str
    seed: int
    error: str
    folder: Path


@dataclass
class BatchResult:
    summaries: list[dict]  # complete runs (skipped or new), in the order of the specs
    failed: list[RunFailure]


def run_batch(
    specs: Sequence[RunSpec],
    out_root: Path,
    *,
    workers: int = 1,
    force: bool = False,
    keep_sumo_output: bool = False,
    executor=None,
    log=print,
) -> BatchResult:
    """Run every spec, one SUMO per process; skip complete runs unless ``force``.

    ``executor``: anything with ``submit(fn, *args)`` returning a future (a
    ``concurrent.futures`` pool, a ``dask.distributed.Client``); by default a local process
    pool of ``workers`` (or this process when ``workers == 1``). A run that raises is
    reported, its logs kept beside the results, and the others carry on.
    """
    summaries: dict[int, dict] = {}
    todo = []
    for i, spec in enumerate(specs):
        done = None if force else read_summary(spec.folder(out_root))
        if done is not None:
            summaries[i] = done
        else:
            todo.append(i)
    other = sorted(
        {s.get("package_version", "unknown") for s in summaries.values()} - {package_version()}
    )
    if other:
        raise UsageError(
            f"{out_root} holds runs made by comc_sumo {', '.join(other)} (this is "
            f"{package_version()}); refusing to mix them: choose another --out or use --force"
        )
    if len(todo) < len(specs):
        log(f"{len(specs) - len(todo)} complete run(s) skipped (use --force to redo them)")
    failed: list[RunFailure] = []
    progress = _Progress(len(todo), log)

    def settle(i: int, get) -> None:
        spec = specs[i]
        try:
            summaries[i] = get()
            progress.done(summaries[i])
        except Exception as exc:  # a crashed run must not stop the batch
            failure = RunFailure(
                spec.scenario.name,
                spec.case,
                spec.seed,
                str(exc) if type(exc) is RuntimeError else f"{type(exc).__name__}: {exc}",
                _failed_folder(spec.folder(out_root)),
            )
            failed.append(failure)
            progress.failed(failure)

    if executor is None and (workers <= 1 or len(todo) <= 1):
        for i in todo:
            settle(i, lambda i=i: _run_task(specs[i], out_root, keep_sumo_output))
    else:
        own = executor is None
        pool = executor or ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
        try:
            futures = {
                pool.submit(_run_task, specs[i], out_root, keep_sumo_output): i for i in todo
            }
            for future in _as_completed(futures):
                settle(futures[future], future.result)
        finally:
            if own:
                pool.shutdown()
    return BatchResult([summaries[i] for i in sorted(summaries)], failed)


class DaskExecutor:
    """A dask.distributed cluster as a batch executor: each run is one task, and the workers
    write the run folders themselves (so ``--out`` must be a folder they all see).

    Start the workers with one thread each (``dask worker tcp://HOST:PORT --nthreads 1``):
    libsumo runs one simulation per process.
    """

    connect_timeout_s = 10.0

    def __init__(self, scheduler: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise UsageError(
                "--scheduler needs dask.distributed: pip install -e '.[dask]'"
            ) from None
        try:
            self.client = Client(scheduler, timeout=f"{self.connect_timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)  # a run is not a cacheable value

    def shutdown(self) -> None:
        self.client.close()


def _as_completed(futures):
    """concurrent.futures or dask futures, in the order they finish."""
    first = next(iter(futures), None)
    if first is not None and type(first).__module__.startswith("distributed"):
        from distributed import as_completed

        return as_completed(list(futures))
    from concurrent.futures import as_completed

    return as_completed(futures)


def _failed_folder(final: Path) -> Path:
    """Where a failed run's logs are: <folder>.failed (run_one moved its work there)."""
    return final.parent / f"{final.name}.failed"


class _Progress:
    """One line per finished run, with an ETA from the mean wall time so far."""

    def __init__(self, total: int, log) -> None:
        self.total, self.count, self.log, self.t0 = total, 0, log, time.perf_counter()

    def _eta(self) -> str:
        elapsed = time.perf_counter() - self.t0
        left = elapsed / self.count * (self.total - self.count)
        return f"elapsed {elapsed / 60:.1f} min, ETA {left / 60:.1f} min"

    def done(self, s: dict) -> None:
        self.count += 1
        self.log(
            f"[{self.count}/{self.total}] {s['scenario']} {s['case']} seed {s['seed']}: all "
            f"delay {s['all_delay_s']:.2f} s, collisions {s['collisions']}, teleports "
            f"{s['teleports']}, wall {s['wall_s']:.1f} s; {self._eta()}"
        )

    def failed(self, f: RunFailure) -> None:
        self.count += 1
        self.log(
            f"[{self.count}/{self.total}] {f.scenario} {f.case} seed {f.seed} FAILED: "
            f"{f.error} (logs in {f.folder}); {self._eta()}"
        )


def build_parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Simulate scenarios (base and CoMC) over seeds.")
    p.add_argument("--scenario", default="2C", metavar="NAME|PATH|all", help="default 2C")
    p.add_argument(
        "--case", "--cases", dest="cases", default="base,comc", help="base, comc or base,comc"
    )
    p.add_argument("--seeds", type=int, default=None, help="run seeds 1..N")
    p.add_argument("--seed-list", default=None, help="comma-separated seeds, e.g. 3,7")
    p.add_argument("--duration", type=float, default=None, help="simulated s (default: scenario)")
    p.add_argument("--step-length", type=float, default=0.1, help="SUMO step in s (default 0.1)")
    p.add_argument("--drain", type=float, default=1800.0, help="max s after the demand ends")
    p.add_argument("--out", type=Path, default=Path("results"), help="default ./results")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="parallel runs")
    p.add_argument("--force", action="store_true", help="redo complete runs")
    p.add_argument("--keep-sumo-output", action="store_true", help="keep SUMO's raw XML outputs")
    p.add_argument(
        "--plan",
        choices=PLAN_MODES,
        default="fixed",
        help="CoMC plan: fixed for the scenario's demand (default, the study's) or adaptive",
    )
    p.add_argument(
        "--penetration",
        metavar="P[,P...]",
        help="sweep: CAV penetration(s) in [0, 1], e.g. 1,0.75,0.5,0.25 (default: the scenario's)",
    )
    p.add_argument(
        "--rho",
        metavar="R[,R...]",
        help="sweep: rho the CoMC plan is computed with, e.g. 0.2,0.5,0.8 (default: scenario's)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on an existing Dask cluster instead of local processes",
    )
    return p


def sweep_variants(
    scenarios: Sequence[Scenario],
    cases: Sequence[str],
    penetrations: Sequence[float | None] = (None,),
    rhos: Sequence[float | None] = (None,),
) -> list[tuple[Scenario, str]]:
    """(scenario variant, case) pairs of a sweep, in run order.

    Each penetration gets its own variant for both cases; rho changes only the CoMC plan, so
    the base case runs once per penetration and is shared by every rho.
    """
    out = []
    for s in scenarios:
        for p in penetrations:
            at_p = s.variant(cav_penetration=p)
            for c in cases:
                if c == "base":
                    out.append((at_p, c))
                else:
                    out += [(at_p.variant(rho=r), c) for r in rhos]
    return out


def _number_list(text: str | None, flag: str, lo: float, hi: float) -> list[float | None]:
    """A comma-separated list of numbers in [lo, hi]; [None] (keep the scenario's) if absent."""
    if text is None:
        return [None]
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"{flag} {text!r} must be comma-separated numbers") from None
    bad = [v for v in values if not lo <= v <= hi]
    if not values or bad:
        raise UsageError(f"{flag} {text!r}: give numbers in [{lo:g}, {hi:g}]")
    return list(dict.fromkeys(values))


def _seeds(args, scenario: Scenario) -> list[int]:
    if args.seed_list is not None and args.seeds is not None:
        raise UsageError("give --seeds N or --seed-list, not both")
    if args.seed_list is not None:
        try:
            seeds = [int(x) for x in args.seed_list.split(",") if x.strip()]
        except ValueError:
            raise UsageError(f"--seed-list {args.seed_list!r} must be integers") from None
        if not seeds or min(seeds) < 0:
            raise UsageError(f"--seed-list {args.seed_list!r} must be integers >= 0")
        return seeds
    if args.seeds is not None:
        if args.seeds < 1:
            raise UsageError(f"--seeds {args.seeds} must be >= 1")
        return list(range(1, args.seeds + 1))
    return list(scenario.seeds)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    for c in cases:
        if c not in CASES:
            raise UsageError(f"unknown case {c!r}: give one of {', '.join(CASES)}")
    if args.duration is not None and not (args.duration > 0):
        raise UsageError(f"--duration {args.duration:g} must be > 0 s")
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers} must be >= 1")
    pens = _number_list(args.penetration, "--penetration", 0.0, 1.0)
    rhos = _number_list(args.rho, "--rho", 0.0, 1.0)
    variants = sweep_variants(load_scenarios(args.scenario), cases, pens, rhos)
    for s, c in variants:
        if c == "comc":
            comc_plan(s)  # refuse an infeasible demand before any run starts
    specs = [
        RunSpec(
            scenario=s,
            case=c,
            seed=k,
            duration_s=args.duration if args.duration is not None else s.duration_s,
            step_length_s=args.step_length,
            drain_s=args.drain,
            plan_mode=args.plan,
        )
        for s, c in variants
        for k in _seeds(args, s)
    ]
    _check_writable(args.out)
    executor = DaskExecutor(args.scheduler) if args.scheduler else None
    try:
        batch = run_batch(
            specs,
            args.out,
            workers=args.workers,
            force=args.force,
            keep_sumo_output=args.keep_sumo_output,
            executor=executor,
        )
    finally:
        if executor is not None:
            executor.shutdown()
    summaries = batch.summaries
    if not summaries:
        raise ComcError("every run failed; see the logs named above")
    table = study_table(pd.DataFrame(summaries))
    print(markdown_table(table), end="")
    write_report(args.out)  # tables and figures over every complete run under --out
    print(f"wrote {args.out / 'summary.csv'}, {args.out / 'summary.md'} and figures")
    flagged = [
        f"{s['scenario']} {s['case']} seed {s['seed']}"
        for s in summaries
        if s["case"] == "comc" and (s["collisions"] or s["teleports"])
    ]
    if flagged:
        print("collisions or teleports in CoMC runs: " + ", ".join(flagged))
    if batch.failed:
        print(
            f"{len(batch.failed)} run(s) failed: "
            + ", ".join(f"{f.scenario} {f.case} seed {f.seed}" for f in batch.failed)
            + "; re-running the same command redoes only those",
            file=sys.stderr,
        )
        return 1
    return 0


def _check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UsageError(
            f"output folder {out} is not writable ({exc.strerror}); choose --out"
        ) from None


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
