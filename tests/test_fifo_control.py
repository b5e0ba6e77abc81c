"""The FIFO controller's decisions on hand-made states, with a fake simulator (no SUMO): the
revision that delays a vehicle's reference by the lag of the vehicle scheduled before it."""

import math

import pytest

from comc_sumo.control.fifo import FifoController, FifoSettings
from comc_sumo.model.fifo import Shifted, lag_s
from comc_sumo.model.vehicles import HUMAN_TYPE_ID
from comc_sumo.site.geometry import STUDY
from comc_sumo.study.scenario import load_scenario
from tests.fakes import FakeSimulator

PARAMS = load_scenario("2C").params


def _controller(t: float = 100.0) -> tuple[FakeSimulator, FifoController]:
    sim = FakeSimulator(t)
    return sim, FifoController(sim, STUDY, PARAMS, FifoSettings())


def _speed_commanded(sim: FakeSimulator, veh: str) -> float:
    return [row[2] for row in sim.commands if row[:2] == ("speed", veh)][-1]


def _admit_two(sim: FakeSimulator, ctl: FifoController) -> None:
    """``a`` and, one headway behind it, ``b`` enter the control zone on the outer lane."""
    v = PARAMS.v_o_mps
    sim.put_mainline("a", ctl.zone_x + 60.0, v)
    sim.put_mainline("b", ctl.zone_x + 60.0 - v * ctl.headway_s, v)
    ctl.step()


def test_a_vehicle_s_reference_is_delayed_by_the_lag_of_the_one_scheduled_before_it():
    sim, ctl = _controller()
    _admit_two(sim, ctl)
    a, b = ctl.slots["a"], ctl.slots["b"]
    assert b.before == "a" and a.before is None
    sim.time_s = t = 110.0
    sim.put_mainline("a", a.reference.x(t) - 20.0, 20.0)  # the lane ahead holds it back
    sim.put_mainline("b", b.reference.x(t), b.reference.v(t))  # on its reference
    ctl.step()
    assert b.slack_s < 1e-3  # scheduled one headway after ``a``: no room
    assert b.shift_s == pytest.approx(20.0 / a.reference.v(t) - b.slack_s)
    assert _speed_commanded(sim, "b") < b.reference.v(t) - 5.0  # it drops back behind ``a``
    assert a.shift_s == 0.0  # nobody before ``a``


def test_a_ramp_vehicle_not_yet_merged_passes_the_look_to_the_one_before_it():
    sim, ctl = _controller()
    v = PARAMS.v_o_mps
    sim.put_mainline("a", ctl.zone_x + 20.0, v)
    ctl.step()
    sim.put_ramp("r", STUDY.ramp_m - 300.0, 16.0)  # on the ramp: says nothing of the gap
    ctl.step()
    sim.put_mainline("b", ctl.zone_x + 1.0, v)
    ctl.step()
    assert ctl.slots["b"].before == "r" and ctl.slots["r"].before == "a"
    sim.time_s = t = 104.0
    a = ctl.slots["a"]
    sim.put_mainline("a", a.reference.x(t) - 10.0, 25.0)
    ctl.step()
    lag = lag_s(a.reference, t, a.reference.x(t) - 10)
    r, b = ctl.slots["r"], ctl.slots["b"]
    assert r.shift_s == pytest.approx(max(0.0, lag - r.slack_s))  # it too waits for ``a``
    assert b.shift_s == pytest.approx(max(0.0, lag - r.slack_s - b.slack_s))  # room kept for r


def test_a_lag_the_schedule_left_room_for_does_not_delay_the_next_vehicle():
    sim, ctl = _controller()
    v = PARAMS.v_o_mps
    sim.put_mainline("a", ctl.zone_x + 1.0, v)
    ctl.step()
    a = ctl.slots["a"]
    sim.time_s = t = 100.0 + 3 * ctl.headway_s  # ``b`` enters three headways after ``a``
    sim.put_mainline("a", a.reference.x(t), v)
    sim.put_mainline("b", ctl.zone_x + 1.0, v)
    ctl.step()
    b = ctl.slots["b"]
    assert b.slack_s == pytest.approx(2 * ctl.headway_s, abs=0.05)
    sim.time_s = t = t + 2.0
    sim.put_mainline("a", a.reference.x(t) - v * ctl.headway_s, v)  # one headway late
    sim.put_mainline("b", b.reference.x(t), v)
    ctl.step()
    assert b.shift_s == 0.0


