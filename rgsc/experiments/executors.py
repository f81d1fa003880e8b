"""Run many specs: a local process pool by default, a Ray cluster on request.

* ``local`` (default): ``workers`` processes (default: the core count), each with one torch
  thread (faster than fewer processes with more threads: ``docs/decisions.md``).
* ``ray``: ``RGSC_EXECUTOR=ray``; ``RGSC_RAY_ADDRESS`` joins an existing cluster, otherwise
  a local Ray instance starts. One CPU per run.

Both call :func:`rgsc.experiments.runner.execute`, whose results depend only on the spec, so
both executors give identical records.

A tqdm bar counts runs done out of the total, with an ETA. A run that raises does not stop
the sweep: failures are collected with their spec and traceback and returned. A worker
killed by the OS (e.g. out of memory) is retried once in a fresh pool, then reported as
failed. Ctrl-C cancels what is queued, stops the workers, and
keeps every finished run (each is marked done only after all its files are written).

Two sweeps on one store share the work: a run that another sweep is training is passed
over, not waited for, and only once every other run has been tried does the sweep wait for
those claims (then it skips each such run, finished by the other sweep, or trains it if the
other sweep stopped before its end).
"""

from __future__ import annotations

import atexit
import json
import multiprocessing as mp
import os
import sys
import traceback
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from tqdm.auto import tqdm

from rgsc.checks import check_choice
from rgsc.experiments.spec import RunSpec
from rgsc.experiments.store import RunStore

EXECUTORS = ("local", "ray")

#: Exit code of a worker that, importing the caller's main module, reached :func:`run_sweep`.
_REENTERED = 86
UNGUARDED_MAIN = (
    "run_sweep ran again in a worker while it imported your script (workers are spawned, "
    "and import the main module): put the code that calls run_sweep under `if __name__ == "
    '"__main__":`'
)


@dataclass
class Failure:
    spec: RunSpec
    error: str
    traceback: str


@dataclass
class SweepResult:
    total: int
    skipped: int = 0
    completed: list[str] = field(default_factory=list)
    failures: list[Failure] = field(default_factory=list)
    interrupted: bool = False

    @property
    def ok(self) -> bool:
        return not self.failures and not self.interrupted


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    # A spawned worker would end with a full interpreter shutdown, slow with torch loaded,
    # and the sweep waits for it (``pool.shutdown(wait=True)``; docs/decisions.md). By then
    # every result has been sent and every run's files are written and renamed (the pool
    # exits workers only after their last task), so nothing is lost; atexit handlers
    # registered before this one (logging's, a coverage tool's) are skipped.
    atexit.register(_exit_now)


