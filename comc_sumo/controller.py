"""The CoMC controller: from a plan (n, d, v_C) to gaps that open and platoons that fill them.

It sees the simulation only through the :class:`Simulator` protocol (implemented over libsumo
by :class:`comc_sumo.session.LibsumoSimulator`), so it never imports SUMO.

A merging cycle is a small state machine (spec 1, 3, 5)::

    (idle) --n wait at WP and a fitting facilitating vehicle F--> FACILITATING
    FACILITATING --release time reached, gap still holds k >= 1 vehicles--> RELEASED
    RELEASED --first member on the mainline--> MERGING
    MERGING --every member merged or failed--> DONE
    any --F lost, gap gone, timeout, end of run--> ABORTED

Rules, where the spec leaves a choice:

* At most one cycle at a time: the next request is considered once the previous cycle is
  done or aborted (its ban lifted, F released). Cycles last about d / v_C plus the merge,
  well under the n / lambda it takes n vehicles to arrive, so this costs no capacity.
* Appointment honours the plan's gap assumption (7): F is the first outer-lane vehicle
  with distance to MP >= d + (v_O - v_C)^2 / (2 x 1.5 m/s^2) (the comfortable ramp, unlike
  (17)'s step, needs that room to still arrive at t_F) whose leader L will leave a gap at
  MP that holds n vehicles:
  t_F - t_L >= (n + 1) h_C, with t_F = t + d / v_C (eq. 17 and its consequence) and
  t_L = t + P_L / v_L. If the first vehicle at >= d does not qualify, the request waits (it
  qualifies within a fraction of a headway as traffic moves).
* F keeps its speed until braking now would bring it to MP at t_F, then changes to v_C at a
  comfortable 1.5 m/s^2 and holds v_C. The ramp centred on d* gives the same arrival as
  the instantaneous change of (17); d* and the time F passed it are logged.
* Release: member k (0 = first) is due at MP at t_F - (k_rel - k) h_C at v_C; from rest at
  its queue position it accelerates at ``launch_accel`` and then holds v_C. Just before
  release the gap is predicted from L's actual state and no more vehicles are released than
  it holds (fewer, or an abort, is logged). While the cycle runs, F's predicted arrival is
  re-estimated every step and every member's schedule shifted with it.
* Controlled vehicles get their speed through setSpeed with SUMO's safety checks on; a
  member may exceed the ramp's 60 km/h from the WP on (its speed factor is raised, and its
  acceleration limit set to a_max, for the controlled phase only) and is handed back to its
  own models (speed, acceleration, speed factor, lane-change parameters) as soon as it is on
  the mainline. The lane change itself is LC2013's, asked for by the route (the acceleration
  lane ends), with lcAssertive raised so the last slot, exactly h_C ahead of F, is taken.
* A member merged "in the gap" when its new leader is L or an earlier member and its new
  follower a later member or F, both with a bumper-to-bumper time gap of at least
  ``min_merge_time_gap_s``; a cut-in tighter than that is a failure, not a success.
* After the demand ends, or when the head of the queue has waited ``max_wait_factor`` n /
  lambda, a cycle may start with fewer than n vehicles, so nobody waits forever. A queue
  that has been due for a cycle ``max_hold_s`` without a facilitating vehicle that qualifies
  drives on uncontrolled.

Mixed traffic (issue 7). Human-driven vehicles (vType ``hdv``) take no command at all:

* They are never F or a member. F is the first outer-lane *CAV* upstream of SC; its leader
  L may be anyone (L is only observed).
* They are bound by the static ban of the network (a signed solid line), not by the
  controller's dynamic ban, which is a command: the ban keeps vClass ``private`` allowed.
* A human-driven ramp vehicle is not stopped at the WP: with no queue there it drives
  through and merges as in the base case. If CAVs are queued, it stops behind them (the ramp
  has one lane) and closes the run: no later CAV can join. A closed run of at least
  ``min_platoon`` CAVs is released at once as a platoon of that size (the gap sized for it)
  if no other cycle is running; a shorter one, or one closed while a cycle runs, drives on
  uncontrolled (its CAVs still approaching never stop): waiting a cycle more would hold the
  human driver behind it, and everyone behind him, for another 40-60 s. The human driver
  then follows the platoon and merges by itself, wherever LC2013 finds room.

Adaptive plans re-solve (n, d, v_C) before each request from the flows counted over the
last ``estimate_window_s`` and the realised rho: outer -> inner changes on SC..MP seen while
the cycles of that window ran, per hour, over the spare inner capacity C - q_m.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

import pandas as pd

from comc_sumo import site
from comc_sumo.errors import ParameterError
from comc_sumo.measure import CONTROL_LOOPS, COUNT_PERIOD_S
from comc_sumo.params import ModelParams
from comc_sumo.plan import Plan, solve_plan
from comc_sumo.session import VehicleState
from comc_sumo.trajectory import (
    Trajectory,
    arrival_if_changing_now,
    launch_to_arrive,
    speed_change,
    speed_change_distance_m,
    tracking_speed,
)
from comc_sumo.vehicles import CAV_TYPE_ID, HUMAN_TYPE_ID, HUMAN_VCLASS, QUEUE_TYPE_ID

RAMP_LANE = f"{site.RAMP_EDGE}_0"
PLAN_MODES = ("fixed", "adaptive")
QUEUE_SPEED_MPS = 1.0  # slower than this behind the WP: the vehicle has joined the queue
STOP_DECEL_MPS2 = 4.5  # the CAV's decel: how a creeping queued vehicle comes to rest


class Simulator(Protocol):
    """What the controller needs of the simulation (see LibsumoSimulator)."""

    step_length_s: float

    @property
    def time_s(self) -> float: ...
    def departed(self) -> tuple[str, ...]: ...
    def vehicle_type(self, veh: str) -> str: ...
    def watch(self, veh: str) -> None: ...
    def unwatch(self, veh: str) -> None: ...
    def watched(self) -> dict[str, VehicleState]: ...
    def state(self, veh: str) -> VehicleState | None: ...
    def lane_vehicles(self, lane_id: str) -> tuple[str, ...]: ...
    def lane_states(self, lane_id: str) -> list[tuple[str, VehicleState]]: ...
    def loop_counts(self, loop_ids: tuple[str, ...]) -> list[int]: ...
    def leader(self, veh: str, dist_m: float) -> tuple[str, float] | None: ...
    def follower(self, veh: str, dist_m: float) -> tuple[str, float] | None: ...
    def lane_change_mode(self, veh: str) -> int: ...
    def accel_mps2(self, veh: str) -> float: ...
    def stop_at(self, veh: str, edge: str, pos_m: float) -> None: ...
    def cancel_stop(self, veh: str) -> None: ...
    def command_speed(self, veh: str, speed_mps: float) -> None: ...
    def release_speed(self, veh: str) -> None: ...
    def set_lane_change_mode(self, veh: str, mode: int) -> None: ...
    def set_accel(self, veh: str, accel_mps2: float) -> None: ...
    def set_speed_factor(self, veh: str, factor: float) -> None: ...
    def set_type(self, veh: str, type_id: str) -> None: ...
    def set_lc_parameter(self, veh: str, name: str, value: float) -> None: ...
    def change_permissions(self, lane_id: str, direction: int) -> tuple[str, ...]: ...
    def set_change_permissions(
        self, lane_id: str, classes: tuple[str, ...] | list[str], direction: int
    ) -> None: ...


@dataclass(frozen=True)
class ControllerConfig:
    """Choices of the controller that the plan does not fix (see the module docstring)."""

    wp_to_mp_m: float = site.WP_TO_MP_M
    launch_accel_fraction: float = 0.8  # of a_max: headroom for the position feedback
    speed_change_rate_mps2: float = 1.5  # F's comfortable deceleration to v_C
    tracking_tau_s: float = 2.0  # time constant of the position feedback
    lc_assertive: float = 1.3
    min_merge_time_gap_s: float = 0.5
    # L's speed drifts between request and release; a small margin at appointment keeps
    # the release from being cut to fewer vehicles for a few hundredths of a second
    appointment_margin_s: float = 0.3
    queue_check_every_s: float = 0.5
    max_wait_factor: float = 3.0
    # mixed traffic: a run of CAVs that a human-driven vehicle has closed behind is platooned
    # only if it has at least this many vehicles; shorter runs drive on by themselves
    min_platoon: int = 3
    # a queue that has been due for a cycle this long without a facilitating vehicle that
    # qualifies drives on uncontrolled (nobody waits into SUMO's 300 s time-to-teleport)
    max_hold_s: float = 120.0
    demand_end_s: float = math.inf
    cycle_timeout_s: float = 120.0  # beyond d / v_C
    # online re-planning (issue 7): "fixed" keeps the plan of the scenario's demand (the
    # study's setting); "adaptive" re-solves it before each request from the controller's own
    # detectors: upstream counts over both lanes at x = 500 m and ramp counts near its start,
    # per 60 s interval, over a rolling window
    plan_mode: str = "fixed"
    estimate_window_s: float = 600.0
    # the realised rho replaces the plan's once the window holds this much cycle time;
    # floored, since a plan for rho -> 0 does not exist at any ramp flow (eq. 8)
    min_rho_cycle_time_s: float = 180.0
    min_rho: float = 0.05
    trace_cycles: int = 3
    trace_every_s: float = 0.5
    trace_followers: int = 30

    @property
    def wp_pos_m(self) -> float:
        """WP as a position on the ramp edge."""
        return site.RAMP_M - self.wp_to_mp_m


@dataclass
class Member:
    veh: str
    k: int
    x_start: float
    ref: Trajectory
    t_due_mp: float
    t_registered: float = math.nan  # when it joined the queue at the WP
    merged: bool = False
    failed: bool = False
    t_merge: float = math.nan
    x_merge: float = math.nan
    new_leader: str = ""
    new_follower: str = ""
    gap_leader_s: float = math.nan
    gap_follower_s: float = math.nan
    in_gap: bool = False
    accel_before: float = math.nan


@dataclass
class Cycle:
    cycle_id: int
    t_request: float
    n_planned: int
    facilitating: str
    leader: str  # "" when F had no leader within d
    p_f_m: float
    v_f_mps: float
    d_star_m: float
    t_f_target: float
    t_l_pred: float
    lc_mode_before: int
    banned: dict[str, tuple[str, ...]]
    v_c_kmh: float  # the plan this cycle ran with
    d_m: float
    queue: tuple[str, ...]  # the registered vehicles to release, head first
    state: str = "FACILITATING"
    f_ref: Trajectory | None = None
    t_brake: float = math.nan
    t_pass_d_star: float = math.nan
    t_f_mp: float = math.nan
    t_l_mp: float = math.nan
    t_release: float = math.nan
    t_f_pred_at_release: float = math.nan
    gap_pred_at_release_s: float = math.nan
    n_released: int = 0
    members: list[Member] = field(default_factory=list)
    followers: tuple[str, ...] = ()
    outcome: str = ""
    reason: str = ""
    t_end: float = math.nan
    # adaptive plans: outer -> inner changes seen on SC..MP while the cycle ran
    seen_outer: set[str] = field(default_factory=set)
    changed_in: set[str] = field(default_factory=set)


class CoMCController:
    """Centralised CoMC control of one run; call :meth:`step` after every simulation step."""

    def __init__(
        self,
        sim: Simulator,
        plan: Plan,
        params: ModelParams,
        config: ControllerConfig | None = None,
    ) -> None:
        self.sim = sim
        self.plan = plan
        self.params = params
        self.cfg = config or ControllerConfig()
        if self.cfg.plan_mode not in PLAN_MODES:
            raise ParameterError(f"plan mode {self.cfg.plan_mode!r}: give one of {PLAN_MODES}")
        self.a_launch = self.cfg.launch_accel_fraction * params.a_max_mps2
        if not self._reachable(plan):
            raise ParameterError(
                f"WP-to-MP run-up {self.cfg.wp_to_mp_m} m cannot bring the platoon to v_C = "
                f"{plan.v_c_kmh:.1f} km/h at {self.a_launch:.2f} m/s^2"
            )
        self._use_plan(plan)
        self.plan_log: list[dict] = []
        self._counts: deque[tuple[int, int]] = deque(
            maxlen=max(1, round(self.cfg.estimate_window_s / COUNT_PERIOD_S))
        )
        self._next_count = COUNT_PERIOD_S + 1e-6  # read each interval once it is complete
        self.dt = sim.step_length_s
        self.cycle: Cycle | None = None
        self.cycles: list[Cycle] = []
        self.trace: list[tuple] = []
        self._next_queue_check = 0.0
        self._next_trace = 0.0
        self._head_since: tuple[str, float] | None = None  # queue head and when it was first seen
        self._ready_since: tuple[str, float] | None = None  # head, since when a cycle is due
        self._registered: dict[str, float] = {}  # vehicle -> when it joined the queue
        self._released: set[str] = set()  # released once: never queued again
        # Every ramp vehicle gets a stop at the WP and the queue forms behind the first one.
        # (Giving each its own slot j x (L + CC0) behind the WP, moved up after a release,
        # was tried: the moving-up chains ended in low-speed W99 collisions in 4 of 60
        # 7200 s CoMC runs, against none in 60 without slots; W99 does not brake for a
        # stopped leader inside CC0.)
        self.flushed = 0  # ramp vehicles let go uncontrolled after the demand ended
        self._human: set[str] = set()  # human-driven vehicles: never commanded
        self.blocked_requests = 0  # platoons started short because a human driver queued behind
        self.short_runs_let_go = 0  # CAVs of closed runs not platooned (module docstring)
        self.given_up = 0  # CAVs let go after max_hold_s without a facilitating vehicle

    # -- the plan in use ------------------------------------------------------------------
    def _reachable(self, plan: Plan) -> bool:
        v_c = plan.v_c_kmh / 3.6
        return self.cfg.wp_to_mp_m >= v_c**2 / (2 * self.a_launch)

    def _use_plan(self, plan: Plan) -> None:
        """Take (n, d, v_C) from a plan; only between cycles, so a cycle keeps its plan."""
        self.v_c = plan.v_c_kmh / 3.6
        self.h_c = self.params.headway_s(self.v_c)
        self.d = plan.d_m
        self.n = plan.n
        self.lam_vps = plan.q_r_vph / 3600.0
        self.sc_x = site.MP_X - self.d

    def _replan(self, t: float) -> None:
        """Re-solve the plan for the demand the detectors saw over the rolling window."""
        if not self._counts:
            return
        hours = len(self._counts) * COUNT_PERIOD_S / 3600.0
        q_m = sum(c[0] for c in self._counts) / 2 / hours  # per lane
        q_r = sum(c[1] for c in self._counts) / hours
        rho = self._rho_estimate(q_m)
        row = {"time_s": t, "q_m_est_vph_per_lane": q_m, "q_r_est_vph": q_r, "rho_est": rho}
        result = solve_plan(q_m, q_r, rho=rho, params=self.params) if q_m > 0 and q_r > 0 else None
        if isinstance(result, Plan) and self._reachable(result):
            if (result.v_c_kmh, result.d_m, result.n) == (self.v_c * 3.6, self.d, self.n):
                return
            self._use_plan(result)
            row.update(action="changed", v_c_kmh=result.v_c_kmh, d_m=result.d_m, n=result.n)
        else:
            if self.plan_log and self.plan_log[-1]["action"] == "fallback":
                return  # said once until the estimate has a plan again
            reason = result.reason if result is not None else "no flow counted"
            row.update(action="fallback", v_c_kmh=self.v_c * 3.6, d_m=self.d, n=self.n)
            row["reason"] = f"kept the last feasible plan: {reason}"
        self.plan_log.append(row)

    def _rho_estimate(self, q_m_vph_per_lane: float) -> float:
        """Realised rho over the cycles that ended within the estimate window: outer -> inner
        changes on SC..MP per hour of cycle time over the spare inner capacity C - q_m (the
        definition measure.realised_rho applies afterwards). The plan's rho until the window
        holds ``min_rho_cycle_time_s`` of cycles, or when the inner lane has no spare room."""
        t = self.sim.time_s
        recent = [
            (len(c.changed_in), c.t_end - c.t_request)
            for c in self.cycles
            if c.state in ("DONE", "ABORTED") and t - c.t_end <= self.cfg.estimate_window_s
        ]
        seconds = sum(d for _, d in recent)
        spare = self.params.capacity_inner_vph - q_m_vph_per_lane
        if seconds < self.cfg.min_rho_cycle_time_s or spare <= 0:
            return self.params.rho
        rho = sum(n for n, _ in recent) / (seconds / 3600.0) / spare
        return min(1.0, max(self.cfg.min_rho, rho))

    def _watch_changes(self, c: Cycle) -> None:
        """Who changed from the outer to the inner lane on SC..MP since the cycle began."""
        for s in site.sections_overlapping(self.sc_x, site.MP_X):
            if s.x1 > site.MP_X:
                continue
            c.changed_in.update(
                v for v in self.sim.lane_vehicles(s.lane_id(s.inner_lane)) if v in c.seen_outer
            )
            c.seen_outer.update(self.sim.lane_vehicles(s.lane_id(s.outer_lane)))

    def _count(self, t: float) -> None:
        if t + 1e-9 < self._next_count:
            return
        self._next_count += COUNT_PERIOD_S
        up0, up1, ramp = self.sim.loop_counts(CONTROL_LOOPS)
        self._counts.append((up0 + up1, ramp))

    def plan_table(self) -> pd.DataFrame:
        return pd.DataFrame(self.plan_log)

    # -- the per-step entry point --------------------------------------------------------
    def step(self) -> None:
        t = self.sim.time_s
        if self.cfg.plan_mode == "adaptive":
            self._count(t)
        for veh in self.sim.departed():
            if self.sim.vehicle_type(veh) == HUMAN_TYPE_ID:
                self._human.add(veh)  # drives by itself: no stop at the WP, no commands
            elif veh.startswith("r."):
                if self.flushed:
                    self.flushed += 1  # the controller has stood down; drive on
                else:
                    # queue with a collision-free model until launched (VehicleType.queue_type)
                    self.sim.set_type(veh, QUEUE_TYPE_ID)
                    self.sim.stop_at(veh, site.RAMP_EDGE, self.cfg.wp_pos_m)
        if t + 1e-9 >= self._next_queue_check:
            # registration runs during cycles too, so a queue that moves up after a release
            # is still counted and the next request can follow the previous cycle at once
            self._next_queue_check = t + self.cfg.queue_check_every_s
            queue, blocked = self._waiting()
            if self.cycle is None:
                self._maybe_request(t, queue, blocked)
            elif self.cfg.plan_mode == "adaptive":
                self._watch_changes(self.cycle)
        if self.cycle is not None:
            self._advance(t, self.sim.watched())

    def close(self) -> None:
        """End of run: an unfinished cycle ends cleanly, logged as aborted."""
        if self.cycle is not None:
            self._end_cycle(self.cycle, "aborted", "end of run", self.sim.time_s)

    # -- request and appointment -----------------------------------------------------------
    def _waiting(self) -> tuple[list[tuple[str, VehicleState]], bool]:
        """The registered vehicles in order from the WP back: the queue that may be released,
        and whether it is blocked (a human-driven vehicle behind it: nobody else can join).

        A ramp vehicle registers when it first slows to a crawl (< 1 m/s) behind the WP, i.e.
        when it has joined the queue, and stays registered while the queue moves up after a
        release; the ramp has one lane, so the order by position is the order of arrival.
        (W99 queues compact slowly: a follower that comes within CC0 of a stopped leader
        coasts on at a few dm/s, so "speed exactly 0" would miss most of the queue.)
        Human-driven vehicles are never stopped at the WP; one that comes up behind the
        queue waits behind it (the ramp has one lane) and ends it.
        """
        on_ramp = [
            (veh, st)
            for veh, st in self.sim.lane_states(RAMP_LANE)
            if st.pos_m <= self.cfg.wp_pos_m + 1
        ]
        on_ramp.sort(key=lambda vs: -vs[1].pos_m)
        claimed = set(self.cycle.queue) if self.cycle is not None else set()
        queue, approaching, blocked = [], [], False
        for veh, st in on_ramp:  # the queue is the registered prefix, without holes
            if veh in self._released:
                continue  # released by an aborted cycle and driving on by itself
            if veh in self._human:
                blocked = True
                break
            if not approaching and (veh in self._registered or st.speed_mps < QUEUE_SPEED_MPS):
                self._registered.setdefault(veh, self.sim.time_s)
                queue.append((veh, st))
            else:
                approaching.append(veh)
        if blocked:
            # the run of CAVs ahead of the human driver is complete. Too short to be worth
            # a cycle, or closed while another cycle runs (waiting for it would hold the
            # human driver and everyone behind for a whole cycle more), it drives on by
            # itself; a CAV still approaching never stops
            run = [v for v, _ in queue if v not in claimed] + approaching
            if run and (len(run) < self.cfg.min_platoon or self.cycle is not None):
                for veh in run:
                    self._let_go(veh)
                self.short_runs_let_go += len(run)
                queue = [(v, st) for v, st in queue if v in claimed]
                return queue, False
        return queue, blocked and not approaching

    def _maybe_request(
        self, t: float, queue: list[tuple[str, VehicleState]], blocked: bool = False
    ) -> None:
        if self.cfg.plan_mode == "adaptive" and len(queue) >= 1:
            self._replan(t)
        if not queue:
            self._head_since = None
            return
        head = queue[0][0]
        if self._head_since is None or self._head_since[0] != head:
            self._head_since = (head, t)
        since = self._head_since[1]
        n_wanted = self.n
        if len(queue) < self.n:
            starving = t - since > self.cfg.max_wait_factor * self.n / self.lam_vps
            if not (t >= self.cfg.demand_end_s or starving or blocked):
                self._ready_since = None
                return
            n_wanted = len(queue)
        if self._ready_since is None or self._ready_since[0] != head:
            self._ready_since = (head, t)  # from now on a cycle is due: look for F
        appointed = self._appoint(t, queue[:n_wanted])
        if appointed:
            self._ready_since = None
            if n_wanted < self.n and blocked:
                self.blocked_requests += 1
        elif t - self._ready_since[1] > self.cfg.max_hold_s:
            # no facilitating vehicle qualified all this time (in mixed traffic the outer
            # lane may run below v_C): the queue drives on by itself rather than wait on
            for veh, _ in queue:
                self._let_go(veh)
            self.given_up += len(queue)
            self._head_since = self._ready_since = None
            return
        if not appointed and t >= self.cfg.demand_end_s and not self._candidates():
            self._flush(queue)

    def _let_go(self, veh: str) -> None:
        """A registered or approaching ramp CAV leaves control for good before any cycle."""
        self.sim.cancel_stop(veh)
        self.sim.set_type(veh, CAV_TYPE_ID)
        self._released.add(veh)

    def _flush(self, queue: list[tuple[str, VehicleState]]) -> None:
        """After the demand: no mainline vehicle is left to facilitate, so the waiting ramp
        vehicles drive on by themselves, and later ones are no longer stopped."""
        for veh in self.sim.lane_vehicles(RAMP_LANE):
            if veh not in self._human and veh not in self._released:
                self._let_go(veh)
        self.flushed = max(1, len(queue))

    def _candidates(self) -> list[tuple[str, float]]:
        """Outer-lane CAVs near SC as (id, x), downstream first: the possible F."""
        lo, hi = self.sc_x - 400.0, self.sc_x + 400.0
        out = []
        for s in site.sections_overlapping(lo, hi):
            if s.x1 > site.MP_X:
                continue
            out += [
                (veh, s.x0 + st.pos_m)
                for veh, st in self.sim.lane_states(s.lane_id(s.outer_lane))
                if veh not in self._human
            ]
        out.sort(key=lambda vx: -vx[1])
        return out

    def _appoint(self, t: float, queue: list[tuple[str, VehicleState]]) -> bool:
        """Start a cycle if a fitting facilitating vehicle is there now; False if not."""
        n = len(queue)
        # a ramp of the comfortable rate instead of (17)'s step reaches MP earlier by
        # (v_f - v_C)^2 / (2 rate v_C): F must start at least that much further upstream
        rate = self.cfg.speed_change_rate_mps2
        margin_m = (self.params.v_o_mps - self.v_c) ** 2 / (2 * rate)
        upstream = [(v, x) for v, x in self._candidates() if x <= self.sc_x - margin_m]
        if not upstream:
            return False
        f, x_f = upstream[0]
        f_state = self.sim.state(f)
        if f_state is None or f_state.speed_mps <= self.v_c:
            return False
        p_f, v_f = site.MP_X - x_f, f_state.speed_mps
        # eq. (17) brings F to MP d / v_C after the request, whatever P_f, as long as
        # P_f <= d v_f / v_C; a vehicle further upstream cannot make it even without
        # slowing, so it aims at its earliest arrival at v_C (brake as late as possible)
        late_brake_m = (v_f**2 - self.v_c**2) / (2 * rate)
        earliest = t + (p_f - late_brake_m) / v_f + (v_f - self.v_c) / rate
        t_f = max(t + self.d / self.v_c, earliest)
        lead = self.sim.leader(f, p_f + 50.0)
        t_l = -math.inf
        if lead is not None:
            l_state = self.sim.state(lead[0])
            x_l = x_f + lead[1] + self.params.length_m
            if l_state is not None and x_l < site.MP_X:
                t_l = t + (site.MP_X - x_l) / max(l_state.speed_mps, 0.1)
        if t_f - t_l < (n + 1) * self.h_c + self.cfg.appointment_margin_s:
            return False  # this F would not get the gap the plan assumes: wait
        banned = self._ban(t)
        cycle = Cycle(
            cycle_id=len(self.cycles) + 1,
            t_request=t,
            n_planned=n,
            facilitating=f,
            leader=lead[0] if lead is not None else "",
            p_f_m=p_f,
            v_f_mps=v_f,
            d_star_m=speed_change_distance_m(self.d, p_f, v_f, self.v_c),
            t_f_target=t_f,
            t_l_pred=t_l,
            lc_mode_before=self.sim.lane_change_mode(f),
            banned=banned,
            v_c_kmh=self.v_c * 3.6,
            d_m=self.d,
            queue=tuple(v for v, _ in queue),
        )
        self.sim.set_lane_change_mode(f, 0)  # F keeps its lane for the whole cycle
        self.sim.watch(f)
        if cycle.leader:
            self.sim.watch(cycle.leader)
        if cycle.cycle_id <= self.cfg.trace_cycles:
            cycle.followers = self._followers(f)
            for veh in cycle.followers:
                self.sim.watch(veh)
        self.cycle = cycle
        self.cycles.append(cycle)
        return True

    def _followers(self, veh: str) -> tuple[str, ...]:
        out = []
        for _ in range(self.cfg.trace_followers):
            nxt = self.sim.follower(veh, 300.0)
            if nxt is None:
                break
            veh = nxt[0]
            out.append(veh)
        return tuple(out)

    def _ban(self, t: float) -> dict[str, tuple[str, ...]]:
        """No inner -> outer changes on every section overlapping SC..EM; returns originals.

        The ban is a command to CAVs: human drivers (vClass private) may still change."""
        banned = {}
        allowed = (*site.BANNED_CHANGE_CLASSES, HUMAN_VCLASS)
        for s in site.sections_overlapping(self.sc_x, site.EM_X):
            lane = s.lane_id(s.inner_lane)
            banned[lane] = self.sim.change_permissions(lane, -1)
            self.sim.set_change_permissions(lane, allowed, -1)
        return banned

    # -- a running cycle --------------------------------------------------------------------
    def _advance(self, t: float, states: dict[str, VehicleState]) -> None:
        c = self.cycle
        f_state = states.get(c.facilitating)
        if f_state is None:
            self._end_cycle(c, "aborted", "facilitating vehicle lost", t)
            return
        x_f = site.mainline_x(f_state.edge, f_state.pos_m)
        self._note_crossings(c, t, states, x_f)
        t_f_pred = self._steer_facilitating(c, t, x_f, f_state)
        if c.state == "FACILITATING":
            self._maybe_release(c, t, t_f_pred, states)
        elif c.state in ("RELEASED", "MERGING"):
            self._steer_members(c, t, t_f_pred, states)
            if all(m.merged or m.failed for m in c.members) and not math.isnan(c.t_f_mp):
                # done once F has passed MP too: F keeps the slot and the gap is measured
                failed = sum(not m.in_gap for m in c.members)
                self._end_cycle(c, "completed" if failed == 0 else "partial", "", t)
                return
        if t - c.t_request > self.d / self.v_c + self.cfg.cycle_timeout_s:
            self._end_cycle(c, "aborted", "timeout", t)
            return
        if c.cycle_id <= self.cfg.trace_cycles and t + 1e-9 >= self._next_trace:
            self._next_trace = t + self.cfg.trace_every_s
            self._record_trace(c, t, states)

    def _note_crossings(self, c: Cycle, t: float, states, x_f: float) -> None:
        x_d_star = site.MP_X - c.d_star_m
        if math.isnan(c.t_pass_d_star) and x_f >= x_d_star:
            c.t_pass_d_star = t
        if math.isnan(c.t_f_mp) and x_f >= site.MP_X:
            c.t_f_mp = t - (x_f - site.MP_X) / max(states[c.facilitating].speed_mps, 0.1)
        if c.leader and math.isnan(c.t_l_mp):
            l_state = states.get(c.leader)
            if l_state is not None:
                x_l = site.mainline_x(l_state.edge, l_state.pos_m)
                if x_l is not None and x_l >= site.MP_X:
                    c.t_l_mp = t - (x_l - site.MP_X) / max(l_state.speed_mps, 0.1)

    def _steer_facilitating(self, c: Cycle, t: float, x_f: float, st: VehicleState) -> float:
        """Brake F when braking now meets t_F, then track the reference; returns F's ETA."""
        if c.f_ref is None:
            eta = arrival_if_changing_now(
                t, x_f, st.speed_mps, site.MP_X, self.v_c, self.cfg.speed_change_rate_mps2
            )
            if eta <= c.t_f_target + self.dt / 2 or st.speed_mps <= self.v_c:
                c.f_ref = speed_change(
                    t, x_f, st.speed_mps, self.v_c, self.cfg.speed_change_rate_mps2
                )
                c.t_brake = t
            else:
                return c.t_f_target
        # F holds v_C until the platoon has merged (the cycle's end releases it)
        v_cmd = tracking_speed(
            c.f_ref, t, x_f, self.dt, self.cfg.tracking_tau_s, self.params.v_o_mps
        )
        self.sim.command_speed(c.facilitating, v_cmd)
        if not math.isnan(c.t_f_mp):
            return c.t_f_mp
        lag_s = (c.f_ref.x(t) - x_f) / self.v_c
        return c.f_ref.time_at(site.MP_X) + max(lag_s, 0.0)

    def _maybe_release(self, c: Cycle, t: float, t_f_pred: float, states) -> None:
        head = self.sim.state(c.queue[0])
        if head is None:
            self._end_cycle(c, "aborted", "platoon head left the ramp", t)
            return
        x_head = site.mainline_x(head.edge, head.pos_m)
        run_up_s = (site.MP_X - x_head) / self.v_c + self.v_c / (2 * self.a_launch)
        t_first_due = t_f_pred - c.n_planned * self.h_c
        if t + self.dt / 2 < t_first_due - run_up_s:
            return
        # predict the gap from L's actual state, just before release
        t_l = c.t_l_mp
        if c.leader and math.isnan(t_l):
            l_state = states.get(c.leader)
            if l_state is not None:
                x_l = site.mainline_x(l_state.edge, l_state.pos_m)
                t_l = t + (site.MP_X - x_l) / max(l_state.speed_mps, 0.1)
        if math.isnan(t_l):
            t_l = -math.inf
        gap = t_f_pred - t_l
        holds = math.floor(gap / self.h_c - 1 + 1e-9) if math.isfinite(gap) else c.n_planned
        k_rel = min(c.n_planned, holds)
        c.gap_pred_at_release_s = gap
        if k_rel < 1:
            self._end_cycle(c, "aborted", f"gap not formed ({gap:.2f} s predicted)", t)
            return
        if k_rel < c.n_planned:
            c.reason = f"released {k_rel} of {c.n_planned}: gap {gap:.2f} s"
        states_now = [self.sim.state(veh) for veh in c.queue[:k_rel]]
        k_rel = next(
            (k for k, st in enumerate(states_now) if st is None or st.edge != site.RAMP_EDGE),
            k_rel,
        )
        if k_rel < 1:
            self._end_cycle(c, "aborted", "platoon left the WP", t)
            return
        c.t_release, c.t_f_pred_at_release, c.n_released = t, t_f_pred, k_rel
        for k, (veh, st) in enumerate(zip(c.queue[:k_rel], states_now, strict=False)):
            # a member still moving up in the queue is held from now and launches from
            # where it comes to rest (W99 creeps up slowly after a release)
            x0 = site.mainline_x(st.edge, st.pos_m) + st.speed_mps**2 / (2 * STOP_DECEL_MPS2)
            t_reg = self._registered.pop(veh, math.nan)
            self._released.add(veh)
            due = t_f_pred - (k_rel - k) * self.h_c
            ref = launch_to_arrive(x0, site.MP_X, due, self.v_c, self.a_launch)
            m = Member(veh=veh, k=k, x_start=x0, ref=ref, t_due_mp=due, t_registered=t_reg)
            self.sim.cancel_stop(veh)
            self.sim.set_type(veh, CAV_TYPE_ID)  # its own W99 again, before the changes below
            m.accel_before = self.sim.accel_mps2(veh)
            # order matters: setAccel gives the vehicle its own type, then the speed factor
            self.sim.set_accel(veh, self.params.a_max_mps2)
            self.sim.set_speed_factor(veh, self.params.v_o_kmh / self.params.v_r_kmh)
            self.sim.set_lc_parameter(veh, "lcAssertive", self.cfg.lc_assertive)
            self.sim.watch(veh)
            c.members.append(m)
        c.state = "RELEASED"

    def _steer_members(self, c: Cycle, t: float, t_f_pred: float, states) -> None:
        shift = t_f_pred - c.t_f_pred_at_release
        for m in c.members:
            if m.merged or m.failed:
                continue
            st = states.get(m.veh)
            if st is None:
                m.failed = True
                continue
            section = site.SECTION_BY_EDGE.get(st.edge)
            x = site.mainline_x(st.edge, st.pos_m)
            if section is not None and st.lane >= section.outer_lane:
                self._record_merge(c, m, t, x)
                c.state = "MERGING"
                continue
            if section is not None and x > site.MERGE_END_X - 15.0:
                m.failed = True  # still on the acceleration lane at its end
                self._hand_back(m)
                continue
            # the schedule moves with F's predicted arrival: read the reference `shift` earlier
            v_max = self.params.v_o_mps
            self.sim.command_speed(
                m.veh,
                tracking_speed(m.ref, t - shift, x, self.dt, self.cfg.tracking_tau_s, v_max),
            )

    def _record_merge(self, c: Cycle, m: Member, t: float, x: float) -> None:
        m.merged, m.t_merge, m.x_merge = True, t, x
        speed = max(self.sim.state(m.veh).speed_mps, 0.1)
        lead = self.sim.leader(m.veh, 300.0)
        if lead is not None:
            m.new_leader, m.gap_leader_s = lead[0], lead[1] / speed
        # F can be n cooperative headways behind the first member: look along the outer lane
        reach_m = (c.n_released + 2) * self.h_c * self.v_c + 200.0
        foll = self._outer_lane_follower(m.veh, x, reach_m)
        if foll is not None:
            m.new_follower, gap_m, f_speed = foll
            m.gap_follower_s = gap_m / max(f_speed, 0.1)
        ahead = {c.leader} | {o.veh for o in c.members if o.k < m.k}
        behind = {c.facilitating} | {o.veh for o in c.members if o.k > m.k}
        ok_leader = m.new_leader in ahead or (not c.leader and m.new_leader not in behind)
        ok_follower = m.new_follower in behind
        gaps_ok = all(
            math.isnan(g) or g >= self.cfg.min_merge_time_gap_s
            for g in (m.gap_leader_s, m.gap_follower_s)
        )
        m.in_gap = ok_leader and ok_follower and gaps_ok
        self._hand_back(m)

    def _outer_lane_follower(
        self, veh: str, x: float, range_m: float
    ) -> tuple[str, float, float] | None:
        """The nearest vehicle behind x on the outer mainline lane: (id, bumper gap, speed)."""
        best = None
        for s in site.sections_overlapping(x - range_m, x):
            for other, st in self.sim.lane_states(s.lane_id(s.outer_lane)):
                if other == veh:
                    continue
                x_o = s.x0 + st.pos_m
                if x_o < x and (best is None or x_o > best[1]):
                    best = (other, x_o, st.speed_mps)
        if best is None:
            return None
        return best[0], x - self.params.length_m - best[1], best[2]

    def _hand_back(self, m: Member) -> None:
        self.sim.release_speed(m.veh)
        self.sim.set_speed_factor(m.veh, 1.0)
        self.sim.set_accel(m.veh, m.accel_before)
        self.sim.set_lc_parameter(m.veh, "lcAssertive", 1.0)

    def _end_cycle(self, c: Cycle, outcome: str, reason: str, t: float) -> None:
        """Every path out of a cycle comes here: nothing is left banned, slowed or held."""
        for lane, classes in c.banned.items():
            self.sim.set_change_permissions(lane, classes, -1)
        if self.sim.state(c.facilitating) is not None:
            self.sim.release_speed(c.facilitating)
            self.sim.set_lane_change_mode(c.facilitating, c.lc_mode_before)
        for m in c.members:
            if not (m.merged or m.failed):
                m.failed = True
                if self.sim.state(m.veh) is not None:
                    self._hand_back(m)
        for veh in {c.facilitating, c.leader, *c.followers, *(m.veh for m in c.members)}:
            if veh and self.sim.state(veh) is not None:
                self.sim.unwatch(veh)
        c.outcome = outcome
        c.reason = "; ".join(r for r in (c.reason, reason) if r)
        c.state = "DONE" if outcome != "aborted" else "ABORTED"
        c.t_end = t
        self.cycle = None

    def _record_trace(self, c: Cycle, t: float, states) -> None:
        roles = {c.facilitating: "facilitating"}
        if c.leader:
            roles[c.leader] = "leader"
        roles.update({v: "follower" for v in c.followers})
        roles.update({m.veh: "platoon" for m in c.members})
        for veh, role in roles.items():
            st = states.get(veh)
            if st is None:
                continue
            x = site.mainline_x(st.edge, st.pos_m)
            self.trace.append((c.cycle_id, t, veh, role, x, st.speed_mps, st.edge, st.lane))

    # -- results ------------------------------------------------------------------------------
    def cycle_table(self) -> pd.DataFrame:
        rows = []
        for c in self.cycles:
            merged = [m for m in c.members if m.merged]
            rows.append(
                {
                    "cycle": c.cycle_id,
                    "t_request_s": c.t_request,
                    "v_c_kmh": c.v_c_kmh,
                    "d_m": c.d_m,
                    "n_planned": c.n_planned,
                    "n_released": c.n_released,
                    "outer_to_inner_seen": len(c.changed_in)
                    if self.cfg.plan_mode == "adaptive"
                    else math.nan,
                    "facilitating": c.facilitating,
                    "leader": c.leader,
                    "p_f_m": c.p_f_m,
                    "v_f_mps": c.v_f_mps,
                    "d_star_m": c.d_star_m,
                    "t_brake_s": c.t_brake,
                    "t_pass_d_star_s": c.t_pass_d_star,
                    "t_release_s": c.t_release,
                    "t_f_target_s": c.t_f_target,
                    "t_f_mp_s": c.t_f_mp,
                    "t_l_mp_s": c.t_l_mp,
                    "gap_pred_request_s": c.t_f_target - c.t_l_pred,
                    "gap_pred_release_s": c.gap_pred_at_release_s,
                    "gap_actual_s": c.t_f_mp - c.t_l_mp if c.leader else math.inf,
                    "gap_needed_s": (c.n_released + 1) * self.h_c,
                    "merged": len(merged),
                    "merged_in_gap": sum(m.in_gap for m in c.members),
                    "min_merge_gap_s": min(
                        (
                            g
                            for m in merged
                            for g in (m.gap_leader_s, m.gap_follower_s)
                            if not math.isnan(g)
                        ),
                        default=math.nan,
                    ),
                    "outcome": c.outcome,
                    "reason": c.reason,
                    "t_end_s": c.t_end,
                }
            )
        return pd.DataFrame(rows)

    def member_table(self) -> pd.DataFrame:
        rows = [
            {
                "cycle": c.cycle_id,
                "k": m.k,
                "id": m.veh,
                "t_registered_s": m.t_registered,
                "t_request_s": c.t_request,
                "t_release_s": c.t_release,
                "t_launch_s": m.ref.t0,
                "x_start_m": m.x_start,
                "t_due_mp_s": m.t_due_mp,
                "t_merge_s": m.t_merge,
                "x_merge_m": m.x_merge,
                "new_leader": m.new_leader,
                "new_follower": m.new_follower,
                "gap_leader_s": m.gap_leader_s,
                "gap_follower_s": m.gap_follower_s,
                "in_gap": m.in_gap,
                "failed": m.failed,
            }
            for c in self.cycles
            for m in c.members
        ]
        return pd.DataFrame(rows)

    def trace_table(self) -> pd.DataFrame:
        return pd.DataFrame(
            self.trace,
            columns=["cycle", "time_s", "id", "role", "x_m", "speed_mps", "edge", "lane"],
        )

    def summary(self) -> dict:
        members = [m for c in self.cycles for m in c.members]
        gaps = [
            g
            for m in members
            if m.merged
            for g in (m.gap_leader_s, m.gap_follower_s)
            if not math.isnan(g)
        ]
        in_gap = sum(m.in_gap for m in members)
        return {
            "cycles_completed": sum(c.outcome == "completed" for c in self.cycles),
            "cycles_partial": sum(c.outcome == "partial" for c in self.cycles),
            "cycles_aborted": sum(c.outcome == "aborted" for c in self.cycles),
            "platoon_vehicles": len(members),
            "merged_in_gap": in_gap,
            "merge_success_rate": in_gap / len(members) if members else math.nan,
            "min_merge_time_gap_s": min(gaps) if gaps else math.nan,
            "v_c_kmh": self.plan.v_c_kmh,
            "d_m": self.plan.d_m,
            "n": self.plan.n,
            "wp_to_mp_m": self.cfg.wp_to_mp_m,
            "flushed_after_demand": self.flushed,
            "blocked_requests": self.blocked_requests,
            "short_runs_let_go": self.short_runs_let_go,
            "given_up_after_max_hold": self.given_up,
            "human_vehicles_seen": len(self._human),
            "plan_mode": self.cfg.plan_mode,
            "plan_changes": sum(r["action"] == "changed" for r in self.plan_log),
            "plan_fallbacks": sum(r["action"] == "fallback" for r in self.plan_log),
        }
