"""What every report notebook shares: the profile, the run store, where outputs go, and the
label (profile + machine) that every table and figure carries.

    ctx = ReportContext.create("smoke", runs_dir="", results_dir="", figures_dir="")

Empty strings mean the defaults: :func:`rgsc.paths.report_store` for the store,
:func:`rgsc.paths.output_dirs` for outputs (``data/results/<profile>/`` and
``figures/<profile>/``; ``smoke``'s under ``build/smoke/``).
"""

from __future__ import annotations

import html
import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from rgsc.experiments.plan import all_specs, budget_specs, experiment_specs
from rgsc.experiments.profiles import get_profile
from rgsc.experiments.store import CachedRunStore, RunStore
from rgsc.files import atomic_write_bytes, atomic_write_text, gzip_bytes
from rgsc.machine import machine_label
from rgsc.paths import output_dirs, report_store


def default_profile(experiments: tuple[str, ...] | list[str] = ()) -> str:
    """``paper`` if its store holds every run of ``experiments`` (with none named: any
    finished paper run), else ``quick``: what a reader who opens a notebook should see."""
    store = RunStore(report_store("paper"))
    done = store.done_hashes()
    if experiments:
        specs = [s for name in experiments for s in experiment_specs(name, "paper")]
        if specs and all(s.hash in done for s in specs):
            return "paper"
        return "quick"
    return "paper" if done else "quick"


def runs_made(profile: str, store: RunStore) -> dict[str, Any]:
    """The finished runs of ``profile`` (experiments and budget study) in ``store``: their
    number, the first and last ``finished_utc`` and the machines with how many runs each made
    (``per_machine``), from each ``timings.json`` (records made before those fields existed
    count, but give no date or machine: how many are ``unrecorded``, and how many of those are
    the budget study's, ``unrecorded_budget``)."""
    done = store.done_hashes()
    study = budget_specs(profile)
    specs = {s.hash: s for s in [*all_specs(profile), *study]}
    budget = {s.hash for s in study}
    stamps, machines = [], Counter()
    n = unrecorded = unrecorded_budget = 0
    for h, s in specs.items():
        if h not in done:
            continue
        n += 1
        tm = store.load_json(s, "timings.json")
        if tm.get("finished_utc"):
            stamps.append(tm["finished_utc"])
        if tm.get("machine"):
            machines[tm["machine"]] += 1
        else:
            unrecorded += 1
            unrecorded_budget += h in budget
    return {
        "done": n,
        "total": len(specs),
        "first": min(stamps) if stamps else None,
        "last": max(stamps) if stamps else None,
        "per_machine": dict(sorted(machines.items())),
        "unrecorded": unrecorded,
        "unrecorded_budget": unrecorded_budget,
    }


