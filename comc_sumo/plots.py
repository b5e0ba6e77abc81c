"""Every figure of the project; the only module that imports matplotlib.

Figures are drawn from tidy tables (pandas DataFrames) that other modules computed or saved,
so a figure can always be redrawn from results on disk without simulating again.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed
import matplotlib.pyplot as plt
import pandas as pd


def plot_max_ramp_flow(df: pd.DataFrame, path: Path) -> Path:
    """The study's Fig. 3: maximum accommodated ramp flow against upstream volume, per rho.

    ``df`` has the columns q_m_vph_per_lane, rho, max_ramp_flow_vph.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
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
    plt.close(fig)
    return path
