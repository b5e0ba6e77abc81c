"""First-in-first-out optimal merging as a road control: every CAV entering the control zone
is given its time to enter the merging zone and driven along the energy-optimal trajectory that
arrives then (:mod:`comc_sumo.model.fifo`; Rios-Torres and Malikopoulos, 2017).

The zones on this site (docs/fifo.md: why these lengths):

* the control zone: the last ``control_zone_m`` before MP, on the outer lane and on the ramp;
* the merging zone: the first ``merging_zone_m`` of the acceleration lane, and the outer lane
  beside it, where ramp vehicles change into the outer lane by SUMO's own lane changing, into
  the slot they were given; every controlled vehicle holds its merging speed through it.

Inner-lane CAVs may not change into the outer lane anywhere on the two zones (the one-sided
ban CoMC uses, here for the whole run), and controlled outer-lane vehicles keep their lane.
A human driver is never commanded: its time is predicted from its speed when it enters and
kept, and the next vehicle is scheduled after it.

The schedule is revised while a vehicle drives to it: when the vehicle its time was spaced
from trails its own reference on the outer lane (a mainline vehicle, or a ramp vehicle once
merged), because the lane ahead cannot hold the merging speed, the vehicle's reference is
delayed by that lag less the slack its time left (:class:`~comc_sumo.model.fifo.Shifted`), so
that the separations the schedule gave hold between the vehicles themselves. Its revised time
is the one it is measured against; the time given at entry is kept beside it (docs/fifo.md:
"Revising the schedule").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import pandas as pd

from comc_sumo.control.base import EVERY_STEP, check_table_keys, settings_from
from comc_sumo.control.lanes import ban_right_changes, lift_ban
from comc_sumo.errors import ParameterError
from comc_sumo.model.fifo import Bounds, Reference, Schedule, Shifted, lag_s
from comc_sumo.model.params import KMH_PER_MPS, ModelParams, is_number
from comc_sumo.model.trajectory import tracking_speed
from comc_sumo.model.vehicles import HUMAN_TYPE_ID
from comc_sumo.sim.simulator import NO_LANE_CHANGES, Role, Simulator, VehicleState
from comc_sumo.site.geometry import Site

# a fifo run's identity carries this: it moves whenever the controller's behaviour does, so
# older fifo runs are simulated again
FIFO_REVISION = 4  # 2: rear-end safety from entry on, FIFO after human drivers, slow entries;
# 3: references delayed by the lag of the vehicle scheduled before; 4: less the slack the
# schedule left behind it, the vehicle before being the one with the latest time
MAIN, RAMP = "main", "ramp"
SLOT_COLUMNS = (
    "id", "road", "human", "t_enter_s", "x_enter_m", "v_enter_mps", "v_merge_mps",
    "t_free_s", "t_assigned_s", "t_revised_s", "t_actual_s", "slot_error_s",
    "entry_slot_error_s", "merge_gap_s",
)  # fmt: skip
TRACE_COLUMNS = ("time_s", "id", "road", "x_m", "t_assigned_s")
SLOT_TOLERANCE_S = 0.5  # a vehicle this close to its time is in its slot
MIN_MERGE_GAP_S = 0.5  # a merge tighter than this is counted (CoMC's merge guard's bound)
MERGE_LOOK_M = 200.0  # a merge's leader and follower are looked for this far
LAG_LOOK_M = 200.0  # this far past the merging zone's end a vehicle holds nobody back
# a vehicle not on the outer lane (a ramp vehicle not merged yet) passes the look for a lag on
# to the one before it, at most this many times
LAG_HOPS = 3


@dataclass(frozen=True)
class FifoSettings:
    """The FIFO controller's parameters (scenario table ``[fifo]``; docs/fifo.md: why)."""

    control_zone_m: float = 400.0  # L, the paper's
    merging_zone_m: float = 200.0  # S: here a lane change must fit in it (the paper: 30 m)
    # vehicles on different roads enter the merging zone h(v) plus this apart: the merge
    # guard's smallest time gap, so that the merging vehicle's follower keeps more than the
    # time gap its car-following holds (h(v) alone leaves SUMO's lane changer no margin)
    merge_margin_s: float = 0.5
    v_min_kmh: float = 18.0  # a controlled vehicle keeps moving
    tracking_tau_s: float = 2.0  # time constant of the position feedback, as CoMC's
    trace_from_s: float = 600.0  # the stretch the time-space figure draws
    trace_s: float = 120.0
    trace_every_s: float = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            zero_ok = f.name == "trace_from_s"
            if not (is_number(v) and math.isfinite(v) and (v >= 0 if zero_ok else v > 0)):
                raise ParameterError(f"fifo.{f.name} = {v!r} must be a number > 0")

    @classmethod
    def from_table(cls, table: dict[str, Any], where: str) -> FifoSettings:
        check_table_keys(table, (f.name for f in fields(cls)), where, "fifo")
        return settings_from(cls, dict(table), where)

    def check_fits(self, site: Site) -> None:
        """The control zone must fit on the ramp (after its entry detector) and upstream of MP;
        the merging zone on the acceleration lane."""
        room_m = min(site.ramp_m - site.ramp_entry_pos_m, site.upstream_m - site.main_entry_x)
        if self.control_zone_m > room_m:
            raise ParameterError(
                f"fifo.control_zone_m = {self.control_zone_m:g} does not fit site "
                f"{site.name!r}: give at most {room_m:g} m (the ramp after its entry "
                "detector, the mainline after its own)"
            )
        if self.merging_zone_m > site.merge_area_m:
            raise ParameterError(
                f"fifo.merging_zone_m = {self.merging_zone_m:g} is longer than the acceleration "
                f"lane of site {site.name!r} ({site.merge_area_m:g} m)"
            )


