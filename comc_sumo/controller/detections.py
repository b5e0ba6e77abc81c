"""What the controller can observe going wrong, as pure functions over states.

A command can be lost, late or ignored (``comc_sumo.faults``); the controller never hears so.
It learns it only from what the vehicles do: a ramp vehicle that creeps up to the one ahead has
not taken its queue type, a vehicle standing at the WP after its "go" has not received it, a
facilitating vehicle running ahead of its braking reference is not slowing, one off the outer
lane is not keeping it. The core and the cycle runner act on these (send again, abort the cycle
cleanly); ``docs/faults.md`` says why each threshold sits where it does.
"""

from __future__ import annotations

import itertools
from collections.abc import Container, Iterable

from comc_sumo.controller.decisions import QUEUE_SPEED_MPS, WP_SLACK_M
from comc_sumo.controller.simulator import VehicleState

RESEND_AFTER_S = 1.0  # a command seen not to take effect is sent again this long after the last
# the queue type stops minGap (1.5 m) behind the vehicle ahead: closer than this, a crawling
# vehicle is still on the CAV's W99 type, which creeps on into the queue
QUEUE_GAP_ALARM_M = 1.0
F_CHECK_S = 3.0  # F is judged against its braking reference from this long after braking began
F_AHEAD_ALARM_M = 10.0  # F this far ahead of its reference is not slowing: the gap won't open
RELEASE_SENDS = 8  # "hand back", "release F" and "let go" go out this often, RESEND_AFTER_S apart


def creeping_into_queue(
    ramp: Iterable[tuple[str, VehicleState]],
    length_m: float,
    wp_pos_m: float,
    skip: Container[str],
) -> list[str]:
    """Crawling ramp vehicles behind the WP closer than ``QUEUE_GAP_ALARM_M`` (bumper to
    bumper) to the one ahead: their "queue at the WP" has not reached them. Vehicles in
    ``skip`` (released, human-driven) are not judged, but still count as the one ahead."""
    rows = sorted(ramp, key=lambda vs: -vs[1].pos_m)
    out = []
    for (_, ahead), (veh, st) in itertools.pairwise(rows):
        if veh in skip or st.pos_m > wp_pos_m + WP_SLACK_M or st.speed_mps >= QUEUE_SPEED_MPS:
            continue
        if ahead.pos_m - length_m - st.pos_m < QUEUE_GAP_ALARM_M:
            out.append(veh)
    return out


def standing_at_wp(ramp: Iterable[tuple[str, VehicleState]], wp_pos_m: float) -> list[str]:
    """Ramp vehicles standing at the WP (the queue's head position)."""
    return [
        veh
        for veh, st in ramp
        if abs(st.pos_m - wp_pos_m) <= WP_SLACK_M and st.speed_mps < QUEUE_SPEED_MPS
    ]


def due_again(t: float, last_sent_s: float) -> bool:
    """Whether a command seen not to take effect may be sent again now."""
    return t - last_sent_s >= RESEND_AFTER_S


def f_not_slowing(t: float, t_brake: float, x_f: float, x_ref: float) -> bool:
    """F, braking since ``t_brake`` towards v_C, runs ``F_AHEAD_ALARM_M`` ahead of its
    reference: it does not follow its speed commands (lost, or ignored)."""
    return t - t_brake >= F_CHECK_S and x_f - x_ref > F_AHEAD_ALARM_M


def off_outer_lane(lane: int, outer_lane: int) -> bool:
    """F left the outer lane: its lane-keeping command did not reach it, or was ignored."""
    return lane != outer_lane
