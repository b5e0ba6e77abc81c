"""Where the project's data folders are: found from this file, never from the working directory.

``scenarios/`` and ``networks/`` sit beside the package in a checkout (``pip install -e .``).
"""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
SCENARIO_DIR = REPO_ROOT / "scenarios"
NETWORK_DIR = REPO_ROOT / "networks"
