r"""The fastest swing-up on ``rgsc/Pendulum-v0``: fewest steps to an energy, and the most energy
by a step, over every admissible torque sequence.

``steps_to_energy`` gives the fewest steps after which some torque sequence with
``|u| ≤ u_max`` has shadow energy ``ẽ ≥ a`` (upright energy; :mod:`rgsc.controllers.energy`).
Continuous-time intuition says pump with ``u = u_max sign θ̇`` (``dE/dt = u θ̇`` is then
maximal); in discrete time that rule is not optimal (at mass 1 from near the bottom it needs 45
steps where 39 suffice), so :func:`steps_to_energy` searches in two stages:

1. greedy pumping from many starts: every torque prefix in ``{±2}^k`` (``k = 6`` on horizons
   ≤ 40, else 3) and "hold ±2 for 8, 13, 21, 34, 55 or 89 steps", each continued by every
   pumping rule: the phase-lead rules ``u = u_max sign(θ̇ + c h a sin θ)``,
   ``c ∈ {0, ½, 1, 1½, 2, 3, 4, 6}`` (``c = 0`` is ``sign θ̇``; ``c > 0`` switches shortly
   before the velocity reverses, as the optimum does), and the one-step lookahead "the
   ``u ∈ {±2}`` that maximises the next ``ẽ``". The earliest crossing over all of them is an
   upper estimate ``T_g``;
2. refinement: for ``T = T_g − 1, T_g − 2, …`` maximise ``ẽ(x_T)`` over ``u ∈ [−2, 2]^T``,
   started from the 8 best greedy sequences, alternating a conditional-gradient ascent
   (adjoint gradient of the step map, a step towards ``2 sign(∂ẽ/∂u)`` with line search) and
   moves of each switch time by ±1, 2, 3, 5, 8 steps, until neither improves; the search
   stops after two consecutive horizons on which ``a`` is not reached.

:func:`max_energy` (the largest ``ẽ`` at any step up to a horizon) uses the same machinery.
Every computation uses the env's own step function, float32 torque included, so it is exact
for the simulated system. The result is a numerical optimum, not a proof; the tests check it
against exhaustive search, and ``docs/decisions.md`` records how closely it agrees on long
horizons.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from rgsc.controllers.energy import (
    A_GRAV,
    _as_masses,
    _as_states,
    _e_shadow,
    _grad_e_shadow,
    _inertia,
    _level_norm,
)
from rgsc.envs.pendulum import DT, LENGTH, MAX_SPEED, MAX_TORQUE, pendulum_dynamics, torque_coef

#: Step sizes the conditional-gradient ascent's line search tries.
_GAMMAS = np.array([1.0, 0.5, 0.25, 0.125, 1 / 16, 1 / 32, 1 / 64, 1 / 128])


def _simulate(th0: np.ndarray, thd0: np.ndarray, mass: np.ndarray, U: np.ndarray):
    """States ``(n, T + 1)`` under torque sequences ``U`` ``(n, T)`` with the env's step."""
    n, T = U.shape
    TH = np.empty((n, T + 1))
    THD = np.empty((n, T + 1))
    TH[:, 0], THD[:, 0] = th0, thd0
    U32 = U.astype(np.float32)
    coef = torque_coef(mass)
    for t in range(T):
        TH[:, t + 1], THD[:, t + 1] = pendulum_dynamics(TH[:, t], THD[:, t], U32[:, t], coef)
    return TH, THD


