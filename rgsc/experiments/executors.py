"""Run many specs: a local process pool by default, a Ray cluster on request.

* ``local`` (default): ``workers`` processes (default: the core count), each with one torch
  thread (faster than fewer processes with more threads: ``docs/decisions.md``).
* ``ray``: ``RGSC_EXECUTOR=ray``; ``RGSC_RAY_ADDRESS`` joins an existing cluster, otherwise
  a local Ray instance starts. One CPU per run.

Both call :func:`rgsc.experiments.runner.execute`, whose results depend only on the spec, so
both executors give identical records.

``stack`` (``--stack N``, ``RGSC_STACK``; default 1, off): each task is a group of up to N
runs that share an env and agent config, trained in one process, one thread each, with
their DDPG updates made jointly as one batched network (:mod:`rgsc.agents.stacked`). The
records are bit-identical to unstacked runs (tested), so stacking only changes speed; a
group's runs are rerun alone if its worker dies.

A tqdm bar counts runs done out of the total, with an ETA. A run that raises does not stop
the sweep: failures are collected with their spec and traceback and returned. A worker
killed by the OS (e.g. out of memory) is retried once in a fresh pool, then reported as
failed. Ctrl-C cancels what is queued, stops the workers, and
keeps every finished run (each is marked done only after all its files are written).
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
    spec_json: dict[str, Any], store_root: str, save_weights: bool, group=None, slot: int = 0
) -> tuple:
    """Worker entry point. Returns ("ok", hash, timings) or ("failed", hash, error, tb)."""
    from rgsc.experiments.runner import execute

    spec = RunSpec.from_json_dict(spec_json)
    try:
        store = RunStore(store_root)
        timings = execute(spec, store, save_weights=save_weights, group=group, slot=slot)
        # "skipped": another sweep finished this run while we waited for its claim.
        return ("skipped" if timings.get("skipped") else "ok", spec.hash, timings)
    except Exception as e:  # noqa: BLE001 - a run's failure must not stop the sweep
        return ("failed", spec.hash, f"{type(e).__name__}: {e}", traceback.format_exc())


def _run_group(spec_jsons: list[dict[str, Any]], store_root: str, save_weights: bool) -> list:
    """Worker entry point for a stack group: one thread per run, updates made jointly."""
    if len(spec_jsons) == 1:
        return [_run_one(spec_jsons[0], store_root, save_weights)]
    import threading

    from rgsc.agents.stacked import StackGroup

    group = StackGroup(len(spec_jsons))
    outs: list[Any] = [None] * len(spec_jsons)

    def work(i: int) -> None:
        outs[i] = _run_one(spec_jsons[i], store_root, save_weights, group, i)

    threads = [threading.Thread(target=work, args=(i,), daemon=True) for i in range(len(outs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return outs


def stack_groups(specs: list[RunSpec], stack: int) -> list[list[RunSpec]]:
    """``specs`` in groups of at most ``stack`` that can share a :class:`StackGroup`.

    Runs group with others of the same env and agent config, in their order; a group's
    runs should take similar time (a group runs as fast as its members allow), which runs
    of one experiment do.
    """
    if stack == 1:
        return [[s] for s in specs]  # the sweep's own order
    by_key: dict[str, list[RunSpec]] = {}
    for s in specs:
        key = json.dumps([s.env_id, s.agent_config().to_dict()], sort_keys=True)
        by_key.setdefault(key, []).append(s)
    return [g[i : i + stack] for g in by_key.values() for i in range(0, len(g), stack)]


def check_stack(stack: Any) -> int:
    """``stack`` (an int, or the text of ``RGSC_STACK``) as an integer >= 1, else ValueError."""
    if isinstance(stack, str):
        try:
            stack = int(stack)
        except ValueError:
            raise ValueError(f"stack must be an integer >= 1, got {stack!r}") from None
    if isinstance(stack, bool) or not isinstance(stack, int) or stack < 1:
        raise ValueError(f"stack must be an integer >= 1, got {stack!r}")
    return stack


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
    stack: int | None = None,
) -> SweepResult:
    """Run every spec not already done in ``store``; return what happened.

    ``stack``: train up to this many compatible runs per task as one stacked network (see
    the module docstring); default ``RGSC_STACK`` or 1.

    A script that calls this at its top level, without ``if __name__ == "__main__":``, gets
    a ``RuntimeError`` saying so (:data:`UNGUARDED_MAIN`), not a list of dead workers.
    """
    if getattr(mp.current_process(), "_inheriting", False):
        # A spawned worker is still importing the caller's main module (multiprocessing's
        # own flag for that phase): leave at once, with a code the parent recognises.
        raise SystemExit(_REENTERED)
    store = store or RunStore()
    executor = executor or os.environ.get("RGSC_EXECUTOR", "local")
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
    stack = check_stack(os.environ.get("RGSC_STACK", "1") if stack is None else stack)
    unique = list({s.hash: s for s in specs}.values())
    # Checked here, in the parent, so partial or corrupted runs are warned about once.
    todo = [s for s in unique if not store.is_done(s)]
    if todo:
        store.check_writable()  # fail once, clearly, before any worker starts
    result = SweepResult(total=len(unique), skipped=len(unique) - len(todo))
    bar = tqdm(
        total=len(unique), initial=result.skipped, desc=desc, unit="run", disable=not progress
    )
    try:
        if todo:
            runner = _run_local if executor == "local" else _run_ray
            groups = stack_groups(todo, stack)
            runner(groups, store, workers or default_workers(), save_weights, result, bar)
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        bar.close()
    return result


def _record(result: SweepResult, spec: RunSpec, out: tuple, bar) -> None:
    if out[0] == "ok":
        result.completed.append(spec.hash)
    elif out[0] == "skipped":
        result.skipped += 1
    else:
        result.failures.append(Failure(spec, out[2], out[3]))
    bar.update(1)


def _run_local(groups, store, workers, save_weights, result, bar) -> None:
    queue = deque(groups)
    suspects: deque[RunSpec] = deque()
    while queue or suspects:
        if suspects:
            # A pool broke: rerun each run that was in flight alone, so only the run that
            # really kills its worker is reported, not its innocent neighbours.
            spec = suspects.popleft()
            if _pool_round(deque([[spec]]), 1, store, save_weights, result, bar):
                err = "worker process died (killed by a signal, or out of memory)"
                result.failures.append(Failure(spec, err, "(no traceback: the process died)"))
                bar.update(1)
        else:
            suspects.extend(_pool_round(queue, workers, store, save_weights, result, bar))


def _pool_round(queue, workers, store, save_weights, result, bar) -> list[RunSpec]:
    """Run the groups in ``queue`` in one pool until empty; if the pool breaks, return the
    runs in flight."""
    ctx = mp.get_context("spawn")  # fresh interpreters: no forked torch or RNG state
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker)
    processes = pool._processes  # the pool's own dict of workers; shutdown() drops its name
    running: dict[Future, list[RunSpec]] = {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                group = queue.popleft()
                jsons = [s.to_json_dict() for s in group]
                fut = pool.submit(_run_group, jsons, str(store.root), save_weights)
                running[fut] = group
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                outs = fut.result()  # raises BrokenProcessPool if a worker died
                for spec, out in zip(running.pop(fut), outs, strict=True):
                    _record(result, spec, out, bar)
        return []
    except BrokenProcessPool:
        pool.shutdown(wait=True)  # joins the workers, so that their exit codes are known
        if any(p.exitcode == _REENTERED for p in processes.values()):
            raise RuntimeError(UNGUARDED_MAIN) from None
        return [s for group in running.values() for s in group]
    except KeyboardInterrupt:
        for proc in list(processes.values()):
            proc.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_ray(groups, store, workers, save_weights, result, bar) -> None:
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
        refs = {
            remote.remote([s.to_json_dict() for s in g], str(store.root), save_weights): g
            for g in groups
        }
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                group = refs[ref]
                try:
                    outs = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - e.g. the worker process crashed
                    err, tb = f"{type(e).__name__}: {e}", traceback.format_exc()
                    outs = [("failed", s.hash, err, tb) for s in group]
                for spec, out in zip(group, outs, strict=True):
                    _record(result, spec, out, bar)
    except KeyboardInterrupt:
        for ref in list(refs):
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()


def _ray_task(spec_jsons: list[dict[str, Any]], store_root: str, save_weights: bool) -> list:
    _init_worker()
    return _run_group(spec_jsons, store_root, save_weights)
