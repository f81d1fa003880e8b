r"""What the physics allows on ``rgsc/Pendulum-v0``: the fastest swing-up and its consequences.

Under Gymnasium's pendulum dynamics with a torque limit of 2 whatever the mass, a heavy
pendulum that starts near the bottom cannot reach the top within the episode, whatever the
controller. This module computes, for any start state and mass, the fewest steps any
controller needs to reach *upright energy*, and from that a lower bound on the maximum
deviation from upright over the protocol's success window. With it a reproduction can tell
failures of the learner from failures of the physics.

Derivation
----------
**Dynamics.** One env step (``rgsc.envs.pendulum.pendulum_step``; dt ``h = 0.05``) is a
symplectic Euler step of ``θ̈ = a sin θ + b u`` with ``a = 3g/(2l) = 15`` and
``b = 3/(m l²)``: ``θ̇' = clip(θ̇ + h (a sin θ + b u), ±8)``, then ``θ' = θ + h θ̇'``.
θ = 0 is upright and ``|u| ≤ u_max = 2``. Mass enters only through ``b``.

**Energy.** The rod's mechanical energy is ``E = ½ I θ̇² + m g (l/2) cos θ`` with ``I = m l²/3``;
it satisfies ``dE/dt = u θ̇`` along the continuous dynamics, and the upright state at rest has
``E_up = m g l/2``. Divided by ``I`` it is ``e = ½ θ̇² + a cos θ`` (units s⁻²), ``e_up = a``.
Gym's integrator, however, does not conserve ``e``: along a free swing close to the separatrix
``e`` oscillates by about 4.5 (±2.2, i.e. ±15 % of ``e_up``) within each swing, so ``e ≥ a``
can hold mid-swing for a pendulum that cannot reach the top. The quantity the integrator
conserves is its *shadow* (modified) energy; to second order in ``h`` it is

    ẽ = ½ θ̇² + a cos θ + (h/2) a θ̇ sin θ + (h²/12)(a² sin² θ − a θ̇² cos θ),

which drifts by at most about 0.017 over free swings up to the separatrix (measured), 300 times
less. Its value at upright and at rest is still ``a``. rgsc therefore defines *upright energy
reached* as ``ẽ ≥ a`` (in joules ``Ẽ = I ẽ ≥ E_up``; :func:`shadow_energy`,
:func:`mechanical_energy`, :func:`upright_energy`). All computations use the env's own step
function, float32 torque included, so they are exact for the simulated system.

**Fastest swing-up.** ``steps_to_upright`` is the fewest steps after which some admissible
torque sequence has ``ẽ ≥ a``. Continuous-time intuition says pump with ``u = u_max sign θ̇``
(``dE/dt = u θ̇`` is then maximal); in discrete time that rule is not optimal (at mass 1 from
near the bottom it needs 45 steps where 39 suffice), so :func:`steps_to_energy` does:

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

**Verification** (``tests/test_controllers.py``; numbers from ``docs/decisions.md``). On 150
random problems (start states as the env draws them, masses 1–10, horizons 5–18) the refined
maximum of ``ẽ`` equals the exhaustive maximum over all ``2^T`` bang-bang sequences in 148;
in one it is 0.0013 below and in one above (both at ``ẽ`` of 18–23, beyond upright energy,
where the speed clip makes an intermediate torque worth more than ±2); on the 54 with
horizons ≤ 9 it is never below the exhaustive maximum over ``{−2, −1, 0, 1, 2}^T``. The
fewest steps to random energy levels equal exhaustive search in 35 of 35 problems, and on the
protocol's start states the tests check them against exhaustive search (horizons ≤ 17) and
against all ±2 sequences with ≤ 3 switches (mass 1, 33–39 steps). On long horizons a
near-exhaustive search (every bang-bang sequence, states merged on a 0.002 rad × 0.004 rad/s
grid, up to 4 million states) agrees: mass 1 episode 3, 39 steps; mass 2 episode 5, 76;
mass 4 episode 3, 158; largest ``ẽ`` by step 201 at mass 6, 11.6694 (search) vs 11.6712
(refined) for episode 0 and 7.2943 vs 7.2943 for episode 3. The bound is a numerical
optimum, not a proof; :func:`bound_for_states` therefore adds ``energy_margin`` (default 0.05
in ``ẽ``: about 3× the drift of ``ẽ`` plus the worst shortfall seen) before turning energy
into an angle, so that the deviation bound errs on the safe side.

**From energy to the success window.** The protocol (``rgsc.evaluation.pendulum_success``)
looks at the states after steps ``s₀ = 201, …, 300`` of each of the 6 test episodes: an
episode's score is the largest ``|θ|`` there, a trial succeeds on a test mass when the mean of
the 6 scores is below 15°. For a state with ``|θ| ≤ α`` (``α < π``),

    ẽ ≥ ẽ_min(α) = a cos α + (h²/12) a² sin² α − ((h/2) a sin α)² / (4 (½ − (h²/12) a cos α)),

the minimum of ẽ over θ̇ at that angle (ẽ is a convex quadratic in θ̇ since
``½ − (h²/12) a cos α > 0``); ``ẽ_min`` decreases on ``[0, π]``. If ``ẽ*`` is the
largest shadow energy any controller can have at a step ≤ ``s₀`` (:func:`max_energy`; at
least ``a`` when upright energy can be reached by then, and the bound is then 0), every
reachable state at step ``s₀`` has ``ẽ_min(|θ|) ≤ ẽ ≤ ẽ*``, so
``|θ_{s₀}| ≥ ẽ_min⁻¹(ẽ* + margin)``, and the episode's score, which includes step ``s₀``, is
at least that angle. A trial can only succeed if the mean of these per-episode lower bounds
is below 15°: ``achievable``. All trials of a training
configuration see the same 6 start states, so the best success *rate* any controller can
reach on that test mass is 0 when not achievable, and at most 1 otherwise
(``best_success_rate``); whether 1 is actually reached is for a controller to show
(:mod:`rgsc.controllers.pendulum`, measured by :mod:`rgsc.controllers.ceiling`).

The bound is only a necessary condition: reaching upright energy by step 201 does not make
holding the pendulum within 15° possible, so there could be a gap between "achievable" and
"reached by the reference controller". On the protocol's start states there is none: both
give test masses 1–5 (``docs/decisions.md``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rgsc.envs.base import check_positive
from rgsc.envs.pendulum import (
    DT,
    GRAVITY,
    LENGTH,
    MAX_SPEED,
    MAX_TORQUE,
    pendulum_dynamics,
    pendulum_step,
    torque_coef,
)
from rgsc.evaluation import N_EPISODES, PENDULUM_EPISODE_STEPS, THRESHOLD_DEG, WINDOW, eval_seeds

ENV_ID = "rgsc/Pendulum-v0"
#: ``a = 3 g / (2 l)``: the gravity term of θ̈ (s⁻²); also the normalised upright energy.
A_GRAV = 1.5 * GRAVITY / LENGTH


_GAMMAS = np.array([1.0, 0.5, 0.25, 0.125, 1 / 16, 1 / 32, 1 / 64, 1 / 128])


# ----------------------------------------------------------------------------- energies
def _inertia(mass: Any) -> Any:
    return np.asarray(mass, dtype=np.float64) * LENGTH**2 / 3.0


def _e_mech(th: Any, thd: Any) -> Any:
    return 0.5 * thd**2 + A_GRAV * np.cos(th)


def _e_shadow(th: Any, thd: Any, h: float = DT) -> Any:
    s, c = np.sin(th), np.cos(th)
    a = A_GRAV
    return (
        0.5 * thd**2
        + a * c
        + 0.5 * h * a * thd * s
        + h * h / 12.0 * (a * a * s * s - a * c * thd**2)
    )


def _grad_e_shadow(th: Any, thd: Any, h: float = DT) -> tuple[Any, Any]:
    s, c = np.sin(th), np.cos(th)
    a = A_GRAV
    d_th = -a * s + 0.5 * h * a * thd * c + h * h / 12.0 * (2 * a * a * s * c + a * s * thd**2)
    d_thd = thd + 0.5 * h * a * s - h * h / 6.0 * a * c * thd
    return d_th, d_thd


def mechanical_energy(theta: Any, theta_dot: Any, mass: Any) -> Any:
    """``½ (m l²/3) θ̇² + m g (l/2) cos θ`` in joules (θ = 0 upright)."""
    return _inertia(mass) * _e_mech(np.asarray(theta), np.asarray(theta_dot))


def shadow_energy(theta: Any, theta_dot: Any, mass: Any, dt: float = DT) -> Any:
    """The energy gym's integrator (step ``dt``) conserves, to second order, in joules."""
    return _inertia(mass) * _e_shadow(np.asarray(theta), np.asarray(theta_dot), dt)


