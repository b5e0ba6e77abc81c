"""One simulation run: scenario x case x seed -> a results folder.

A run is a pure function of its :class:`~comc_sumo.experiment.RunSpec` and the package
version: its folder records all of them in ``summary.json`` beside the per-vehicle table, the
speed cells and the collisions. The folder is built under a temporary name and renamed into
place only when complete, so an interrupted run never leaves a folder that looks finished.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from comc_sumo import layout, measure, metering, site
from comc_sumo.controller import CoMCController, ControllerConfig
from comc_sumo.demand import Arrival, make_arrivals, write_routes
from comc_sumo.errors import ComcError
from comc_sumo.experiment import RunSpec, run_set, setting
from comc_sumo.incident import Incident
from comc_sumo.params import S_PER_H
from comc_sumo.plan import NoPlan, Plan
from comc_sumo.scenario import Scenario
from comc_sumo.session import LibsumoSimulator, SumoConfig, SumoSession

# an uncontrolled run advances in stretches of this much simulated time per call into SUMO:
# long enough to cost nothing, short enough that Ctrl-C is answered within a second
CHUNK_S = 60.0


def _network(where: site.Site, metered: bool, folder: Path) -> Path:
    """The run's copy of the site's network: the shipped one (the study's site), or built
    for the run's own site with netconvert."""
    shipped = where.shipped_net(metered)
    if shipped is None:  # its plain-XML sources stay out of the run folder
        with tempfile.TemporaryDirectory() as tmp:
            built = site.build_network(where, Path(tmp), metered=metered)
            return shutil.copyfile(built, folder / layout.NET_FILE)
    if not shipped.is_file() and where.net_file is not None:
        raise ComcError(
            f"the derived network {shipped} of site {where.name!r} is missing (its cache was "
            "cleared, or this machine cannot see it): load the scenario again here, e.g. "
            "with python -m comc_sumo.site --scenario, and rerun"
        )
    if not shipped.is_file():
        raise ComcError(
            f"network {shipped} is missing: rebuild it with python -m comc_sumo.site --rebuild"
        )
    return shutil.copyfile(shipped, folder / layout.NET_FILE)


def prepare_run_files(spec: RunSpec, folder: Path) -> tuple[Path, list[Arrival]]:
    """Network, routes, detectors and the ``run.sumocfg`` of a run: the folder holds all
    that ``sumo -c`` / ``sumo-gui -c`` need, so it opens as it is on another machine.

    Returns the configuration file and the demand written into the routes.
    """
    folder.mkdir(parents=True, exist_ok=True)
    metered, where = spec.case.is_metered, spec.site
    s = spec.scenario
    arrivals = make_arrivals(
        s.demand_profile, spec.duration_s, spec.seed, s.cav_penetration, where.lanes
    )
    routes = write_routes(
        arrivals, s.vehicle, folder / layout.ROUTES_FILE, where, human=s.human, metered=metered
    )
    detectors = folder / layout.DETECTORS_FILE
    meter_rows = (
        metering.detectors_xml_rows(spec.meter_settings(), where, layout.METER_LOOPS_FILE)
        if metered
        else []
    )
    detectors.write_text(
        measure.detectors_xml(where, spec.duration_s, meter_rows), encoding="utf-8"
    )
    net = _network(where, metered, folder)
    config = SumoConfig(
        net_file=net,
        route_file=routes,
        additional_files=(detectors,),
        end_s=spec.duration_s + spec.drain_s,
        step_length_s=spec.step_length_s,
        lanechange_duration_s=spec.lanechange_duration_s,
        seed=spec.seed,
        tripinfo_file=folder / layout.TRIPINFO_FILE,
        statistics_file=folder / layout.STATISTICS_FILE,
        collision_file=folder / layout.COLLISION_XML_FILE,
    )
    return config.write(folder / layout.CONFIG_FILE), arrivals


def comc_plan(scenario: Scenario) -> Plan:
    """The scenario's plan, or a one-line error saying what to do when none exists."""
    result = scenario.plan()
    if isinstance(result, NoPlan) and result.max_ramp_flow_vph == 0:
        raise ComcError(
            f"scenario {scenario.name} has no feasible CoMC plan at any ramp volume "
            f"({result.reason}): the mainline volume q_m = {scenario.q_m_vph_per_lane:g} "
            "veh/h/lane leaves no room; lower q_m or run --case base"
        )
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
    meter: metering.Meter | None = None
    incident: Incident | None = None


def simulate(spec: RunSpec, config_file: Path, backend: str = "libsumo") -> SimResult:
    """Run SUMO over the demand and the drain (with the controller for ``comc``);
    ``backend``: libsumo, or TraCI to ``sumo`` or ``sumo-gui`` (session.BACKENDS)."""
    end = spec.duration_s + spec.drain_s
    t0 = time.perf_counter()
    log = config_file.parent / layout.SUMO_LOG_FILE
    with SumoSession(config_file, console_log=log, backend=backend) as session:
        stall = spec.scenario.stall
        incident = stall and Incident(
            LibsumoSimulator(session), stall, spec.site, metered=spec.case.is_metered
        )
        if spec.case.is_metered:
            meter = metering.Meter(LibsumoSimulator(session), spec.meter_settings(), spec.site)
            while _running(session, spec.duration_s, end):
                session.step()
                meter.step()
                incident and incident.step()
            return SimResult(
                time.perf_counter() - t0, session.time_s, meter=meter, incident=incident
            )
        if not spec.case.is_controlled:
            # no Python in the loop: SUMO runs each stretch in one call (up to the incident)
            while _running(session, spec.duration_s, end):
                t = session.time_s
                due = incident.due_s if incident else math.inf
                if t >= due - 1e-9:
                    incident.step()  # at t, as the controller acts, for the coming step
                    session.step()
                    continue
                session.run_until(min(t + CHUNK_S, end, due))
                if session.time_s <= t:  # a due time inside this step: SUMO did not move
                    session.step()
            return SimResult(time.perf_counter() - t0, session.time_s, incident=incident)
        controller = CoMCController(
            LibsumoSimulator(session),
            comc_plan(spec.scenario),
            spec.scenario.params,
            ControllerConfig(
                demand_end_s=spec.duration_s,
                plan_mode=spec.case.plan_mode,
                strategy=spec.case.strategy,
                vehicle=spec.scenario.vehicle,
                site=spec.site,
                lanechange_duration_s=spec.lanechange_duration_s,
            ),
            faults=spec.scenario.faults,
            fault_seed=spec.seed,
        )
        while _running(session, spec.duration_s, end):
            session.step()
            controller.step()
            incident and incident.step()  # after the controller: its lane hold goes last
        controller.close()
        return SimResult(time.perf_counter() - t0, session.time_s, controller, incident=incident)


def _running(session: SumoSession, demand_end_s: float, end_s: float) -> bool:
    """Demand still arriving, or vehicles still on their way before the drain's end."""
    t = session.time_s
    return t < demand_end_s - 1e-9 or (session.vehicles_expected() > 0 and t < end_s - 1e-9)


def run_one(
    spec: RunSpec, out_root: Path, *, keep_sumo_output: bool = False, backend: str = "libsumo"
) -> dict:
    """Simulate and measure one run into ``spec.folder(out_root)``; returns its summary.
    The backend does not change the numbers (a test checks TraCI against libsumo)."""
    final = spec.folder(out_root)
    tmp = layout.tmp_folder(final, os.getpid())
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        config_file, arrivals = prepare_run_files(spec, tmp)
        result = simulate(spec, config_file, backend)
        summary = measure_run(spec, tmp, arrivals, result)
        if not keep_sumo_output:
            for name in RAW_OUTPUTS:
                (tmp / name).unlink(missing_ok=True)
        text = json.dumps(summary, indent=1) + "\n"
        (tmp / layout.SUMMARY_FILE).write_text(text, encoding="utf-8")
        if final.exists():  # redone: the old run is kept aside, never deleted
            aside = layout.replaced_folder(
                final, f"{time.strftime('%Y%m%dT%H%M%S')}-{time.time_ns()}"
            )
            aside.parent.mkdir(exist_ok=True)
            os.replace(final, aside)
        os.replace(tmp, final)
        shutil.rmtree(layout.failed_folder(final), ignore_errors=True)  # a failure redone
        return summary
    except Exception:
        # keep what the failed run wrote (SUMO's log above all) and say why it failed
        failed = layout.failed_folder(final)
        shutil.rmtree(failed, ignore_errors=True)
        if tmp.exists():
            (tmp / layout.ERROR_FILE).write_text(traceback.format_exc(), encoding="utf-8")
            os.replace(tmp, failed)
        raise
    except BaseException:  # interrupted: leave nothing that looks like a result
        shutil.rmtree(tmp, ignore_errors=True)
        raise


# SUMO's own outputs, read into the tables above and then discarded (--keep-sumo-output)
RAW_OUTPUTS = (
    measure.CROSSINGS_FILE,
    measure.EDGEDATA_FILE,
    measure.HALTS_FILE,
    measure.CONTROL_FILE,
    measure.LANE_CHANGE_FILE,
    layout.TRIPINFO_FILE,
    layout.COLLISION_XML_FILE,
    layout.METER_LOOPS_FILE,
)


def measure_run(spec: RunSpec, folder: Path, arrivals: list[Arrival], result: SimResult) -> dict:
    """Write the run's tables from SUMO's outputs; returns its summary."""
    vehicles = measure.per_vehicle_table(
        arrivals,
        measure.read_crossings(folder / measure.CROSSINGS_FILE),
        measure.read_tripinfo(folder / layout.TRIPINFO_FILE),
        spec.site,
    )
    cells = measure.read_speed_cells(folder / measure.EDGEDATA_FILE, spec.duration_s, spec.site)
    collisions = measure.read_collisions(folder / layout.COLLISION_XML_FILE)
    rows = {
        name: _write_table(df, folder / name)
        for name, df in (
            (layout.VEHICLES_FILE, vehicles),
            (layout.SPEED_CELLS_FILE, cells),
            (layout.COLLISIONS_FILE, collisions),
        )
    }
    s = spec.scenario
    identity = spec.identity()
    summary = {
        "identity": identity,
        "run_set": run_set(identity),
        "setting": setting(identity),
        "scenario": s.name,
        "scenario_family": s.family,
        "cav_penetration": s.cav_penetration,
        "faults": s.faults.label,
        "case": spec.case.label,
        "seed": spec.seed,
        "duration_s": spec.duration_s,
        "step_length_s": spec.step_length_s,
        "drain_s": spec.drain_s,
        "lanechange_duration_s": spec.lanechange_duration_s,
        "end_s": result.end_s,
        "site": spec.site.describe(),
        **measure.travel_time_summary(vehicles),
        "collisions": len(collisions),
        "accel_lane_halts": measure.read_accel_lane_halts(folder / measure.HALTS_FILE),
        **measure.read_statistics(folder / layout.STATISTICS_FILE),
        **_controller_outputs(result.controller, spec, folder, rows),
        **_meter_outputs(result.meter, folder, rows),
        **(result.incident.record() if result.incident else {}),
        "wall_s": round(result.wall_s, 3),
        "sumo_version": identity["sumo_version"],
        "package_version": identity["package_version"],
        "vehicle": dataclasses.asdict(s.vehicle),
        "human_vehicle": dataclasses.asdict(s.human),
        "scenario_file": str(s.source) if s.source else None,
        "scenario_toml": s.source.read_text(encoding="utf-8") if s.source else None,
        "table_rows": rows,  # what a complete folder holds, to tell a table cut short
    }
    return _judged(summary)


def _judged(summary: dict) -> dict:
    """The summary with its verdict: every vehicle accounted for, by our table and by SUMO's
    own counts alike, and nothing that makes the run invalid."""
    summary["conservation_ok"] = bool(
        summary["sumo_loaded"] == summary["loaded"]
        and summary["sumo_inserted"] == summary["loaded"] - summary["not_inserted"]
        and summary["sumo_running"] == summary["unfinished"]
    )
    reasons = measure.invalid_reasons(summary)
    if not summary["conservation_ok"]:
        reasons.append("vehicle counts disagree with SUMO's")
    summary["valid"] = not reasons
    summary["invalid_reasons"] = "; ".join(reasons)
    return summary


def _write_table(df, path: Path) -> int:
    df.to_csv(path, index=False)
    return len(df)


def _meter_outputs(meter: metering.Meter | None, folder: Path, rows: dict[str, int]) -> dict:
    """The meter's log per control interval (its row count into ``rows``); summary keys."""
    if meter is None:
        return {}
    log = pd.DataFrame(meter.log, columns=list(metering.METER_COLUMNS))
    rows[layout.METER_FILE] = _write_table(log, folder / layout.METER_FILE)
    return meter.summary()


def _controller_outputs(
    controller: CoMCController | None, spec: RunSpec, folder: Path, rows: dict[str, int]
) -> dict:
    """Write the cycle log, member and trace tables (their row counts into ``rows``); the
    summary's controller keys."""
    if controller is None:
        return {}
    cycles = controller.cycle_table()
    for name, df in (
        (layout.CYCLES_FILE, cycles),
        (layout.MEMBERS_FILE, controller.member_table()),
        (layout.TRACE_FILE, controller.trace_table()),
        (layout.PLANS_FILE, controller.plan_table()),
    ):
        rows[name] = _write_table(df, folder / name)
    changes = measure.read_outer_lane_changes(folder / measure.LANE_CHANGE_FILE, spec.site)
    rho = measure.realised_rho(
        changes,
        cycles,
        spec.scenario.q_m_vph_per_lane,
        spec.scenario.params.capacity_inner_vph,
        spec.site.mp_x,
        spec.site.lanes,
    )
    return {
        **controller.summary(),
        "rho_planned": spec.scenario.params.rho,
        "rho_realised": rho,
        "expected_cycles": spec.scenario.q_r_vph * spec.duration_s / S_PER_H / controller.plan.n,
    }