def test_the_revised_time_is_what_the_slot_error_is_measured_against():
    sim, ctl = _controller()
    _admit_two(sim, ctl)
    b = ctl.slots["b"]
    b.shift_s = 1.5  # as the last step left it
    t_cross = b.t_assigned_s + 1.6
    sim.time_s = t_cross
    del sim.vehicles["a"]  # it has left, unmeasured
    sim.put_mainline("b", STUDY.mp_x + 0.01, 30.0)
    ctl.step()
    row = b.row()
    assert row["t_revised_s"] == pytest.approx(b.t_assigned_s + 1.5)
    assert row["slot_error_s"] == pytest.approx(0.1, abs=0.01)
    assert row["entry_slot_error_s"] == pytest.approx(1.6, abs=0.01)
    summary = ctl.summary()
    assert summary["fifo_in_slot_share"] == 1.0 and summary["fifo_in_entry_slot_share"] == 0.0
    assert summary["fifo_revised_share"] == 1.0
    assert summary["fifo_revision_max_s"] == pytest.approx(1.5)


def test_a_shifted_reference_is_the_same_trajectory_later():
    sim, ctl = _controller()
    _admit_two(sim, ctl)
    ref = ctl.slots["a"].reference
    late = Shifted(ref, 2.0)
    assert late.x(112.0) == ref.x(110.0) and late.v(112.0) == ref.v(110.0)
    assert lag_s(ref, 110.0, ref.x(110.0) + 5.0) == 0.0  # ahead of it: no lag
    assert math.isclose(lag_s(ref, 110.0, ref.x(110.0)), 0.0)


def test_the_vehicle_before_is_the_one_with_the_latest_time_not_the_last_to_enter():
    sim, ctl = _controller()
    v = PARAMS.v_o_mps
    sim.put_mainline("a", ctl.zone_x + 1.0, v)
    ctl.step()
    sim.time_s = 100.5
    sim.put_mainline("a", ctl.slots["a"].reference.x(100.5), v)
    sim.put_ramp("h", STUDY.ramp_m - 100.0, 16.0, vtype=HUMAN_TYPE_ID)  # predicted early
    ctl.step()
    sim.time_s = 101.0
    sim.put_mainline("b", ctl.zone_x + 1.0, v)
    ctl.step()
    a, h, b = ctl.slots["a"], ctl.slots["h"], ctl.slots["b"]
    assert h.t_assigned_s < a.t_assigned_s  # the human's time is not the latest
    assert b.before == "a" and b.slack_s < 0.05  # spaced from ``a``, with no room
    sim.time_s = t = 104.0
    sim.put_mainline("a", a.reference.x(t) - v, v)  # one second late
    sim.put_mainline("b", b.reference.x(t), v)
    ctl.step()
    assert b.shift_s == pytest.approx(1.0 - b.slack_s, abs=0.05)


def test_who_counts_as_on_the_outer_lane():
    sim, ctl = _controller()
    _admit_two(sim, ctl)
    a = ctl.slots["a"]
    t = sim.time_s
    past = STUDY.merge_end_x + 5.0  # merged, and past the acceleration lane's end
    sim.put_mainline("a", past, 30.0)
    assert ctl._outer_lane_lag(a, t, {}) == pytest.approx(lag_s(a.reference, t, past))
    sim.put_mainline("a", past, 30.0, lane="inner")
    assert ctl._outer_lane_lag(a, t, {}) is None  # on the inner lane: holds nobody back
    del sim.vehicles["a"]
    assert ctl._outer_lane_lag(a, t, {}) == 0.0  # gone: far ahead


def test_a_reference_delayed_past_its_start_holds_the_entry_speed():
    sim, ctl = _controller()
    _admit_two(sim, ctl)
    ref = ctl.slots["a"].reference
    late = Shifted(ref, 5.0)
    assert late.v(100.0) == ref.v0_mps
    assert late.x(100.0) == pytest.approx(ref.x0_m - 5.0 * ref.v0_mps)