def _gradient(TH: np.ndarray, THD: np.ndarray, mass: np.ndarray, U: np.ndarray, horizon):
    """``∂ ẽ(x_{horizon_i}) / ∂u_t`` by the adjoint of the step map; zero for ``t ≥ horizon_i``."""
    n, T = U.shape
    b = 3.0 / (mass * LENGTH**2)
    h = DT
    lam_th = np.zeros(n)
    lam_thd = np.zeros(n)
    G = np.zeros((n, T))
    for t in range(T - 1, -1, -1):
        hit = horizon == t + 1
        if hit.any():
            g_th, g_thd = _grad_e_shadow(TH[hit, t + 1], THD[hit, t + 1])
            lam_th[hit] += g_th
            lam_thd[hit] += g_thd
        th, thd = TH[:, t], THD[:, t]
        raw = thd + h * (A_GRAV * np.sin(th) + b * U[:, t])
        free = (np.abs(raw) < MAX_SPEED).astype(np.float64)  # the speed clip kills derivatives
        # θ̇' = θ̇ + h (a sin θ + b u);  θ' = θ + h θ̇'
        dthd_dth = h * A_GRAV * np.cos(th) * free
        dthd_dthd = free
        dthd_du = h * b * free
        G[:, t] = (lam_th * h + lam_thd) * dthd_du
        new_th = lam_th * (1.0 + h * dthd_dth) + lam_thd * dthd_dth
        new_thd = (lam_th * h + lam_thd) * dthd_dthd
        lam_th, lam_thd = new_th, new_thd
    return G


def _final_energy(TH, THD, horizon):
    rows = np.arange(TH.shape[0])
    return _e_shadow(TH[rows, horizon], THD[rows, horizon])


def _conditional_gradient(th0, thd0, mass, U, horizon, best, iters: int):
    """Frank–Wolfe ascent of ẽ(x_horizon) on ``[−2, 2]^T`` with a line search; in place."""
    n, T = U.shape
    k = len(_GAMMAS)
    TH, THD = _simulate(th0, thd0, mass, U)
    improved_any = np.zeros(n, dtype=bool)
    for _ in range(iters):
        G = _gradient(TH, THD, mass, U, horizon)
        D = MAX_TORQUE * np.sign(G) - U
        Uc = np.clip(U[None] + _GAMMAS[:, None, None] * D[None], -MAX_TORQUE, MAX_TORQUE)
        Uc = Uc.reshape(k * n, T)
        THc, THDc = _simulate(*(np.tile(x, k) for x in (th0, thd0, mass)), Uc)
        Ec = _final_energy(THc, THDc, np.tile(horizon, k)).reshape(k, n)
        j = np.argmax(Ec, axis=0)
        cand = Ec[j, np.arange(n)]
        better = cand > best + 1e-12
        if not better.any():
            break
        improved_any |= better
        U[better] = Uc.reshape(k, n, T)[j[better], np.flatnonzero(better)]
        best[better] = cand[better]
        TH, THD = _simulate(th0, thd0, mass, U)
    return improved_any


def _shift_switches(th0, thd0, mass, U, horizon, best, shifts=(1, 2, 3, 5, 8)):
    """One round of local search: move each switch of each sequence by ± ``shifts`` steps."""
    n, T = U.shape
    rows, cands = [], []
    for i in range(n):
        u = U[i, : horizon[i]]
        for t in np.flatnonzero(u[1:] != u[:-1]):  # a switch between t and t + 1
            for d in shifts:
                c = U[i].copy()  # move the switch left: the right value starts earlier
                c[max(0, t + 1 - d) : t + 1] = u[t + 1]
                cands.append(c)
                c = U[i].copy()  # move it right: the left value lasts longer
                c[t + 1 : min(horizon[i], t + 1 + d)] = u[t]
                cands.append(c)
                rows += [i, i]
    if not cands:
        return np.zeros(n, dtype=bool)
    rows = np.asarray(rows)
    Uc = np.stack(cands)
    THc, THDc = _simulate(th0[rows], thd0[rows], mass[rows], Uc)
    Ec = _final_energy(THc, THDc, horizon[rows])
    improved = np.zeros(n, dtype=bool)
    for i in np.unique(rows):
        sel = np.flatnonzero(rows == i)
        j = sel[np.argmax(Ec[sel])]
        if Ec[j] > best[i] + 1e-12:
            U[i] = Uc[j]
            best[i] = Ec[j]
            improved[i] = True
    return improved


