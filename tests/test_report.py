"""Sweep tables from run summaries: exact arithmetic on small synthetic batches."""

import pandas as pd
import pytest

from comc_sumo.paths import SCENARIO_DIR
from comc_sumo.report.tables import sweep_markdown, sweep_table


def run(scenario, case, seed, p, all_delay, rho=None, family="2C"):
    row = {
        "scenario": scenario,
        "scenario_family": family,
        "cav_penetration": p,
        "case": case,
        "seed": seed,
        "all_delay_s": all_delay,
        "mainline_delay_s": all_delay / 2,
        "ramp_delay_s": all_delay * 2,
        "collisions": 0,
        "teleports": 0,
        "unfinished": 0,
        "not_inserted": 0,
    }
    if case.startswith("comc"):
        row |= {
            "rho_planned": rho,
            "platoon_vehicles": 10,
            "merged_in_gap": 9,
            "rho_realised": 0.2,
            "short_runs_let_go": seed,
            "given_up_after_max_hold": 0,
        }
    return row


def test_sweep_compares_comc_with_the_base_of_the_same_penetration():
    runs = pd.DataFrame(
        [
            run("2C", "base", 1, 1.0, 10.0),
            run("2C", "base", 2, 1.0, 14.0),
            run("2C", "comc", 1, 1.0, 6.0, rho=0.5),
            run("2C", "comc", 2, 1.0, 6.0, rho=0.5),
            run("2C-rho0.8", "comc", 1, 1.0, 18.0, rho=0.8),
            run("2C-cav50", "base", 1, 0.5, 20.0),
            run("2C-cav50", "comc", 1, 0.5, 25.0, rho=0.5),
        ]
    )
    t = sweep_table(runs).set_index(["cav_penetration", "rho_planned"])
    assert t.loc[(1.0, 0.5), "base_all_delay_s"] == 12.0
    assert t.loc[(1.0, 0.5), "all_delay_s_change_pct"] == pytest.approx(-50.0)
    assert t.loc[(1.0, 0.8), "all_delay_s_change_pct"] == pytest.approx(50.0)  # shared base
    assert t.loc[(0.5, 0.5), "all_delay_s_change_pct"] == pytest.approx(25.0)
    assert t.loc[(0.5, 0.5), "ramp_delay_s_change_pct"] == pytest.approx(25.0)
    assert t.loc[(1.0, 0.5), "merge_success_rate"] == pytest.approx(0.9)
    assert t.loc[(1.0, 0.5), "seeds"] == 2 and t.loc[(1.0, 0.5), "short_runs_let_go"] == 1.5
    md = sweep_markdown(sweep_table(runs))
    assert "| 2C | comc | 0.50 | 0.5 | 1 | 20.00 -> 25.00 (+25 %)" in md


def test_a_sweep_of_two_strategies_has_a_labelled_row_for_each():
    runs = pd.DataFrame(
        [
            run("2C-cav50", "base", 1, 0.5, 20.0),
            run("2C-cav50", "comc-where-pays", 1, 0.5, 25.0, rho=0.5),
            run("2C-cav50", "comc-sized", 1, 0.5, 21.0, rho=0.5),
            run("2C", "base", 1, 1.0, 10.0),
            run("2C", "comc-sized", 1, 1.0, 8.0, rho=0.5),
        ]
    )
    md = sweep_markdown(sweep_table(runs))
    assert "| 2C | comc-sized | 0.50 | 0.5 | 1 | 20.00 -> 21.00 (+5 %)" in md
    assert "| 2C | comc-where-pays | 0.50 | 0.5 | 1 | 20.00 -> 25.00 (+25 %)" in md


def test_runs_made_before_mixed_traffic_count_as_full_penetration():
    old = pd.DataFrame([run("1A", "base", 1, 1.0, 2.0), run("1A", "comc", 1, 1.0, 3.0, rho=0.5)])
    old = old.drop(columns=["scenario_family", "cav_penetration"])
    t = sweep_table(old)
    assert list(t["scenario_family"]) == ["1A"] and list(t["cav_penetration"]) == [1.0]
    assert t["all_delay_s_change_pct"].iloc[0] == pytest.approx(50.0)


