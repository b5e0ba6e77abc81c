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

import dataclasses
import itertools
import math
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from comc_sumo.errors import ScenarioError
from comc_sumo.params import DEFAULT_PARAMS, KMH_PER_MPS, LAUNCH_ACCEL_FRACTION, is_number
from comc_sumo.paths import NETWORK_DIR

SECTION_M = 100.0
BOUNDARY_EPS_M = 0.01
RAMP_EDGE = "ramp"
# The ramp-metered variant (ALINEA case only): the ramp is cut at the WP into ``ramp`` (to
# the stop line) and ``ramp_meter`` (stop line to MP), joined by a traffic-light node whose
# one link is the meter; the same storage behind the stop line as CoMC's queue.
METER_EDGE = "ramp_meter"
METER_TLS = "meter"
STUDY_NAME = "study"


def wp_rule_m(v_o_kmh: float, a_max_mps2: float = DEFAULT_PARAMS.a_max_mps2) -> float:
    """The WP's distance before MP: from rest, room to reach any v_C < v_O at the launch's
    share of a_max, rounded up to 10 m. At 120 km/h and 0.8 x 2.75 m/s^2: 252 m -> 260 m (the
    six study plans need at most 175 m, for 100 km/h)."""
    v = v_o_kmh / KMH_PER_MPS
    return math.ceil(v * v / (2 * LAUNCH_ACCEL_FRACTION * a_max_mps2) / 10.0) * 10.0


class SiteError(ScenarioError):
    """A site that cannot be simulated as given; the message says what to change."""


@dataclass(frozen=True)
class Section:
    """One mainline edge: [x0, x1) on the mainline coordinate."""

    edge_id: str
    x0: float
    x1: float
    lanes: int  # every lane of the edge: the mainline's L, one more in the merging area
    is_merge_area: bool = False  # lane 0 is the acceleration lane

    @property
    def length_m(self) -> float:
        return self.x1 - self.x0

    @property
    def outer_lane(self) -> int:
        """Index of the outer mainline lane (the acceleration lane is 0 in the merging area)."""
        return 1 if self.is_merge_area else 0

    @property
    def inner_lane(self) -> int:
        """The inner lane next to the outer one: every change into the outer lane comes from
        it, so the one-sided ban is a ban on its right changes (all L - 1 inner lanes kept
        out of the outer lane)."""
        return self.outer_lane + 1

    def lane_id(self, index: int) -> str:
        return f"{self.edge_id}_{index}"


