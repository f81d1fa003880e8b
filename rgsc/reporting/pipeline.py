"""Run every report notebook in order (papermill), then turn each into HTML (nbconvert).

    rgsc report --profile paper              # report from the run store

Reports never train: ``rgsc run`` does (``make reproduce`` calls it first). Every notebook
gets ``train=False``; one whose runs are missing says so, and which command trains them.

Order and outputs come from ``notebooks/manifest.json``. Each notebook in ``notebooks/`` is a
jupytext pair, ``<name>.ipynb`` and ``<name>.py`` (percent format, the one reviewed); before
anything runs, :func:`validate` checks that the two have the same cells. For each notebook:

1. papermill executes it with the parameters ``profile``, ``runs_dir``, ``results_dir``,
   ``figures_dir`` and ``train`` on the kernel ``rgsc``; the executed copy goes to
   ``build/notebooks/<profile>/`` (the sources are never written);
2. every output the manifest declares for it must exist afterwards;
3. nbconvert writes ``reports/<profile>/<name>.html`` (:mod:`.notebook_html`).

Finally ``reports/<profile>/index.html`` links every report and output (:mod:`.index_page`).
:func:`validate` rejects a bad configuration (an unknown profile or notebook, a missing
kernel) with a one-line ``ValueError`` before anything runs (``rgsc report``: exit code 2).
A failing notebook stops the pipeline with :class:`NotebookFailed`, naming the notebook, the
cell and the error (exit code 1); its executed copy and HTML are still written.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rgsc.paths import NOTEBOOKS, ROOT, report_store
from rgsc.reporting.index_page import write_index
from rgsc.reporting.notebook_html import to_html
from rgsc.reporting.report_files import Dirs, Step, expected_outputs, resolve_dirs

MANIFEST = NOTEBOOKS / "manifest.json"
#: The parameters every notebook takes, with their types (checked against each notebook).
PARAMETERS: dict[str, type] = {
    "profile": str,
    "runs_dir": str,
    "results_dir": str,
    "figures_dir": str,
    "train": bool,
}


class NotebookFailed(RuntimeError):
    """A notebook raised, or did not write an output it declares."""


def load_manifest(path: str | Path = MANIFEST) -> dict[str, Any]:
    return json.loads(Path(path).read_text())


@dataclass
class Config:
    profile: str
    train: bool = False
    """Let the notebooks train what is missing (tests only; ``rgsc report`` never does)."""
    runs_dir: str = ""
    results_dir: str = ""
    figures_dir: str = ""
    reports_dir: str = ""
    executed_dir: str = ""
    kernel: str = ""
    only: list[str] = field(default_factory=list)
    log_output: bool = False


def validate(cfg: Config, manifest: dict[str, Any]) -> None:
    """Raise ``ValueError`` (one line) for anything in ``cfg`` that would fail later."""
    from rgsc.experiments.profiles import get_profile

    get_profile(cfg.profile)
    names = [nb["name"] for nb in manifest["notebooks"]]
    for o in cfg.only:
        if o not in names and not any(n.startswith(o) for n in names):
            raise ValueError(f"unknown notebook {o!r} (known: {', '.join(names)})")
    params = notebook_parameters(cfg)
    for k, t in PARAMETERS.items():
        if not isinstance(params[k], t):
            raise ValueError(f"parameter {k} must be {t.__name__}, got {params[k]!r}")
    kernel = cfg.kernel or manifest.get("kernel", "rgsc")
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        KernelSpecManager().get_kernel_spec(kernel)
    except NoSuchKernel:
        raise ValueError(
            f"no Jupyter kernel named {kernel!r}: run `make install` (it installs the kernel)"
        ) from None
    for nb in manifest["notebooks"]:
        src = ROOT / nb["path"]
        if not src.is_file():
            raise ValueError(f"notebook {nb['path']} is missing")
        # Papermill runs the .ipynb, reviews read the .py: a report from cells nobody reviewed
        # is refused. Notebooks outside notebooks/ (the tests' own) are not paired.
        if src.parent == NOTEBOOKS and (differs := unpaired_cells(src)):
            raise ValueError(
                f"notebook {nb['path']} and {src.with_suffix('.py').name} differ ({differs}): "
                "run `make sync-notebooks`"
            )
    if not cfg.train:
        _check_store_has_runs(cfg.profile, params["runs_dir"])


def unpaired_cells(notebook: str | Path) -> str:
    """Where a notebook and its jupytext text (the ``.py`` beside it) disagree, in words, or
    ``""`` when they have the same cells: type, source and tags (``parameters``, which
    papermill reads). Cell ids and outputs live only in the ``.ipynb``."""
    import jupytext
    import nbformat

    notebook = Path(notebook)
    text = notebook.with_suffix(".py")
    if not text.is_file():
        return f"no {text.name}"

    def cells(nb: Any) -> list[tuple[str, str, list[str]]]:
        return [(c.cell_type, c.source, c.metadata.get("tags", [])) for c in nb.cells]

    ipynb, py = cells(nbformat.read(notebook, as_version=4)), cells(jupytext.read(text))
    for i, (a, b) in enumerate(zip(ipynb, py, strict=False)):
        if a != b:
            what = "type" if a[0] != b[0] else "source" if a[1] != b[1] else "tags"
            return f"cell {i}: its {what}"
    if len(ipynb) != len(py):
        return f"{len(ipynb)} cells against {len(py)}"
    return ""


def notebook_parameters(cfg: Config, dirs: Dirs | None = None) -> dict[str, Any]:
    """What papermill passes to every notebook (the keys of :data:`PARAMETERS`)."""
    # Resolved here, in the caller's directory: the kernels run in notebooks/, where a
    # relative path (``RGSC_RUNS=data/runs/quick``) would name an empty store.
    src = cfg.runs_dir or os.environ.get("RGSC_RUNS", "")
    runs = str(Path(src).expanduser().resolve()) if src else ""
    return {
        "profile": cfg.profile,
        "runs_dir": runs,
        "results_dir": str(dirs.results) if dirs else cfg.results_dir,
        "figures_dir": str(dirs.figures) if dirs else cfg.figures_dir,
        "train": bool(cfg.train),
    }


def _check_store_has_runs(profile: str, runs_dir: str) -> None:
    """Without training, a store with no finished run of ``profile`` would turn every table
    into empty cells and overwrite the saved ones: refuse, in one line, before any notebook."""
    from rgsc.experiments.profiles import all_specs, budget_specs
    from rgsc.experiments.store import RunStore

    store = RunStore(runs_dir or report_store(profile))
    done = store.done_hashes()
    if not any(s.hash in done for s in all_specs(profile) + budget_specs(profile)):
        raise ValueError(
            f"no finished run of profile {profile!r} in the run store {store.root} "
            "(set RGSC_RUNS or --runs-dir, or train first)"
        )


def _local_kernel_manager() -> type:
    """A kernel manager that talks to its kernel over Unix sockets (IPC) instead of TCP on
    localhost: the kernel is on this machine anyway, and over TCP without CurveZMQ keys every
    kernel prints "running over TCP without encryption". It also shuts a finished kernel
    down without interrupting it first (see below)."""
    from jupyter_client.manager import AsyncKernelManager

    class LocalKernelManager(AsyncKernelManager):
        def __init__(self, **kwargs: Any) -> None:
            kwargs.setdefault("transport", "ipc")
            super().__init__(**kwargs)

        async def _async_interrupt_kernel(self) -> None:
            # jupyter_client's shutdown sends SIGINT before its shutdown request. Papermill
            # shuts a kernel down only after its last cell, so the interrupt has nothing to
            # stop, and a kernel it catches between two iterations logs "KeyboardInterrupt
            # caught in kernel" although the notebook succeeded. A cell that runs too long is
            # interrupted by nbclient's own timeout, not through here.
            if self.shutting_down:
                return
            await super()._async_interrupt_kernel()

    return LocalKernelManager


def _selected(cfg: Config, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    nbs = manifest["notebooks"]
    if not cfg.only:
        return list(nbs)
    return [nb for nb in nbs if any(nb["name"] == o or nb["name"].startswith(o) for o in cfg.only)]


def _describe_failure(name: str, e: BaseException) -> str:
    from papermill.exceptions import PapermillExecutionError

    if isinstance(e, PapermillExecutionError):
        first = next((ln for ln in (e.source or "").splitlines() if ln.strip()), "")
        return (
            f"notebook {name} failed in cell {e.cell_index} (execution count "
            f"{e.exec_count}): {e.ename}: {e.evalue} [cell starts: {first.strip()}]"
        )
    msg = str(e).strip().splitlines()[0] if str(e).strip() else ""
    return f"notebook {name} failed: {type(e).__name__}: {msg}"


class _QuietParameterParse:
    """Papermill reads a parameters cell line by line to warn about unknown parameters, and
    says "Unable to parse line" for any line with two ``=`` (``trained_on: str = "mass=10"``,
    valid Python). The parameters are injected all the same; the warning is noise."""

    def filter(self, record) -> bool:
        return not record.getMessage().startswith("Unable to parse line")


def run_pipeline(
    cfg: Config, *, manifest: dict[str, Any] | None = None, log=None
) -> tuple[list[Step], Dirs]:
    """Execute and convert every selected notebook; raise :class:`NotebookFailed` at the first
    failure (after writing its executed copy, its HTML and the index)."""
    import logging

    import papermill as pm

    logging.getLogger("papermill.translators").addFilter(_QuietParameterParse())
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    manifest = manifest or load_manifest()
    validate(cfg, manifest)
    dirs = resolve_dirs(
        cfg.profile,
        results=cfg.results_dir,
        figures=cfg.figures_dir,
        reports=cfg.reports_dir,
        executed=cfg.executed_dir,
    )
    for p in (dirs.results, dirs.figures, dirs.reports, dirs.executed):
        p.mkdir(parents=True, exist_ok=True)
    params = notebook_parameters(cfg, dirs)
    kernel = cfg.kernel or manifest.get("kernel", "rgsc")
    declared = expected_outputs(manifest, dirs)
    optional = expected_outputs(manifest, dirs, optional=True)
    selected = _selected(cfg, manifest)
    steps = [Step(nb["name"], nb["title"], nb["makes"]) for nb in manifest["notebooks"]]
    by_name = {s.name: s for s in steps}
    started = time.perf_counter()
    log(
        f"pipeline: profile {cfg.profile}, {len(selected)} notebook(s)"
        f"{', training what is missing' if cfg.train else ''}; "
        f"store {params['runs_dir'] or report_store(cfg.profile)}"
    )
    previous = _interrupt_on_sigterm()
    try:
        for i, nb in enumerate(selected, 1):
            step = by_name[nb["name"]]
            src = ROOT / nb["path"]
            step.executed = dirs.executed / f"{nb['name']}.ipynb"
            step.html = dirs.reports / f"{nb['name']}.html"
            log(f"[{i}/{len(selected)}] {nb['name']} ...")
            t0 = time.perf_counter()
            error: BaseException | None = None
            try:
                pm.execute_notebook(
                    str(src),
                    str(step.executed),
                    parameters=params,
                    kernel_name=kernel,
                    cwd=str(NOTEBOOKS),
                    progress_bar=False,
                    log_output=cfg.log_output,
                    kernel_manager_class=_local_kernel_manager(),
                )
            except Exception as e:  # noqa: BLE001 - reported below, with the cell
                error = e
            step.seconds = time.perf_counter() - t0
            if step.executed.exists():
                try:
                    to_html(step.executed, step.html, nb["title"])
                except Exception as e:  # noqa: BLE001
                    error = error or e
            if error is None:
                missing = [p for p in declared[nb["name"]] if not p.exists()]
                if missing:
                    shown = ", ".join(str(p) for p in missing[:5])
                    error = NotebookFailed(
                        f"did not write {len(missing)} declared output(s): {shown}"
                    )
            step.outputs = [p for p in optional[nb["name"]] if p.exists()]
            if error is not None:
                step.status = "failed"
                step.error = _describe_failure(nb["name"], error)
                log(f"    FAILED after {step.seconds:.1f} s: {step.error}")
                log(f"    executed copy: {step.executed}; report: {step.html}")
                raise NotebookFailed(step.error)
            step.status = "ok"
            log(f"    ok in {step.seconds:.1f} s -> {step.html}")
            # After every notebook: an interrupted or killed rebuild leaves a usable index.
            write_index(steps, dirs, cfg.profile, time.perf_counter() - started)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        index = write_index(steps, dirs, cfg.profile, time.perf_counter() - started)
        log(f"pipeline: index {index} ({time.perf_counter() - started:.1f} s in all)")
    return steps, dirs


def _interrupt_on_sigterm():
    """A SIGTERM (a closed terminal, a job's time limit) stops the pipeline as Ctrl-C does,
    so the index of the finished notebooks is still written. Returns the previous handler
    (None off the main thread, where signals cannot be set)."""

    def stop(signum, frame):
        raise KeyboardInterrupt

    try:
        return signal.signal(signal.SIGTERM, stop)
    except ValueError:
        return None
