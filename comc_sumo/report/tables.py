"""Tables and figures from saved results, without simulating: ``python -m comc_sumo.report``.

* default: ``<out>/<scenario>/summary.csv`` (one row per run), ``<out>/summary.csv`` (mean and
  spread over seeds per scenario and case, the change CoMC vs base, the study's figures
  beside them), ``<out>/summary.md`` (the same as a markdown table),
  ``<out>/ramp_delay_breakdown.csv``, ``<out>/speed_contours.png``,
  ``<out>/delay_changes.png`` (the optimiser's Fig. 3, which depends on no run, comes from
  ``python -m comc_sumo.plan --sweep max-ramp-flow``);
* ``--time-space SCENARIO/CASE/seed-K [--cycle N]``: the time-space diagram of a cycle.
"""

from __future__ import annotations

import json
import logging
import math
import tomllib
from collections.abc import Sequence
from functools import cache
from pathlib import Path

import pandas as pd

from comc_sumo.errors import ComcError
from comc_sumo.model.params import KMH_PER_MPS, kmh_to_mps
from comc_sumo.report.degradation import write_degradation
from comc_sumo.sim import measure
from comc_sumo.site.geometry import STUDY, Site
from comc_sumo.study import folders
from comc_sumo.study.cases import ALINEA, BASE, COMC, Case, CaseKind, kind_of
from comc_sumo.study.scenario import MEASURES, parse_scenario
from comc_sumo.study.spec import CASE_KEYS, SETTINGS, made_by, made_by_other_controller, setting
from comc_sumo.versions import package_version, sumo_version

PROG = "python -m comc_sumo.report"
_logger = logging.getLogger(__name__)


def read_table(path: Path) -> pd.DataFrame:
    """A CSV of a results folder, or a one-line error saying which file and what to do."""
    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        raise ComcError(f"{path} is missing: re-run that run (python -m comc_sumo.run)") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ComcError(f"{path} is corrupt ({exc}); re-run that run with --force") from None


SAFETY = ("collisions", "teleports", "unfinished", "not_inserted")  # summed over seeds
PER_RUN_MEANS = (
    "emergency_brakings",
    "accel_lane_halts",
    "mean_depart_delay_s",
    "rho_realised",
    "rho_planned",
)


def read_summaries(out: Path, log=_logger.warning) -> pd.DataFrame:
    """One row per complete run of this package version, with its ``folder``. A run whose
    summary is corrupt, or that lacks a file, is left out and named (``log``), as are runs of
    other versions; runs of one scenario made with different settings get scenario labels that
    say what differs (``2C [duration_s 300]``), so that no row mixes them."""
    rows = []
    for folder in folders.run_folders(out):
        path = folder / folders.SUMMARY_FILE
        try:
            row = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            row = f"its summary.json is corrupt ({exc})"
        if not isinstance(row, dict):
            why = row if isinstance(row, str) else "its summary.json is not a JSON object"
            log(f"left out {folder}: {why}; re-run it with --force")
            continue
        case = row.get("case")
        controlled = isinstance(case, str) and kind_of(case) is CaseKind.COMC
        broken = folders.folder_problems(folder, row, controlled)
        if "all_delay_s" not in row:
            broken.append("summary.json incomplete")
        if broken:
            log(f"left out {folder}: {'; '.join(broken)} (the run command redoes it)")
            continue
        if isinstance(row.get("identity"), dict):  # summaries keep the setting they were
            row["setting"] = setting(row["identity"])  # written with: derived afresh
        rows.append({**row, "folder": str(folder)})
    if not rows:
        raise ComcError(f"no complete runs under {out}: run python -m comc_sumo.run first")
    runs = pd.DataFrame(rows)
    makers = runs.apply(_made_by, axis=1)
    current = f"comc_sumo {package_version()}, SUMO {sumo_version()}"
    other = makers != current
    if other.any():
        versions = "; ".join(sorted(set(makers[other])))
        log(
            f"left out {int(other.sum())} run(s) under {out} made by {versions} (this is "
            f"{current}); redo them with --force to include them"
        )
    stale = ~other & runs.apply(lambda r: made_by_other_controller(r.get("identity")), axis=1)
    if stale.any():
        log(
            f"left out {int(stale.sum())} CoMC run(s) under {out} made by an older controller "
            "(an older revision of the controller or of its strategy); the run command redoes "
            "them"
        )
    other |= stale
    moved = ~other & ~runs.apply(_in_its_folder, axis=1)
    if moved.any():
        log(
            f"left out {int(moved.sum())} run folder(s) under {out} whose summary names another "
            f"run (copied or renamed?), e.g. {runs.loc[moved, 'folder'].iloc[0]}"
        )
    runs = runs[~other & ~moved].reset_index(drop=True)
    if runs.empty:
        raise ComcError(f"no runs of {current} under {out}")
    return label_settings(runs)


