"""The command-line holes a newcomer found (issue 32): each input gets one clear line and exit
status 2, or the fix it needed; none needs a simulation."""

import json

import pytest

from comc_sumo.cli import grid as grid_cli
from comc_sumo.cli import run as run_cli
from comc_sumo.cli.plan import main as plan_main
from comc_sumo.cli.report import main as report_main
from comc_sumo.cli.site import main as site_main
from comc_sumo.errors import ComcError, ScenarioError
from comc_sumo.study.batch import BatchResult
from comc_sumo.study.cases import BASE
from comc_sumo.study.grid import grid_cells
from comc_sumo.study.scenario import load_scenario
from comc_sumo.study.spec import MAX_SEED, RunSpec

DEMAND = "[demand]\nq_m_vph_per_lane = {q_m}\nq_r_vph = {q_r}\n"


def one_line(capsys, *needles):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


def test_a_plan_longer_than_the_study_site_s_upstream_is_refused(tmp_path, capsys):
    f = tmp_path / "long-d.toml"
    f.write_text(DEMAND.format(q_m=2000, q_r=30))  # d = 3287 m on the 2000-m upstream
    assert run_cli.main(["--scenario", str(f), "--seed-list", "1", "--out", str(tmp_path)]) == 2
    one_line(capsys, "shorter than the plan's d = 3287 m")
    cells, no_plan = grid_cells([2000.0], [30.0], 600.0)
    assert "3287" in no_plan[cells[0].name]  # the grid runs no CoMC there, saying why


def test_seeds_beyond_sumo_s_range_are_refused(tmp_path, capsys):
    argv = ["--seed-list", str(2**31), "--out", str(tmp_path)]
    assert run_cli.main(argv) == 2
    one_line(capsys, "--seed-list", str(MAX_SEED))
    with pytest.raises(ComcError, match="seed"):
        RunSpec(load_scenario("1A"), BASE, 2**31, 600.0)
    f = tmp_path / "seeds.toml"
    f.write_text(f"seeds = [1, {2**31}]\n" + DEMAND.format(q_m=2000, q_r=300))
    with pytest.raises(ScenarioError, match="seeds"):
        load_scenario(f)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--seeds", "100000000"], "--seeds 100000000: give 1 to 1000"),
        (["--seed-list", ",".join(map(str, range(1001)))], "give at most 1000"),
        (["--out", ""], "argument --out"),
    ],
)
def test_inputs_that_would_eat_the_machine_or_the_checkout(tmp_path, capsys, argv, needle):
    assert run_cli.main(["--duration", "60", *argv]) == 2
    one_line(capsys, needle)


def test_a_symlink_loop_as_net_file_is_one_line(tmp_path, capsys):
    (tmp_path / "a.net.xml").symlink_to(tmp_path / "b.net.xml")
    (tmp_path / "b.net.xml").symlink_to(tmp_path / "a.net.xml")
    f = tmp_path / "s.toml"
    f.write_text(DEMAND.format(q_m=2000, q_r=300) + '[site]\nnet_file = "a.net.xml"\n')
    for main, argv in (
        (run_cli.main, ["--scenario", str(f), "--out", str(tmp_path / "o")]),
        (site_main, ["--scenario", str(f)]),
        (plan_main, ["--scenario", str(f)]),
    ):
        assert main(argv) == 2
        one_line(capsys, "loop of symbolic links")


def test_a_human_sigma_sumo_refuses_is_refused_by_the_loader(tmp_path):
    f = tmp_path / "h.toml"
    f.write_text(DEMAND.format(q_m=2000, q_r=300) + "[human]\nsigma = 5\n")
    with pytest.raises(ScenarioError, match=r"human\.sigma"):
        load_scenario(f)


def test_no_run_finished_is_not_bad_input(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(run_cli, "run_batch", lambda *a, **k: BatchResult([], []))
    argv = ["--scenario", "1A", "--cases", "base", "--seed-list", "1", "--duration", "60"]
    assert run_cli.main([*argv, "--out", str(tmp_path)]) == 1
    one_line(capsys, "no run finished")


def test_a_grid_whose_every_run_is_invalid_writes_no_grid_and_says_so(
    tmp_path, capsys, monkeypatch
):
    invalid = {"valid": False, "scenario": "grid-qm2000-qr300", "case": "base", "seed": 1,
               "all_delay_s": 1.0, "ramp_delay_s": 1.0, "mainline_delay_s": 1.0}  # fmt: skip
    monkeypatch.setattr(grid_cli, "run_batch", lambda *a, **k: BatchResult([invalid], []))
    argv = ["--q-m", "2000", "--q-r", "300", "--seeds", "1", "--duration", "60"]
    assert grid_cli.main([*argv, "--out", str(tmp_path)]) == 1
    one_line(capsys, "no run is valid")
    assert not (tmp_path / "grid.csv").exists()


def test_comc_without_cavs_is_left_out_with_a_line(capsys):
    parser = run_cli.build_parser()
    args = parser.parse_args(["--scenario", "1A", "--penetration", "0,1", "--seed-list", "1"])
    specs = run_cli._specs(args)
    labels = {(s.scenario.name, s.case.label) for s in specs}
    assert labels == {("1A-cav0", "base"), ("1A", "base"), ("1A", "comc")}
    one_line(capsys, "left out at 0 % CAVs", "1A-cav0 comc")


def test_report_cycle_without_time_space_is_refused(tmp_path, capsys):
    assert report_main(["--out", str(tmp_path), "--cycle", "2"]) == 2
    one_line(capsys, "--cycle", "--time-space")


def test_a_comc_run_without_cycles_has_no_time_space_diagram(tmp_path, capsys):
    run = tmp_path / "2C" / "comc" / "seed-1"
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps({"case": "comc", "cycles": 0}))
    (run / "cycles.csv").write_text("\n")  # what a run with no cycle writes
    assert report_main(["--out", str(tmp_path), "--time-space", "2C/comc/seed-1"]) == 2
    one_line(capsys, "had no CoMC cycle")