def upright_energy(mass: Any) -> Any:
    """Energy of the upright state at rest, ``m g l / 2`` (both energies agree there)."""
    return np.asarray(mass, dtype=np.float64) * GRAVITY * LENGTH / 2.0


def _e_min(alpha: Any, h: float = DT) -> Any:
    """Least normalised shadow energy of a state at angle ``alpha`` (minimised over θ̇)."""
    s, c = np.sin(alpha), np.cos(alpha)
    a = A_GRAV
    beta = 0.5 * h * a * s
    quad = 0.5 - h * h / 12.0 * a * c
    return a * c + h * h / 12.0 * a * a * s * s - beta * beta / (4.0 * quad)


_ALPHA_GRID = np.linspace(0.0, math.pi, 200_001)
_EMIN_GRID = _e_min(_ALPHA_GRID)  # strictly decreasing (checked in the tests)


def min_angle_for_energy(e_norm: Any) -> Any:
    """Smallest ``|θ|`` (rad) a state with normalised shadow energy ≤ ``e_norm`` can have."""
    e = np.asarray(e_norm, dtype=np.float64)
    # np.interp needs increasing x: reverse the decreasing grid.
    return np.interp(e, _EMIN_GRID[::-1], _ALPHA_GRID[::-1], left=math.pi, right=0.0)


