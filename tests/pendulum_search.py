"""Exhaustive search for the fastest swing-up on the gym pendulum: what the tests check
:func:`rgsc.controllers.swing_up.steps_to_energy` against."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from rgsc.controllers.energy import _as_masses, _as_states, _e_shadow, _level_norm
from rgsc.controllers.swing_up import _simulate
from rgsc.envs.pendulum import MAX_TORQUE, pendulum_step


def brute_force_steps(
    state: Sequence[float],
    mass: float,
    horizon: int,
    *,
    level: float | None = None,
    torques: Sequence[float] = (-MAX_TORQUE, MAX_TORQUE),
    max_switches: int | None = None,
    chunk: int = 65_536,
) -> int | None:
    """Fewest steps ≤ ``horizon`` to shadow energy ≥ ``level`` by exhaustive search, or None.

    Without ``max_switches``: every sequence in ``torques^horizon`` (keep ``horizon`` ≤ ~18 for
    two torques). With ``max_switches = k``: every ±``u_max`` sequence with at most ``k``
    switches (``2 Σ_j C(horizon − 1, j)`` sequences), for longer horizons.
    """
    s = _as_states(state)
    m = float(_as_masses(mass, 1)[0])
    lev = float(_level_norm(level, np.array([m]))[0])
    if _e_shadow(s[0, 0], s[0, 1]) >= lev:
        return 0
    T = int(horizon)
    if max_switches is None:
        tq = np.asarray(torques, dtype=np.float32)
        th, thd = s[:, 0], s[:, 1]
        for t in range(T):
            th = np.repeat(th, len(tq))
            thd = np.repeat(thd, len(tq))
            u = np.tile(tq, len(th) // len(tq))
            th, thd, _ = pendulum_step(th, thd, u, m)
            if (_e_shadow(th, thd) >= lev).any():
                return t + 1
        return None
    best: int | None = None
    combos = itertools.chain.from_iterable(
        itertools.combinations(range(1, T), j) for j in range(int(max_switches) + 1)
    )
    while True:
        block = list(itertools.islice(combos, chunk))
        if not block:
            return best
        flips = np.zeros((len(block), T), dtype=np.int8)
        for r, sw in enumerate(block):
            flips[r, list(sw)] = 1
        sign = 1 - 2 * (np.cumsum(flips, axis=1) % 2)
        U = np.concatenate([MAX_TORQUE * sign, -MAX_TORQUE * sign]).astype(np.float64)
        nseq = len(U)
        TH, THD = _simulate(np.full(nseq, s[0, 0]), np.full(nseq, s[0, 1]), np.full(nseq, m), U)
        hit = _e_shadow(TH[:, 1:], THD[:, 1:]) >= lev
        if hit.any():
            t_hit = int(np.argmax(hit.any(axis=0))) + 1
            best = t_hit if best is None else min(best, t_hit)