def _made_by(run: pd.Series) -> str:
    versions = made_by(run.to_dict())
    return f"comc_sumo {versions['package_version']}, SUMO {versions['sumo_version']}"


def _in_its_folder(run: pd.Series) -> bool:
    """Whether a summary's own scenario, case and seed are those of the folder it is in."""
    identity = run.get("identity")
    if not isinstance(identity, dict):
        return True
    parts = (identity.get("scenario"), identity.get("case"), f"seed-{identity.get('seed')}")
    return Path(run["folder"]).parts[-3:] == tuple(str(p) for p in parts)


def label_settings(runs: pd.DataFrame) -> pd.DataFrame:
    """Scenario labels that keep runs of different settings (identity without seed and case)
    apart: a scenario with one setting keeps its name."""
    runs = runs.copy()
    runs["scenario_name"] = runs["scenario"]
    if "setting" not in runs:
        return runs
    for name, rows in runs.groupby("scenario"):
        if rows["setting"].nunique() < 2:
            continue
        identities = rows.drop_duplicates("setting")[["setting", "identity"]]
        keys = sorted({k for i in identities["identity"] for k in i} - {"seed", *CASE_KEYS})
        varying = [k for k in keys if len({repr(i.get(k)) for i in identities["identity"]}) > 1]
        labels = {
            st: f"{name} [" + ", ".join(f"{k} {ident.get(k)}" for k in varying) + "]"
            for st, ident in zip(identities["setting"], identities["identity"], strict=True)
        }
        runs.loc[rows.index, "scenario"] = rows["setting"].map(labels)
    return runs


def study_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and case: mean and standard deviation over the valid seeds, the counts of
    runs and of invalid runs (kept out of the means), change vs base, the study's figures."""
    runs = label_settings(runs) if "scenario_name" not in runs else runs.copy()
    runs["valid"] = _valid(runs)
    g = runs.groupby(["scenario", "case"])
    gv = runs[runs["valid"]].groupby(["scenario", "case"])
    table = gv[list(MEASURES)].mean().reindex(g.size().index)
    for m in MEASURES:
        table[f"{m}_sd"] = gv[m].std(ddof=1)
    for m in SAFETY:
        if m in runs:
            table[m] = g[m].sum()
    for m in PER_RUN_MEANS:
        if m in runs:
            table[f"{m}_per_run"] = g[m].mean()
    if "platoon_vehicles" in runs:
        table["merge_success_rate"] = g["merged_in_gap"].sum() / g["platoon_vehicles"].sum()
        table["min_merge_time_gap_s"] = g["min_merge_time_gap_s"].min()
        table["cycles_per_run"] = g["cycles_completed"].mean() + g["cycles_partial"].mean()
        table["expected_cycles_per_run"] = g["expected_cycles"].mean()
    if "fifo_vehicles" in runs:  # FIFO merging: within 0.5 s of their time, and the merges
        arrived = g["fifo_arrived"].sum()
        for share in ("fifo_in_slot_share", "fifo_in_entry_slot_share", "fifo_revised_share"):
            if share in runs:  # weighted by the vehicles that arrived
                table[share] = (runs[share] * runs["fifo_arrived"]).groupby(
                    [runs["scenario"], runs["case"]]
                ).sum() / arrived.where(arrived > 0)
        if "fifo_revision_max_s" in runs:
            table["fifo_revision_max_s"] = g["fifo_revision_max_s"].max()
        if "fifo_tightest_merge_s" in runs:
            table["fifo_tightest_merge_s"] = g["fifo_tightest_merge_s"].min()
    table.insert(0, "invalid_runs", g.size() - gv.size().reindex(g.size().index).fillna(0))
    table.insert(0, "runs", g.size())
    table.insert(0, "seeds", gv.size().reindex(g.size().index).fillna(0).astype(int))
    table = table.reset_index()
    table["invalid_runs"] = table["invalid_runs"].astype(int)
    base = table[table["case"].map(kind_of) == CaseKind.BASE].set_index("scenario")
    for m in ("all_delay_s", "mainline_delay_s", "ramp_delay_s"):
        ref = table["scenario"].map(base[m]) if len(base) else float("nan")
        table[f"{m}_change_pct"] = 100.0 * (table[m] - ref) / ref
    first = runs.groupby(["scenario", "case"]).first()
    study = [
        _study_figures(first.loc[(sc, case)], case)
        for sc, case in zip(table["scenario"], table["case"], strict=True)
    ]
    return pd.concat([table, pd.DataFrame(study)], axis=1)


