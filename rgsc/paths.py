"""Central paths. Everything that reads or writes project files gets its location here."""

from __future__ import annotations

import os
from pathlib import Path

#: The repository root (the folder holding ``pyproject.toml``).
ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "data"
PAPER_TABLES = DATA / "paper"
RESULTS = DATA / "results"
FIGURES = ROOT / "figures"
REPORTS = ROOT / "reports"
NOTEBOOKS = ROOT / "notebooks"
BENCH_RESULTS = ROOT / "benchmarks" / "results"


def runs_dir() -> Path:
    """The run store: ``$RGSC_RUNS`` if set, else ``runs/`` at the repo root."""
    return Path(os.environ.get("RGSC_RUNS", ROOT / "runs")).expanduser()
