"""The CoMC controller: from a plan (n, d, v_C) to gaps that open and platoons that fill them.

:class:`CoMCController` coordinates one run: every step it reads what the decisions need
through the :class:`~comc_sumo.controller.simulator.Simulator`, asks the pure decision
functions and the strategy's policies what to do, and applies their answers through
:class:`~comc_sumo.controller.commands.Commands`. The cycle's phases, the rules and why
(appointment, speed change, release, merge, hand-back, mixed traffic) are described in
``docs/design.md``; the evidence behind the choices is there too.
"""

from __future__ import annotations

import math
from collections.abc import Container
from dataclasses import dataclass

import pandas as pd

from comc_sumo.controller import decisions as dec
from comc_sumo.controller.activation import make_activation
from comc_sumo.controller.commands import Commands, RepeatedReleases, ban_lanes
from comc_sumo.controller.obstacles import Obstacle, ObstacleWatch
from comc_sumo.controller.planner import PlatoonPlans, make_planner
from comc_sumo.controller.recorder import (
    Counters,
    Recorder,
    cycle_summary,
    cycle_table,
    member_table,
)
from comc_sumo.controller.recovery import Recovery
from comc_sumo.controller.running import CycleRunner, launch_due
from comc_sumo.controller.simulator import Simulator, VehicleState
from comc_sumo.controller.state import (
    Abort,
    Appointment,
    Cycle,
    Ending,
    Outcome,
    PlanInUse,
    RampBook,
)
from comc_sumo.controller.strategy import DEFAULT_STRATEGY, Strategy, strategy_named
from comc_sumo.errors import ParameterError
from comc_sumo.faults import NO_FAULTS, FaultSettings, FaultyLink
from comc_sumo.params import KMH_PER_MPS, LAUNCH_ACCEL_FRACTION, ModelParams
from comc_sumo.plan import Plan
from comc_sumo.site import STUDY, Site
from comc_sumo.vehicles import CAV_DEFAULT, HUMAN_TYPE_ID, VehicleType

Queue = list[tuple[str, VehicleState]]

# A controlled run's identity carries this: it moves whenever the controller's behaviour does
# within one package version, so older CoMC runs are simulated again (2: the merge guard; 3: the
# guard from the step before the acceleration lane, fault detections, repeated releases; 4: a
# held member keeps a speed it can stop from before the lane's end; 5: no F looked for while a
# vehicle stands on the merge, F released at the acceleration lane's end, a member whose cycle
# ends is let go from the WP as well as handed back).
CONTROLLER_REVISION = 5


def revisions(strategy: str) -> dict[str, int]:
    """The revisions a controlled run's identity carries: the controller's, and the strategy's
    own once it has moved (runs of the strategies that have not keep their identity)."""
    own = strategy_named(strategy).revision
    return {"controller_revision": CONTROLLER_REVISION} | (
        {"strategy_revision": own} if own > 1 else {}
    )


