"""First-in-first-out optimal merging (Rios-Torres and Malikopoulos, IEEE T-ITS 18(4), 2017):
the schedule and the energy-optimal trajectory, as pure functions in SI units.

Every vehicle entering the control zone (length L before the merging zone, on the outer lane
and on the ramp alike) is given a time t_m to enter the merging zone, first in first out:

    t_m,i = max(t_free,i, t_m,i-1 + h)                                   (schedule)

with ``t_free`` the earliest time its bounded optimal trajectory reaches the merging zone and
h = h(v_m) the CAV's equilibrium time headway at the merging speed (spec 2: h(v) = (CC0 + L +
CC1 v) / v), for vehicles on the same road and on different roads alike: one vehicle per
headway through the merging zone. A human driver's time
is predicted from its speed and kept (it takes no command).

Between its entry state (x_0, v_0) at t_0 and (x_m, v_m) at t_m, the trajectory minimising
1/2 int u^2 dt (the paper's energy proxy) for the double integrator x'' = u is, without active
constraints, u linear in time and x cubic (the paper's unconstrained solution):

    u(t) = a (t - t_0) + b,  v(t) = a (t - t_0)^2 / 2 + b (t - t_0) + v_0,
    x(t) = a (t - t_0)^3 / 6 + b (t - t_0)^2 / 2 + v_0 (t - t_0) + x_0         (cubic)

Speed and acceleration bounds are kept by the schedule: a trajectory is used only if it stays
within them, and ``t_free`` is the earliest arrival whose trajectory does.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Protocol

TIME_TOL_S = 1e-3  # the earliest arrival is found to this


@dataclass(frozen=True)
class Bounds:
    """What a controlled trajectory may ask of the vehicle."""

    v_min_mps: float  # no slower (above 0: a controlled vehicle keeps moving)
    v_max_mps: float
    u_max_mps2: float  # |acceleration|


@dataclass(frozen=True)
class Cubic:
    """The unconstrained energy-optimal trajectory from (t0, x0, v0) over ``duration_s``."""

    t0_s: float
    x0_m: float
    v0_mps: float
    jerk_mps3: float  # a: u changes linearly at this rate
    accel0_mps2: float  # b: u at t0
    duration_s: float

    def __post_init__(self) -> None:  # read at every step of every controlled vehicle
        object.__setattr__(self, "t_end_s", self.t0_s + self.duration_s)

    def u(self, t_s: float) -> float:
        """Acceleration (m/s^2); none after the arrival."""
        if t_s > self.t_end_s:
            return 0.0
        return self.jerk_mps3 * (t_s - self.t0_s) + self.accel0_mps2

    def v(self, t_s: float) -> float:
        """Speed (m/s); after the arrival the merging speed is held."""
        tau = (t_s if t_s < self.t_end_s else self.t_end_s) - self.t0_s
        return (self.jerk_mps3 * tau / 2 + self.accel0_mps2) * tau + self.v0_mps

    def x(self, t_s: float) -> float:
        """Position (m) on the coordinate it was given in; after the arrival at constant
        speed, so that it is a reference through the merging zone too."""
        end = self.t_end_s
        tau = (t_s if t_s < end else end) - self.t0_s
        along = ((self.jerk_mps3 * tau / 6 + self.accel0_mps2 / 2) * tau + self.v0_mps) * tau
        beyond = (t_s - end) * self.v(end) if t_s > end else 0.0
        return self.x0_m + along + beyond

    def cost(self) -> float:
        """1/2 int u^2 dt over the trajectory (m^2/s^3)."""
        a, b, T = self.jerk_mps3, self.accel0_mps2, self.duration_s
        return (a * a * T**3 / 3 + a * b * T * T + b * b * T) / 2

    def extreme_speeds(self) -> tuple[float, float]:
        """The lowest and highest speed over the trajectory."""
        ends = [self.v0_mps, self.v(self.t_end_s)]
        a, b = self.jerk_mps3, self.accel0_mps2
        if a != 0 and 0 < -b / a < self.duration_s:
            ends.append(self.v(self.t0_s - b / a))
        return min(ends), max(ends)

    def within(self, bounds: Bounds) -> bool:
        lo, hi = self.extreme_speeds()
        u_peak = max(abs(self.accel0_mps2), abs(self.u(self.t_end_s)))
        eps = 1e-9
        return (
            lo >= bounds.v_min_mps - eps
            and hi <= bounds.v_max_mps + eps
            and u_peak <= bounds.u_max_mps2 + eps
        )


def optimal_cubic(
    t0_s: float, x0_m: float, v0_mps: float, t1_s: float, x1_m: float, v1_mps: float
) -> Cubic:
    """The trajectory that minimises 1/2 int u^2 dt from (t0, x0, v0) to (t1, x1, v1): the
    four boundary conditions fix the cubic's four coefficients (paper's unconstrained case)."""
    T = t1_s - t0_s
    if T <= 0:
        raise ValueError(f"arrival {t1_s} s is not after the start {t0_s} s")
    dv = v1_mps - v0_mps  # = b T + a T^2 / 2
    dx = x1_m - x0_m - v0_mps * T  # = b T^2 / 2 + a T^3 / 6
    a = (6 * dv * T - 12 * dx) / T**3
    b = (dv - a * T * T / 2) / T
    return Cubic(t0_s, x0_m, v0_mps, a, b, T)


def earliest_arrival(
    t0_s: float, x0_m: float, v0_mps: float, x1_m: float, v1_mps: float, bounds: Bounds
) -> float | None:
    """The earliest time the vehicle can reach (x1, v1) on a trajectory within the bounds
    (its free time), or None if none reaches it (it cannot get to v1 in the distance)."""
    dist = x1_m - x0_m
    if dist <= 0:
        return None
    slowest = max(bounds.v_min_mps, 0.1)
    t_hi = dist / slowest  # long enough to be gentle, if anything is
    lo = dist / bounds.v_max_mps  # nothing arrives sooner than at top speed throughout
    grid = [lo + (t_hi - lo) * k / 200 for k in range(1, 201)]
    first = next(
        (
            T
            for T in grid
            if optimal_cubic(t0_s, x0_m, v0_mps, t0_s + T, x1_m, v1_mps).within(bounds)
        ),
        None,
    )
    if first is None:
        return None
    hi, lo_t = first, first - (t_hi - lo) / 200
    while hi - lo_t > TIME_TOL_S:
        mid = (hi + lo_t) / 2
        ok = optimal_cubic(t0_s, x0_m, v0_mps, t0_s + mid, x1_m, v1_mps).within(bounds)
        hi, lo_t = (mid, lo_t) if ok else (hi, mid)
    return t0_s + hi


def reachable_speed(v0_mps: float, dist_m: float, v_wanted_mps: float, bounds: Bounds) -> float:
    """The merging speed a vehicle aims for: ``v_wanted`` if it can reach it over the distance
    at the bounds' acceleration, else the fastest it can (v^2 = v0^2 + 2 u d, with a margin so
    that a bounded cubic exists)."""
    reachable = math.sqrt(max(v0_mps, 0.0) ** 2 + bounds.u_max_mps2 * dist_m)  # half of 2 u d
    return min(v_wanted_mps, reachable, bounds.v_max_mps)


def scheduled_time(t_free_s: float, previous_s: float | None, headway_s: float) -> float:
    """A CAV's time to enter the merging zone: first in first out, no earlier than its free
    time and ``headway_s`` after the vehicle before it (a human driver's is predicted:
    :meth:`Schedule.assign`)."""
    if previous_s is None:
        return t_free_s
    return max(t_free_s, previous_s + headway_s)


def keeps_distance(
    leader: Reference,
    follower: Cubic,
    standstill_m: float,
    time_gap_s: float,
    step_s: float = 0.5,
) -> bool:
    """Rear-end safety on the same road: the follower's trajectory stays at least its
    equilibrium distance (standstill gap + length + time gap x speed, front to front) behind
    the leader's reference over the whole trajectory (the paper's rear-end constraint, with
    the distance the vehicles' car-following keeps). A follower that entered closer than
    that must not close in any further: no arrival time could undo how it entered."""
    t0 = follower.t0_s
    entry_gap = leader.x(t0) - follower.x(t0)
    n = max(1, math.ceil(follower.duration_s / step_s))
    for k in range(1, n + 1):
        t = t0 + follower.duration_s * k / n
        wanted = min(standstill_m + time_gap_s * follower.v(t), entry_gap)
        if leader.x(t) - follower.x(t) < wanted - 1e-6:
            return False
    return True


class Reference(Protocol):
    def x(self, t_s: float) -> float: ...
    def v(self, t_s: float) -> float: ...


LAG_SPEED_FLOOR_MPS = 1.0  # a lag is read at no less than this reference speed


def lag_s(ref: Reference, t_s: float, x_m: float) -> float:
    """How many seconds a vehicle at ``x_m`` is behind its reference at ``t_s``: the distance
    it trails by over the reference's speed; 0 when it is ahead or on it."""
    return max(0.0, (ref.x(t_s) - x_m) / max(ref.v(t_s), LAG_SPEED_FLOOR_MPS))