@dataclass(frozen=True)
class Site:
    """An on-ramp site: its geometry, speed limits, WP, sections and detector positions.

    Every consumer (network build, demand, controller, metering, measurement, figures) reads
    the site from here. The defaults are the studied site (spec 4); ``d_prime_m`` and the
    speed limits are the model's (``ModelParams``), which the site embodies.
    """

    name: str = STUDY_NAME
    upstream_m: float = 2000.0
    merge_area_m: float = 240.0  # the acceleration lane beside the mainline
    downstream_m: float = 500.0
    ramp_m: float = 700.0
    lanes: int = 2  # mainline lanes L, upstream and downstream of the merging area
    # The Waiting Position (CoMC): ramp vehicles stop this far before MP, by the WP rule
    # (``wp_rule_m``): 260 m at v_O = 120 km/h (ramp position 440 m). Behind it, the 440 m of
    # ramp hold the n_max = 20 queue (20 x 5.87 m = 117 m) and the stop, with room to spare.
    wp_to_mp_m: float = wp_rule_m(DEFAULT_PARAMS.v_o_kmh)
    d_prime_m: float = DEFAULT_PARAMS.d_prime_m  # MP to EM (spec Table 2)
    mainline_kmh: float = DEFAULT_PARAMS.v_o_kmh  # speed limit = the plan's v_O
    ramp_kmh: float = DEFAULT_PARAMS.v_r_kmh  # ramp speed limit = the ramp arrival speed v_r
    # The static one-sided ban (both cases): no inner -> outer change from this far upstream
    # of MP to EM, i.e. "in and near the merging area" (spec 4); it lets vehicles about to
    # reach the merging area settle in their lanes before ramp vehicles arrive.
    static_ban_lead_m: float = 200.0
    # Measurement points (spec 4): 100 m after the start of the entry links, 100 m before the
    # end; the adaptive plan's count loops; the speed contour's first cell.
    entry_offset_m: float = 100.0
    exit_offset_m: float = 100.0
    control_x: float = 500.0
    control_ramp_pos_m: float = 20.0
    cell_from_x: float = 500.0
    # A site found in a user's network (comc_sumo.discover): its ramp edge, its mainline
    # edges (split into sections) and the derived network they are in; empty for the
    # project's own straight sites, which are built from the lengths above.
    ramp_edge: str = RAMP_EDGE
    given_sections: tuple[Section, ...] = ()
    net_file: Path | None = None
    source_digest: str = ""  # the user's network, hints and derivation, for the identity
    note: str = ""  # where a found site's search stopped short, for the errors that follow

    # -- points on the mainline coordinate -------------------------------------------------
    @cached_property
    def mp_x(self) -> float:
        """The merging point: start of the merging area."""
        return self.upstream_m

    @cached_property
    def merge_end_x(self) -> float:
        """End of the acceleration lane."""
        return self.upstream_m + self.merge_area_m

    @cached_property
    def em_x(self) -> float:
        """End of merging: MP + d'."""
        return self.mp_x + self.d_prime_m

    @cached_property
    def end_x(self) -> float:
        return self.upstream_m + self.merge_area_m + self.downstream_m

    @cached_property
    def static_ban_start_x(self) -> float:
        return self.mp_x - self.static_ban_lead_m

    @cached_property
    def main_entry_x(self) -> float:
        return self.entry_offset_m

    @cached_property
    def ramp_entry_pos_m(self) -> float:
        return self.entry_offset_m

    @cached_property
    def exit_x(self) -> float:
        return self.end_x - self.exit_offset_m

    @cached_property
    def wp_pos_m(self) -> float:
        """The WP as a position on the ramp edge."""
        return self.ramp_m - self.wp_to_mp_m

    @cached_property
    def wp_x(self) -> float:
        return self.mp_x - self.wp_to_mp_m

    # -- sections and routes ---------------------------------------------------------------
    @cached_property
    def sections(self) -> tuple[Section, ...]:
        """The mainline edges from x = 0 to the network end, in driving order."""
        if self.given_sections:
            return self.given_sections
        merge = (self.mp_x, self.merge_end_x)
        return tuple(
            Section(
                edge_id=f"main_{math.floor(x0):04d}",
                x0=x0,
                x1=x1,
                lanes=self.lanes + (merge[0] <= x0 < merge[1]),
                is_merge_area=merge[0] <= x0 < merge[1],
            )
            for x0, x1 in itertools.pairwise(self.cut_points())
        )

    def cut_points(self) -> list[float]:
        """Section boundaries: every multiple of 100 m, and MP, the lane's end, EM, the end."""
        if self.given_sections:
            return [s.x0 for s in self.given_sections] + [self.given_sections[-1].x1]
        end = self.end_x
        xs = {x * SECTION_M for x in range(int(end // SECTION_M) + 1)}
        xs |= {0.0, self.mp_x, self.merge_end_x, self.em_x, end}
        return sorted(x for x in xs if 0.0 <= x <= end)

    @property
    def ramp_lane(self) -> str:
        return f"{self.ramp_edge}_0"

    @cached_property
    def control_loops(self) -> tuple[str, ...]:
        """The controller's count loops: every mainline lane at ``control_x``, then the ramp."""
        return (*(f"ctl_up_{lane}" for lane in range(self.lanes)), "ctl_ramp")

    @cached_property
    def section_by_edge(self) -> dict[str, Section]:
        return {s.edge_id: s for s in self.sections}

    @property
    def mainline_route(self) -> tuple[str, ...]:
        return tuple(s.edge_id for s in self.sections)

    @property
    def ramp_route(self) -> tuple[str, ...]:
        return (self.ramp_edge, *(s.edge_id for s in self.sections if s.x0 >= self.mp_x))

    @property
    def metered_ramp_route(self) -> tuple[str, ...]:
        return (self.ramp_edge, METER_EDGE, *self.ramp_route[1:])

    def section_at(self, x: float) -> Section:
        """The mainline section that contains x (x = end_x belongs to the last one)."""
        for s in self.sections:
            if s.x0 <= x < s.x1:
                return s
        if x == self.end_x:
            return self.sections[-1]
        raise ValueError(f"x = {x} m is outside the mainline (0..{self.end_x} m)")

    def sections_overlapping(self, x0: float, x1: float) -> tuple[Section, ...]:
        """Sections that share more than a point with [x0, x1]: the rounded-out segment (a
        boundary within a centimetre of x0 or x1 counts as at it: sections cut by netconvert
        in a user's network end within millimetres of the point asked for)."""
        return tuple(
            s for s in self.sections if s.x1 > x0 + BOUNDARY_EPS_M and s.x0 < x1 - BOUNDARY_EPS_M
        )

    def static_ban_sections(self) -> tuple[Section, ...]:
        """Sections whose inner lane may never change right (towards the outer lane)."""
        return self.sections_overlapping(self.static_ban_start_x, self.em_x)

    def mainline_x(self, edge_id: str, lane_pos_m: float) -> float | None:
        """Mainline coordinate of a position on an edge; the ramp maps to x = MP - (ramp
        length - pos), so the WP is at MP - wp_to_mp_m."""
        s = self.section_by_edge.get(edge_id)
        if s is not None:
            return s.x0 + lane_pos_m
        if edge_id == self.ramp_edge:
            return self.mp_x - (self.ramp_m - lane_pos_m)
        if edge_id == METER_EDGE:
            return self.mp_x - (self.wp_to_mp_m - lane_pos_m)
        return None

    # -- the network -------------------------------------------------------------------------
    @property
    def is_study(self) -> bool:
        """The studied site's geometry, whose networks are shipped in ``networks/``."""
        return dataclasses.replace(self, name=STUDY_NAME) == STUDY

    def shipped_net(self, metered: bool = False) -> Path | None:
        """The site's network file when it exists before a run: the study's in ``networks/``,
        or the derived network of a site found in a user's network; None: built per run."""
        if self.net_file is not None:
            return None if metered else self.net_file
        if not self.is_study:
            return None
        return NETWORK_DIR / ("site_metered.net.xml" if metered else "site.net.xml")

    def identity(self) -> dict:
        """What defines the site for a run's identity: its fields, with a derived network
        by its content (not by where it is cached)."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        del fields["note"]  # words for errors, not the site
        if self.net_file is not None:  # not where it is cached, but what it was made from
            fields["net_file"] = self.source_digest
        return fields

    def describe(self) -> dict[str, float | str]:
        """The site's defining figures, for a run's summary and the report."""
        return {k: getattr(self, k) for k in _DESCRIBED}


# A scenario's [site] table: the geometry of a straight on-ramp like the study's
SITE_KEYS = ("name", "upstream_m", "merge_area_m", "downstream_m", "ramp_m", "wp_to_mp_m", "lanes")
LANES = (2, 3, 4)
_DESCRIBED = (*SITE_KEYS, "mainline_kmh", "ramp_kmh", "ramp_edge")
MIN_MERGE_AREA_M = 50.0
MAX_LENGTH_M = 20000.0


def site_from_table(table: Mapping[str, Any], where: str) -> Site:
    """The site of a scenario's ``[site]`` table (absent keys: the study's values), checked
    for what the geometry alone decides; :func:`check_holds` checks it against the plan."""
    unknown = sorted(set(table) - set(SITE_KEYS))
    if unknown:
        raise SiteError(f"{where}: [site] has no key {unknown[0]!r}; known: {', '.join(SITE_KEYS)}")
    values = dict(table)
    name = values.pop("name", "custom")
    lanes = values.pop("lanes", 2)
    if type(lanes) is not int or lanes not in LANES:
        raise SiteError(
            f"{where}: site.lanes = {lanes!r}: give a mainline of {LANES[0]} to {LANES[-1]} lanes"
        )
    name = site_name(name, where)
    for key, v in values.items():
        if not (is_number(v) and 0 < v <= MAX_LENGTH_M):
            raise SiteError(f"{where}: site.{key} = {v!r} must be metres in (0, {MAX_LENGTH_M:g}]")
    site = Site(name=name, lanes=lanes, **{k: float(v) for k, v in values.items()})
    check_geometry(site, where)
    return site


def site_name(value: object, where: str) -> str:
    """A [site] table's name: a non-empty string, without surrounding blanks."""
    if not isinstance(value, str) or not value.strip():
        raise SiteError(f"{where}: site.name = {value!r} must be a non-empty string")
    return value.strip()


def check_geometry(site: Site, where: str) -> None:
    """What the geometry alone must allow: the measurement upstream, room to merge, EM
    before the exit loop, the WP on the ramp."""
    need_up = site.cell_from_x + SECTION_M  # the entry and control loops and a first cell
    if site.upstream_m < need_up:
        raise SiteError(
            f"{where}: {_given(site, 'upstream_m')} is too short: the measurement "
            f"needs {need_up:g} m upstream of MP (loops at {site.main_entry_x:g} and "
            f"{site.control_x:g} m); give more"
        )
    if site.merge_area_m < MIN_MERGE_AREA_M:
        raise SiteError(
            f"{where}: {_given(site, 'merge_area_m')}: an acceleration lane shorter "
            f"than {MIN_MERGE_AREA_M:g} m leaves no room to merge"
        )
    if site.em_x > site.exit_x:
        need = site.d_prime_m - site.merge_area_m + site.exit_offset_m
        raise SiteError(
            f"{where}: {_given(site, 'downstream_m')} ends before EM (d' = "
            f"{site.d_prime_m:g} m after MP) and the exit loop {site.exit_offset_m:g} m before "
            f"the end: give at least {need:g} m"
        )
    if site.wp_to_mp_m >= site.ramp_m:
        raise SiteError(
            f"{where}: {_given(site, 'wp_to_mp_m')} puts the WP before the ramp's "
            f"start (ramp {site.ramp_m:g} m){site.note}"
        )


_FOUND_AS = {  # how a found site's figure is named: the user sets the network, not the key
    "upstream_m": "the network's mainline upstream of MP",
    "merge_area_m": "the network's acceleration lane",
    "downstream_m": "the network's mainline downstream of the merging area",
    "wp_to_mp_m": "the WP's distance before MP",
}


def _given(site: Site, key: str) -> str:
    """``site.key = value`` for a site of lengths; the network's figure for a found site."""
    value = getattr(site, key)
    if site.net_file is None:
        return f"site.{key} = {value:g}"
    return f"{_FOUND_AS[key]} ({value:.0f} m)"


def check_holds(
    site: Site, d_m: float, v_c_kmh: float, a_launch_mps2: float, queue_m: float, stop_m: float
) -> None:
    """The site holds the plan: the WP's run-up reaches v_C, the ramp behind it holds n_max
    and the stopping distance, and the mainline upstream of MP holds the control segment d."""
    run_up_m = (v_c_kmh / KMH_PER_MPS) ** 2 / (2 * a_launch_mps2)
    if site.wp_to_mp_m < run_up_m:
        raise SiteError(
            f"site {site.name!r}: WP {site.wp_to_mp_m:g} m before MP is too short to reach "
            f"v_C = {v_c_kmh:.1f} km/h at {a_launch_mps2:.2f} m/s^2: it needs {run_up_m:.0f} m"
        )
    behind_m = queue_m + stop_m
    if site.wp_pos_m < behind_m:
        raise SiteError(
            f"site {site.name!r}: ramp {site.ramp_m:g} m: the WP needs {site.wp_to_mp_m:g} m "
            f"plus {queue_m:.0f} m of queue and {stop_m:.0f} m to stop behind it; give a ramp "
            f"of at least {math.ceil(site.wp_to_mp_m + behind_m):.0f} m{site.note}"
        )
    if d_m + site.main_entry_x > site.mp_x:
        raise SiteError(
            f"site {site.name!r}: the mainline upstream of MP ({site.upstream_m:g} m) is "
            f"shorter than the plan's d = {d_m:.0f} m plus the {site.main_entry_x:g} m entry: "
            f"it needs {math.ceil(d_m + site.main_entry_x):.0f} m{site.note}"
        )


STUDY = Site()


# -- network sources ---------------------------------------------------------------------

# Solid line: emergency and authority vehicles may still cross it; our vehicles may not.
BANNED_CHANGE_CLASSES = ("emergency", "authority")


def plain_xml(site: Site, metered: bool = False) -> dict[str, str]:
    """The netconvert plain-XML sources: {'nod': ..., 'edg': ..., 'con': ...}; ``metered``:
    the ramp cut at the WP by the meter's traffic light."""
    ramp_mps = site.ramp_kmh / KMH_PER_MPS
    points = list(enumerate(site.cut_points()))
    nodes = [f'    <node id="n{i}" x="{x:.2f}" y="0.00" type="priority"/>' for i, x in points]
    # The ramp starts its length upstream of MP, offset to the right, and runs straight into
    # MP; its length is set explicitly so that the geometry's slant does not change it.
    nodes.append(
        f'    <node id="ramp_start" x="{site.mp_x - site.ramp_m:.2f}" y="-40.00" type="priority"/>'
    )
    node_of = {x: f"n{i}" for i, x in points}
    edges = _mainline_edges(site, node_of)
    ramp_to, ramp_m = node_of[site.mp_x], site.ramp_m
    if metered:
        ramp_to, ramp_m = METER_TLS, site.wp_pos_m
        _add_meter(site, nodes, edges, node_of[site.mp_x], ramp_mps)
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

    cons = _connections(site, metered)
    return {"nod": doc("nodes", nodes), "edg": doc("edges", edges), "con": doc("connections", cons)}


def _mainline_edges(site: Site, node_of: dict[float, str]) -> list[str]:
    """One edge per section; the static ban on the inner lane where it applies."""
    main_mps = site.mainline_kmh / KMH_PER_MPS
    static = {s.edge_id for s in site.static_ban_sections()}
    banned = " ".join(BANNED_CHANGE_CLASSES)
    edges = []
    for s in site.sections:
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


def _connections(site: Site, metered: bool) -> list[str]:
    """Lane by lane along the mainline, and the ramp (through the meter) onto the
    acceleration lane."""
    cons = []
    for a, b in itertools.pairwise(site.sections):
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
        f'    <connection from="{last_ramp}" to="{site.section_at(site.mp_x).edge_id}" '
        'fromLane="0" toLane="0"/>'
    )
    return cons


def _add_meter(
    site: Site, nodes: list[str], edges: list[str], mp_node: str, ramp_mps: float
) -> None:
    """The meter's traffic-light node at the WP, on the straight ramp, and the ramp's last
    stretch from it to MP."""
    share = site.wp_pos_m / site.ramp_m
    nodes.append(
        f'    <node id="{METER_TLS}" x="{site.wp_x:.2f}" y="{-40.0 * (1 - share):.2f}" '
        'type="traffic_light"/>'
    )
    edges.append(
        f'    <edge id="{METER_EDGE}" from="{METER_TLS}" to="{mp_node}" numLanes="1" '
        f'speed="{ramp_mps:.4f}" length="{site.wp_to_mp_m:.2f}"/>'
    )


def netconvert_binary() -> Path:
    """netconvert of the pinned eclipse-sumo package (no SUMO_HOME needed)."""
    import sumo  # the eclipse-sumo package; imported here so the geometry needs no SUMO

    return Path(sumo.SUMO_HOME) / "bin" / "netconvert"


def build_network(
    site: Site, out_dir: Path = NETWORK_DIR, *, metered: bool = False, stem: str | None = None
) -> Path:
    """Write the plain-XML sources and run netconvert; returns the .net.xml path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = stem or ("site_metered" if metered else "site")
    files = {}
    for kind, text in plain_xml(site, metered).items():
        path = out_dir / f"{stem}.{kind}.xml"
        path.write_text(text, encoding="utf-8")
        files[kind] = path
    net = out_dir / f"{stem}.net.xml"
    netconvert(
        [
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
        ]
    )
    return net


def netconvert(args: Sequence[str]) -> None:
    """Run the pinned netconvert (warnings off); a failure is one line with its first error."""
    cmd = [str(netconvert_binary()), *args, "--no-warnings", "true"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        first = next((x for x in lines if x.startswith("Error")), lines[-1] if lines else "")
        raise SiteError(f"netconvert could not build the network: {first or 'no message'}")


def site_lines(site: Site, d_m: float | None = None) -> list[str]:
    """What ``python -m comc_sumo.site --scenario X`` prints: the site as the project uses it.
    ``d_m``: the plan's cooperative distance, for SC and the control segment."""
    merge = [x for x in site.sections if x.is_merge_area]
    lines = [
        f"site {site.name!r}: mainline {site.lanes} lanes, {site.mainline_kmh:g} km/h; ramp "
        f"1 lane, {site.ramp_kmh:g} km/h",
        f"  upstream {site.upstream_m:g} m | merging area (acceleration lane) "
        f"{site.merge_area_m:g} m | downstream {site.downstream_m:g} m | ramp {site.ramp_m:g} m",
        f"  MP x = {site.mp_x:g} m, end of the acceleration lane x = {site.merge_end_x:g} m, "
        f"EM x = {site.em_x:g} m (MP + d'), network end x = {site.end_x:g} m",
        f"  WP {site.wp_to_mp_m:g} m before MP (ramp position {site.wp_pos_m:g} m, x = "
        f"{site.wp_x:g} m): {site.wp_pos_m:g} m of ramp behind it",
        f"  {len(site.sections)} mainline sections of at most {SECTION_M:g} m "
        f"({len(merge)} in the merging area, {merge[0].lanes} lanes there)",
        f"  static one-sided ban x = {site.static_ban_start_x:g} .. {site.em_x:g} m",
    ]
    if d_m is not None:
        sc = site.mp_x - d_m
        lines.append(f"  plan: SC x = {sc:.0f} m (d = {d_m:.0f} m): the ban spans SC .. EM")
    if site.net_file is not None:
        lines.append(
            f"  found in your network: ramp edge {site.ramp_edge!r}, mainline "
            f"{site.sections[0].edge_id!r} .. {site.sections[-1].edge_id!r}; derived network "
            f"{site.net_file}"
        )
    lines += [
        f"  detectors: entry x = {site.main_entry_x:g} m and ramp {site.ramp_entry_pos_m:g} m, "
        f"exit x = {site.exit_x:g} m, control counts x = {site.control_x:g} m and ramp "
        f"{site.control_ramp_pos_m:g} m, speed cells from x = {site.cell_from_x:g} m",
    ]
    return lines


def site_marks(site: Site, d_m: float | None = None) -> dict[str, float]:
    """Named points on the mainline coordinate for the site's drawing."""
    marks = {
        "WP": site.wp_x,
        "MP": site.mp_x,
        "end of acc. lane": site.merge_end_x,
        "EM": site.em_x,
        "entry": site.main_entry_x,
        "exit": site.exit_x,
    }
    if d_m is not None:
        marks["SC"] = site.mp_x - d_m
    return marks


def drawing(site: Site, net_file: Path, marks_x: dict[str, float]) -> dict:
    """What the site's figure draws, in the network's own coordinates: every lane's shape
    (the ramp's apart), the named points and the section starts, each placed on its lane
    (the WP on the ramp, the rest on the outer mainline lane)."""
    import sumolib  # only the drawing needs it
    from sumolib.geomhelper import polyLength, positionAtShapeOffset

    net = sumolib.net.readNet(str(net_file))

    def at(lane, pos_m: float) -> tuple[float, float]:
        shape = lane.getShape()
        return positionAtShapeOffset(shape, pos_m * polyLength(shape) / lane.getLength())

    def on_main(x: float) -> tuple[float, float]:
        sec = site.section_at(x)
        return at(net.getEdge(sec.edge_id).getLane(sec.outer_lane), x - sec.x0)

    ramp = net.getEdge(site.ramp_edge).getLane(0)
    points = {k: at(ramp, site.wp_pos_m) if k == "WP" else on_main(x) for k, x in marks_x.items()}
    lanes = [(ln.getID(), list(ln.getShape())) for e in net.getEdges() for ln in e.getLanes()]
    return {
        "lanes": lanes,
        "ramp_lanes": {site.ramp_lane},
        "marks": points,
        "sections": [on_main(s.x0) for s in site.sections],
    }


def build_parser():
    from comc_sumo.cli import OneLineParser
    from comc_sumo.layout import DEFAULT_OUT

    p = OneLineParser(
        prog="python -m comc_sumo.site",
        description="Print the site a scenario runs on and draw its network with the points "
        "marked (--scenario), or rebuild the shipped networks/ of the study's site (--rebuild).",
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--scenario", help="a scenario name or .toml file")
    what.add_argument(
        "--rebuild", action="store_true", help="rewrite networks/ with the pinned netconvert"
    )
    p.add_argument(
        "--png", type=Path, help=f"the drawing (default {DEFAULT_OUT}/site_<scenario>.png)"
    )
    return p


def _png_path(png: Path | None) -> Path | None:
    """A --png that names a PNG file (not a folder, not another format)."""
    from comc_sumo.cli import UsageError

    if png is not None and (png.is_dir() or png.suffix.lower() != ".png"):
        raise UsageError(f"--png {png}: give the path of a .png file")
    return png


def _show(scenario_name: str, png: Path | None) -> int:
    import tempfile

    from comc_sumo.layout import DEFAULT_OUT
    from comc_sumo.plan import Plan
    from comc_sumo.plots import plot_site
    from comc_sumo.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    where, plan = scenario.site, scenario.plan()
    d_m = plan.d_m if isinstance(plan, Plan) else None
    print("\n".join(site_lines(where, d_m)))
    png = png or DEFAULT_OUT / f"site_{scenario.name}.png"
    with tempfile.TemporaryDirectory() as tmp:
        net = where.shipped_net() or build_network(where, Path(tmp))
        drawn = drawing(where, net, site_marks(where, d_m))
    title = f"{scenario.name}: site {where.name!r}"
    print(f"wrote {plot_site(drawn, title, png)}")
    return 0


def main(argv=None) -> int:
    """``python -m comc_sumo.site``: rebuild ``networks/`` with the pinned netconvert; with
    ``--scenario``, show the site a scenario runs on."""
    from comc_sumo.cli import UsageError, run_main

    def _main(args_in) -> int:
        args = build_parser().parse_args(args_in)
        if args.scenario:
            return _show(args.scenario, _png_path(args.png))
        if args.png is not None:
            raise UsageError("--png draws a scenario's site: give --scenario too")
        net, metered = build_network(STUDY), build_network(STUDY, metered=True)
        print(f"wrote {net} ({len(STUDY.sections)} mainline sections + ramp) and {metered} "
              f"(the ramp meter's variant) with {netconvert_binary()}")  # fmt: skip
        return 0

    return run_main("python -m comc_sumo.site", _main, argv)


if __name__ == "__main__":
    raise SystemExit(main())
