"""The feasibility rule: the shortest episode length T at which physics lets every test mass
be met, for the ``feasible_T`` protocol.

:data:`T_GRID`, :func:`feasibility_table`, :func:`shortest_feasible`, :func:`feasible_T`; the
declared result is :data:`rgsc.protocols.variants.FEASIBLE_T` (its evidence is committed in
:data:`FEASIBILITY_CSV`; ``python -m rgsc.protocols`` rewrites it). The rule reads the reference
controllers and the swing-up bound (:mod:`rgsc.controllers.bound`), never learned policies.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from rgsc.evaluation import N_EPISODES, THRESHOLD_DEG, WINDOW, max_deviation_deg, pendulum_angle
from rgsc.paths import DATA
from rgsc.protocols.variants import (
    DEFAULT_PROTOCOL,
    ENGINE_OF,
    GYM,
    PROTOCOLS,
    PYMUNK,
    TEST_MASSES,
)
from rgsc.rollout import rollout

#: Candidate episode lengths for ``feasible_T``, shortest first; 300 is the printed length.
T_GRID = (300, 400, 500, 600, 800, 1000)
#: The committed feasibility table (computing it takes about 1.5 CPU-minutes).
FEASIBILITY_CSV = DATA / "protocols" / "feasibility.csv"
FEASIBILITY_COLUMNS = ["env_id", "T", "mass", "controller_mean_max_dev_deg", "controller_met"]


def shortest_feasible(
    met: Mapping[int, Mapping[float, bool]],
    bound_allows: Callable[[int], bool] | None = None,
    grid: Sequence[int] = T_GRID,
) -> int | None:
    """The rule, on a feasibility table: the shortest T of ``grid`` at which the controller
    met the criterion at every mass (``met[T][mass]``) and, where a bound exists,
    ``bound_allows(T)`` (no test mass excluded). None when no T of the grid qualifies.

    ``bound_allows`` is consulted only at T the controller passes, shortest first (it is the
    expensive part; a controller that meets the criterion already shows that no bound can
    exclude the mass, so it is a consistency check).
    """
    for T in sorted(grid):
        row = met.get(T)
        if row is None:
            raise ValueError(f"feasibility table has no row for T = {T}")
        if row and all(row.values()) and (bound_allows is None or bound_allows(T)):
            return int(T)
    return None


def feasibility_table(
    env_id: str, grid: Sequence[int] = T_GRID, test_masses: Iterable[float] = TEST_MASSES
) -> dict[int, dict[float, float]]:
    """``T -> mass -> mean over the printed starts of the controller's window maximum``.

    One rollout per mass, of ``max(grid)`` steps: the controller is memoryless and the
    physics deterministic, so the first T steps of it are the T-step episode (tested).
    """
    from rgsc.controllers import make_controller

    p = PROTOCOLS[DEFAULT_PROTOCOL]
    seeds = p.seeds()
    engine = ENGINE_OF[env_id]
    longest = max(grid)
    out: dict[int, dict[float, float]] = {int(T): {} for T in grid}
    for m in test_masses:
        ctl = make_controller(env_id, {"mass": float(m)})
        ro = rollout(ctl, env_id, [{"mass": float(m)}] * len(seeds), seeds, time_limit=longest)
        angles = pendulum_angle(ro.obs[:, 1:], engine)
        for T in grid:
            dev = max_deviation_deg(angles[:, : int(T)], p.window)
            out[int(T)][float(m)] = float(dev.mean())
    return out


def bound_allows(
    env_id: str, T: int, test_masses: Iterable[float] = TEST_MASSES, *, window: int = WINDOW
) -> bool:
    """Whether the swing-up bound leaves every test mass achievable with T-step episodes.

    gym: first the cheap sufficient check (greedy pumping reaches upright energy from every
    printed start by the window's first step), else :func:`rgsc.controllers.bound.
    bound_for_states` on the masses it leaves. pymunk has no bound: True (there the
    controller's success is itself the proof of feasibility).
    """
    if env_id == PYMUNK:
        return True
    from rgsc.controllers.bound import bound_for_states, eval_start_states
    from rgsc.controllers.swing_up import steps_to_energy

    first = int(T) - int(window) + 1
    states = eval_start_states(N_EPISODES)
    for m in test_masses:
        greedy = steps_to_energy(states, float(m), max_steps=first, refine=False)
        if np.all((greedy >= 0) & (greedy <= first)):
            continue
        b = bound_for_states(states, float(m), window=window, episode_steps=int(T), max_steps=first)
        if not b.achievable:
            return False
    return True


def load_feasibility(path: Path = FEASIBILITY_CSV) -> dict[str, dict[int, dict[float, float]]]:
    """The committed table: ``env_id -> T -> mass -> controller mean window max (deg)``."""
    import pandas as pd

    frame = pd.read_csv(path)
    out: dict[str, dict[int, dict[float, float]]] = {}
    for r in frame.itertuples(index=False):
        out.setdefault(r.env_id, {}).setdefault(int(r.T), {})[float(r.mass)] = float(
            r.controller_mean_max_dev_deg
        )
    return out


def write_feasibility(path: Path = FEASIBILITY_CSV) -> None:
    """Recompute the table for both engines and write it (``python -m rgsc.protocols``)."""
    import pandas as pd

    rows = []
    for env_id in (GYM, PYMUNK):
        for T, by_mass in feasibility_table(env_id).items():
            for m, d in by_mass.items():
                rows.append([env_id, T, m, round(d, 6), bool(d < THRESHOLD_DEG)])
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows, columns=FEASIBILITY_COLUMNS).to_csv(path, index=False)


def feasible_T(env_id: str, *, recompute: bool = False) -> int | None:
    """The feasibility rule for ``env_id`` (the shortest T of :data:`T_GRID` at which the
    reference controller meets the printed criterion on every test mass 1-10 from the
    printed starts, and the swing-up bound excludes no mass).

    The controller's table is read from :data:`FEASIBILITY_CSV` unless ``recompute`` (or the
    file is missing); the bound is checked at the chosen T only (cheap, under a second).
    """
    if env_id not in ENGINE_OF:
        raise ValueError(f"not a pendulum env: {env_id!r} (known: {', '.join(ENGINE_OF)})")
    table = None
    if not recompute and FEASIBILITY_CSV.is_file():
        table = load_feasibility().get(env_id)
    if table is None:
        table = feasibility_table(env_id)
    met = {T: {m: d < THRESHOLD_DEG for m, d in row.items()} for T, row in table.items()}
    return shortest_feasible(met, lambda T: bound_allows(env_id, T))