@dataclass(frozen=True)
class Shifted:
    """A reference delayed by ``shift_s``: the same trajectory, ``shift_s`` later, so that it
    reaches MP at the assigned time plus the shift (the revised time)."""

    ref: Cubic
    shift_s: float

    def x(self, t_s: float) -> float:
        t = t_s - self.shift_s
        if t < self.ref.t0_s:  # before its start: the entry speed, held
            return self.ref.x0_m + self.ref.v0_mps * (t - self.ref.t0_s)
        return self.ref.x(t)

    def v(self, t_s: float) -> float:
        t = t_s - self.shift_s
        return self.ref.v0_mps if t < self.ref.t0_s else self.ref.v(t)


@dataclass(frozen=True)
class Assignment:
    """What the schedule gives a vehicle entering the control zone."""

    t_free_s: float
    t_assigned_s: float
    v_merge_mps: float
    reference: Reference  # a commanded vehicle's trajectory; else what it is expected to do
    commanded: bool  # False: a human driver, or a CAV no bounded trajectory brings to MP
    within_bounds: bool = True
    rear_end_kept: bool = True  # False: no time up to MAX_WAIT_S kept the distance
    spaced_from: str | None = None  # the vehicle with the latest time when it was scheduled
    slack_s: float = 0.0  # how much later than one separation after that vehicle its time is