def _exit_now() -> None:
    """Leave the worker process at once (its first atexit handler to run)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _run_one(
    spec_json: dict[str, Any], store_root: str, save_weights: bool, wait: bool = True
) -> tuple:
    """Worker entry point. Returns ("ok", hash, timings), ("skipped", hash, timings),
    ("busy", hash) when ``wait`` is False and another process holds the run's claim, or
    ("failed", hash, error, tb)."""
    from rgsc.experiments.runner import execute

    spec = RunSpec.from_json_dict(spec_json)
    try:
        store = RunStore(store_root)
        timings = execute(spec, store, save_weights=save_weights, wait=wait)
        if timings is None:
            return ("busy", spec.hash)
        # "skipped": another sweep finished this run while we waited for its claim.
        return ("skipped" if timings.get("skipped") else "ok", spec.hash, timings)
    except Exception as e:  # noqa: BLE001 - a run's failure must not stop the sweep
        return ("failed", spec.hash, f"{type(e).__name__}: {e}", traceback.format_exc())


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def run_sweep(
    specs: list[RunSpec],
    store: RunStore | None = None,
    *,
    executor: str | None = None,
    workers: int | None = None,
    save_weights: bool = False,
    progress: bool = True,
    desc: str = "runs",
) -> SweepResult:
    """Run every spec not already done in ``store``; return what happened.

    A script that calls this at its top level, without ``if __name__ == "__main__":``, gets
    a ``RuntimeError`` saying so (:data:`UNGUARDED_MAIN`), not a list of dead workers.
    """
    if getattr(mp.current_process(), "_inheriting", False):
        # A spawned worker is still importing the caller's main module (multiprocessing's
        # own flag for that phase): leave at once, with a code the parent recognises.
        raise SystemExit(_REENTERED)
    store = store or RunStore()
    executor = executor or os.environ.get("RGSC_EXECUTOR", "local")
    check_choice("executor", executor, EXECUTORS)
    unique = list({s.hash: s for s in specs}.values())
    # Checked here, in the parent, so partial or corrupted runs are warned about once.
    todo = [s for s in unique if not store.is_done(s)]
    if todo:
        store.check_writable()  # fail once, clearly, before any worker starts
    result = SweepResult(total=len(unique), skipped=len(unique) - len(todo))
    # The bar redraws in place; where stderr is a log file, not a terminal or a notebook, it
    # would print every redraw, so there only the lines for each run started and ended show.
    live = sys.stderr.isatty() or "ipykernel" in sys.modules
    bar = _Progress(
        total=len(unique), initial=result.skipped, desc=desc, unit="run",
        disable=not (progress and live),
    )  # fmt: skip
    bar.plan(todo, store, workers or default_workers(), lines=progress)
    try:
        if todo:
            runner = _run_local if executor == "local" else _run_ray
            n = workers or default_workers()
            # First pass: pass over runs another sweep holds; then wait for those claims.
            held: list[RunSpec] = []
            runner(todo, store, n, save_weights, result, bar, held)
            if held:
                runner(held, store, n, save_weights, result, bar, None)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        bar.close()
    return result


def run_label(spec: RunSpec) -> str:
    """A run in a few words: env, learner, method, training setting, seed and hash."""
    learner = "" if spec.learner == "rgsc" else f" ({spec.learner})"
    agent = "".join(f" {k}={v}" for k, v in spec.agent)
    train = spec.train_label if spec.method == "fixed" else spec.method
    return f"{spec.env_id.split('/')[-1]}{learner} {train}{agent} seed {spec.seed} [{spec.hash}]"


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class _Progress(tqdm):
    """The sweep's bar (runs done of total), plus a line when each run starts and ends with
    an estimate of the time left: each run still to do costs the median finished run of its
    kind in the store (:func:`rgsc.experiments.results.status_table`'s rule), else the mean
    of the runs this sweep has finished, shared among the workers."""

    def plan(self, todo: list[RunSpec], store: RunStore, workers: int, lines: bool) -> None:
        self.left = {s.hash: s for s in todo}
        self.workers = max(1, workers)
        self.lines = lines
        self.done = self.n
        self.finished_s: list[float] = []
        self.estimate = _store_estimates(store, todo) if todo and lines else None

    def started(self, spec: RunSpec) -> None:
        if self.lines:
            self.write(f"  started  {run_label(spec)}", file=sys.stderr)

    def ended(self, spec: RunSpec, out: tuple) -> None:
        self.left.pop(spec.hash, None)
        self.done += 1
        if not self.lines:
            return
        what = {"ok": "finished", "skipped": "done elsewhere", "failed": "FAILED"}[out[0]]
        took = ""
        if out[0] == "ok":
            secs = float(out[2].get("total_s", float("nan")))
            self.finished_s.append(secs)
            took = f" in {_duration(secs)}"
        self.write(f"  {what} {run_label(spec)}{took}; {self.done}/{self.total} done, "
                   f"{self.eta()}", file=sys.stderr)  # fmt: skip

    def eta(self) -> str:
        if not self.left:
            return "nothing left"
        mean = sum(self.finished_s) / len(self.finished_s) if self.finished_s else None
        costs = [(self.estimate(s) if self.estimate else None) or mean for s in self.left.values()]
        if None in costs:
            return f"{len(self.left)} left (time unknown until one of their kind has finished)"
        return f"about {_duration(sum(costs) / self.workers)} left"


def _store_estimates(store: RunStore, todo: list[RunSpec]):
    """Cost estimates from the finished runs in ``store`` of the kinds ``todo`` holds."""
    from rgsc.experiments.results import _cost_estimates, spec_kind

    kinds = {spec_kind(s, method=m) for s in todo for m in (True, False)}
    finished = []
    # Only an estimate: marked runs are read without verifying their checksums.
    for d in store.root.iterdir() if store.root.is_dir() else ():
        try:
            if not (d / "DONE").is_file():
                continue
            spec = RunSpec.from_json_dict(json.loads((d / "spec.json").read_text()))
            if spec_kind(spec) in kinds or spec_kind(spec, method=False) in kinds:
                secs = json.loads((d / "timings.json").read_text())["total_s"]
                finished.append((spec, float(secs)))
        except (OSError, KeyError, ValueError, TypeError):
            continue
    return _cost_estimates(finished)


def _record(result: SweepResult, spec: RunSpec, out: tuple, bar, held) -> None:
    if out[0] == "busy":
        held.append(spec)  # counted when the second pass settles it
        return
    if out[0] == "ok":
        result.completed.append(spec.hash)
    elif out[0] == "skipped":
        result.skipped += 1
    else:
        result.failures.append(Failure(spec, out[2], out[3]))
    if hasattr(bar, "ended"):
        bar.ended(spec, out)
    bar.update(1)


def _run_local(specs, store, workers, save_weights, result, bar, held) -> None:
    """Run ``specs`` in a local pool. With a ``held`` list, runs another process has
    claimed are not waited for but appended to it; with None, their claims are waited for."""
    queue = deque(specs)
    suspects: deque[RunSpec] = deque()
    while queue or suspects:
        if suspects:
            # A pool broke: rerun each run that was in flight alone, so only the run that
            # really kills its worker is reported, not its innocent neighbours.
            spec = suspects.popleft()
            if _pool_round(deque([spec]), 1, store, save_weights, result, bar, held):
                err = "worker process died (killed by a signal, or out of memory)"
                result.failures.append(Failure(spec, err, "(no traceback: the process died)"))
                bar.update(1)
        else:
            suspects.extend(_pool_round(queue, workers, store, save_weights, result, bar, held))


def _pool_round(queue, workers, store, save_weights, result, bar, held) -> list[RunSpec]:
    """Run the specs in ``queue`` in one pool until empty; if the pool breaks, return the
    runs in flight."""
    ctx = mp.get_context("spawn")  # fresh interpreters: no forked torch or RNG state
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker)
    processes = pool._processes  # the pool's own dict of workers; shutdown() drops its name
    running: dict[Future, RunSpec] = {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                spec = queue.popleft()
                fut = pool.submit(
                    _run_one, spec.to_json_dict(), str(store.root), save_weights, held is None
                )
                running[fut] = spec
                if hasattr(bar, "started"):
                    bar.started(spec)
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                out = fut.result()  # raises BrokenProcessPool if a worker died
                _record(result, running.pop(fut), out, bar, held)
        return []
    except BrokenProcessPool:
        pool.shutdown(wait=True)  # joins the workers, so that their exit codes are known
        if any(p.exitcode == _REENTERED for p in processes.values()):
            raise RuntimeError(UNGUARDED_MAIN) from None
        return list(running.values())
    except KeyboardInterrupt:
        for proc in list(processes.values()):
            proc.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_ray(specs, store, workers, save_weights, result, bar, held) -> None:
    try:
        import ray
    except ImportError:
        raise ValueError("executor 'ray' needs ray: pip install 'rgsc[ray]'") from None
    address = os.environ.get("RGSC_RAY_ADDRESS")
    started_here = not ray.is_initialized()
    if started_here:
        kw: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        ray.init(include_dashboard=False, log_to_driver=False, **kw)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
        root, wait_claims = str(store.root), held is None
        refs = {remote.remote(s.to_json_dict(), root, save_weights, wait_claims): s for s in specs}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                spec = refs[ref]
                try:
                    out = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - e.g. the worker process crashed
                    out = ("failed", spec.hash, f"{type(e).__name__}: {e}", traceback.format_exc())
                _record(result, spec, out, bar, held)
    except KeyboardInterrupt:
        for ref in list(refs):
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()


def _ray_task(spec_json: dict[str, Any], store_root: str, save_weights: bool, wait: bool) -> tuple:
    _init_worker()
    return _run_one(spec_json, store_root, save_weights, wait)