def _run(case, seed, delay, collisions=0, teleports=0):
    row = {m: delay for m in ("mainline_tt_s", "ramp_tt_s", "all_tt_s")}
    row |= {m: delay for m in ("mainline_delay_s", "ramp_delay_s", "all_delay_s")}
    return row | {
        "scenario": "2C",
        "scenario_family": "2C",
        "scenario_toml": (SCENARIO_DIR / "2C.toml").read_text(encoding="utf-8"),
        "case": case,
        "seed": seed,
        "collisions": collisions,
        "teleports": teleports,
        "unfinished": 0,
        "not_inserted": 0,
    }


def test_adaptive_runs_are_flagged_and_tabled_like_fixed_ones():
    from comc_sumo.report.tables import flagged_runs, study_table

    runs = [_run("base", 1, 10.0), _run("comc", 1, 8.0), _run("comc-adaptive", 1, 5.0, 2, 1)]
    assert flagged_runs(runs) == ["2C comc-adaptive seed 1 (2 collisions; 1 teleports)"]
    table = study_table(pd.DataFrame(runs)).set_index("case")
    assert table.loc["comc-adaptive", "all_delay_s_change_pct"] == pytest.approx(-50.0)
    assert table.loc["comc", "all_delay_s_change_pct"] == pytest.approx(-20.0)
    assert table.loc["comc-adaptive", "collisions"] == 2
    # the study's published figures belong to the fixed plan only
    assert table.loc["comc", "study_all_delay_s"] == pytest.approx(10.72)
    assert pd.isna(table.loc["comc-adaptive", "study_all_delay_s"])


def test_invalid_runs_stay_out_of_the_means_and_are_counted():
    from comc_sumo.report.tables import markdown_table, study_table

    bad = _run("comc", 2, 1.0, collisions=3) | {"valid": False, "invalid_reasons": "3 collisions"}
    good = _run("comc", 1, 8.0) | {"valid": True}
    table = study_table(pd.DataFrame([_run("base", 1, 10.0), good, bad])).set_index("case")
    assert table.loc["comc", "all_delay_s"] == 8.0  # not (8 + 1) / 2
    assert (table.loc["comc", "seeds"], table.loc["comc", "runs"]) == (1, 2)
    assert table.loc["comc", "invalid_runs"] == 1 and table.loc["comc", "collisions"] == 3
    assert "1 (+1 invalid)" in markdown_table(table.reset_index())


def test_a_users_scenario_named_like_a_study_one_gets_no_study_figures():
    from comc_sumo.report.tables import study_table

    own = _run("base", 1, 10.0) | {
        "scenario_toml": "[demand]\nq_m_vph_per_lane = 1200\nq_r_vph = 300\n"
    }
    table = study_table(pd.DataFrame([own]))
    assert pd.isna(table.loc[0, "study_all_delay_s"])


def test_runs_of_different_settings_get_rows_of_their_own():
    from comc_sumo.report.tables import study_table

    short = _run("base", 1, 10.0) | {"setting": "a", "identity": {"duration_s": 300.0, "seed": 1}}
    long = _run("base", 2, 20.0) | {"setting": "b", "identity": {"duration_s": 600.0, "seed": 2}}
    table = study_table(pd.DataFrame([short, long])).set_index("scenario")
    assert table.loc["2C [duration_s 300.0]", "all_delay_s"] == 10.0
    assert table.loc["2C [duration_s 600.0]", "seeds"] == 1


def test_case_labels_round_trip():
    from comc_sumo.study.cases import BASE, COMC, Case

    for case in (BASE, COMC, Case.named("comc", "adaptive")):
        assert Case.parse(case.label) == case
    assert Case.parse("comc-adaptive").is_controlled and not BASE.is_controlled


def fault_run(case, seed, faults, all_delay, merged=9, collisions=0, aborted=0):
    row = run("2C" if faults == "none" else f"2C-faults-{faults}", case, seed, 1.0, all_delay)
    row |= {"faults": faults, "collisions": collisions}
    if case.startswith("comc"):
        row |= {
            "cycles_completed": 4,
            "cycles_partial": 1,
            "cycles_aborted": aborted,
            "min_merge_time_gap_s": 0.7,
            "fault_left_under_command": 0,
            "merged_in_gap": merged,
        }
    return row


