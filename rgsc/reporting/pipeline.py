"""Run the report notebooks (papermill), then turn each into HTML (nbconvert).

    rgsc report --profile paper              # report from the run store
    rgsc report --profile paper --jobs 1     # one notebook after another

Reports never train: ``rgsc run`` does (``make reproduce`` calls it first). Every notebook
gets ``train=False``; one whose runs are missing says so, and which command trains them.

The notebooks and their outputs come from ``notebooks/manifest.json``. Each notebook in
``notebooks/`` is a jupytext pair, ``<name>.ipynb`` and ``<name>.py`` (percent format, the one
reviewed); before anything runs, :func:`validate` checks that the two have the same cells.
Up to ``jobs`` notebooks run at once, each on a kernel of its own (:mod:`.kernels`); one
starts once the notebooks in its ``after`` list, whose outputs it reads, have finished
(:mod:`.schedule`). For each notebook:

1. papermill executes it with the parameters ``profile``, ``runs_dir``, ``results_dir``,
   ``figures_dir`` and ``train`` on the kernel ``rgsc`` in ``notebooks/``; the executed copy
   goes to ``build/notebooks/<profile>/`` (the sources are never written);
2. nbconvert writes ``reports/<profile>/<name>.html`` (:mod:`.notebook_html`);
3. every output the manifest declares for it must exist.

Finally ``reports/<profile>/index.html`` links every report and output, in the manifest's
order (:mod:`.index_page`). :func:`validate` rejects a bad configuration (an unknown profile
or notebook, a missing kernel, a bad ``jobs`` or ``after``) with a one-line ``ValueError``
before anything runs (``rgsc report``: exit code 2). A failing notebook stops the pipeline
with :class:`NotebookFailed`, naming the notebook, the cell and the error (exit code 1): no
other notebook starts, those running finish, and its executed copy and HTML are written.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rgsc.checks import check_int
from rgsc.files import atomic_write_text
from rgsc.paths import NOTEBOOKS, ROOT, report_store
from rgsc.reporting.index_page import write_index
from rgsc.reporting.kernels import Kernels
from rgsc.reporting.notebook_html import to_html
from rgsc.reporting.report_files import Dirs, Step, expected_outputs, resolve_dirs
from rgsc.reporting.schedule import check_order, critical_order, run_scheduled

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


def default_jobs() -> int:
    """How many notebooks run at once unless told: the CPU cores this process may use, at
    most 4 (a notebook is mostly its kernel, one single-threaded process; each kernel holds
    its own copy of the libraries and the records it reads, so more would mostly cost
    memory)."""
    return min(4, len(os.sched_getaffinity(0)))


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
    jobs: int = field(default_factory=default_jobs)
    """Notebooks run at once (:func:`default_jobs`); 1: one after another. With ``train``,
    one at a time: a notebook reads runs that another one trains."""


def validate(cfg: Config, manifest: dict[str, Any]) -> None:
    """Raise ``ValueError`` (one line) for anything in ``cfg`` that would fail later."""
    from rgsc.experiments.profiles import get_profile

    get_profile(cfg.profile)
    check_int("jobs", cfg.jobs, at_least=1)
    check_order(manifest["notebooks"])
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
    from rgsc.experiments.plan import all_specs, budget_specs
    from rgsc.experiments.store import RunStore

    store = RunStore(runs_dir or report_store(profile))
    done = store.done_hashes()
    if not any(s.hash in done for s in all_specs(profile) + budget_specs(profile)):
        raise ValueError(
            f"no finished run of profile {profile!r} in the run store {store.root} "
            "(set RGSC_RUNS or --runs-dir, or train first)"
        )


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
    """Execute and convert every selected notebook, up to ``cfg.jobs`` at once; after a
    failure start no other, let those running finish, then raise :class:`NotebookFailed`
    (the failed notebook's executed copy and HTML, and the index, are written)."""
    import logging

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
    kernels = Kernels()
    rebuild = _Rebuild(cfg, manifest, dirs, kernels, log)
    log(
        f"pipeline: profile {cfg.profile}, {len(rebuild.names)} notebook(s), "
        f"{rebuild.jobs} at a time{', training what is missing' if cfg.train else ''}; "
        f"store {rebuild.params['runs_dir'] or report_store(cfg.profile)}"
    )
    previous = _interrupt_on_sigterm()
    try:
        run_scheduled(
            critical_order(rebuild.names, rebuild.after, rebuild.last_seconds()),
            rebuild.after,
            rebuild.execute,
            rebuild.finish,
            jobs=rebuild.jobs,
            started=rebuild.start,
        )
        if rebuild.failed:
            left = [s for s in rebuild.steps if s.name in rebuild.names and s.status == "not run"]
            if left:
                log(f"pipeline: {len(left)} notebook(s) not started after the failure")
            raise NotebookFailed(rebuild.failed[0].error)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        kernels.close()  # an interrupted rebuild's kernels, still running
        rebuild.save_seconds()
        index = rebuild.write_index()
        log(f"pipeline: index {index} ({rebuild.seconds():.1f} s in all)")
    return rebuild.steps, dirs


class _Rebuild:
    """One rebuild: every notebook's :class:`Step` (in the manifest's order, as the index
    lists them), and what happens to a selected one as it starts (:meth:`start`), runs
    (:meth:`execute`, papermill, in a thread of its own) and ends (:meth:`finish`)."""

    def __init__(
        self,
        cfg: Config,
        manifest: dict[str, Any],
        dirs: Dirs,
        kernels: Kernels,
        log: Callable[[str], None],
    ) -> None:
        self.cfg, self.dirs, self.kernels, self.log = cfg, dirs, kernels, log
        self.began = time.perf_counter()
        self.notebooks = {nb["name"]: nb for nb in manifest["notebooks"]}
        self.steps = [Step(nb["name"], nb["title"], nb["makes"]) for nb in manifest["notebooks"]]
        self.names = [nb["name"] for nb in _selected(cfg, manifest)]
        self.after = {n: self.notebooks[n].get("after", []) for n in self.names}
        # Notebooks that train read the runs that others train: one at a time.
        self.jobs = 1 if cfg.train else cfg.jobs
        self.params = notebook_parameters(cfg, dirs)
        self.kernel = cfg.kernel or manifest.get("kernel", "rgsc")
        self.declared = expected_outputs(manifest, dirs)
        self.optional = expected_outputs(manifest, dirs, optional=True)
        self.failed: list[Step] = []
        self._step = {s.name: s for s in self.steps}
        self._count = itertools.count(1)

    def seconds(self) -> float:
        return time.perf_counter() - self.began

    @property
    def _seconds_file(self) -> Path:
        return self.dirs.executed / "seconds.json"

    def last_seconds(self) -> dict[str, float]:
        """Each notebook's seconds in the last rebuild that ran it ok (none on a fresh clone),
        from which :func:`critical_order` starts the longest chains first."""
        try:
            seen = json.loads(self._seconds_file.read_text())
        except (OSError, ValueError):
            return {}
        return seen if isinstance(seen, dict) else {}

    def save_seconds(self) -> None:
        """Record the seconds of the notebooks that ran ok, beside the executed notebooks."""
        seen = self.last_seconds()
        seen.update({s.name: round(s.seconds, 1) for s in self.steps if s.status == "ok"})
        atomic_write_text(self._seconds_file, json.dumps(seen, indent=1, sort_keys=True) + "\n")

    def write_index(self) -> Path:
        return write_index(self.steps, self.dirs, self.cfg.profile, self.seconds())

    def start(self, name: str) -> None:
        step = self._step[name]
        step.executed = self.dirs.executed / f"{name}.ipynb"
        step.html = self.dirs.reports / f"{name}.html"
        self.log(f"[{next(self._count)}/{len(self.names)}] {name} ...")

    def execute(self, name: str) -> None:
        import papermill as pm

        step = self._step[name]
        t0 = time.perf_counter()
        try:
            pm.execute_notebook(
                str(ROOT / self.notebooks[name]["path"]),
                str(step.executed),
                parameters=self.params,
                kernel_name=self.kernel,
                # The kernel runs in notebooks/, as nbclient's resources say: papermill's own
                # cwd would change the folder of this whole process, under the other threads.
                resources={"metadata": {"path": str(NOTEBOOKS)}},
                progress_bar=False,
                log_output=self.cfg.log_output,
                kernel_manager_class=self.kernels.manager(name),
            )
        finally:
            step.seconds = time.perf_counter() - t0

    def finish(self, name: str, error: BaseException | None) -> bool:
        step = self._step[name]
        if step.executed.exists():
            try:
                to_html(step.executed, step.html, step.title)
            except Exception as e:  # noqa: BLE001 - reported below
                error = error or e
        if error is None:
            missing = [p for p in self.declared[name] if not p.exists()]
            if missing:
                shown = ", ".join(str(p) for p in missing[:5])
                error = NotebookFailed(f"did not write {len(missing)} declared output(s): {shown}")
        step.outputs = [p for p in self.optional[name] if p.exists()]
        if error is None:
            step.status = "ok"
            self.log(f"    {name} ok in {step.seconds:.1f} s -> {step.html}")
        else:
            step.status = "failed"
            step.error = _describe_failure(name, error)
            self.failed.append(step)
            self.log(f"    {name} FAILED after {step.seconds:.1f} s: {step.error}")
            self.log(f"    executed copy: {step.executed}; report: {step.html}")
        # After every notebook: an interrupted or killed rebuild leaves a usable index.
        self.write_index()
        return error is None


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
