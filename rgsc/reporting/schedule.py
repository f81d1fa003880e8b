"""Which report notebooks may run at once, and running them so.

A notebook of ``notebooks/manifest.json`` lists in ``after`` the notebooks whose outputs it
reads (the summary reads nearly every table's); it starts only once they have finished.
:func:`check_order` rejects an ``after`` list that names an unknown notebook or closes a
cycle; :func:`run_scheduled` runs notebooks, at most ``jobs`` at a time, each as soon as the
ones it comes after are done, the first in the given order first among those ready;
:func:`critical_order` puts the longest chain of work first, from the seconds each notebook
took last time.

    check_order(manifest["notebooks"])
    run_scheduled(critical_order(names, after, seconds), after, execute, finish, jobs=2)
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

from rgsc.checks import check_int


def check_order(notebooks: Sequence[Mapping[str, Any]]) -> None:
    """Raise ``ValueError`` (one line) where a notebook's ``after`` is not a list of other
    notebooks' names, or where notebooks wait for each other in a cycle."""
    after = {nb["name"]: nb.get("after", []) for nb in notebooks}
    for name, before in after.items():
        if not isinstance(before, list) or not all(isinstance(b, str) for b in before):
            raise ValueError(f"notebook {name}: after must be a list of names, got {before!r}")
        for b in before:
            if b not in after:
                raise ValueError(
                    f"notebook {name} comes after {b!r}, which is no notebook of the manifest"
                )
    done: set[str] = set()

    def visit(name: str, path: list[str]) -> None:
        if name in path:
            cycle = path[path.index(name) :] + [name]
            raise ValueError(f"notebooks wait for each other: {' -> '.join(cycle)}")
        if name in done:
            return
        for b in after[name]:
            visit(b, [*path, name])
        done.add(name)

    for name in after:
        visit(name, [])


def critical_order(
    names: Sequence[str], after: Mapping[str, Collection[str]], seconds: Mapping[str, float]
) -> list[str]:
    """``names`` with the longest chain of work first: each name ranks by its own ``seconds``
    (1 where none is known) plus the largest rank of those that come after it, and ties keep
    the order of ``names``. Started in this order, a notebook that others wait for, and the
    longest, go first, so the last minutes are not one notebook on one core (list scheduling
    by critical path). With no seconds known, the ones others wait for go first."""
    chosen = set(names)
    later: dict[str, list[str]] = {n: [] for n in names}
    for n in names:
        for b in after.get(n, ()):
            if b in chosen:
                later[b].append(n)
    rank: dict[str, float] = {}

    def of(n: str) -> float:
        if n not in rank:
            cost = seconds.get(n)
            own = float(cost) if isinstance(cost, (int, float)) and cost > 0 else 1.0
            rank[n] = own + max((of(m) for m in later[n]), default=0.0)
        return rank[n]

    position = {n: i for i, n in enumerate(names)}
    return sorted(names, key=lambda n: (-of(n), position[n]))


def run_scheduled(
    names: Sequence[str],
    after: Mapping[str, Collection[str]],
    execute: Callable[[str], None],
    finish: Callable[[str, BaseException | None], bool],
    *,
    jobs: int,
    started: Callable[[str], None] | None = None,
) -> None:
    """Run ``execute(name)`` for every name of ``names``, each in a thread of its own and at
    most ``jobs`` at a time.

    A name starts once every name of ``after[name]`` that is among ``names`` has finished
    ok (one that is not selected is not waited for); of those ready, the first in ``names``
    starts first. ``started(name)`` and ``finish(name, error)`` run in the calling thread,
    as a name starts and once it has ended (``error``: what ``execute`` raised, else None);
    ``finish`` says whether it went ok. After one that did not, nothing more starts: those
    running are waited for, then this returns (the caller reports the failure). What
    ``execute`` raises that is no ``Exception`` (``KeyboardInterrupt``) is raised here at
    once; the threads are daemons, so a running notebook does not keep the process alive.
    """
    jobs = check_int("jobs", jobs, at_least=1)
    selected = set(names)
    waiting = list(names)
    running: set[str] = set()
    ok: set[str] = set()
    ended: queue.Queue[tuple[str, BaseException | None]] = queue.Queue()
    stopped = False

    def work(name: str) -> None:
        try:
            execute(name)
        except BaseException as e:  # noqa: BLE001 - handed to the calling thread, which decides
            ended.put((name, e))
        else:
            ended.put((name, None))

    while running or (waiting and not stopped):
        ready = [] if stopped else [n for n in waiting if _ready(n, after, selected, ok)]
        for name in ready[: jobs - len(running)]:
            waiting.remove(name)
            running.add(name)
            if started is not None:
                started(name)
            threading.Thread(target=work, args=(name,), name=name, daemon=True).start()
        if not running:  # check_order rules this out
            raise RuntimeError(f"no notebook can start: {', '.join(waiting)} wait for others")
        name, error = ended.get()
        running.discard(name)
        if error is not None and not isinstance(error, Exception):
            raise error
        if finish(name, error):
            ok.add(name)
        else:
            stopped = True


def _ready(
    name: str, after: Mapping[str, Collection[str]], selected: set[str], ok: set[str]
) -> bool:
    return all(b in ok or b not in selected for b in after.get(name, ()))