def test_degradation_rows_per_fault_level_against_the_one_base():
    from comc_sumo.report.degradation import degradation_markdown, degradation_table

    runs = pd.DataFrame(
        [
            fault_run("base", 1, "none", 10.0),
            fault_run("base", 2, "none", 14.0),
            fault_run("comc", 1, "none", 6.0),
            fault_run("comc", 2, "none", 6.0),
            fault_run("comc", 1, "loss0.2", 9.0, merged=5, aborted=2),
            fault_run("comc", 2, "loss0.2", 15.0, merged=6, collisions=1),
            fault_run("comc", 1, "delay0.5", 6.6),
        ]
    )
    t = degradation_table(runs).set_index("faults")
    assert t.loc["loss0.2", "merge_success_rate"] == pytest.approx(11 / 20)
    assert t.loc["loss0.2", "all_delay_s_change_pct"] == pytest.approx(0.0)  # 12 against 12
    assert t.loc["loss0.2", "collisions"] == 1 and t.loc["loss0.2", "cycles_aborted_per_run"] == 1
    assert t.loc["delay0.5", "all_delay_s_change_pct"] == pytest.approx(-45.0)
    assert (t.loc["delay0.5", "fault_kind"], t.loc["delay0.5", "fault_level"]) == ("delay", 0.5)
    assert t.loc["none", "fault_kind"] == "none"
    assert "| 2C | comc | loss0.2 | 2 | 55.0% |" in degradation_markdown(degradation_table(runs))
    assert degradation_table(runs[runs["faults"] == "none"]).empty  # no sweep: no table


def test_the_verdict_gives_each_case_s_change_against_the_base_and_its_seeds():
    from comc_sumo.report.tables import verdict_markdown

    table = pd.DataFrame(
        [
            {"scenario": "2C", "case": "fifo", "all_delay_s": 3.0, "seeds": 2,
             "all_delay_s_change_pct": 50.0},
            {"scenario": "2C", "case": "base", "all_delay_s": 2.0, "seeds": 2,
             "all_delay_s_change_pct": float("nan")},
            {"scenario": "2C", "case": "comc-sized", "all_delay_s": 1.0, "seeds": 1,
             "all_delay_s_change_pct": -50.0},
        ]
    )  # fmt: skip
    lines = verdict_markdown(table).splitlines()
    assert lines[0] == "| scenario | base [s] | comc-sized [s] | fifo [s] |"  # CoMC first
    assert lines[2] == "| 2C | 2.00 (2 seeds) | 1.00 (-50 %, 1 seed) | 3.00 (+50 %, 2 seeds) |"


def test_fifo_shares_are_weighted_by_the_vehicles_that_arrived():
    from comc_sumo.report.tables import safety_markdown, study_table

    def fifo(seed, arrived, in_slot, revised, revision_max):
        return _run("fifo", seed, 3.0) | {
            "fifo_vehicles": arrived, "fifo_arrived": arrived, "fifo_in_slot_share": in_slot,
            "fifo_in_entry_slot_share": in_slot, "fifo_revised_share": revised,
            "fifo_revision_max_s": revision_max, "fifo_tightest_merge_s": 0.9 + seed / 100,
        }  # fmt: skip

    runs = [_run("base", 1, 2.0), fifo(1, 100, 1.0, 0.0, 0.3), fifo(2, 300, 0.5, 0.2, 0.7)]
    row = study_table(pd.DataFrame(runs)).set_index("case").loc["fifo"]
    assert row["fifo_in_slot_share"] == pytest.approx(0.625)  # (100 + 150) / 400
    assert row["fifo_revised_share"] == pytest.approx(0.15)
    assert row["fifo_revision_max_s"] == 0.7 and row["fifo_tightest_merge_s"] == 0.91
    assert "FIFO: largest revision [s]" in safety_markdown(study_table(pd.DataFrame(runs)))