def _refine(th0, thd0, mass, U, horizon, iters: int = 200, rounds: int = 30):
    """Maximise ẽ at each member's horizon over ``u ∈ [−2, 2]^T``.

    Alternates conditional-gradient ascent with switch-time moves until neither improves.
    """
    U = U.copy()
    TH, THD = _simulate(th0, thd0, mass, U)
    best = _final_energy(TH, THD, horizon)
    active = np.ones(len(U), dtype=bool)
    for _ in range(rounds):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        sub_u, sub_b = U[idx], best[idx]
        args = (th0[idx], thd0[idx], mass[idx], sub_u, horizon[idx], sub_b)
        a = _conditional_gradient(*args, iters=iters)
        b = _shift_switches(*args)
        U[idx], best[idx] = sub_u, sub_b
        active[idx] = a | b
    return U, best


def _prefixes(prefix_len: int, max_steps: int) -> list[np.ndarray]:
    out = [np.array(p, dtype=np.float64) for p in itertools.product((-2.0, 2.0), repeat=prefix_len)]
    for k in (8, 13, 21, 34, 55, 89):
        if prefix_len < k < max_steps:
            out += [np.full(k, -2.0), np.full(k, 2.0)]
    return out


#: Phase leads ``c`` of the pumping rules ``u = u_max sign(θ̇ + c h a sin θ)`` (``c = 0``: the
#: textbook ``u_max sign θ̇``; ``c > 0`` switches before the velocity reverses).
_LEADS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)


def _greedy(th0, thd0, mass, prefixes: list[np.ndarray], steps: int, level: np.ndarray):
    """Pump from every prefix with every pumping rule, for every member.

    The rules are the phase-lead sign rules (:data:`_LEADS`) and the one-step lookahead "pick
    ``u ∈ {±u_max}`` maximising the next shadow energy". Returns the torque sequences
    ``(n, P, steps)``, the shadow energies ``(n, P, steps + 1)`` and the first step each
    reaches ``level`` (``-1`` if never), ``(n, P)``, with ``P = len(prefixes) × (rules)``.
    """
    n_rules = len(_LEADS) + 1
    n, P = len(th0), len(prefixes) * n_rules
    th = np.repeat(th0, P)
    thd = np.repeat(thd0, P)
    m = np.repeat(mass, P)
    lev = np.repeat(level, P)
    rule = np.tile(np.arange(n_rules), n * len(prefixes))
    lead = np.array(_LEADS + (0.0,))[rule]
    look = rule == len(_LEADS)
    U = np.empty((n * P, steps))
    E = np.empty((n * P, steps + 1))
    E[:, 0] = _e_shadow(th, thd)
    first = np.where(E[:, 0] >= lev, 0, -1)
    plen = np.array([len(p) for p in prefixes])
    pre = np.zeros((len(prefixes), max(plen.max(), 1)))
    for i, p in enumerate(prefixes):
        pre[i, : len(p)] = p
    pre = np.tile(np.repeat(pre, n_rules, axis=0), (n, 1))
    plen = np.tile(np.repeat(plen, n_rules), n)
    up, dn = np.float32(MAX_TORQUE), np.float32(-MAX_TORQUE)
    coef = torque_coef(m)
    for t in range(steps):
        a1, b1 = pendulum_dynamics(th, thd, up, coef)
        a2, b2 = pendulum_dynamics(th, thd, dn, coef)
        u_look = np.where(_e_shadow(a1, b1) >= _e_shadow(a2, b2), MAX_TORQUE, -MAX_TORQUE)
        u_lead = np.where(thd + lead * DT * A_GRAV * np.sin(th) >= 0.0, MAX_TORQUE, -MAX_TORQUE)
        u = np.where(t < plen, pre[:, min(t, pre.shape[1] - 1)], np.where(look, u_look, u_lead))
        U[:, t] = u
        th, thd = pendulum_dynamics(th, thd, u.astype(np.float32), coef)
        E[:, t + 1] = _e_shadow(th, thd)
        first = np.where((first < 0) & (E[:, t + 1] >= lev), t + 1, first)
    return U.reshape(n, P, steps), E.reshape(n, P, steps + 1), first.reshape(n, P)


def _prefix_len(steps: int) -> int:
    return 6 if steps <= 40 else 3