@dataclass
class Slot:
    """One vehicle's entry into the control zone, its time and, once there, its arrival."""

    veh: str
    road: str
    human: bool
    t_enter_s: float
    x_enter_m: float
    v_enter_mps: float
    v_merge_mps: float
    t_free_s: float
    t_assigned_s: float
    reference: Reference  # what it is commanded to do, or (not commanded) expected to
    commanded: bool
    before: str | None = None  # the vehicle with the latest time when it was scheduled
    slack_s: float = 0.0  # how much later than one separation after ``before`` its time is
    shift_s: float = 0.0  # its reference's delay now: the lag ahead beyond its slack
    t_revised_s: float = math.nan  # its assigned time plus the shift when it reached MP
    t_actual_s: float = math.nan
    last: tuple[float, float] | None = None  # (t, x) at its last step
    lc_mode_before: int | None = None
    accel_before: float = math.nan
    merge_gap_s: float = math.nan  # a ramp vehicle's tightest time gap as it enters the lane

    def row(self) -> dict:
        return {
            "id": self.veh, "road": self.road, "human": self.human,
            "t_enter_s": self.t_enter_s, "x_enter_m": self.x_enter_m,
            "v_enter_mps": self.v_enter_mps, "v_merge_mps": self.v_merge_mps,
            "t_free_s": self.t_free_s, "t_assigned_s": self.t_assigned_s,
            "t_revised_s": self.t_revised_s, "t_actual_s": self.t_actual_s,
            "slot_error_s": self.t_actual_s - self.t_revised_s,
            "entry_slot_error_s": self.t_actual_s - self.t_assigned_s,
            "merge_gap_s": self.merge_gap_s,
        }  # fmt: skip


