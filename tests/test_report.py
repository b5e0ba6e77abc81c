"""Sweep tables from run summaries: exact arithmetic on small synthetic batches."""

import pandas as pd
import pytest

from comc_sumo.report import sweep_markdown, sweep_table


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
    if case == "comc":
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
    assert "| 2C | 0.50 | 0.5 | 1 | 20.00 -> 25.00 (+25 %)" in md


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
        "case": case,
        "seed": seed,
        "collisions": collisions,
        "teleports": teleports,
        "unfinished": 0,
        "not_inserted": 0,
    }


def test_adaptive_runs_are_flagged_and_tabled_like_fixed_ones():
    from comc_sumo.report import flagged_runs, study_table

    runs = [_run("base", 1, 10.0), _run("comc", 1, 8.0), _run("comc-adaptive", 1, 5.0, 2, 1)]
    assert flagged_runs(runs) == ["2C comc-adaptive seed 1"]
    table = study_table(pd.DataFrame(runs)).set_index("case")
    assert table.loc["comc-adaptive", "all_delay_s_change_pct"] == pytest.approx(-50.0)
    assert table.loc["comc", "all_delay_s_change_pct"] == pytest.approx(-20.0)
    assert table.loc["comc-adaptive", "collisions"] == 2
    # the study's published figures belong to the fixed plan only
    assert table.loc["comc", "study_all_delay_s"] == pytest.approx(10.72)
    assert pd.isna(table.loc["comc-adaptive", "study_all_delay_s"])


def test_case_labels_round_trip():
    from comc_sumo.cases import BASE, COMC, Case

    for case in (BASE, COMC, Case.named("comc", "adaptive")):
        assert Case.parse(case.label) == case
    assert Case.parse("comc-adaptive").is_controlled and not BASE.is_controlled