@dataclass(frozen=True)
class ControllerConfig:
    """Choices of the controller that the plan does not fix (``docs/design.md``: why)."""

    site: Site = STUDY  # geometry, WP and sections (comc_sumo.site)
    launch_accel_fraction: float = LAUNCH_ACCEL_FRACTION  # of a_max (params.py: why)
    speed_change_rate_mps2: float = 1.5  # F's comfortable deceleration to v_C
    tracking_tau_s: float = 2.0  # time constant of the position feedback
    lc_assertive: float = 1.3  # members take the last slot, exactly h_C ahead of F
    min_merge_time_gap_s: float = 0.5  # a tighter cut-in is a failed merge, and is not made
    # SUMO's --lanechange.duration: the merge guard predicts the gaps half-way through
    lanechange_duration_s: float = 0.0
    # L's speed drifts between request and release: a margin at appointment keeps the
    # release from being cut to fewer vehicles for a few hundredths of a second
    appointment_margin_s: float = 0.3
    queue_check_every_s: float = 0.5
    max_wait_factor: float = 3.0  # a head waiting this many n / lambda starts a short cycle
    min_platoon: int = 3  # a run of CAVs closed by a human driver is platooned from this size
    # a queue due for a cycle this long without a qualifying F drives on uncontrolled
    max_hold_s: float = 120.0
    demand_end_s: float = math.inf
    cycle_timeout_s: float = 120.0  # beyond d / v_C
    # the CAV (length, minGap, decel): how a member still moving up in the queue comes to
    # rest, how far apart the queue stands, when a late queue command is still safe
    vehicle: VehicleType = CAV_DEFAULT
    # predictive strategy: ramp vehicles announce themselves this far before the WP (V2I
    # range; inf: on entering the ramp)
    announce_range_m: float = math.inf
    flexible_candidates: int = 4  # how many F candidates the flexible appointment tries
    activation_window_s: float = 300.0  # where-pays: measured over the last 5 min
    # where-pays: on when the merge area costs this share more than the plan's CoMC, off
    # once the inflow has fallen by this share
    activation_band: float = 0.1
    strategy: str = DEFAULT_STRATEGY  # the policies (controller.strategy.STRATEGIES)
    plan_mode: str = "fixed"  # or "adaptive": re-solved online (planner.AdaptivePlanner)
    estimate_window_s: float = 600.0
    min_rho_cycle_time_s: float = 180.0  # of cycles in the window before rho is measured
    min_rho: float = 0.05  # no plan exists for rho -> 0 (eq. 8)
    trace_cycles: int = 3
    trace_every_s: float = 0.5
    trace_followers: int = 30

    @property
    def stop_decel_mps2(self) -> float:
        return self.vehicle.decel_mps2

    @property
    def queue_spacing_m(self) -> float:
        """Front to front in the standing queue."""
        return self.vehicle.length_m + self.vehicle.min_gap_m

    @property
    def wp_to_mp_m(self) -> float:
        return self.site.wp_to_mp_m

    @property
    def wp_pos_m(self) -> float:
        """WP as a position on the ramp edge."""
        return self.site.wp_pos_m