class FifoController:
    """FIFO optimal merging of one run, a :class:`~comc_sumo.control.base.RoadControl`: call
    :meth:`step` after every simulation step."""

    due_s = EVERY_STEP

    def __init__(
        self, sim: Simulator, site: Site, params: ModelParams, settings: FifoSettings
    ) -> None:
        self.sim, self.site, self.s = sim, site, settings
        self.zone_x = site.mp_x - settings.control_zone_m
        self.merge_end_x = site.mp_x + settings.merging_zone_m
        self.v_merge = params.v_o_mps  # everyone enters the merging zone at the outer lane's
        self.headway_s = params.headway_s(self.v_merge)  # h(v_O), spec 2: the same road
        self.schedule = Schedule(
            site.mp_x,
            self.v_merge,
            # |u| up to the spec's a_max (and its braking rate b, the same 2.75 m/s^2)
            Bounds(settings.v_min_kmh / KMH_PER_MPS, params.v_o_mps, params.a_max_mps2),
            self.headway_s,
            self.headway_s + settings.merge_margin_s,  # vehicles of different roads
            params.cc0_m + params.length_m,
            params.cc1_s,
        )
        self.a_max = params.a_max_mps2
        self.ramp_factor = params.v_o_kmh / params.v_r_kmh  # a ramp CAV may exceed 60 km/h
        entry = site.section_at(self.zone_x)
        self.entry_lane = entry.lane_id(entry.outer_lane)
        self.slots: dict[str, Slot] = {}  # every vehicle that entered the zone, by id
        self.gone: set[str] = set()  # vehicles scheduled that have left the network
        self.controlled: dict[str, Slot] = {}  # those still commanded or watched
        self.out_of_bounds = 0  # assigned later than a bounded trajectory can wait
        self.rear_end_unkept = 0  # no time within the wait kept the distance behind its leader
        self.left_alone = 0  # CAVs that no bounded trajectory brings to MP
        self.unmerged = 0  # ramp vehicles still on the acceleration lane at the zone's end
        self.trace: list[tuple] = []
        self._next_trace = settings.trace_from_s
        lanes = [
            s.lane_id(s.inner_lane)
            for s in site.sections_overlapping(self.zone_x, self.merge_end_x)
        ]
        self.banned = ban_right_changes(sim, lanes)

    # -- every step -------------------------------------------------------------------------
    def step(self) -> None:
        t = self.sim.time_s
        self._admit(t)
        states = self.sim.watched()
        for veh, slot in list(self.controlled.items()):
            st = states.get(veh)
            if st is None:
                if not self.sim.present(veh):
                    del self.controlled[veh]  # gone: nothing to hand back
                continue  # teleporting: it is back later
            x = self.site.mainline_x(st.edge, st.pos_m)
            if x is None:
                continue
            self._arrival(slot, t, x)
            merged = slot.road == RAMP and self._merged(st)
            if merged:
                slot.merge_gap_s = self._merge_gap(veh, st)
            if merged or x >= self.merge_end_x:
                self.unmerged += slot.road == RAMP and not merged
                self._release(slot)
            elif slot.commanded:
                slot.shift_s = self._lag_ahead(slot, t, states)
                ref = Shifted(slot.reference, slot.shift_s) if slot.shift_s else slot.reference
                v = tracking_speed(
                    ref, t, x, self.sim.step_length_s, self.s.tracking_tau_s, self.v_merge
                )
                self.sim.command_speed(veh, v)
        self._trace(t, states)

    def _lag_ahead(self, slot: Slot, t: float, states: dict[str, VehicleState]) -> float:
        """How much later than its time the vehicle must be: the lag of the nearest vehicle
        scheduled before it that is on the outer lane, less the slack the schedule left
        between them (0 if none is within LAG_HOPS, or it is past the merging zone and the
        look). A vehicle passed over (a ramp vehicle not merged yet) keeps its separation."""
        before, slack = slot.before, slot.slack_s
        for _ in range(LAG_HOPS):
            if before is None:
                return 0.0
            lag = self._outer_lane_lag(self.slots[before], t, states)
            if lag is not None:
                return max(0.0, lag - slack)
            slack += self.slots[before].slack_s
            before = self.slots[before].before
        return 0.0

    def _outer_lane_lag(
        self, slot: Slot, t: float, states: dict[str, VehicleState]
    ) -> float | None:
        """How far (s) the vehicle trails its reference, its own shift included: 0 once it is
        past the look or gone; None while it is not on the outer lane (on the ramp or the
        acceleration lane, on the inner lane) or teleporting."""
        if slot.veh in self.gone:
            return 0.0
        st = states.get(slot.veh) or self.sim.state(slot.veh)
        if st is None:
            if self.sim.present(slot.veh):
                return None
            self.gone.add(slot.veh)
            return 0.0
        section = self.site.section_by_edge.get(st.edge)
        if section is None or st.lane != section.outer_lane:
            return None
        x = section.x0 + st.pos_m
        if x > self.merge_end_x + LAG_LOOK_M:
            return 0.0
        return lag_s(slot.reference, t, x)

    def _admit(self, t: float) -> None:
        """Vehicles that entered the control zone since the last step, first in first out."""
        entering = []
        for lane in (self.entry_lane, self.site.ramp_lane):
            for veh, st in self.sim.lane_states(lane):
                if veh in self.slots:
                    continue
                x = self.site.mainline_x(st.edge, st.pos_m)
                if x is not None and self.zone_x <= x < self.site.mp_x:
                    entering.append((x - self.zone_x, veh, st, x))
        for _, veh, st, x in sorted(entering, reverse=True):  # the furthest in entered first
            self._schedule(t, veh, st, x)

    def _schedule(self, t: float, veh: str, st: VehicleState, x: float) -> None:
        road = RAMP if st.edge == self.site.ramp_edge else MAIN
        human = self.sim.vehicle_type(veh) == HUMAN_TYPE_ID
        a = self.schedule.assign(road, human, t, x, st.speed_mps, veh)
        self.left_alone += not human and not a.commanded
        self.out_of_bounds += not a.within_bounds
        self.rear_end_unkept += not a.rear_end_kept
        slot = Slot(veh, road, human, t, x, st.speed_mps, a.v_merge_mps, a.t_free_s,
                    a.t_assigned_s, a.reference, a.commanded, a.spaced_from, a.slack_s)  # fmt: skip
        self.slots[veh] = self.controlled[veh] = slot
        self.sim.watch(veh)
        if a.commanded:
            self._take(slot)

    def _take(self, slot: Slot) -> None:
        veh = slot.veh
        if slot.road == MAIN:  # it keeps the outer lane through the zones
            slot.lc_mode_before = self.sim.lane_change_mode(veh)
            self.sim.set_lane_change_mode(veh, NO_LANE_CHANGES)
        slot.accel_before = self.sim.accel_mps2(veh)
        self.sim.set_accel(veh, self.a_max)  # gives it a type of its own: the factor after
        if slot.road == RAMP:
            self.sim.set_speed_factor(veh, self.ramp_factor)
        self.sim.show(veh, Role.PLATOON if slot.road == RAMP else Role.FACILITATING)

    def _release(self, slot: Slot) -> None:
        """It drives on by itself: its speed, lane changing, acceleration and (a ramp
        vehicle's) speed factor back."""
        veh = slot.veh
        del self.controlled[veh]
        self.sim.unwatch(veh)
        if not slot.commanded:
            return
        self.sim.release_speed(veh)
        if slot.lc_mode_before is not None:
            self.sim.set_lane_change_mode(veh, slot.lc_mode_before)
        self.sim.set_accel(veh, slot.accel_before)
        if slot.road == RAMP:
            self.sim.set_speed_factor(veh, 1.0)
        self.sim.show(veh, None)

    def _merge_gap(self, veh: str, st: VehicleState) -> float:
        """The tightest time gap, bumper to bumper, to the new leader (at its own speed) and
        to the new follower (at the follower's), as the vehicle crosses into the outer lane."""
        gaps = [math.inf]
        ahead = self.sim.leader(veh, MERGE_LOOK_M)
        if ahead is not None and st.speed_mps > 0:
            gaps.append(ahead[1] / st.speed_mps)
        behind = self.sim.follower(veh, MERGE_LOOK_M)
        if behind is not None:
            f = self.sim.state(behind[0])
            if f is not None and f.speed_mps > 0:
                gaps.append(behind[1] / f.speed_mps)
        return min(gaps)

    def _merged(self, st: VehicleState) -> bool:
        """In the outer lane of the merging area: a ramp vehicle has merged."""
        s = self.site.section_by_edge.get(st.edge)
        return s is not None and s.is_merge_area and st.lane == s.outer_lane

    def _arrival(self, slot: Slot, t: float, x: float) -> None:
        """The time it crossed MP, interpolated between its steps on either side."""
        mp = self.site.mp_x
        if math.isnan(slot.t_actual_s) and x >= mp:
            if slot.last is not None and slot.last[1] < mp:
                t0, x0 = slot.last
                slot.t_actual_s = t0 + (t - t0) * (mp - x0) / (x - x0)
            else:
                slot.t_actual_s = t
            slot.t_revised_s = slot.t_assigned_s + slot.shift_s
        slot.last = (t, x)

    def _trace(self, t: float, states: dict[str, VehicleState]) -> None:
        """The traced stretch: every controlled vehicle's place, for the time-space figure."""
        s = self.s
        if not (s.trace_from_s <= t < s.trace_from_s + s.trace_s) or t < self._next_trace - 1e-9:
            return
        self._next_trace = t + s.trace_every_s
        for veh, slot in self.controlled.items():
            st = states.get(veh)
            x = None if st is None else self.site.mainline_x(st.edge, st.pos_m)
            if x is not None:
                self.trace.append((t, veh, slot.road, x, slot.t_assigned_s))

    # -- the end and the results ------------------------------------------------------------
    def close(self) -> None:
        """End of run: every vehicle still commanded (teleporting ones too) drives on by
        itself; the ban lifts."""
        for slot in list(self.controlled.values()):
            if self.sim.present(slot.veh):
                self._release(slot)
        lift_ban(self.sim, self.banned)

    def tables(self) -> dict[str, pd.DataFrame]:
        return {
            "slots": pd.DataFrame(
                [slot.row() for slot in self.slots.values()], columns=list(SLOT_COLUMNS)
            ),
            "fifo_trace": pd.DataFrame(self.trace, columns=list(TRACE_COLUMNS)),
        }

    def summary(self) -> dict:
        arrived = [s for s in self.slots.values() if s.commanded and not math.isnan(s.t_actual_s)]
        errors = [abs(s.t_actual_s - s.t_revised_s) for s in arrived]
        entry_errors = [abs(s.t_actual_s - s.t_assigned_s) for s in arrived]
        revisions = [s.t_revised_s - s.t_assigned_s for s in arrived]
        merges = [s.merge_gap_s for s in self.slots.values() if not math.isnan(s.merge_gap_s)]
        return {
            "fifo_vehicles": sum(slot.commanded for slot in self.slots.values()),
            "fifo_humans": sum(slot.human for slot in self.slots.values()),
            "fifo_arrived": len(arrived),
            "fifo_in_slot_share": _share_within(errors),
            "fifo_slot_error_max_s": max(errors, default=math.nan),
            "fifo_in_entry_slot_share": _share_within(entry_errors),
            "fifo_revised_share": 1.0 - _share_within(revisions),  # by more than 0.5 s
            "fifo_revision_max_s": max(revisions, default=math.nan),
            "fifo_out_of_bounds": self.out_of_bounds,
            "fifo_unmerged": self.unmerged,
            "fifo_left_alone": self.left_alone,
            "fifo_rear_end_unkept": self.rear_end_unkept,
            "fifo_tightest_merge_s": min(merges, default=math.nan),
            "fifo_merges_below_0_5_s": sum(g < MIN_MERGE_GAP_S for g in merges),
            "fifo_headway_s": self.headway_s,
            "fifo_control_zone_m": self.s.control_zone_m,
            "fifo_merging_zone_m": self.s.merging_zone_m,
        }


def _share_within(values: list[float]) -> float:
    """The share of values within SLOT_TOLERANCE_S; NaN for none."""
    if not values:
        return math.nan
    return sum(v <= SLOT_TOLERANCE_S for v in values) / len(values)
