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
BUILD = ROOT / "build"
BENCH_RESULTS = ROOT / "benchmarks" / "results"
#: The profiles whose tables and figures the repository keeps. Any other profile's (``smoke``'s:
#: a test of the pipeline, retrained from scratch each time) are build outputs.
PUBLISHED_PROFILES = ("quick", "paper")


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


def output_dirs(profile: str) -> dict[str, Path]:
    """Where a profile's reports go unless told otherwise: ``results`` (CSV), ``figures`` (PNG
    and SVG), ``reports`` (HTML) and ``executed`` (the executed notebooks).

    A published profile's results and figures are ``data/results/<profile>/`` and
    ``figures/<profile>/``, committed; another's go under ``build/<profile>/``, with the
    executed notebooks (``build/notebooks/<profile>/``) and the HTML (``reports/<profile>/``).
    """
    if profile in PUBLISHED_PROFILES:
        results, figures = RESULTS / profile, FIGURES / profile
    else:
        results, figures = BUILD / profile / "results", BUILD / profile / "figures"
    return {
        "results": results,
        "figures": figures,
        "reports": REPORTS / profile,
        "executed": BUILD / "notebooks" / profile,
    }


def results_page_path(profile: str, results_dir: str | os.PathLike) -> Path:
    """Where a profile's RESULTS.md goes beside the CSVs of ``results_dir``: the root
    ``RESULTS.md`` for paper's default outputs, else ``<results_dir>/RESULTS.md``."""
    if (
        profile == "paper"
        and Path(results_dir).resolve() == output_dirs("paper")["results"].resolve()
    ):
        return ROOT / "RESULTS.md"
    return Path(results_dir) / "RESULTS.md"


def cache_dir() -> Path:
    """Results computed from code alone, reused across notebook kernels (the reference
    controllers' ceilings, a no-preference bandit's curricula: :mod:`rgsc.reporting.build_cache`):
    ``$RGSC_CACHE`` if set, else ``build/cache``. Never committed; each entry's name holds a
    fingerprint of the code and machine that made it."""
    return Path(os.environ.get("RGSC_CACHE", BUILD / "cache")).expanduser()


def extensions_dir() -> Path:
    """Compiled C++ extensions (:mod:`rgsc.agents.native`): ``$RGSC_EXT_DIR`` if set, else
    ``$XDG_CACHE_HOME/rgsc/extensions`` (``~/.cache/rgsc/extensions``)."""
    if os.environ.get("RGSC_EXT_DIR"):
        return Path(os.environ["RGSC_EXT_DIR"]).expanduser()
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(cache).expanduser() / "rgsc" / "extensions"


def relative_link(path: Path, folder: Path) -> str:
    """``path`` as a link from a page in ``folder``: relative, with forward slashes."""
    return Path(os.path.relpath(path, folder)).as_posix()