class CoMCController:
    """Centralised CoMC control of one run; call :meth:`step` after every simulation step."""

    def __init__(
        self,
        sim: Simulator,
        plan: Plan,
        params: ModelParams,
        config: ControllerConfig | None = None,
        faults: FaultSettings = NO_FAULTS,
        fault_seed: int = 0,
    ) -> None:
        """``faults``: the link its commands reach the vehicles over (comc_sumo.faults; a
        perfect one by default), drawn from ``fault_seed``."""
        self.sim, self.plan, self.params = sim, plan, params
        self.cfg = cfg = config or ControllerConfig()
        self.strategy = strategy_named(cfg.strategy)
        self.a_launch = cfg.launch_accel_fraction * params.a_max_mps2
        # the fastest v_C the WP-to-MP run-up reaches at a_launch (from rest, v^2 = 2 a s)
        self.v_c_max_mps = math.sqrt(2 * self.a_launch * cfg.wp_to_mp_m)
        if not self._reachable(plan):
            raise ParameterError(
                f"WP-to-MP run-up {cfg.wp_to_mp_m} m cannot bring the platoon to v_C = "
                f"{plan.v_c_kmh:.1f} km/h at {self.a_launch:.2f} m/s^2"
            )
        self.site = cfg.site
        self.active = PlanInUse.of(plan, params, self.site.mp_x)
        self.planner = make_planner(
            cfg.plan_mode,
            params,
            self.site,
            self._reachable,
            window_s=cfg.estimate_window_s,
            min_rho_cycle_time_s=cfg.min_rho_cycle_time_s,
            min_rho=cfg.min_rho,
        )
        commands = Commands(sim, params, cfg.lc_assertive)
        self.link = FaultyLink(commands, faults, fault_seed) if faults.any else None
        self.commands = RepeatedReleases(self.link or commands, sim)
        self.activation = make_activation(self.strategy.activation, plan, params.v_o_mps, cfg)
        self.recorder = Recorder(self.site)
        self.counters = Counters()
        self.cycle: Cycle | None = None
        self.cycles: list[Cycle] = []
        self.ramp = RampBook()
        self.recovery = Recovery(
            self.commands, sim, self.site, cfg.wp_pos_m, cfg.vehicle, self.ramp
        )
        self.obstacles = ObstacleWatch(sim, self.site)
        self.platoon_plans = PlatoonPlans(params, self.site, self.v_c_max_mps)
        self.runner = CycleRunner(
            sim, self.commands, params, cfg, self.strategy, self.ramp, self.recorder, self.a_launch
        )
        self._next_queue_check = 0.0
        self._approaching: Queue = []  # CAVs moving up behind the queue, head first
        self._t_end = math.nan  # set by close()
        self._head_since: tuple[str, float] | None = None  # queue head, first seen when
        self._ready_since: tuple[str, float] | None = None  # head, since when a cycle is due

    def _reachable(self, plan: Plan) -> bool:
        return plan.v_c_kmh / KMH_PER_MPS <= self.v_c_max_mps

    # -- the per-step entry point ------------------------------------------------------------
    def step(self) -> None:
        t = self.sim.time_s
        if self.link is not None:
            self.link.deliver()  # messages whose delay has run out
        self.commands.step()  # releasing messages sent again
        self.planner.observe_step(t, self.sim)
        self.activation.observe_step(t, self.sim)
        self._admit()
        if t + dec.TIME_EPS_S >= self._next_queue_check:
            # registration runs during cycles too, so a queue that moves up after a release
            # is counted and the next request can follow the previous cycle at once
            self._next_queue_check = t + self.cfg.queue_check_every_s
            ramp = self.sim.lane_states(self.site.ramp_lane)
            self.recovery.check_ramp(t, ramp, launch_due(self.cycle))
            queue, blocked = self._queue(ramp)
            obstacle = self._watch_obstacles(t)
            if self.cycle is None:
                if self.activation.update(t, self.sim):
                    if self.activation.ready(t, self.sim, self.active.v_c_mps):
                        self._maybe_request(t, queue, blocked, obstacle)
                else:
                    self._stand_down()
            else:
                self.planner.observe_cycle(self.cycle, self.sim)
        if self.cycle is not None and not self.runner.advance(self.cycle, t, self.sim.watched()):
            self.cycle = None

    def close(self) -> None:
        """End of run: an unfinished cycle ends cleanly, logged as aborted."""
        self._t_end = self.sim.time_s
        if self.cycle is not None:
            ending = Ending(Outcome.ABORTED, Abort.END_OF_RUN.value)
            self.runner.end(self.cycle, ending, self.sim.time_s)
            self.cycle = None
        if self.link is not None:
            self.link.close()

    # -- the ramp queue and requests ------------------------------------------------------
    def _admit(self) -> None:
        """Every ramp CAV gets a stop at the WP; human drivers are only noted."""
        for veh in self.sim.departed():
            if self.sim.vehicle_type(veh) == HUMAN_TYPE_ID:
                self.ramp.human.add(veh)
            elif self.sim.depart_edge(veh) == self.site.ramp_edge:
                if self.counters.flushed:
                    self.counters.flushed += 1  # the controller has stood down: drive on
                    self.ramp.released.add(veh)
                elif not self.activation.on:
                    self.ramp.released.add(veh)  # CoMC is off: it merges by itself
                else:
                    self.commands.queue_at_wp(veh, self.site.ramp_edge, self.cfg.wp_pos_m)
                    self.recovery.sent(veh, self.sim.time_s)

    def _queue(self, ramp: list[tuple[str, VehicleState]]) -> tuple[Queue, bool]:
        """The registered queue head first, and whether a human driver closed it."""
        scan = dec.scan_queue(
            ramp,
            self.cfg.wp_pos_m,
            self.ramp.registered,
            self.ramp.released,
            self.ramp.human,
        )
        for veh, _ in scan.queue:
            self.ramp.registered.setdefault(veh, self.sim.time_s)
        claimed = self.cycle.queue if self.cycle is not None else ()
        run = dec.closed_run_to_let_go(scan, claimed, self.cycle is not None, self.cfg.min_platoon)
        if run:
            for veh in run:
                self._let_go(veh)
            self.counters.short_runs_let_go += len(run)
            self._approaching = []
            return [(v, st) for v, st in scan.queue if v in claimed], False
        self._approaching = list(scan.approaching_states)
        return list(scan.queue), scan.blocked and not scan.approaching

    def _watch_obstacles(self, t: float) -> Obstacle | None:
        """The obstacle on the merge, read while it matters (F may be looked for, or the
        running cycle has launched no member yet); such a cycle ends for it."""
        c = self.cycle
        if (c is not None and c.members) or (c is None and not self.activation.on):
            self.obstacles.forget()
            return None
        obstacle = self.obstacles.update(t, {c.facilitating} if c is not None else ())
        if obstacle is not None and c is not None:
            self.obstacles.act_on(obstacle)
            self.runner.end(c, Ending(Outcome.ABORTED, obstacle.reason), t)
            self.cycle = None
        return obstacle

    def _maybe_request(
        self, t: float, queue: Queue, blocked: bool, obstacle: Obstacle | None
    ) -> None:
        if not queue:
            self._head_since = None
            return
        self.active = self.planner.next_plan(t, self.active, self.cycles)
        head = queue[0][0]
        if self._head_since is None or self._head_since[0] != head:
            self._head_since = (head, t)
        demand_over = t >= self.cfg.demand_end_s
        at_rest = len(queue)
        queue = queue + self._joining(t, queue)
        request = self.strategy.request
        n_wanted = request.size(
            len(queue), self.active, t - self._head_since[1], demand_over, blocked, self.cfg
        )
        n_wanted, plan = self.platoon_plans.choose(
            request, n_wanted, at_rest, self.active, t, self.cycles
        )
        if n_wanted is None:
            self._ready_since = None
            return
        if self._ready_since is None or self._ready_since[0] != head:
            self._ready_since = (head, t)  # from now on a cycle is due: look for F
        if obstacle is not None:  # none towards it: the queue waits, as long as it would for F
            self.obstacles.act_on(obstacle, self.cfg.queue_check_every_s)
        if obstacle is None and self._appoint(t, queue[:n_wanted], self._ready_since[1], plan):
            self._ready_since = None
            if n_wanted < self.active.n and blocked:
                self.counters.blocked_requests += 1
        elif t - self._ready_since[1] > self.cfg.max_hold_s:
            for veh, _ in queue:  # no F qualified all this time: drive on by itself
                self._let_go(veh)
            self.counters.given_up += len(queue)
            self._head_since = self._ready_since = None
        elif demand_over and not candidates(self.sim, self.site, plan.sc_x, self.ramp.human):
            self._flush(queue)

    def _joining(self, t: float, queue: Queue) -> Queue:
        """The approaching vehicles (within announce range) a request may count on."""
        return joining_vehicles(
            self.strategy, t, queue, self._approaching, self.active, self.cfg, self.a_launch
        )

    def _let_go(self, veh: str) -> None:
        self.commands.let_go(veh)
        self.ramp.released.add(veh)

    def _flush(self, queue: Queue) -> None:
        """After the demand no mainline vehicle is left to facilitate: the waiting ramp
        vehicles drive on by themselves, and later ones are no longer stopped."""
        self._stand_down()
        self.counters.flushed = max(1, len(queue))

    def _stand_down(self) -> None:
        """Every ramp CAV still held at or towards the WP drives on by itself."""
        for veh in self.sim.lane_vehicles(self.site.ramp_lane):
            if veh not in self.ramp.human and veh not in self.ramp.released:
                self._let_go(veh)

    def _appoint(self, t: float, queue: Queue, t_due: float, plan: PlanInUse) -> bool:
        """Start a cycle on ``plan`` if a fitting facilitating vehicle is there now."""
        rule = self.strategy.appointment
        for f, x_f in rule.candidates(
            candidates(self.sim, self.site, plan.sc_x, self.ramp.human),
            plan,
            self.params.v_o_mps,
            self.cfg,
        ):
            a = self._try_facilitating(t, len(queue), f, x_f, plan)
            if a is not None:
                self._start_cycle(t, a, tuple(v for v, _ in queue), t_due, plan)
                return True
        return False

    def _try_facilitating(
        self, t: float, n: int, f: str, x_f: float, plan: PlanInUse
    ) -> Appointment | None:
        """The appointment of F if its leader's gap holds n; None if not."""
        f_state = self.sim.state(f)
        if f_state is None:
            return None
        lead = self.sim.leader(f, self.site.mp_x - x_f + dec.LEADER_REACH_M)
        leader = None
        if lead is not None:
            l_state = self.sim.state(lead[0])
            x_l = x_f + lead[1] + self.params.length_m
            leader = dec.LeaderSeen(lead[0], x_l, l_state.speed_mps if l_state else None)
        return self.strategy.appointment.appoint(
            t, n, f, x_f, f_state.speed_mps, leader, plan, self.site.mp_x, self.cfg
        )

    def _start_cycle(
        self, t: float, a: Appointment, queue: tuple[str, ...], t_due: float, plan: PlanInUse
    ) -> None:
        banned = self.commands.ban_right_changes(ban_lanes(self.site, plan.sc_x, self.site.em_x))
        c = Cycle(
            cycle_id=len(self.cycles) + 1,
            t_request=t,
            n_planned=len(queue),
            appointment=a,
            plan=plan,
            lc_mode_before=self.commands.take_facilitating(a.facilitating),
            banned=banned,
            queue=queue,
            t_due=t_due,
            t_f_target=a.t_f_target,
        )
        self.commands.watch([a.facilitating] + ([a.leader] if a.leader else []))
        if c.cycle_id <= self.cfg.trace_cycles:
            c.followers = followers(self.sim, a.facilitating, self.cfg.trace_followers)
            self.commands.watch(c.followers)
        self.cycle = c
        self.cycles.append(c)

    # -- results ----------------------------------------------------------------------------
    def cycle_table(self) -> pd.DataFrame:
        return cycle_table(self.cycles, self.planner.watches_changes)

    def member_table(self) -> pd.DataFrame:
        return member_table(self.cycles)

    def trace_table(self) -> pd.DataFrame:
        return self.recorder.trace_table()

    def plan_table(self) -> pd.DataFrame:
        """The planner's changes and the activation's switches, in time order."""
        rows = sorted(self.planner.log + self.activation.log, key=lambda r: r["time_s"])
        return pd.DataFrame(rows)

    def summary(self) -> dict:
        self.counters.humans_seen = len(self.ramp.human)
        log = self.planner.log
        return {
            **cycle_summary(self.cycles, self.counters),
            "v_c_kmh": self.plan.v_c_kmh,
            "d_m": self.plan.d_m,
            "n": self.plan.n,
            "wp_to_mp_m": self.cfg.wp_to_mp_m,
            "plan_mode": self.planner.mode,
            "plan_changes": sum(r["action"] == "changed" for r in log),
            "plan_fallbacks": sum(r["action"] == "fallback" for r in log),
            **self.activation.summary(self._t_end),
            **self.recovery.summary(),
            **self.obstacles.summary(),
            **(self.link.summary() if self.link is not None else {}),
        }