def steps_to_energy(
    states: Any,
    mass: Any,
    level: Any = None,
    *,
    max_steps: int = 2000,
    refine: bool = True,
    n_keep: int = 8,
) -> np.ndarray:
    """Fewest steps after which some torque sequence has shadow energy ≥ ``level``.

    ``states``: ``(θ, θ̇)`` or an ``(n, 2)`` array of start states (θ = 0 upright); ``mass``: one
    mass or one per state; ``level``: joules, default :func:`upright_energy` (the swing-up
    bound). Returns an ``(n,)`` int array, ``-1`` where not reached within ``max_steps``.
    ``refine=False`` skips the optimisation (greedy pumping only: an upper estimate).
    """
    s = _as_states(states)
    n = len(s)
    m = _as_masses(mass, n)
    lev = _level_norm(level, m)
    if not 1 <= int(max_steps):
        raise ValueError(f"max_steps must be >= 1, got {max_steps!r}")
    steps = int(max_steps)
    # Greedy stage: grow the horizon until every member has crossed (or max_steps).
    horizon = min(steps, 64)
    while True:
        prefixes = _prefixes(_prefix_len(horizon), horizon)
        U, E, first = _greedy(s[:, 0], s[:, 1], m, prefixes, horizon, lev)
        first_any = np.where(first >= 0, first, np.iinfo(np.int64).max).min(axis=1)
        done = first_any < np.iinfo(np.int64).max
        if done.all() or horizon >= steps:
            break
        horizon = min(steps, 4 * horizon)
    best = np.where(done, first_any, -1).astype(np.int64)
    if not refine:
        return best
    # Refinement: try one step fewer until two horizons in a row fail.
    todo = np.flatnonzero(best > 1)
    fails = np.zeros(n, dtype=int)
    trial = best.copy()
    order = np.argsort(np.where(first >= 0, first, np.iinfo(np.int64).max), axis=1)
    keep = order[:, : min(n_keep, order.shape[1])]
    while todo.size:
        trial[todo] -= 1
        T = int(trial[todo].max())
        th0 = np.repeat(s[todo, 0], keep.shape[1])
        thd0 = np.repeat(s[todo, 1], keep.shape[1])
        mm = np.repeat(m[todo], keep.shape[1])
        hz = np.repeat(trial[todo], keep.shape[1])
        U0 = U[todo[:, None], keep[todo]].reshape(-1, U.shape[2])[:, :T]
        _, e_best = _refine(th0, thd0, mm, U0, hz)
        ok = e_best.reshape(len(todo), -1).max(axis=1) >= lev[todo]
        for i, good in zip(todo, ok, strict=True):
            if good:
                best[i] = trial[i]
                fails[i] = 0
            else:
                fails[i] += 1
        todo = todo[(fails[todo] < 2) & (trial[todo] > 1)]
    return best


def max_energy(states: Any, mass: Any, horizon: int, *, refine: bool = True) -> np.ndarray:
    """Largest shadow energy (J) any controller can have at some step ≤ ``horizon``."""
    s = _as_states(states)
    n = len(s)
    m = _as_masses(mass, n)
    T = int(horizon)
    if T < 0:
        raise ValueError(f"horizon must be >= 0, got {horizon!r}")
    e0 = _e_shadow(s[:, 0], s[:, 1])
    if T == 0:
        return _inertia(m) * e0
    prefixes = _prefixes(_prefix_len(T), T)
    U, E, _ = _greedy(s[:, 0], s[:, 1], m, prefixes, T, np.full(n, np.inf))
    e_best = E.max(axis=(1, 2))
    if refine:
        P = U.shape[1]
        keep = np.argsort(-E[:, :, -1], axis=1)[:, : min(8, P)]
        U0 = U[np.arange(n)[:, None], keep].reshape(-1, T)
        k = keep.shape[1]
        _, e_ref = _refine(
            np.repeat(s[:, 0], k), np.repeat(s[:, 1], k), np.repeat(m, k), U0, np.full(n * k, T)
        )
        e_best = np.maximum(e_best, e_ref.reshape(n, k).max(axis=1))
    return _inertia(m) * e_best
