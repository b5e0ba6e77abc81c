"""FIFO optimal merging's pure parts, without SUMO: the closed form against hand values of the
paper's equations, its optimality, the schedule's order and separations, the bounds."""

import itertools
import math

import pytest

from comc_sumo.model.fifo import (
    Bounds,
    Cubic,
    Schedule,
    earliest_arrival,
    keeps_distance,
    optimal_cubic,
    reachable_speed,
    scheduled_time,
)

BOUNDS = Bounds(v_min_mps=1.0, v_max_mps=100 / 3, u_max_mps2=2.2)


def test_the_closed_form_meets_its_four_boundary_conditions():
    c = optimal_cubic(10.0, 1600.0, 16.0, 26.0, 2000.0, 30.0)
    assert c.x(10.0) == pytest.approx(1600.0) and c.v(10.0) == pytest.approx(16.0)
    assert c.x(26.0) == pytest.approx(2000.0) and c.v(26.0) == pytest.approx(30.0)


def test_hand_values_of_the_paper_s_unconstrained_solution():
    # from rest over 100 m in 10 s, arriving at 20 m/s: v(T) = a T^2/2 + b T = 20 and
    # x(T) = a T^3/6 + b T^2/2 = 100 give a = (6*20*10 - 12*100)/1000 = 0, b = 2
    c = optimal_cubic(0.0, 0.0, 0.0, 10.0, 100.0, 20.0)
    assert c.jerk_mps3 == pytest.approx(0.0) and c.accel0_mps2 == pytest.approx(2.0)
    assert c.cost() == pytest.approx(0.5 * 4.0 * 10.0)  # 1/2 int b^2 dt
    # at constant speed nothing is asked: a = b = 0
    still = optimal_cubic(0.0, 0.0, 30.0, 10.0, 300.0, 30.0)
    assert (still.jerk_mps3, still.accel0_mps2, still.cost()) == pytest.approx((0, 0, 0))
    # arriving 2 s late at the same speed: a = 12 * 60 / 12^3, b = -a T / 2 (u antisymmetric)
    late = optimal_cubic(0.0, 0.0, 30.0, 12.0, 300.0, 30.0)
    assert late.jerk_mps3 == pytest.approx(12 * 60 / 12**3)
    assert late.accel0_mps2 == pytest.approx(-late.jerk_mps3 * 12 / 2)


@pytest.mark.parametrize("k", [1e-3, -1e-3, 0.02, -0.05])
def test_no_other_trajectory_through_the_same_boundary_values_costs_less(k):
    c = optimal_cubic(0.0, 0.0, 25.0, 14.0, 400.0, 33.0)
    T = c.duration_s

    def cost_with(kk: float) -> float:  # x + kk t^2 (T-t)^2 keeps x and v at both ends
        n = 4000
        dt = T / n
        total = 0.0
        for i in range(n):
            t = (i + 0.5) * dt
            u = c.u(t) + kk * (2 * (T - t) ** 2 - 8 * t * (T - t) + 2 * t * t)
            total += u * u * dt
        return total / 2

    assert cost_with(0.0) == pytest.approx(c.cost(), rel=1e-4)
    assert cost_with(k) > cost_with(0.0)


def test_the_bounds_a_trajectory_must_keep():
    assert optimal_cubic(0.0, 0.0, 30.0, 12.0, 360.0, 30.0).within(BOUNDS)
    assert not optimal_cubic(0.0, 0.0, 16.0, 4.0, 100.0, 33.0).within(BOUNDS)  # too hard
    assert not optimal_cubic(0.0, 0.0, 30.0, 60.0, 360.0, 30.0).within(BOUNDS)  # near a stop


def test_the_free_time_is_the_earliest_bounded_arrival():
    t_free = earliest_arrival(5.0, 0.0, 30.0, 400.0, 100 / 3, BOUNDS)
    assert optimal_cubic(5.0, 0.0, 30.0, t_free, 400.0, 100 / 3).within(BOUNDS)
    assert not optimal_cubic(5.0, 0.0, 30.0, t_free - 0.01, 400.0, 100 / 3).within(BOUNDS)
    assert t_free - 5.0 > 400.0 / (100 / 3)  # it has to speed up first


def test_a_vehicle_that_cannot_reach_the_merging_speed_aims_for_what_it_can():
    assert earliest_arrival(0.0, 0.0, 2.0, 60.0, 100 / 3, BOUNDS) is None
    v = reachable_speed(2.0, 60.0, 100 / 3, BOUNDS)
    assert v < 100 / 3 and earliest_arrival(0.0, 0.0, 2.0, 60.0, v, BOUNDS) is not None
    assert reachable_speed(16.0, 400.0, 100 / 3, BOUNDS) == pytest.approx(100 / 3)


def test_first_in_first_out_with_one_headway_between_slots():
    h = 1.1
    times, previous = [], None
    for t_free in (10.0, 10.4, 13.0, 13.5):  # in the order they entered the zone
        previous = scheduled_time(t_free, previous, h)
        times.append(previous)
    assert times == pytest.approx([10.0, 11.1, 13.0, 14.1])
    assert all(b - a >= h - 1e-9 for a, b in itertools.pairwise(times))