# ----------------------------------------------------------------------------- checks
def _as_states(states: Any) -> np.ndarray:
    s = np.asarray(states, dtype=np.float64)
    if s.ndim == 1:
        s = s.reshape(1, -1)
    if s.ndim != 2 or s.shape[1] != 2 or not np.all(np.isfinite(s)):
        raise ValueError(f"start states must be finite (θ, θ̇) pairs, got {states!r}")
    return s


def _as_masses(mass: Any, n: int) -> np.ndarray:
    m = np.asarray(mass, dtype=np.float64)
    if m.ndim == 0:
        m = np.full(n, check_positive("mass", float(m)))
    else:
        if m.shape != (n,):
            raise ValueError(f"need one mass or {n} masses, got {mass!r}")
        for v in m:
            check_positive("mass", v)
    return m


def _level_norm(level: Any, masses: np.ndarray) -> np.ndarray:
    if level is None:
        return np.full(masses.shape, A_GRAV)
    lv = np.asarray(level, dtype=np.float64)
    if not np.all(np.isfinite(lv)):
        raise ValueError(f"energy level must be finite, got {level!r}")
    return np.broadcast_to(lv, masses.shape) / _inertia(masses)


# ----------------------------------------------------------------------------- dynamics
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


# ----------------------------------------------------------------------------- public API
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


def eval_start_states(n_episodes: int = N_EPISODES, offset: int = 0) -> np.ndarray:
    """Start states ``(n, 2)`` of ``reset(seed)`` for ``eval_seeds(n, offset)`` (offset 0: the
    protocol's test starts)."""
    import gymnasium as gym

    import rgsc  # noqa: F401  (registers the envs)

    env = gym.make(ENV_ID).unwrapped
    out = []
    for seed in eval_seeds(n_episodes, offset):
        env.reset(seed=seed)
        out.append(np.array(env.state, dtype=np.float64))
    return np.stack(out)


@dataclass(frozen=True)
class PendulumBound:
    """What any controller can reach on one test mass from given start states."""

    mass: float
    start_states: np.ndarray
    """``(n, 2)`` ``(θ, θ̇)``, θ = 0 upright."""
    steps_to_upright: np.ndarray
    """``(n,)`` fewest steps to upright (shadow) energy; ``-1``: not within ``max_steps``."""
    max_energy_at_window: np.ndarray
    """``(n,)`` largest shadow energy (J) reachable by the window's first step."""
    min_window_deviation_deg: np.ndarray
    """``(n,)`` lower bound on each episode's max deviation over the window (degrees)."""
    mean_min_deviation_deg: float
    """The protocol's statistic (mean over episodes) for those lower bounds."""
    achievable: bool
    """Whether the protocol's mean can be below the threshold for some controller."""
    threshold_deg: float

    @property
    def best_success_rate(self) -> float:
        """Upper bound on the success rate of any controller over trials (same start states)."""
        return 1.0 if self.achievable else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "mass": self.mass,
            "steps_to_upright": [int(v) for v in self.steps_to_upright],
            "min_window_deviation_deg": [float(v) for v in self.min_window_deviation_deg],
            "mean_min_deviation_deg": self.mean_min_deviation_deg,
            "achievable": self.achievable,
            "best_success_rate": self.best_success_rate,
        }


def bound_for_states(
    states: Any,
    mass: float,
    *,
    threshold_deg: float = THRESHOLD_DEG,
    window: int = WINDOW,
    episode_steps: int = PENDULUM_EPISODE_STEPS,
    energy_margin: float = 0.05,
    max_steps: int = 2000,
) -> PendulumBound:
    """The bound for arbitrary start states ``(n, 2)`` on one mass (see the module docstring)."""
    s = _as_states(states)
    m = check_positive("mass", mass)
    if not 1 <= int(window) <= int(episode_steps):
        raise ValueError(f"window must be in 1..{episode_steps}, got {window!r}")
    first_window_step = int(episode_steps) - int(window) + 1
    steps = steps_to_energy(s, m, max_steps=max_steps)
    late = (steps < 0) | (steps > first_window_step)
    inertia = float(_inertia(m))
    e_star = np.full(len(s), A_GRAV * inertia)
    dev = np.zeros(len(s))
    if late.any():
        e_star[late] = max_energy(s[late], m, first_window_step)
        dev[late] = np.degrees(min_angle_for_energy(e_star[late] / inertia + energy_margin))
    mean_dev = float(dev.mean())
    return PendulumBound(
        mass=m,
        start_states=s,
        steps_to_upright=steps,
        max_energy_at_window=e_star,
        min_window_deviation_deg=dev,
        mean_min_deviation_deg=mean_dev,
        achievable=bool(mean_dev < threshold_deg),
        threshold_deg=float(threshold_deg),
    )


def pendulum_bound(
    test_masses: Iterable[float] = tuple(float(m) for m in range(1, 11)),
    n_episodes: int = N_EPISODES,
    **kwargs: Any,
) -> list[PendulumBound]:
    """:func:`bound_for_states` on the protocol's start states, for each test mass."""
    states = eval_start_states(n_episodes)
    return [bound_for_states(states, float(m), **kwargs) for m in test_masses]