def _valid(runs: pd.DataFrame) -> pd.Series:
    """Which runs count in the means (summaries written before validity existed do)."""
    if "valid" not in runs:
        return pd.Series(True, index=runs.index)
    return runs["valid"].fillna(True).astype(bool)


def _study_figures(run: pd.Series, case: str) -> dict[str, float]:
    """The study's published figures for a run's case, from the scenario file the run was
    made with (a user's file of the same name has its own, or none)."""
    nothing = {f"study_{m}": float("nan") for m in MEASURES}
    toml, family = run.get("scenario_toml"), run.get("scenario_family")
    if not isinstance(toml, str) or (isinstance(family, str) and family != run["scenario_name"]):
        return nothing  # a sweep variant: the study published nothing for it
    try:
        key = Case.parse(case).study_reference
    except ComcError:
        return nothing
    ref = _reference_results(toml).get(key, {}) if key else {}
    return {f"study_{m}": ref.get(m, float("nan")) for m in MEASURES}


@cache
def _reference_results(toml: str) -> dict:
    try:
        return dict(parse_scenario(tomllib.loads(toml)).reference_results)
    except (ComcError, tomllib.TOMLDecodeError):
        return {}


def flagged_runs(summaries: Sequence[dict]) -> list[str]:
    """Runs of any case that are invalid (collisions, teleports, vehicles not inserted,
    unfinished or lost), as "scenario case seed k (why)"."""
    out = []
    for s in summaries:
        why = s.get("invalid_reasons")
        if why is None:  # a summary written before runs had a validity
            why = "; ".join(measure.invalid_reasons(s))
        if why:
            out.append(f"{s['scenario']} {s['case']} seed {s['seed']} ({why})")
    return out


def markdown_table(table: pd.DataFrame) -> str:
    """The README's table: our mean +- sd beside the study's value, per measure."""
    head = "| scenario | case | seeds |" + "".join(
        f" {m.replace('_s', '').replace('_', ' ')} [s] (study) |" for m in MEASURES
    )
    lines = [head, "|" + "---|" * (3 + len(MEASURES))]
    for _, r in table.iterrows():
        cells = "".join(f" {_cell(r[m], r[m + '_sd'], r['study_' + m])} |" for m in MEASURES)
        lines.append(f"| {r['scenario']} | {r['case']} | {_seeds_cell(r)} |{cells}")
    return "\n".join(lines) + "\n"