MAX_WAIT_S = 60.0  # a time is pushed back for rear-end safety at most this long after entry
COARSE_S, FINE_S = 0.5, 0.05  # ... in steps of COARSE_S, then back in steps of FINE_S


class Schedule:
    """The first-in-first-out schedule of one run: each vehicle, in the order they enter, is
    given its time at the merging zone (MP); pure, so that it can be checked without SUMO.

    ``h_same_s`` separates vehicles of one road, ``h_cross_s`` vehicles of different roads;
    a vehicle's time is no earlier than the latest one given so far plus the separation,
    and its trajectory keeps the equilibrium distance (``standstill_m`` + ``time_gap_s`` x
    speed) behind the vehicle ahead of it on its road. A human driver takes no command: its
    time is predicted (its free time, or behind the vehicle ahead of it) and kept."""

    def __init__(
        self,
        mp_x: float,
        v_merge_mps: float,
        bounds: Bounds,
        h_same_s: float,
        h_cross_s: float,
        standstill_m: float,
        time_gap_s: float,
    ) -> None:
        self.mp_x, self.v_merge, self.bounds = mp_x, v_merge_mps, bounds
        self.h_same, self.h_cross = h_same_s, h_cross_s
        self.standstill_m, self.time_gap_s = standstill_m, time_gap_s
        # (road, time, name) of the vehicle with the latest time given: the next CAV's is
        # one separation after it
        self.latest: tuple[str, float, str | None] | None = None
        self.last_on: dict[str, Assignment] = {}  # each road's last vehicle

    def assign(
        self, road: str, human: bool, t: float, x: float, v0: float, name: str | None = None
    ) -> Assignment:
        ahead = self.last_on.get(road)
        a = self._human(road, t, x, v0, ahead) if human else self._cav(road, t, x, v0, ahead)
        if self.latest is not None:
            road_before, t_before, before = self.latest
            slack = a.t_assigned_s - t_before - self.separation_s(road_before, road)
            a = dataclasses.replace(a, spaced_from=before, slack_s=max(0.0, slack))
        self.last_on[road] = a
        if self.latest is None or a.t_assigned_s > self.latest[1]:
            self.latest = (road, a.t_assigned_s, name)
        return a

    def separation_s(self, road_before: str, road: str) -> float:
        """The time the schedule keeps between two vehicles' times at MP."""
        return self.h_same if road_before == road else self.h_cross

    def _human(self, road: str, t: float, x: float, v0: float, ahead) -> Assignment:
        """Its own speed, and no earlier than one headway behind the vehicle ahead."""
        dist = self.mp_x - x
        t_m = t + dist / max(v0, self.bounds.v_min_mps)
        if ahead is not None:
            t_m = max(t_m, ahead.t_assigned_s + self.h_same)
        return Assignment(t_m, t_m, v0, optimal_cubic(t, x, v0, t_m, self.mp_x, v0), False)

    def _cav(self, road: str, t: float, x: float, v0: float, ahead) -> Assignment:
        dist = self.mp_x - x
        own = Bounds(
            min(self.bounds.v_min_mps, v0), max(self.bounds.v_max_mps, v0), self.bounds.u_max_mps2
        )  # it may enter slower or faster than the bounds: from there on it keeps them
        v_m = reachable_speed(v0, dist, self.v_merge, own)
        t_free = earliest_arrival(t, x, v0, self.mp_x, v_m, own)
        if t_free is None:  # nothing bounded brings it to MP: left alone, predicted
            alone = self._human(road, t, x, v0, ahead)
            return Assignment(alone.t_free_s, alone.t_assigned_s, v0, alone.reference, False)
        previous = self.latest
        h = self.separation_s(previous[0], road) if previous else self.h_same
        t_m = scheduled_time(t_free, previous and previous[1], h)
        ref = optimal_cubic(t, x, v0, t_m, self.mp_x, v_m)
        kept = True
        if ahead is not None and not self._keeps(ahead.reference, ref):
            t_m, ref, kept = self._behind(ahead.reference, t, x, v0, t_m, v_m)
        return Assignment(t_free, t_m, v_m, ref, True, ref.within(own), kept)

    def _keeps(self, leader: Reference, follower: Cubic) -> bool:
        return keeps_distance(leader, follower, self.standstill_m, self.time_gap_s)

    def _behind(self, leader: Reference, t, x, v0, t_m, v_m) -> tuple[float, Cubic, bool]:
        """The earliest time after ``t_m`` that keeps the distance behind ``leader``: found in
        coarse steps, then refined; the first time again if none does within MAX_WAIT_S."""

        def cubic(at: float) -> Cubic:
            return optimal_cubic(t, x, v0, at, self.mp_x, v_m)

        late = t_m
        while late < t + MAX_WAIT_S:
            late += COARSE_S
            if self._keeps(leader, cubic(late)):
                while late - FINE_S > t_m and self._keeps(leader, cubic(late - FINE_S)):
                    late -= FINE_S
                return late, cubic(late), True
        return t_m, cubic(t_m), False
