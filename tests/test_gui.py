"""TraCI and sumo-gui behind the same simulator interface as libsumo: the same numbers, and a
window a user can watch (tested under Xvfb where it is installed)."""

import json
import shutil

import numpy as np
import pytest
from matplotlib import image

from comc_sumo.cases import COMC
from comc_sumo.controller import CoMCController, ControllerConfig
from comc_sumo.experiment import RunSpec
from comc_sumo.run import main
from comc_sumo.scenario import load_scenario
from comc_sumo.session import LibsumoSimulator, SumoSession
from comc_sumo.single_run import comc_plan, prepare_run_files, run_one

VOLATILE = {"wall_s"}


def spec():
    return RunSpec(load_scenario("1A"), COMC, 1, 240.0)  # 1A's first cycle starts near 100 s


def test_traci_on_the_plain_binary_gives_libsumo_s_numbers(tmp_path):
    lib = run_one(spec(), tmp_path / "libsumo")
    traci = run_one(spec(), tmp_path / "traci", backend="traci")
    assert lib["cycles_completed"] >= 1
    assert {k: v for k, v in lib.items() if k not in VOLATILE} == {
        k: v for k, v in traci.items() if k not in VOLATILE
    }
    for name in ("vehicles.csv", "cycles.csv", "members.csv"):
        a = spec().folder(tmp_path / "libsumo") / name
        assert a.read_bytes() == (spec().folder(tmp_path / "traci") / name).read_bytes(), name


def test_gui_watches_one_run_and_needs_a_screen(tmp_path, capsys, monkeypatch):
    out = str(tmp_path / "out")
    assert main(["--scenario", "1A,2C", "--seeds", "1", "--out", out, "--gui"]) == 2
    assert "--gui watches one run; this command makes 4" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    argv = ["--scenario", "1A", "--cases", "comc", "--seed-list", "1", "--out", out, "--gui"]
    assert main(argv) == 2
    assert "xvfb-run -a" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="Xvfb is not installed")
def test_a_cycle_in_sumo_gui_under_xvfb_makes_a_screenshot(tmp_path):
    """F in red and the platoon in blue, in view: the screenshot is not blank."""
    s = spec()
    cfg, _ = prepare_run_files(s, tmp_path / "run")
    shot = tmp_path / "cycle.png"
    with SumoSession(cfg, backend="gui", display_wrapper=["xvfb-run", "-a"]) as session:
        sim = LibsumoSimulator(session)
        ctl = CoMCController(sim, comc_plan(s.scenario), s.scenario.params, ControllerConfig())
        gui, veh = session.lib.gui, session.lib.vehicle
        while session.time_s < 240.0 and not (ctl.cycle and ctl.cycle.members):
            session.step()
            ctl.step()
        assert ctl.cycle is not None and ctl.cycle.members
        veh.setColor(ctl.cycle.facilitating, (255, 0, 0, 255))
        for m in ctl.cycle.members:
            veh.setColor(m.veh, (0, 0, 255, 255))
        gui.trackVehicle("View #0", ctl.cycle.members[0].veh)
        gui.setZoom("View #0", 800.0)
        gui.screenshot("View #0", str(shot))
        session.step()
    pixels = image.imread(shot)
    assert pixels.shape[0] > 100 and float(np.std(pixels)) > 0.02  # not one flat colour
    assert json.dumps(pixels.shape)  # a real image was written
