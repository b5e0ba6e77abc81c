"""The demand grid: cells, the change table, the map and bad input."""

import pytest

from comc_sumo.cli import grid as grid_cli
from comc_sumo.cli.common import UsageError
from comc_sumo.report.grid import grid_table
from comc_sumo.report.plots import plot_demand_grid
from comc_sumo.study import grid


def test_flow_values_ranges_and_lists():
    assert grid_cli.flow_values("1600:1800:100", "--q-m") == [1600.0, 1700.0, 1800.0]
    assert grid_cli.flow_values("200,500", "--q-r") == [200.0, 500.0]
    for bad in ("1800:1600:100", "0,100", "a", "100:200:0", "7000", "1600:2300:0.001", "200,200"):
        with pytest.raises(UsageError):
            grid_cli.flow_values(bad, "--q-m")


def test_cells_without_a_plan_are_named_with_the_reason():
    cells, no_plan = grid.grid_cells([2200.0], [500.0, 600.0], 3600.0)
    assert [c.name for c in cells] == ["grid-qm2200-qr500", "grid-qm2200-qr600"]
    assert list(no_plan) == ["grid-qm2200-qr600"]
    assert "no feasible CoMC plan" in no_plan["grid-qm2200-qr600"]
    assert grid.grid_cells([2200.0], [600.0], 3600.0, plan_comc=False)[1] == {}


def _run(q_m, q_r, case, seed, delay, valid=True):
    return {"scenario": f"grid-qm{q_m}-qr{q_r}", "case": case, "seed": seed, "valid": valid,
            "all_delay_s": delay, "ramp_delay_s": delay, "mainline_delay_s": delay}  # fmt: skip


def test_grid_table_is_the_change_against_base_over_valid_runs(tmp_path):
    runs = [
        _run(2000, 300, "base", 1, 10.0),
        _run(2000, 300, "base", 2, 12.0),
        _run(2000, 300, "comc-where-pays", 1, 5.5),
        _run(2000, 300, "comc-where-pays", 2, 99.0, valid=False),  # kept out
        _run(2200, 500, "base", 1, 20.0),
        _run(2200, 500, "comc-where-pays", 1, 30.0),
    ]
    table = grid_table(runs).set_index(["q_m_vph_per_lane", "q_r_vph", "case"])
    assert table.loc[(2000, 300, "comc-where-pays"), "change_pct"] == pytest.approx(-50.0)
    assert table.loc[(2000, 300, "comc-where-pays"), "seeds"] == 1
    assert table.loc[(2200, 500, "comc-where-pays"), "change_pct"] == pytest.approx(50.0)
    marks = {"1A": (2000.0, 300.0)}
    plot_demand_grid(table.reset_index(), marks, "base", "test", tmp_path / "grid.png")
    assert (tmp_path / "grid.png").stat().st_size > 0


def test_bad_grid_input_is_one_line_and_exit_2(tmp_path, capsys):
    for argv in (
        ["--controller", "bogus"],
        ["--q-m", "2300", "--q-r", "900"],  # no feasible cell
        ["--seeds", "0"],
    ):
        assert grid_cli.main([*argv, "--out", str(tmp_path / "g")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("python -m comc_sumo.grid: error:"), err
    assert not (tmp_path / "g").exists()


def test_a_cell_without_a_plan_still_runs_its_base_and_the_other_cases(tmp_path, monkeypatch):
    seen = []

    class Nothing:
        summaries, failed = [], []

    def fake_batch(specs, out, workers):
        seen.extend((s.scenario.name, s.case.label) for s in specs)
        return Nothing()

    monkeypatch.setattr(grid_cli, "run_batch", fake_batch)
    argv = ["--q-m", "2200", "--q-r", "500,600", "--cases", "comc,fifo", "--seeds", "1"]
    assert grid_cli.main([*argv, "--out", str(tmp_path / "g")]) == grid_cli.EXIT_RUNS_FAILED
    assert sorted(seen) == sorted(
        [("grid-qm2200-qr500", c) for c in ("base", "comc", "fifo")]
        + [("grid-qm2200-qr600", c) for c in ("base", "fifo")]  # no CoMC plan there
    )
