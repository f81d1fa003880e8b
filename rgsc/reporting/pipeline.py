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
3. nbconvert writes ``reports/<profile>/<name>.html``.

Finally ``reports/<profile>/index.html`` links every report and output. :func:`validate`
rejects a bad configuration (an unknown profile or notebook, a missing kernel) with a
one-line ``ValueError`` before anything runs (``rgsc report``: exit code 2). A failing
notebook stops the pipeline with :class:`NotebookFailed`, naming the notebook, the cell and
the error (exit code 1); its executed copy and HTML are still written.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import os
import re
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rgsc.paths import NOTEBOOKS, ROOT, output_dirs, report_store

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
class Dirs:
    results: Path
    figures: Path
    reports: Path
    executed: Path

    def fmt(self, template: str) -> Path:
        return Path(
            template.format(
                results=self.results,
                figures=self.figures,
                reports=self.reports,
                executed=self.executed,
            )
        )


def resolve_dirs(
    profile: str,
    *,
    results: str | Path | None = None,
    figures: str | Path | None = None,
    reports: str | Path | None = None,
    executed: str | Path | None = None,
) -> Dirs:
    """The output folders: the given ones, else the profile's (:func:`rgsc.paths.output_dirs`)."""
    d = output_dirs(profile)

    def pick(given, key):
        return (Path(given).expanduser() if given else d[key]).resolve()

    return Dirs(
        pick(results, "results"),
        pick(figures, "figures"),
        pick(reports, "reports"),
        pick(executed, "executed"),
    )


def expected_outputs(
    manifest: dict[str, Any], dirs: Dirs, *, optional: bool = False
) -> dict[str, list[Path]]:
    """Per notebook, the files it declares (its optional ones too when ``optional``)."""
    out = {}
    for nb in manifest["notebooks"]:
        items = list(nb["outputs"]) + (list(nb.get("optional_outputs", [])) if optional else [])
        out[nb["name"]] = [dirs.fmt(t) for t in items]
    return out


@dataclass
class Step:
    name: str
    title: str
    makes: list[str]
    status: str = "not run"
    seconds: float = float("nan")
    error: str = ""
    html: Path | None = None
    executed: Path | None = None
    outputs: list[Path] = field(default_factory=list)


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


def _shown_value(name: str, value: Any) -> str:
    """A parameter as the report shows it: paths inside the repository relative to it."""
    if isinstance(value, str) and value.startswith(str(ROOT)):
        value = os.path.relpath(value, ROOT)
    return f"{name} = {value!r}"


def _for_reading(nb: Any, title: str) -> Any:
    """The executed notebook as a report shows it: papermill's injected cell folded into the
    parameters cell (which then says what this report ran with, not the defaults), and
    every image given alternative text."""
    injected = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    params = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    if injected and params:
        ran = {}
        for line in injected[0].source.splitlines():
            name, sep, value = line.partition(" = ")
            if sep and name.isidentifier():
                try:
                    ran[name] = json.loads(value.replace("True", "true").replace("False", "false"))
                except ValueError:
                    ran[name] = value
        lines = [_shown_value(k, v) for k, v in ran.items()]
        params[0].source = "# the parameters this report ran with\n" + "\n".join(lines)
        nb.cells = [c for c in nb.cells if c is not injected[0]]
    n = 0
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "image/png" in data and "text/html" not in data:
                # nbconvert's lab template writes no alt text for a PNG output; as HTML
                # (which it prefers to the PNG) the image carries one.
                n += 1
                png = "".join(data["image/png"]).replace("\n", "")
                alt = html.escape(f"{title}: figure {n}", quote=True)
                data["text/html"] = (
                    f'<img src="data:image/png;base64,{png}" alt="{alt}" style="max-width:100%">'
                )
    return nb


def _to_html(executed: Path, target: Path, title: str = "") -> Path:
    import nbformat
    from nbconvert import HTMLExporter

    nb = _for_reading(nbformat.read(executed, as_version=4), title or executed.stem)
    body, _ = HTMLExporter().from_notebook_node(nb)
    # Every report links back to the landing page beside it.
    back = '<p style="margin:1em 2em"><a href="index.html">← all reports and RESULTS</a></p>'
    body = re.sub(r"(<body[^>]*>)", lambda m: m.group(1) + back, body, count=1)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(body, encoding="utf-8")
    return target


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
                    _to_html(step.executed, step.html, nb["title"])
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
            write_index(steps, dirs, cfg, time.perf_counter() - started)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        index = write_index(steps, dirs, cfg, time.perf_counter() - started)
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


def _shown(path: Path) -> str:
    """A folder as the index names it: relative to the repository where it is inside it."""
    path = Path(path)
    return _rel(path, ROOT) if path.is_relative_to(ROOT) else str(path)


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


