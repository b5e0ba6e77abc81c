"""The results folder: where each run's files are and what they are called.

``<out>/<scenario>/<case label>/seed-<k>/`` holds one run; run and report both name its files
from here, so the layout is written once.
"""

from __future__ import annotations

from pathlib import Path

SUMMARY_FILE = "summary.json"
VEHICLES_FILE = "vehicles.csv"
SPEED_CELLS_FILE = "speed_cells.csv"
COLLISIONS_FILE = "collisions.csv"
CYCLES_FILE = "cycles.csv"
MEMBERS_FILE = "members.csv"
TRACE_FILE = "trace.csv"
PLANS_FILE = "plans.csv"
CONFIG_FILE = "run.sumocfg"
ROUTES_FILE = "routes.rou.xml.gz"
DETECTORS_FILE = "detectors.add.xml"
SUMO_LOG_FILE = "sumo.log"
TRIPINFO_FILE = "tripinfo.xml"
STATISTICS_FILE = "statistics.xml"
COLLISION_XML_FILE = "collisions.xml"
ERROR_FILE = "error.txt"


def run_folder(out: Path, scenario: str, case_label: str, seed: int) -> Path:
    return out / scenario / case_label / f"seed-{seed}"


def failed_folder(final: Path) -> Path:
    """Where a failed run's logs are kept: ``<folder>.failed``."""
    return final.parent / f"{final.name}.failed"


def tmp_folder(final: Path, pid: int) -> Path:
    """Where a run is built before it is renamed into place."""
    return final.parent / f".{final.name}.tmp-{pid}"


def run_folders(out: Path) -> list[Path]:
    """Every run folder under out that has a summary."""
    return sorted(p.parent for p in out.glob(f"*/*/seed-*/{SUMMARY_FILE}"))


def case_folders(out: Path, scenario: str, case_label: str) -> list[Path]:
    return sorted((out / scenario / case_label).glob("seed-*"))