def safety_markdown(table: pd.DataFrame) -> str:
    """Safety and control figures per scenario and case, summed or averaged over seeds."""
    cols = [
        ("collisions", "collisions", "{:.0f}"),
        ("teleports", "teleports", "{:.0f}"),
        ("unfinished", "unfinished", "{:.0f}"),
        ("not_inserted", "not inserted", "{:.0f}"),
        ("emergency_brakings_per_run", "emergency brakings / run", "{:.1f}"),
        ("accel_lane_halts_per_run", "halts below 5 km/h on the acceleration lane / run", "{:.1f}"),
        ("merge_success_rate", "merged in the gap", "{:.2%}"),
        ("min_merge_time_gap_s", "min merge time gap [s]", "{:.2f}"),
        ("rho_realised_per_run", "realised rho", "{:.2f}"),
        ("rho_planned_per_run", "planned rho", "{:.2f}"),
        ("cycles_per_run", "cycles / run", "{:.1f}"),
        ("expected_cycles_per_run", "lambda T / n", "{:.1f}"),
        ("fifo_in_slot_share", "FIFO: within 0.5 s of their time", "{:.2%}"),
        ("fifo_in_entry_slot_share", "FIFO: ... of the time given at entry", "{:.2%}"),
        ("fifo_revised_share", "FIFO: revised by more than 0.5 s", "{:.2%}"),
        ("fifo_revision_max_s", "FIFO: largest revision [s]", "{:.2f}"),
        ("fifo_tightest_merge_s", "FIFO: tightest merge [s]", "{:.2f}"),
    ]
    cols = [c for c in cols if c[0] in table]
    lines = [
        "| scenario | case |" + "".join(f" {label} |" for _, label, _ in cols),
        "|" + "---|" * (2 + len(cols)),
    ]
    for _, r in table.iterrows():
        cells = "".join(" - |" if pd.isna(r[c]) else f" {fmt.format(r[c])} |" for c, _, fmt in cols)
        lines.append(f"| {r['scenario']} | {r['case']} |{cells}")
    return "\n".join(lines) + "\n"


def verdict_markdown(table: pd.DataFrame) -> str:
    """The verdict: all-vehicle delay per scenario of the base case and, for every other case,
    its delay and change against the base, with the valid seeds behind each mean."""
    cases = sorted(set(table["case"]) - {BASE.label}, key=_case_order)
    lines = [
        "| scenario | base [s] |" + "".join(f" {c} [s] |" for c in cases),
        "|" + "---|" * (2 + len(cases)),
    ]
    for scenario, rows in table.groupby("scenario", sort=True):
        by = rows.set_index("case")
        if BASE.label not in by.index:
            continue
        base = by.loc[BASE.label]
        cells = [f" {base['all_delay_s']:.2f} ({_seeds(base['seeds'])}) |"]
        for c in cases:
            if c not in by.index or pd.isna(by.loc[c, "all_delay_s"]):
                cells.append(" - |")
                continue
            r = by.loc[c]
            change = r["all_delay_s_change_pct"]
            cells.append(f" {r['all_delay_s']:.2f} ({change:+.0f} %, {_seeds(r['seeds'])}) |")
        lines.append(f"| {scenario} |" + "".join(cells))
    return "\n".join(lines) + "\n"


def _seeds(n: int) -> str:
    return f"{n} seed" + ("" if n == 1 else "s")


def _case_order(label: str) -> tuple[int, str]:
    """The verdict's columns: CoMC's strategies, then ALINEA, then FIFO merging."""
    kind = kind_of(label)
    return ([CaseKind.COMC, CaseKind.ALINEA, CaseKind.FIFO].index(kind) if kind else 9, label)


def _seeds_cell(r: pd.Series) -> str:
    """The valid seeds behind a row's means, and the invalid runs left out of them."""
    invalid = r.get("invalid_runs", 0)
    return f"{r['seeds']}" + (f" (+{invalid} invalid)" if invalid else "")


def _cell(mean: float, sd: float, study: float) -> str:
    text = f"{mean:.2f}" + ("" if pd.isna(sd) else f" ± {sd:.2f}")
    return text + ("" if pd.isna(study) else f" ({study:.2f})")


