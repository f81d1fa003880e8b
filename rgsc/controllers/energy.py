r"""The energies of ``rgsc/Pendulum-v0`` that the swing-up bound works with.

**Dynamics.** One env step (``rgsc.envs.pendulum.pendulum_step``; dt ``h = 0.05``) is a
symplectic Euler step of ``θ̈ = a sin θ + b u`` with ``a = 3g/(2l) = 15`` and
``b = 3/(m l²)``: ``θ̇' = clip(θ̇ + h (a sin θ + b u), ±8)``, then ``θ' = θ + h θ̇'``.
θ = 0 is upright and ``|u| ≤ u_max = 2``. Mass enters only through ``b``.

**Energy.** The rod's mechanical energy is ``E = ½ I θ̇² + m g (l/2) cos θ`` with ``I = m l²/3``;
it satisfies ``dE/dt = u θ̇`` along the continuous dynamics, and the upright state at rest has
``E_up = m g l/2``. Divided by ``I`` it is ``e = ½ θ̇² + a cos θ`` (units s⁻²), ``e_up = a``.
Gym's integrator, however, does not conserve ``e``: along a free swing close to the separatrix
``e`` oscillates by about 4.5 (±15 % of ``e_up``) within each swing, so ``e ≥ a`` can hold
mid-swing for a pendulum that cannot reach the top. The quantity the integrator conserves is
its *shadow* (modified) energy; to second order in ``h`` it is

    ẽ = ½ θ̇² + a cos θ + (h/2) a θ̇ sin θ + (h²/12)(a² sin² θ − a θ̇² cos θ),

which drifts by at most about 0.017 over free swings up to the separatrix. Its value at
upright and at rest is still ``a``. rgsc therefore defines *upright energy reached* as
``ẽ ≥ a`` (in joules ``Ẽ = I ẽ ≥ E_up``; :func:`shadow_energy`, :func:`mechanical_energy`,
:func:`upright_energy`).

**Least energy at an angle.** For a state with ``|θ| ≤ α`` (``α < π``),

    ẽ ≥ ẽ_min(α) = a cos α + (h²/12) a² sin² α − ((h/2) a sin α)² / (4 (½ − (h²/12) a cos α)),

the minimum of ẽ over θ̇ at that angle (ẽ is a convex quadratic in θ̇ since
``½ − (h²/12) a cos α > 0``); ``ẽ_min`` decreases on ``[0, π]``, and
:func:`min_angle_for_energy` inverts it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rgsc.checks import check_positive
from rgsc.envs.pendulum import DT, GRAVITY, LENGTH

#: ``a = 3 g / (2 l)``: the gravity term of θ̈ (s⁻²); also the normalised upright energy.
A_GRAV = 1.5 * GRAVITY / LENGTH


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


# -- inputs: start states, masses and energy levels, checked ----------------------------------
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
