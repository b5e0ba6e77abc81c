"""Every figure of the project; the only module that imports matplotlib.

Figures are drawn from tidy tables (pandas DataFrames) that other modules computed or saved,
so a figure can always be redrawn from results on disk without simulating again.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib import rcParams
from matplotlib.figure import Figure

from comc_sumo.sim.simulator import Role
from comc_sumo.site.geometry import Site

# Figures are built as Figure objects (files only, no screen): pyplot and its backend
# machinery are never imported, which keeps a run's report cheap.


def _figure(nrows: int = 1, ncols: int = 1, **kwargs):
    """A figure and its axes, as ``plt.subplots`` gives them."""
    subplot_kw = {k: kwargs.pop(k) for k in ("squeeze", "sharex", "sharey") if k in kwargs}
    fig = Figure(**kwargs)
    return fig, fig.subplots(nrows, ncols, **subplot_kw)


def plot_max_ramp_flow(df: pd.DataFrame, path: Path) -> Path:
    """The study's Fig. 3: maximum accommodated ramp flow against upstream volume, per rho.

    ``df`` has the columns q_m_vph_per_lane, rho, max_ramp_flow_vph.
    """
    fig, ax = _figure(figsize=(6.4, 4.4), dpi=120)
    for rho, group in df.groupby("rho"):
        ax.plot(group["q_m_vph_per_lane"], group["max_ramp_flow_vph"], label=f"rho = {rho:g}")
    ax.set_xlabel("upstream mainline volume q_m [veh/h/lane]")
    ax.set_ylabel("maximum accommodated ramp flow [veh/h]")
    ax.set_title("CoMC: maximum accommodated ramp flow")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


# drawn in this order, the platoon and F on top
ROLE_STYLE = {
    Role.FOLLOWER: dict(color="0.6", lw=0.8, label="F's followers"),
    Role.LEADER: dict(color="black", lw=1.6, label="leader of F (L)"),
    Role.PLATOON: dict(color="tab:blue", lw=1.4, label="platoon (ramp, then outer lane)"),
    Role.FACILITATING: dict(color="tab:red", lw=2.2, label="facilitating vehicle (F)"),
}


def plot_time_space(
    trace: pd.DataFrame,
    cycle: pd.Series,
    marks_m: dict[str, float],
    title: str,
    path: Path,
) -> Path:
    """Time-space diagram of one cycle on the mainline coordinate.

    ``trace`` has columns time_s, id, role, x_m (ramp positions mapped onto the mainline
    coordinate, so the platoon is drawn where it will merge); ``marks_m`` names positions
    drawn as horizontal lines (SC, d*, WP, MP, EM); ``cycle`` is the row of the cycle log.
    """
    fig, ax = _figure(figsize=(8.0, 5.6), dpi=120)
    seen = set()
    for role in ROLE_STYLE:
        for _, g in trace[trace["role"] == role.value].groupby("id"):
            style = dict(ROLE_STYLE[role])
            if role in seen:
                style.pop("label")
            seen.add(role)
            ax.plot(g["time_s"], g["x_m"], **style)
    _mark_positions(ax, marks_m)
    for name, t in (("request", cycle["t_request_s"]), ("release", cycle["t_release_s"])):
        if pd.notna(t):
            ax.axvline(t, color="0.7", lw=0.8, ls=":")
            ax.annotate(
                name,
                (t, 0.01),
                xycoords=("data", "axes fraction"),
                rotation=90,
                fontsize=8,
                va="bottom",
                ha="right",
            )
    lo = min(marks_m.values()) - 150.0
    ax.set_ylim(lo, max(marks_m.values()) + 100.0)
    t0, t1 = cycle["t_request_s"] - 5.0, cycle["t_end_s"] + 20.0
    ax.set_xlim(t0, t1)
    return _finish_time_space(fig, ax, title, path)


def _mark_positions(ax, marks_m: dict[str, float]) -> None:
    """Named positions of the mainline coordinate as dashed lines, MP in green."""
    for name, x in marks_m.items():
        ax.axhline(x, color="tab:green" if name.startswith("MP") else "0.4", lw=0.8, ls="--")
        ax.annotate(
            name,
            (1.0, x),
            xycoords=("axes fraction", "data"),
            xytext=(4, 0),
            textcoords="offset points",
            va="center",
            fontsize=8,
        )


def _finish_time_space(fig, ax, title: str, path: Path) -> Path:
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position along the mainline x [m]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.25)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout(rect=(0, 0, 0.93, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


ROAD_STYLE = {  # FIFO merging's two roads
    "main": dict(color="0.45", lw=0.9, label="outer lane"),
    "ramp": dict(color="tab:orange", lw=1.3, label="ramp (then outer lane)"),
}


def plot_fifo_stretch(
    trace: pd.DataFrame, marks_m: dict[str, float], mp_x: float, title: str, path: Path
) -> Path:
    """Time-space diagram of a FIFO merging stretch: every controlled vehicle from the control
    zone's start through the merging zone, its assigned time at MP a dot on the MP line.

    ``trace`` has columns time_s, id, road, x_m (ramp positions on the mainline coordinate),
    t_assigned_s; ``marks_m`` names positions drawn as lines (the zones, MP)."""
    fig, ax = _figure(figsize=(8.0, 5.6), dpi=120)
    seen = set()
    for (road, _), g in trace.groupby(["road", "id"]):
        style = dict(ROAD_STYLE[road])
        if road in seen:
            style.pop("label")
        seen.add(road)
        ax.plot(g["time_s"], g["x_m"], **style)
    slots = trace.drop_duplicates("id")
    ax.scatter(slots["t_assigned_s"], [mp_x] * len(slots), s=12, color="tab:green", zorder=3,
               label="assigned time at MP")  # fmt: skip
    _mark_positions(ax, marks_m)
    ax.set_xlim(trace["time_s"].min(), trace["time_s"].max())
    ax.set_ylim(min(marks_m.values()) - 50.0, max(marks_m.values()) + 50.0)
    return _finish_time_space(fig, ax, title, path)


def plot_speed_contours(
    panels: dict[tuple[str, str], pd.DataFrame], sites: dict[tuple[str, str], Site], path: Path
) -> Path:
    """The study's Fig. 6: mean speed in 5-min x 100-m cells, base and CoMC side by side.

    ``panels`` maps (scenario, case) to cells with columns time_from_s, x_from_m, speed_kmh,
    ``sites`` to the site of its runs. One colour scale for all panels; the merging area is
    marked by dashed lines.
    """
    scenarios = sorted({s for s, _ in panels})
    cases = sorted({c for _, c in panels})
    fig, axes = _figure(
        len(scenarios),
        len(cases),
        figsize=(4.2 * len(cases), 2.5 * len(scenarios) + 0.6),
        dpi=110,
        squeeze=False,
        sharex=True,
        sharey=True,
        layout="constrained",
    )
    image = None
    for i, sc in enumerate(scenarios):
        for j, case in enumerate(cases):
            ax = axes[i][j]
            cells = panels.get((sc, case))
            if cells is None:
                ax.set_visible(False)
                continue
            grid = cells.pivot(index="x_from_m", columns="time_from_s", values="speed_kmh")
            t = [*grid.columns, grid.columns[-1] + 300.0]
            where = sites[(sc, case)]
            x = [*grid.index, where.end_x]  # the last cell ends at the network end
            image = ax.pcolormesh(
                [v / 60.0 for v in t], x, grid.values, cmap="RdYlGn", vmin=0, vmax=120
            )
            for xm in (where.mp_x, where.merge_end_x):
                ax.axhline(xm, color="k", lw=0.7, ls="--")
            ax.set_title(f"{sc} {case}", fontsize=9)
            if j == 0:
                ax.set_ylabel("x [m]")
            if i == len(scenarios) - 1:
                ax.set_xlabel("time [min]")
    if image is not None:
        cbar = fig.colorbar(image, ax=axes, shrink=0.9)
        cbar.set_label("mean speed [km/h]")
    fig.suptitle("Mean speed, all lanes, all seeds (dashed: merging area)", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_delay_changes(table: pd.DataFrame, path: Path, case: str, base_case: str) -> Path:
    """The study's Fig. 5: change of mean delay, ``case`` vs ``base_case``, per path and
    scenario, with the study's change beside ours. ``table`` is report.study_table's output."""
    comc = table[table["case"] == case].set_index("scenario")
    base = table[table["case"] == base_case].set_index("scenario")
    scenarios = [s for s in comc.index if s in base.index]
    paths = [("mainline", "tab:blue"), ("ramp", "tab:orange"), ("all", "tab:green")]
    fig, ax = _figure(figsize=(8.0, 4.4), dpi=120)
    width = 0.13
    for k, (p, color) in enumerate(paths):
        m = f"{p}_delay_s"
        ours = [comc.loc[s, m] - base.loc[s, m] for s in scenarios]
        study = [comc.loc[s, f"study_{m}"] - base.loc[s, f"study_{m}"] for s in scenarios]
        xs = [i + (2 * k - 2.5) * width for i in range(len(scenarios))]
        ax.bar(xs, ours, width, color=color, label=f"{p} (SUMO, ours)")
        ax.bar(
            [x + width for x in xs],
            study,
            width,
            color=color,
            alpha=0.35,
            hatch="//",
            label=f"{p} (study, VISSIM)",
        )
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(range(len(scenarios)), scenarios)
    ax.set_ylabel(f"mean delay, {case} minus {base_case} [s]")
    ax.set_title(f"Change of delay with {case}, per path (below 0: {case} better)", fontsize=10)
    ax.legend(fontsize=7, ncol=3)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_delay_vs_penetration(table: pd.DataFrame, path: Path) -> Path:
    """Mean delay of every vehicle, base and CoMC, and its change, against CAV penetration.

    ``table`` is report.sweep_table's output. Per scenario family: the base (dashed, the same
    for every rho) and one CoMC line per planned rho; a rho run at one penetration only is
    a lone marker.
    """
    fig, (ax_abs, ax_pct) = _figure(1, 2, figsize=(10.0, 4.2), dpi=120)
    colors = rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (family, rows) in enumerate(table.groupby("scenario_family")):
        color = colors[i % len(colors)]
        base = rows.drop_duplicates("cav_penetration").sort_values("cav_penetration")
        x = base["cav_penetration"]
        ax_abs.plot(x, base["base_all_delay_s"], "--s", color=color, label=f"{family} base")
        for j, (rho, part) in enumerate(rows.groupby("rho_planned")):
            part = part.sort_values("cav_penetration")
            style = "-o" if len(part) > 1 else ("^", "v", "D", "x")[j % 4]
            label = f"{family} CoMC, rho {rho:g} in the plan"
            x = part["cav_penetration"]
            ax_abs.plot(x, part["comc_all_delay_s"], style, color=color, ms=6, label=label)
            ax_pct.plot(x, part["all_delay_s_change_pct"], style, color=color, ms=6)
    ax_abs.set_ylabel("mean delay, all vehicles [s]")
    ax_pct.set_ylabel("change of mean delay, CoMC vs base [%]")
    ax_pct.axhline(0, color="k", lw=0.8)
    for ax in (ax_abs, ax_pct):
        ax.set_xlabel("CAV penetration (the rest are human-driven)")
        ax.invert_xaxis()
        ax.grid(True, alpha=0.3)
    ax_abs.legend(fontsize=7)
    fig.suptitle("CoMC in mixed traffic (mean over seeds)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_degradation(table: pd.DataFrame, path: Path) -> Path:
    """Merge success and the change of all-vehicle delay against base, over each fault's level.

    ``table`` is degradation.degradation_table's output; every fault kind has a column of its
    own, with the fault-free runs at level 0 in each, one line per scenario and CoMC case.
    """
    kinds = [k for k in ("delay", "loss", "noncompliant") if k in set(table["fault_kind"])]
    fig, axes = _figure(
        2, max(len(kinds), 1), figsize=(4.0 * max(len(kinds), 1), 6.4), dpi=120, squeeze=False
    )
    units = {
        "delay": "command delay [s]",
        "loss": "message loss",
        "noncompliant": "non-compliant share",
    }
    for (family, case), rows in table.groupby(["scenario_family", "case"]):
        clean = rows[rows["fault_kind"] == "none"]
        for j, kind in enumerate(kinds):
            part = pd.concat([clean, rows[rows["fault_kind"] == kind]]).sort_values("fault_level")
            label = f"{family} {case}"
            axes[0][j].plot(
                part["fault_level"], 100 * part["merge_success_rate"], "-o", label=label
            )
            axes[1][j].plot(part["fault_level"], part["all_delay_s_change_pct"], "-o", label=label)
    for j, kind in enumerate(kinds):
        axes[0][j].set_ylabel("platoon vehicles merged in the gap [%]")
        axes[1][j].set_ylabel("all-vehicle delay vs base [%]")
        axes[1][j].axhline(0, color="k", lw=0.8)
        for ax in (axes[0][j], axes[1][j]):
            ax.set_xlabel(units[kind])
            ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle("CoMC under communication faults (mean over seeds)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_demand_grid(
    table: pd.DataFrame,
    marks: dict[str, tuple[float, float]],
    base_case: str,
    title: str,
    path: Path,
) -> Path:
    """The demand grid: the base's all-vehicle delay (s), so that its breakdown shows, and one
    map per other case of the change against base (%), with named demands (the study's six)
    marked. ``table`` is ``grid.grid_table``'s."""
    import numpy as np
    from matplotlib.colors import LogNorm, TwoSlopeNorm

    cases = [base_case, *(c for c in table["case"].unique() if c != base_case)]
    q_ms = sorted(table["q_m_vph_per_lane"].unique())
    q_rs = sorted(table["q_r_vph"].unique())
    fig, axes = _figure(
        1, len(cases), squeeze=False, figsize=(4.2 * len(cases), 3.8), layout="constrained"
    )
    change = TwoSlopeNorm(vmin=-100.0, vcenter=0.0, vmax=100.0)
    delays = table.loc[table["case"] == base_case, "all_delay_s"].clip(lower=0.1)
    delay = LogNorm(vmin=0.5, vmax=max(10.0, float(delays.max()) if len(delays) else 10.0))
    for ax, case in zip(axes[0], cases, strict=True):
        is_base = case == base_case
        column, fmt = ("all_delay_s", "{:.1f}") if is_base else ("change_pct", "{:+.0f}")
        cell = table[table["case"] == case].set_index(["q_r_vph", "q_m_vph_per_lane"])
        z = np.full((len(q_rs), len(q_ms)), np.nan)
        for i, q_r in enumerate(q_rs):
            for j, q_m in enumerate(q_ms):
                if (q_r, q_m) in cell.index:
                    z[i, j] = cell.loc[(q_r, q_m), column]
                    # white on the colour map's dark half
                    dark = delay(z[i, j]) < 0.5 if is_base else abs(z[i, j]) > 60.0
                    ax.text(j, i - 0.15, fmt.format(z[i, j]), ha="center", va="center",
                            fontsize=7, color="white" if dark else "black")  # fmt: skip
        im = ax.imshow(
            np.clip(z, 0.1, None) if is_base else z,
            origin="lower",
            cmap="viridis" if is_base else "RdBu_r",
            norm=delay if is_base else change,
            aspect="auto",
        )
        fig.colorbar(im, ax=ax, shrink=0.8)
        for name, (q_m, q_r) in marks.items():
            if q_m in q_ms and q_r in q_rs:
                ax.text(q_ms.index(q_m), q_rs.index(q_r) + 0.25, name, ha="center",
                        fontsize=7, weight="bold")  # fmt: skip
        ax.set_xticks(range(len(q_ms)), [f"{v:g}" for v in q_ms], fontsize=7)
        ax.set_yticks(range(len(q_rs)), [f"{v:g}" for v in q_rs], fontsize=7)
        ax.set_xlabel("q_m [veh/h/lane]")
        ax.set_ylabel("q_r [veh/h]")
        what = "all-vehicle delay [s]" if is_base else "all-vehicle delay vs base [%]"
        ax.set_title(f"{case}: {what}", fontsize=9)
    fig.suptitle(title, fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path


def plot_meter(log: pd.DataFrame, title: str, path: Path) -> Path:
    """ALINEA over one run: occupancy downstream against its target, and the release rate."""
    fig, (ax_o, ax_r) = _figure(2, 1, sharex=True, figsize=(7.0, 5.0), dpi=120)
    t_min = log["time_s"] / 60.0
    ax_o.plot(t_min, log["occupancy_pct"], lw=1, label="occupancy downstream")
    ax_o.plot(t_min, log["o_target_pct"], "k--", lw=1, label="o_target")
    ax_o.set_ylabel("occupancy [%]")
    ax_o.legend(fontsize=8)
    ax_r.step(t_min, log["rate_vph"], where="post", lw=1, color="tab:orange", label="rate r(k)")
    flushed = log[log["flushed"].astype(bool)]
    if not flushed.empty:
        ax_r.plot(flushed["time_s"] / 60.0, flushed["rate_vph"], "rx", label="queue flush")
    ax_r.set_ylabel("release rate [veh/h]")
    ax_r.set_xlabel("time [min]")
    ax_r.legend(fontsize=8)
    for ax in (ax_o, ax_r):
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"ALINEA: {title}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_site(drawn: dict, title: str, path: Path) -> Path:
    """The network of a site, lane by lane (the ramp in orange), with its named points and
    its section starts, in the network's own coordinates (``site.drawing``). A long, flat
    site is drawn with its height stretched; a compact one at true scale."""
    fig, ax = _figure(figsize=(11.0, 4.0), dpi=110)
    for lane_id, shape in drawn["lanes"]:
        xs, ys = zip(*shape, strict=True)
        ramp = lane_id in drawn["ramp_lanes"]
        ax.plot(xs, ys, color="tab:orange" if ramp else "0.35", lw=1.2)
    sx, sy = zip(*drawn["sections"], strict=True)
    ax.plot(sx, sy, "|", color="tab:blue", ms=7, label="section starts")
    for k, (name, (x, y)) in enumerate(sorted(drawn["marks"].items(), key=lambda kv: kv[1])):
        ax.plot([x], [y], "o", color="tab:green" if name in ("MP", "EM") else "tab:red", ms=4)
        ax.annotate(
            name, (x, y), xytext=(3, 8 + 9 * (k % 2)), textcoords="offset points", fontsize=7
        )
    width = max(sx) - min(sx)
    height = max(y for _, shape in drawn["lanes"] for _, y in shape) - min(
        y for _, shape in drawn["lanes"] for _, y in shape
    )
    if height > width / 8:
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (network coordinates)")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def plot_cycle_sketch(path: Path) -> Path:
    """A schematic of one CoMC cycle on the study's site (not to scale): the platoon waiting
    at the WP, F slowing from SC, the gap opening ahead of it, the inner lane's one-sided ban
    over the control segment, and the merging area with its acceleration lane."""
    fig, ax = _figure(figsize=(9.0, 2.6), dpi=110)
    lane = 1.0
    # the mainline (inner, outer), the acceleration lane over the merging area, the ramp
    for y in (0.0, lane, 2 * lane):
        ax.plot([0, 100], [y, y], color="0.3", lw=1.0)
    ax.plot([55, 75], [-lane, -lane], color="0.3", lw=1.0)
    ax.plot([75, 78], [-lane, 0.0], color="0.3", lw=1.0)
    ax.plot([30, 55], [-2.2 * lane, 0.0], color="tab:orange", lw=1.2)
    ax.plot([30, 55], [-3.2 * lane, -lane], color="tab:orange", lw=1.2)
    ax.axvspan(55, 75, color="tab:green", alpha=0.08)
    ax.fill_between([22, 87], 1.05 * lane, 1.95 * lane, color="tab:orange", alpha=0.15)
    ax.annotate("inner lane: no changes into the outer lane (the ban, SC .. EM)",
                (24, 1.5 * lane), fontsize=7, va="center")  # fmt: skip
    car = dict(marker="s", ms=7, ls="none")
    ax.plot([10, 15, 42, 47], [0.5] * 4, color="0.5", **car)  # mainline traffic, outer lane
    ax.plot([22], [0.5], color="tab:red", **car)  # F, slowing from SC
    ax.plot([34, 37, 40], [-2.35, -2.08, -1.82], color="tab:blue", **car)  # queued at the WP
    ax.annotate("", (40, 0.5), (24, 0.5), arrowprops=dict(arrowstyle="<->", color="tab:red"))
    ax.annotate("the gap F opens", (28, 0.75), fontsize=7, color="tab:red")
    ax.annotate("F (slows to v_C at SC)", (14, -0.35), fontsize=7, color="tab:red")
    ax.annotate("platoon of n at the WP (ramp)", (33, -3.5), fontsize=7, color="tab:blue")
    ax.annotate("merging area: acceleration lane", (56, -1.5), fontsize=7, color="tab:green")
    for x, name in ((22, "SC"), (55, "MP"), (87, "EM")):
        ax.axvline(x, color="0.5", lw=0.8, ls=":")
        ax.annotate(name, (x, 2.15 * lane), fontsize=8, ha="center")
    ax.annotate("d", (38.5, 2.5 * lane), fontsize=8, ha="center")
    ax.annotate("", (55, 2.4 * lane), (22, 2.4 * lane), arrowprops=dict(arrowstyle="<->"))
    ax.set_xlim(0, 100)
    ax.set_ylim(-3.8 * lane, 2.9 * lane)
    ax.axis("off")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