@dataclass
class ReportContext:
    profile: str
    store: CachedRunStore
    """The run store, read through a :class:`~rgsc.experiments.store.CachedRunStore` (a plain
    :class:`RunStore` given is replaced by one of the same folder): the finished runs are
    listed once and each record file is read once for the whole report."""
    results_dir: Path
    figures_dir: Path
    runs: dict[str, Any] = field(default_factory=dict)
    """What the store's finished runs of the profile say of themselves (:func:`runs_made`):
    how many, the first and last finish times, the machines. Outputs carry this, never the
    time or machine of the rebuild, so a rebuild from the same records gives the same bytes."""

    def __post_init__(self) -> None:
        if not isinstance(self.store, CachedRunStore):
            self.store = CachedRunStore(self.store.root)

    @classmethod
    def create(
        cls,
        profile: str = "",
        runs_dir: str = "",
        results_dir: str = "",
        figures_dir: str = "",
        experiments: tuple[str, ...] | list[str] = (),
    ) -> ReportContext:
        """Validate ``profile``; resolve the store and output folders (created if missing).

        An empty ``profile`` is the best published one for ``experiments`` (a notebook's
        own): ``paper`` where its committed records hold all their runs, else ``quick``
        (:func:`default_profile`). An empty ``runs_dir`` is :func:`rgsc.paths.report_store`.
        The store is passed explicitly to everything that reads or trains (nothing here
        changes ``$RGSC_RUNS``).
        """
        profile = profile or default_profile(experiments)
        get_profile(profile)
        root = Path(runs_dir).expanduser() if runs_dir else report_store(profile)
        store = CachedRunStore(root.resolve())
        default = output_dirs(profile)
        res = Path(results_dir).expanduser() if results_dir else default["results"]
        fig = Path(figures_dir).expanduser() if figures_dir else default["figures"]
        res.mkdir(parents=True, exist_ok=True)
        fig.mkdir(parents=True, exist_ok=True)
        return cls(profile, store, res.resolve(), fig.resolve(), runs_made(profile, store))

    # -- labels ------------------------------------------------------------------------------
    @property
    def created(self) -> str:
        """The newest finished run's time (UTC), or "" where the records do not say."""
        return self.runs.get("last") or ""

    @property
    def label(self) -> str:
        """``profile paper · runs made on <machine> · newest <time>``: on every output."""
        machines = "; ".join(self.runs.get("per_machine", {}))
        if not machines:
            return f"profile {self.profile} · machine and dates of the runs not recorded"
        made = f"runs made on {machines}{self._older()}"
        return f"profile {self.profile} · {made} · newest {self.created}"

    def _older(self) -> str:
        """`` (and N earlier runs and M budget-study runs, unrecorded)``: the records that name
        no machine, the experiments' and the budget study's apart (as RESULTS.md counts them)."""
        study = self.runs.get("unrecorded_budget", 0)
        earlier = self.runs.get("unrecorded", 0) - study
        parts = [f"{earlier} earlier runs"] if earlier else []
        parts += [f"{study} budget-study runs"] if study else []
        return f" (and {' and '.join(parts)}, unrecorded)" if parts else ""

    def provenance(self, **extra: Any) -> dict[str, Any]:
        """What a saved table's ``.meta.json`` says of it: the profile and its runs (not the
        store's path: the same records, from a clone or a snapshot, give the same file)."""
        return {"profile": self.profile, "runs": self.runs, **extra}

    def __repr__(self) -> str:
        return (
            f"ReportContext({self.label}; store {self.store.root}; results {self.results_dir};"
            f" figures {self.figures_dir})"
        )

    def _repr_html_(self) -> str:
        rows = {
            "profile": self.profile,
            "this machine": machine_label(),
            "runs": self.label,
            "run store": str(self.store.root),
            "results": str(self.results_dir),
            "figures": str(self.figures_dir),
        }
        body = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
            for k, v in rows.items()
        )
        return f"<table>{body}</table>"

    # -- runs --------------------------------------------------------------------------------
    def status(self, *experiments: str) -> pd.DataFrame:
        """Finished / needed runs of each experiment in this context's store."""
        done = self.store.done_hashes()
        rows = []
        for name in experiments:
            specs = {s.hash for s in experiment_specs(name, self.profile)}
            rows.append({"experiment": name, "done": len(specs & done), "total": len(specs)})
        return pd.DataFrame(rows)

    def sweep(self, specs: list) -> Any:
        """Train what ``specs`` lack in this context's store (keeping each run's actor where
        the profile says so), then :meth:`check_sweep` the result."""
        from rgsc.experiments import run_sweep

        save = get_profile(self.profile).save_weights
        result = run_sweep(specs, store=self.store, progress=False, save_weights=save)
        self.store.refresh()  # the workers wrote the new runs through stores of their own
        self.runs = runs_made(self.profile, self.store)  # the outputs now describe these runs
        return self.check_sweep(result)

    def check_sweep(self, result: Any) -> Any:
        """Raise (naming every failed run) unless a :func:`run_sweep` result is ok."""
        print(
            f"sweep: {len(result.completed)} trained, {result.skipped} reused, "
            f"{len(result.failures)} failed, {result.total} total"
        )
        if result.interrupted:
            raise RuntimeError("the sweep was interrupted; rerun to continue")
        if result.failures:
            lines = [
                f"{f.spec.hash} ({f.spec.method}, {f.spec.train_label}): {f.error}"
                for f in result.failures
            ]
            raise RuntimeError(f"{len(result.failures)} run(s) failed: " + "; ".join(lines))
        return result

    # -- outputs -----------------------------------------------------------------------------
    def result_path(self, name: str) -> Path:
        return self.results_dir / name

    def save_table(
        self,
        frame: pd.DataFrame,
        stem: str,
        index: bool = True,
        compressed: bool = False,
        float_format: str | None = None,
        **meta: Any,
    ) -> Path:
        """Write ``<results>/<stem>.csv`` and its provenance ``<stem>.meta.json``.

        ``compressed``: write ``<stem>.csv.gz`` instead (gzip with no time stamp, so the same
        frame gives the same bytes; :func:`pandas.read_csv` reads it as it is), and remove a
        ``<stem>.csv`` left by an uncompressed save, and the other way round: a table has one
        file. ``float_format``: as :meth:`pandas.DataFrame.to_csv` (None: every digit); the
        meta file records it.
        """
        plain, packed = self.result_path(f"{stem}.csv"), self.result_path(f"{stem}.csv.gz")
        path, stale = (packed, plain) if compressed else (plain, packed)
        data = frame.to_csv(index=index, float_format=float_format).encode()
        atomic_write_bytes(path, gzip_bytes(data) if compressed else data)
        stale.unlink(missing_ok=True)
        if float_format is not None:
            meta = {"float_format": float_format, **meta}
        atomic_write_text(
            self.result_path(f"{stem}.meta.json"),
            json.dumps(self.provenance(**meta), indent=1, default=str) + "\n",
        )
        return path