def joining_vehicles(
    strategy: Strategy,
    t: float,
    queue: Queue,
    approaching: Queue,
    plan: PlanInUse,
    cfg: ControllerConfig,
    a_launch: float,
) -> Queue:
    """Of the CAVs moving up behind the queue, those within announce range that the
    strategy's request counts on (none for ``paper``)."""
    where = cfg.site
    near = [
        (veh, st)
        for veh, st in approaching
        if where.wp_x - where.mainline_x(st.edge, st.pos_m) <= cfg.announce_range_m
    ]
    if not near:
        return []
    tail = queue[-1][1]
    k = strategy.request.joining(
        t,
        len(queue),
        where.mainline_x(tail.edge, tail.pos_m),
        [(where.mainline_x(st.edge, st.pos_m), st.speed_mps) for _, st in near],
        plan,
        cfg,
        a_launch,
        where.mp_x,
    )
    return near[:k]


def candidates(
    sim: Simulator, site: Site, sc_x: float, human: Container[str]
) -> list[tuple[str, float]]:
    """Outer-lane CAVs near SC as (id, x), downstream first: the possible F."""
    out = []
    for s in site.sections_overlapping(
        sc_x - dec.CANDIDATE_WINDOW_M, sc_x + dec.CANDIDATE_WINDOW_M
    ):
        if s.x1 > site.mp_x:
            continue
        out += [
            (veh, s.x0 + st.pos_m)
            for veh, st in sim.lane_states(s.lane_id(s.outer_lane))
            if veh not in human
        ]
    out.sort(key=lambda vx: -vx[1])
    return out


def followers(sim: Simulator, veh: str, k: int) -> tuple[str, ...]:
    """Up to k vehicles behind veh on its lane, nearest first (a cycle's traced followers)."""
    out = []
    for _ in range(k):
        nxt = sim.follower(veh, dec.NEIGHBOUR_REACH_M)
        if nxt is None:
            break
        veh = nxt[0]
        out.append(veh)
    return tuple(out)
