"""The studied site in one place: geometry, lane roles, and building ``networks/`` (spec 4).

Mainline coordinate ``x`` (m) runs from the start of the upstream segment (x = 0). The merging
point MP is the start of the merging area (x = 2000), the end of merging EM is MP + d'
(x = 2457.2). The on-ramp (700 m, one lane) ends at MP and continues as the acceleration lane,
the rightmost of three lanes of the 240 m merging area.

Why the mainline is cut into sections of at most 100 m:

* the controller's one-sided lane-change ban must cover the control segment SC..EM, whose
  start SC = MP - d moves with the plan; SUMO bans lane changes per lane, so per section.
  With 100 m sections the ban covers SC..EM rounded outward to the section boundary upstream
  of SC (at most 100 m extra), and EM is a section boundary itself;
* the speed contour is reported in 100 m cells; with sections cut at every multiple of 100 m,
  SUMO's own ``edgeData`` output measures every cell exactly (Edie's space-mean speed: distance
  travelled over time spent) with no per-step work in Python.

Edges are named by their start ``x`` in whole metres (``main_1900``); ``ramp`` is the on-ramp.
Mainline lanes: upstream and downstream index 0 = outer (right), 1 = inner (left); in the
merging area 0 = acceleration lane, 1 = outer, 2 = inner.
"""

from __future__ import annotations

import itertools
import math
import subprocess
from dataclasses import dataclass
from pathlib import Path

from comc_sumo.params import DEFAULT_PARAMS, KMH_PER_MPS
from comc_sumo.paths import NETWORK_DIR

UPSTREAM_M = 2000.0
MERGE_AREA_M = 240.0
DOWNSTREAM_M = 500.0
RAMP_M = 700.0
# The model's quantities that the site embodies, read from the one place they are defined:
D_PRIME_M = DEFAULT_PARAMS.d_prime_m  # MP to EM (spec Table 2)
MAINLINE_KMH = DEFAULT_PARAMS.v_o_kmh  # speed limit = the plan's original speed v_O
RAMP_KMH = DEFAULT_PARAMS.v_r_kmh  # ramp speed limit = the ramp arrival speed v_r
SECTION_M = 100.0

MP_X = UPSTREAM_M  # merging point: start of the merging area
MERGE_END_X = UPSTREAM_M + MERGE_AREA_M  # end of the acceleration lane
EM_X = MP_X + D_PRIME_M  # end of merging
END_X = UPSTREAM_M + MERGE_AREA_M + DOWNSTREAM_M  # network end, 2740 m

# The static one-sided ban (both cases): no inner -> outer change from 200 m upstream of MP
# to EM, i.e. "in and near the merging area" (spec 4). 200 m lets vehicles that are about to
# reach the merging area settle in their lanes before ramp vehicles arrive.
STATIC_BAN_START_X = MP_X - 200.0

# Measurement points (spec 4): 100 m after the start of the entry link, 100 m before the end.
MAIN_ENTRY_X = 100.0
RAMP_ENTRY_POS_M = 100.0
EXIT_X = END_X - 100.0

RAMP_EDGE = "ramp"

# The Waiting Position (CoMC): ramp vehicles stop here, 260 m before MP (ramp position 440 m).
# From rest, 260 m bring a platoon vehicle to any v_C < v_O = 120 km/h at MP at 0.8 a_max
# (2.2 m/s^2 needs 252 m for 119.9 km/h; the six plans need at most 175 m for 100 km/h), the
# rest of a_max is headroom for the controller's feedback. Behind it, the 440 m of ramp hold
# the n_max = 20 queue (20 x 5.87 m = 117 m) and the 51 m a 60 km/h vehicle needs to stop at
# b = 2.75 m/s^2, with room to spare for queues longer than a platoon.
WP_TO_MP_M = 260.0
NET_FILE = NETWORK_DIR / "site.net.xml"
PLAIN_PREFIX = NETWORK_DIR / "site"

# The ramp-metered variant (ALINEA case only): the ramp is cut at the WP into ``ramp`` (to
# the stop line) and ``ramp_meter`` (stop line to MP), joined by a traffic-light node whose
# one link is the meter; the same storage behind the stop line as CoMC's queue.
METER_EDGE = "ramp_meter"
METER_TLS = "meter"
METERED_NET_FILE = NETWORK_DIR / "site_metered.net.xml"


@dataclass(frozen=True)
class Section:
    """One mainline edge: [x0, x1) on the mainline coordinate."""

    edge_id: str
    x0: float
    x1: float
    lanes: int  # 2, or 3 in the merging area

    @property
    def length_m(self) -> float:
        return self.x1 - self.x0

    @property
    def inner_lane(self) -> int:
        return self.lanes - 1

    @property
    def outer_lane(self) -> int:
        """Index of the outer mainline lane (the acceleration lane is 0 in the merging area)."""
        return self.lanes - 2

    @property
    def is_merge_area(self) -> bool:
        return self.lanes == 3

    def lane_id(self, index: int) -> str:
        return f"{self.edge_id}_{index}"