def mean_speed_cells(run_dirs: Sequence[Path]) -> pd.DataFrame:
    """Speed cells over the runs in run_dirs: distance / time summed over the runs (Edie)."""
    frames = [read_table(Path(f) / folders.SPEED_CELLS_FILE) for f in run_dirs]
    cells = pd.concat(frames)
    cells["distance_m"] = cells["speed_kmh"].fillna(0.0) / KMH_PER_MPS * cells["sampled_s"]
    agg = cells.groupby(["time_from_s", "x_from_m"], as_index=False)[
        ["distance_m", "sampled_s"]
    ].sum()
    agg["speed_kmh"] = (
        KMH_PER_MPS * agg["distance_m"] / agg["sampled_s"].where(agg["sampled_s"] > 0)
    )
    return agg


def ramp_delay_breakdown(run_dirs: Sequence[Path], scenario: str, case: str) -> pd.DataFrame:
    """Where a CoMC platoon vehicle's delay comes from, mean over members of all seeds (s).

    Each part is the time spent minus the ideal time over the same stretch at the design
    speeds (60 km/h on the ramp, 120 km/h on the mainline), so the parts add up to the delay.
    A member's timeline: approach (entry to joining the queue, or to its launch if it was
    requested before it stopped), wait for n (to the moment its cycle was due), wait for an
    F that qualifies (due to the request), request to launch (the lead the plan's d / v_C
    gives the speed change, less the run-up), run-up (launch to merging, from rest), after
    the merge (merge to the exit point). Runs without ``t_due_s`` leave the F part empty.
    """
    rows = [_member_parts(f) for f in map(Path, run_dirs)]
    rows = [r for r in rows if r is not None]
    head = {"scenario": scenario, "case": case}
    if not rows:
        return pd.DataFrame([{**head, "members": 0}])
    parts = pd.concat(rows)
    return pd.DataFrame([{**head, "members": len(parts), **parts.mean().to_dict()}])


def site_of(summary) -> Site:
    """The site a run was made on (its summary's ``site``; runs made before sites were data
    are the study's)."""
    described = summary.get("site")
    return Site(**described) if isinstance(described, dict) else STUDY


def _member_parts(folder: Path) -> pd.DataFrame | None:
    """The breakdown's parts for every merged member of one run (None: no cycle ran)."""
    summary = json.loads((folder / folders.SUMMARY_FILE).read_text(encoding="utf-8"))
    if summary.get("platoon_vehicles", 1) == 0:
        return None  # no cycle ran (mixed traffic): members.csv is empty
    where = site_of(summary)
    v_ramp, v_main = kmh_to_mps(where.ramp_kmh), kmh_to_mps(where.mainline_kmh)
    x_entry = where.mp_x - where.ramp_m + where.ramp_entry_pos_m
    members = read_table(folder / folders.MEMBERS_FILE)
    vehicles = read_table(folder / folders.VEHICLES_FILE).set_index("id")
    m = members[members["t_merge_s"].notna()].join(vehicles, on="id")
    launch = m["t_launch_s"]
    joined = m["t_registered_s"].fillna(launch).clip(upper=launch)
    due = m["t_due_s"] if "t_due_s" in m else m["t_request_s"]
    due = due.clip(lower=joined, upper=launch)
    request = m["t_request_s"].clip(lower=due, upper=launch)
    ideal_merge_x = m["x_merge_m"].clip(upper=where.mp_x)
    beyond = m["x_merge_m"] - ideal_merge_x
    f_part = request - due if "t_due_s" in m else math.nan
    return pd.DataFrame(
        {
            "approach_s": joined - m["entry_s"] - (m["x_start_m"] - x_entry) / v_ramp,
            "wait_for_n_s": due - joined,
            "wait_for_qualifying_f_s": f_part,
            "request_to_launch_s": launch - request,
            "run_up_s": m["t_merge_s"]
            - launch
            - (ideal_merge_x - m["x_start_m"]) / v_ramp
            - beyond / v_main,
            "after_merge_s": m["exit_s"]
            - m["t_merge_s"]
            - (where.exit_x - m["x_merge_m"]) / v_main,
            "delay_s": m["delay_s"],
        }
    )


SWEEP_DELAYS = ("all_delay_s", "mainline_delay_s", "ramp_delay_s")
SWEEP_PER_RUN = (  # means per run; SAFETY counts are summed over the seeds
    "platoon_vehicles",
    "short_runs_let_go",
    "given_up_after_max_hold",
    "rho_realised",
    "ramp_delay_cav_s",
    "ramp_delay_hdv_s",
)