def _publish(path: Path, dirs: Dirs) -> Path:
    """A copy of an output inside the reports folder (``files/<its folder>/<name>``), so that
    ``reports/<profile>/`` can be moved or served on its own; returns the copy."""
    path = Path(path).resolve()
    if path.is_relative_to(dirs.reports):  # a report beside the index: linked as it is
        return path
    for kind, root in (("results", dirs.results), ("figures", dirs.figures)):
        if path.is_relative_to(root):
            copy = dirs.reports / "files" / kind / path.relative_to(root)
            break
    else:
        copy = dirs.reports / "files" / "other" / path.name
    if path.is_file():
        copy.parent.mkdir(parents=True, exist_ok=True)
        if not copy.exists() or copy.stat().st_mtime < path.stat().st_mtime:
            shutil.copy2(path, copy)
    return copy


def _published_page(html_text: str, dirs: Dirs) -> str:
    """The landing page's links and images re-pointed to copies inside the reports folder."""

    def repoint(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"[a-z]+:|#|/", target) or not target.startswith(".."):
            return m.group(0)
        source = (dirs.reports / html.unescape(target)).resolve()
        if not source.is_file():
            return m.group(0)
        return f'{m.group(1)}"{html.escape(_rel(_publish(source, dirs), dirs.reports))}"'

    return re.sub(r'((?:src|href)=)"([^"]+)"', repoint, html_text)


def write_index(steps: list[Step], dirs: Dirs, cfg: Config, seconds: float) -> Path:
    """``reports/<profile>/index.html``: a landing page. First the profile's RESULTS.md, in
    its order (the claims summary figure, what reproduces, the claims, the tables beside the
    paper's, the physics check, …, provenance), where the summary notebook wrote one; then
    every notebook's report, status, time and outputs."""
    from rgsc.machine import machine_label
    from rgsc.reporting.results_page import as_html, page_path

    now = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    rows = []
    for i, s in enumerate(steps, 1):
        link = (
            f"<a href='{html.escape(_rel(s.html, dirs.reports))}'>{html.escape(s.name)}</a>"
            if s.html and s.html.exists()
            else html.escape(s.name)
        )
        colour = {"ok": "#d8f0d8", "failed": "#f6d5d5"}.get(s.status, "#eee")
        outs = " ".join(
            f"<a href='{html.escape(_rel(_publish(p, dirs), dirs.reports))}'>"
            f"{html.escape(p.name)}</a>"
            for p in s.outputs
        )
        secs = f"{s.seconds:.1f}" if s.seconds == s.seconds else ""
        rows.append(
            f"<tr><td>{i}</td><td>{link}</td><td>{html.escape(s.title)}</td>"
            f"<td>{html.escape(', '.join(s.makes))}</td>"
            f"<td style='background:{colour}'>{html.escape(s.status)}</td><td>{secs}</td>"
            f"<td style='font-size:80%'>{outs}</td></tr>"
            + (
                f"<tr><td></td><td colspan='6' style='color:#a00'>{html.escape(s.error)}</td></tr>"
                if s.error
                else ""
            )
        )
    results = page_path(cfg.profile, dirs.results)
    landing = (
        _published_page(as_html(results, dirs.reports), dirs)
        if results.is_file()
        else ("<p>No RESULTS.md yet: the summary notebook (09) writes it.</p>")
    )
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>rgsc reports — profile {html.escape(cfg.profile)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:80em}} table{{border-collapse:collapse;
display:block;overflow-x:auto;max-width:100%}}
td,th{{padding:.3em .6em;border-bottom:1px solid #ddd;vertical-align:top;text-align:left}}
img{{max-width:100%}} .results h1{{font-size:1.6em}}
</style></head><body>
<p><a href="#notebooks">the notebooks' reports</a> · profile <b>{html.escape(cfg.profile)}</b></p>
<div class="results">{landing}</div>
<h1 id="notebooks">The notebooks' reports</h1>
<p>profile <b>{html.escape(cfg.profile)}</b> · rebuilt on {html.escape(machine_label())} · {now} ·
{seconds:.1f} s</p>
<p>results: {html.escape(_shown(dirs.results))}<br>figures: {html.escape(_shown(dirs.figures))}<br>
executed notebooks: {html.escape(_shown(dirs.executed))} (copies of the outputs shown here are
in <code>files/</code> beside this page)</p>
<table><tr><th>#</th><th>report</th><th>what</th><th>makes</th><th>status</th><th>seconds</th>
<th>outputs</th></tr>
{"".join(rows)}
</table></body></html>
"""
    path = dirs.reports / "index.html"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path