def _cut_points() -> list[float]:
    xs = {x * SECTION_M for x in range(int(END_X // SECTION_M) + 1)}
    xs |= {0.0, MP_X, MERGE_END_X, EM_X, END_X}
    return sorted(x for x in xs if 0.0 <= x <= END_X)


def mainline_sections() -> tuple[Section, ...]:
    """The mainline edges from x = 0 to the network end, in driving order."""
    xs = _cut_points()
    return tuple(
        Section(
            edge_id=f"main_{math.floor(x0):04d}",
            x0=x0,
            x1=x1,
            lanes=3 if MP_X <= x0 < MERGE_END_X else 2,
        )
        for x0, x1 in itertools.pairwise(xs)
    )


SECTIONS = mainline_sections()
SECTION_BY_EDGE = {s.edge_id: s for s in SECTIONS}
MAINLINE_ROUTE = tuple(s.edge_id for s in SECTIONS)
RAMP_ROUTE = (RAMP_EDGE, *(s.edge_id for s in SECTIONS if s.x0 >= MP_X))
METERED_RAMP_ROUTE = (RAMP_EDGE, METER_EDGE, *RAMP_ROUTE[1:])


def section_at(x: float) -> Section:
    """The mainline section that contains x (x = END_X belongs to the last one)."""
    for s in SECTIONS:
        if s.x0 <= x < s.x1:
            return s
    if x == END_X:
        return SECTIONS[-1]
    raise ValueError(f"x = {x} m is outside the mainline (0..{END_X} m)")


def sections_overlapping(x0: float, x1: float) -> tuple[Section, ...]:
    """Sections that share more than a point with [x0, x1]: the rounded-out segment."""
    return tuple(s for s in SECTIONS if s.x1 > x0 and s.x0 < x1)


def static_ban_sections() -> tuple[Section, ...]:
    """Sections whose inner lane may never change right (towards the outer lane)."""
    return sections_overlapping(STATIC_BAN_START_X, EM_X)


def mainline_x(edge_id: str, lane_pos_m: float) -> float | None:
    """Mainline coordinate of a position on an edge; the ramp maps to x = MP - (700 - pos)."""
    s = SECTION_BY_EDGE.get(edge_id)
    if s is not None:
        return s.x0 + lane_pos_m
    if edge_id == RAMP_EDGE:
        return MP_X - (RAMP_M - lane_pos_m)
    if edge_id == METER_EDGE:
        return MP_X - (WP_TO_MP_M - lane_pos_m)
    return None


# -- network sources ---------------------------------------------------------------------

# Solid line: emergency and authority vehicles may still cross it; our vehicles may not.
BANNED_CHANGE_CLASSES = ("emergency", "authority")


def plain_xml(metered: bool = False) -> dict[str, str]:
    """The netconvert plain-XML sources: {'nod': ..., 'edg': ..., 'con': ...}; ``metered``:
    the ramp cut at the WP by the meter's traffic light."""
    ramp_mps = RAMP_KMH / KMH_PER_MPS
    nodes = [f'    <node id="n{i}" x="{x:.2f}" y="0.00" type="priority"/>' for i, x in _nodes()]
    # The ramp starts 700 m upstream of MP, offset to the right, and runs straight into MP;
    # its length is set explicitly so that the geometry's slant does not change it.
    nodes.append(f'    <node id="ramp_start" x="{MP_X - RAMP_M:.2f}" y="-40.00" type="priority"/>')
    node_of = {x: f"n{i}" for i, x in _nodes()}
    edges = _mainline_edges(node_of)
    ramp_to, ramp_m = node_of[MP_X], RAMP_M
    if metered:
        ramp_to, ramp_m = METER_TLS, RAMP_M - WP_TO_MP_M
        _add_meter(nodes, edges, node_of[MP_X], ramp_mps)
    edges.append(
        f'    <edge id="{RAMP_EDGE}" from="ramp_start" to="{ramp_to}" numLanes="1" '
        f'speed="{ramp_mps:.4f}" length="{ramp_m:.2f}"/>'
    )

    def doc(root: str, rows: list[str]) -> str:
        return (
            f'<?xml version="1.0" encoding="UTF-8"?>\n<!-- generated by comc_sumo.site; '
            f"edit comc_sumo/site.py, not this file -->\n<{root}>\n"
            + "\n".join(rows)
            + f"\n</{root}>\n"
        )

    cons = _connections(metered)
    return {"nod": doc("nodes", nodes), "edg": doc("edges", edges), "con": doc("connections", cons)}


def _mainline_edges(node_of: dict[float, str]) -> list[str]:
    """One edge per section; the static ban on the inner lane where it applies."""
    main_mps = MAINLINE_KMH / KMH_PER_MPS
    static = {s.edge_id for s in static_ban_sections()}
    banned = " ".join(BANNED_CHANGE_CLASSES)
    edges = []
    for s in SECTIONS:
        lanes = []
        if s.edge_id in static:
            lanes.append(f'        <lane index="{s.inner_lane}" changeRight="{banned}"/>')
        body = "\n".join(lanes)
        edges.append(
            f'    <edge id="{s.edge_id}" from="{node_of[s.x0]}" to="{node_of[s.x1]}" '
            f'numLanes="{s.lanes}" speed="{main_mps:.4f}" length="{s.length_m:.2f}"'
            + (f">\n{body}\n    </edge>" if body else "/>")
        )
    return edges


def _connections(metered: bool) -> list[str]:
    """Lane by lane along the mainline, and the ramp (through the meter) onto the
    acceleration lane."""
    cons = []
    for a, b in itertools.pairwise(SECTIONS):
        # Lane by lane, the outer and inner lanes keep their roles: entering the merging area
        # they shift up by one (the acceleration lane is 0 there), leaving it they shift down
        # and the acceleration lane ends.
        offset = b.lanes - a.lanes
        for lane in range(a.lanes):
            to = lane + offset
            if to < 0:
                continue
            cons.append(
                f'    <connection from="{a.edge_id}" to="{b.edge_id}" fromLane="{lane}" '
                f'toLane="{to}"/>'
            )
    last_ramp = METER_EDGE if metered else RAMP_EDGE
    if metered:
        cons.append(
            f'    <connection from="{RAMP_EDGE}" to="{METER_EDGE}" fromLane="0" toLane="0"/>'
        )
    cons.append(
        f'    <connection from="{last_ramp}" to="{section_at(MP_X).edge_id}" fromLane="0" '
        'toLane="0"/>'
    )
    return cons


def _add_meter(nodes: list[str], edges: list[str], mp_node: str, ramp_mps: float) -> None:
    """The meter's traffic-light node at the WP, on the straight ramp, and the ramp's last
    260 m from it to MP."""
    share = (RAMP_M - WP_TO_MP_M) / RAMP_M
    nodes.append(
        f'    <node id="{METER_TLS}" x="{MP_X - WP_TO_MP_M:.2f}" y="{-40.0 * (1 - share):.2f}" '
        'type="traffic_light"/>'
    )
    edges.append(
        f'    <edge id="{METER_EDGE}" from="{METER_TLS}" to="{mp_node}" numLanes="1" '
        f'speed="{ramp_mps:.4f}" length="{WP_TO_MP_M:.2f}"/>'
    )


def _nodes() -> list[tuple[int, float]]:
    return list(enumerate(_cut_points()))


def netconvert_binary() -> Path:
    """netconvert of the pinned eclipse-sumo package (no SUMO_HOME needed)."""
    import sumo  # the eclipse-sumo package; imported here so the geometry needs no SUMO

    return Path(sumo.SUMO_HOME) / "bin" / "netconvert"


def build_network(out_dir: Path = NETWORK_DIR, *, metered: bool = False) -> Path:
    """Write the plain-XML sources and run netconvert; returns the .net.xml path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = (METERED_NET_FILE if metered else NET_FILE).name.removesuffix(".net.xml")
    files = {}
    for kind, text in plain_xml(metered).items():
        path = out_dir / f"{stem}.{kind}.xml"
        path.write_text(text, encoding="utf-8")
        files[kind] = path
    net = out_dir / f"{stem}.net.xml"
    cmd = [
        str(netconvert_binary()),
        "--node-files",
        str(files["nod"]),
        "--edge-files",
        str(files["edg"]),
        "--connection-files",
        str(files["con"]),
        "--output-file",
        str(net),
        # Straight joins of equal sections need no junction interior; without internal
        # lanes every edge keeps its exact length, so x is exact along the whole path.
        "--no-internal-links",
        "true",
        "--no-turnarounds",
        "true",
        "--offset.disable-normalization",
        "true",
        "--output.street-names",
        "false",
        # 120 km/h is 33.3333 m/s; the default 2 decimals would make it 119.988 km/h
        "--precision",
        "4",
        "--no-warnings",
        "true",
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return net


def main() -> int:
    """``python -m comc_sumo.site``: rebuild ``networks/`` with the pinned netconvert."""
    net, metered = build_network(), build_network(metered=True)
    print(f"wrote {net} ({len(SECTIONS)} mainline sections + ramp) and {metered} (the ramp "
          f"meter's variant) with {netconvert_binary()}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