def sweep_table(runs: pd.DataFrame) -> pd.DataFrame:
    """CoMC against base over CAV penetration and planned rho (issue 7), mean over seeds.

    One row per (scenario family, CoMC case, penetration, planned rho), beside the base
    runs of the same family and penetration (the base does not depend on rho); the change is
    CoMC minus base in % of base. Runs made before mixed traffic count as penetration 1.
    """
    runs = runs.copy()
    for col, default in (("scenario_family", runs["scenario"]), ("cav_penetration", 1.0)):
        runs[col] = runs[col].fillna(default) if col in runs else default
    # runs of other simulation settings are other rows (a missing setting: -1, "unknown")
    settings = [c for c in SETTINGS if c in runs]
    runs[settings] = runs[settings].fillna(-1.0)
    key = ["scenario_family", "cav_penetration", *settings]
    kinds = runs["case"].map(kind_of)
    valid = _valid(runs)
    base = runs[(kinds == CaseKind.BASE) & valid].groupby(key)[list(SWEEP_DELAYS)].mean()
    comc = runs[kinds == CaseKind.COMC]
    if comc.empty or base.empty:
        return pd.DataFrame()
    # a --faults sweep's levels are rows of their own (one base for all of them)
    levels = ["faults"] if "faults" in comc else []
    comc = comc.assign(**{c: comc[c].fillna("none") for c in levels})
    g = comc.groupby([*key, "case", "rho_planned", *levels])
    gv = comc[valid[comc.index]].groupby(g.keys)
    table = gv[list(SWEEP_DELAYS)].mean().reindex(g.size().index).add_prefix("comc_")
    table.insert(0, "seeds", gv.size().reindex(g.size().index).fillna(0).astype(int))
    table.insert(1, "invalid_runs", g.size() - table["seeds"])
    for m in SAFETY:
        table[m] = g[m].sum()
    for m in SWEEP_PER_RUN:
        if m in comc:
            table[m] = g[m].mean()
    table["merge_success_rate"] = g["merged_in_gap"].sum() / g["platoon_vehicles"].sum()
    table = table.reset_index()
    ref = table.set_index(key).index.map(lambda k: base.loc[k] if k in base.index else None)
    for m in SWEEP_DELAYS:
        table[f"base_{m}"] = [r[m] if r is not None else float("nan") for r in ref]
        table[f"{m}_change_pct"] = 100.0 * (table[f"comc_{m}"] / table[f"base_{m}"] - 1.0)
    return table.sort_values(
        ["scenario_family", "case", "rho_planned", "cav_penetration"],
        ascending=[True, True, True, False],
    ).reset_index(drop=True)


