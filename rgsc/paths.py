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


def committed_runs(profile: str) -> Path:
    """Where a profile's records are committed: ``data/runs/<profile>`` (quick, paper)."""
    return DATA / "runs" / profile


def report_store(profile: str) -> Path:
    """The store reports read by default: ``$RGSC_RUNS`` if set, else the profile's committed
    records where they exist, else ``runs/``. So a notebook opened in JupyterLab, or
    ``make figures``, shows what the repository holds."""
    if os.environ.get("RGSC_RUNS"):
        return runs_dir()
    committed = committed_runs(profile)
    return committed if committed.is_dir() else runs_dir()


def extensions_dir() -> Path:
    """Compiled C++ extensions (:mod:`rgsc.agents.native`): ``$RGSC_EXT_DIR`` if set, else
    ``$XDG_CACHE_HOME/rgsc/extensions`` (``~/.cache/rgsc/extensions``)."""
    if os.environ.get("RGSC_EXT_DIR"):
        return Path(os.environ["RGSC_EXT_DIR"]).expanduser()
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(cache).expanduser() / "rgsc" / "extensions"