def test_a_cubic_s_extreme_speed_is_inside_or_at_an_end():
    c = Cubic(0.0, 0.0, 30.0, 0.5, -3.0, 12.0)  # slows, then speeds up
    lo, hi = c.extreme_speeds()
    assert lo == pytest.approx(30.0 - 9.0) and hi == pytest.approx(max(30.0, c.v(12.0)))
    assert not math.isnan(lo)


H = 1.1
SCHEDULE = dict(mp_x=400.0, v_merge_mps=100 / 3, bounds=BOUNDS, h_same_s=H, h_cross_s=H + 0.5,
                standstill_m=5.87, time_gap_s=0.9)  # fmt: skip


def test_the_schedule_is_first_in_first_out_with_the_separations_of_each_pair():
    s = Schedule(**SCHEDULE)
    a = s.assign("main", False, 0.0, 0.0, 100 / 3)
    b = s.assign("ramp", False, 0.1, 0.0, 100 / 3)  # another road: h + 0.5 s
    c = s.assign("ramp", False, 0.2, 0.0, 100 / 3)  # the same road: h
    assert a.t_assigned_s == pytest.approx(a.t_free_s)
    assert b.t_assigned_s == pytest.approx(a.t_assigned_s + H + 0.5)
    assert c.t_assigned_s >= b.t_assigned_s + H - 1e-9
    assert all(x.commanded and x.rear_end_kept for x in (a, b, c)) and a.within_bounds


def test_after_a_human_driver_the_next_vehicle_is_scheduled_after_the_latest_time():
    s = Schedule(**SCHEDULE)
    late = s.assign("main", False, 0.0, 0.0, 20.0)  # slow: due late
    human = s.assign("ramp", True, 1.0, 0.0, 100 / 3)  # its own, earlier, predicted time
    assert not human.commanded and human.t_assigned_s < late.t_assigned_s
    nxt = s.assign("ramp", False, 2.0, 0.0, 100 / 3)
    assert nxt.t_assigned_s >= late.t_assigned_s + H + 0.5 - 1e-9  # FIFO is kept


def test_each_time_names_the_vehicle_it_is_spaced_from_and_the_slack_left():
    s = Schedule(**SCHEDULE)
    first = s.assign("main", False, 0.0, 0.0, 20.0, "late")  # slow: due late
    assert first.spaced_from is None and first.slack_s == 0.0
    human = s.assign("ramp", True, 1.0, 0.0, 100 / 3, "h")  # earlier: not the latest
    nxt = s.assign("ramp", False, 2.0, 0.0, 100 / 3, "c")
    assert human.spaced_from == "late" and nxt.spaced_from == "late"  # not the human
    assert nxt.slack_s == pytest.approx(nxt.t_assigned_s - first.t_assigned_s - (H + 0.5))
    assert human.slack_s == 0.0  # earlier than one separation after it: no room, not less


def test_a_human_driver_keeps_its_predicted_time_and_the_next_one_follows_it():
    s = Schedule(**SCHEDULE)
    s.assign("main", False, 0.0, 0.0, 100 / 3)
    human = s.assign("ramp", True, 0.1, 0.0, 100 / 3)
    predicted = 0.1 + 400.0 / (100 / 3)
    assert human.t_assigned_s == predicted  # not moved, though closer than h to the one before
    nxt = s.assign("ramp", False, 0.2, 0.0, 100 / 3)  # free at 12.2 s: one h after the human
    assert nxt.t_assigned_s == pytest.approx(predicted + H)


def test_a_human_driver_is_predicted_behind_the_vehicle_ahead_of_it():
    s = Schedule(**SCHEDULE)
    ahead = s.assign("main", False, 0.0, 0.0, 20.0)
    human = s.assign("main", True, 0.5, 0.0, 100 / 3)
    assert human.t_assigned_s == pytest.approx(ahead.t_assigned_s + H)


def test_a_cav_that_entered_too_close_is_not_pushed_to_the_end_of_the_wait():
    s = Schedule(**SCHEDULE)
    s.assign("main", False, 0.0, 30.0, 100 / 3)  # 30 m ahead: closer than 5.87 + 0.9 v = 35.9
    b = s.assign("main", False, 0.0, 0.0, 100 / 3)
    assert b.commanded and b.rear_end_kept and b.t_assigned_s - b.t_free_s < 5.0


def test_a_cav_slower_than_the_speed_bound_at_entry_is_still_commanded():
    s = Schedule(**SCHEDULE)
    a = s.assign("ramp", False, 0.0, 0.0, 0.5)  # below v_min = 1 m/s
    assert a.commanded and a.v_merge_mps > 0.5


def test_rear_end_safety_over_the_whole_trajectory():
    leader = optimal_cubic(0.0, 40.0, 30.0, 12.0, 400.0, 30.0)
    keeps = optimal_cubic(0.0, 0.0, 30.0, 13.5, 400.0, 30.0)
    closes_in = optimal_cubic(0.0, 0.0, 30.0, 11.0, 400.0, 33.0)
    assert keeps_distance(leader, keeps, 5.87, 0.9)
    assert not keeps_distance(leader, closes_in, 5.87, 0.9)