def sweep_markdown(table: pd.DataFrame) -> str:
    """The README's sweep table: delays base -> CoMC and the change, per CoMC case,
    penetration and rho."""
    head = (
        "| scenario | case | CAV share | rho (plan) | seeds | all delay [s] base -> CoMC (change) "
        "| mainline delay [s] | ramp delay [s] | ramp delay CAV / human [s] | collisions "
        "| teleports | merged in the gap | CAVs let go / run | realised rho |"
    )
    lines = [head, "|" + "---|" * 14]

    def change(r: pd.Series, m: str) -> str:
        return f"{r[f'base_{m}']:.2f} -> {r[f'comc_{m}']:.2f} ({r[f'{m}_change_pct']:+.0f} %)"

    for _, r in table.iterrows():
        split = (
            f"{r['ramp_delay_cav_s']:.1f} / {r['ramp_delay_hdv_s']:.1f}"
            if pd.notna(r.get("ramp_delay_hdv_s"))
            else "-"
        )
        let_go = r.get("short_runs_let_go", 0) + r.get("given_up_after_max_hold", 0)
        lines.append(
            f"| {r['scenario_family']} | {r['case']} | {r['cav_penetration']:.2f} "
            f"| {r['rho_planned']:.1f} "
            f"| {_seeds_cell(r)} | {change(r, 'all_delay_s')} | {change(r, 'mainline_delay_s')} "
            f"| {change(r, 'ramp_delay_s')} | {split} | {r['collisions']:.0f} "
            f"| {r['teleports']:.0f} | {r['merge_success_rate']:.1%} "
            f"| {let_go:.1f} | {r['rho_realised']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def write_sweep(out: Path, runs: pd.DataFrame) -> pd.DataFrame | None:
    """sweep.csv, sweep.md and delay_vs_penetration.png when out holds a sweep."""
    from comc_sumo.report.plots import plot_delay_vs_penetration

    table = sweep_table(runs)
    if table.empty:
        return None
    per_family = table.groupby("scenario_family")[["cav_penetration", "rho_planned"]].nunique()
    if not (per_family > 1).any(axis=None):
        return None  # no family varies: the study table says it all
    table.to_csv(out / "sweep.csv", index=False)
    (out / "sweep.md").write_text(sweep_markdown(table), encoding="utf-8")
    plot_delay_vs_penetration(table, out / "delay_vs_penetration.png")
    return table


def write_report(out: Path) -> pd.DataFrame:
    """summary.csv, summary.md and speed_contours.png under out, from saved runs."""
    from comc_sumo.report.plots import plot_delay_changes, plot_meter, plot_speed_contours

    runs = read_summaries(out)
    for scenario, rows in runs.groupby("scenario_name"):
        keep = [c for c in rows.columns if c not in ("scenario_toml", "vehicle", "identity")]
        rows[keep].sort_values(["case", "seed"]).to_csv(out / scenario / "summary.csv", index=False)
    table = study_table(runs)
    run_dirs = runs.groupby(["scenario", "case"])["folder"].apply(list)
    table.to_csv(out / "summary.csv", index=False)
    (out / "summary.md").write_text(
        markdown_table(table) + "\n" + safety_markdown(table), encoding="utf-8"
    )
    (out / "verdict.md").write_text(verdict_markdown(table), encoding="utf-8")
    controlled = runs["case"].map(kind_of) == CaseKind.COMC
    pairs = sorted(set(runs.loc[controlled, ["scenario", "case"]].itertuples(index=False)))
    if pairs:
        breakdown = pd.concat(
            [ramp_delay_breakdown(run_dirs[(sc, case)], sc, case) for sc, case in pairs]
        )
        breakdown.to_csv(out / "ramp_delay_breakdown.csv", index=False)
    panels = {
        (sc, case): mean_speed_cells(run_dirs[(sc, case)])
        for sc, case in table[["scenario", "case"]].itertuples(index=False)
    }
    first = runs.groupby(["scenario", "case"]).first()
    sites = {key: site_of(first.loc[key]) for key in panels}
    plot_speed_contours(panels, sites, out / "speed_contours.png")
    labels = set(table["case"])
    if BASE.label in labels:
        compared = (CaseKind.COMC, CaseKind.ALINEA)
        for case in sorted(c for c in labels if kind_of(c) in compared):
            name = "delay_changes.png" if case == COMC.label else f"delay_changes_{case}.png"
            plot_delay_changes(table, out / name, case, BASE.label)
    for scenario, rows in runs[runs["case"] == ALINEA.label].groupby("scenario"):
        first = rows.sort_values("seed").iloc[0]  # the meter of one run, its lowest seed
        path = Path(first["folder"]) / folders.METER_FILE
        try:
            meter_log = read_table(path)
        except (ComcError, KeyError) as exc:
            _logger.warning(f"no meter figure for {scenario}: {path} is unreadable ({exc})")
            continue
        name = first["scenario_name"]  # a file name; another setting of it gets its digest
        if scenario != name:
            name = f"{name}-{first['setting'][:8]}"
        plot_meter(meter_log, f"{scenario}, seed {first['seed']}", out / f"meter_{name}.png")
    write_sweep(out, runs)
    write_degradation(out, runs)
    return table


def time_space_figure(run_folder: Path, cycle_id: int | None, out_dir: Path, stem: str) -> Path:
    """The time-space diagram of cycle ``cycle_id`` (default 1) of a CoMC run folder, or of
    the traced stretch of a FIFO run folder (which has no cycles), as ``out_dir/stem...png``."""
    from comc_sumo.report.plots import plot_time_space

    summary = _run_summary(run_folder)
    if summary.get("case") == "fifo":
        if cycle_id is not None:
            raise ComcError(f"{run_folder} is a FIFO run: it has no cycles; leave out --cycle")
        return fifo_stretch_figure(run_folder, summary, out_dir / f"{stem}.png")
    if not (run_folder / folders.CYCLES_FILE).is_file():
        raise ComcError(
            f"{run_folder} is neither a CoMC nor a FIFO run: time-space diagrams draw CoMC "
            "cycles and FIFO stretches"
        )
    if not summary.get("cycles"):
        raise ComcError(f"{run_folder} had no CoMC cycle (CoMC stayed off): nothing to draw")
    cycle_id = 1 if cycle_id is None else cycle_id
    out = out_dir / f"{stem}_cycle{cycle_id}.png"
    trace = read_table(run_folder / folders.TRACE_FILE)
    cycles = read_table(run_folder / folders.CYCLES_FILE)
    if cycle_id not in set(trace["cycle"]):
        traced = sorted(set(trace["cycle"]))
        raise ComcError(f"cycle {cycle_id} was not traced in {run_folder}; traced: {traced}")
    row = cycles[cycles["cycle"] == cycle_id].iloc[0]
    d, wp = row["d_m"], summary["wp_to_mp_m"]  # the cycle's own plan
    mp_x = site_of(summary).mp_x
    marks = {
        f"SC (MP - d = {d:.0f} m)": mp_x - d,
        f"d* = {row['d_star_m']:.0f} m": mp_x - row["d_star_m"],
        f"WP (ramp, MP - {wp:.0f} m)": mp_x - wp,
        "MP": mp_x,
        "EM": site_of(summary).em_x,
    }
    title = (
        f"{summary['scenario']} CoMC, seed {summary['seed']}, cycle {cycle_id}: n = "
        f"{int(row['n_released'])}, v_C = {row['v_c_kmh']:.1f} km/h, gap at MP "
        f"{row['gap_actual_s']:.2f} s (needed {row['gap_needed_s']:.2f} s)"
    )
    return plot_time_space(trace[trace["cycle"] == cycle_id], row, marks, title, out)


def _run_summary(run_folder: Path) -> dict:
    try:
        summary = json.loads((run_folder / folders.SUMMARY_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ComcError(f"{run_folder}: its summary.json is unreadable ({exc})") from None
    if not isinstance(summary, dict):
        raise ComcError(f"{run_folder}: its summary.json is not a JSON object")
    return summary


def fifo_stretch_figure(run_folder: Path, summary: dict, out: Path) -> Path:
    """The traced stretch of a FIFO run: its vehicles through the control and merging zones."""
    from comc_sumo.report.plots import plot_fifo_stretch

    trace = read_table(run_folder / folders.FIFO_TRACE_FILE)
    if trace.empty:
        raise ComcError(f"{run_folder}: no FIFO vehicle was traced (the run ends before it)")
    where = site_of(summary)
    # the zones as the run had them (older runs' summaries lack them: where the trace starts
    # and ends, on 10 m)
    zone = summary.get(
        "fifo_control_zone_m", 10 * math.ceil((where.mp_x - trace["x_m"].min()) / 10)
    )
    merge = summary.get(
        "fifo_merging_zone_m", 10 * math.floor((trace["x_m"].max() - where.mp_x) / 10)
    )
    marks = {
        f"control zone starts (MP - {zone:g} m)": where.mp_x - zone,
        "MP": where.mp_x,
        f"merging zone ends (MP + {merge:g} m)": where.mp_x + merge,
    }
    title = (
        f"{summary['scenario']} FIFO merging, seed {summary['seed']}: "
        f"{100 * summary['fifo_in_slot_share']:.1f} % within 0.5 s of their time"
    )
    return plot_fifo_stretch(trace, marks, where.mp_x, title, out)
