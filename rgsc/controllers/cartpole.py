"""LQR balance for ``rgsc/CartPoleContinuous-v0``, designed for the true cart and pole masses.

The model is the env's own Euler step (:func:`rgsc.envs.cartpole.cartpole_step`: Gymnasium's
CartPole-v1 equations, pole half-length 0.5, ``polemass_length = m_p · 0.5``, τ = 0.02 s)
linearised at the upright equilibrium by central differences, which gives exactly the
discrete system the env integrates near upright:

    x_{t+1} = A x_t + B F_t,   A = I + τ A_c,  B = τ B_c,

with, for ``M = m_c + m_p`` and ``D = l (4/3 − m_p / M)``, ``θ̈ = (g θ − F/M) / D`` and
``ẍ = F/M − m_p l θ̈ / M``. The gain ``K`` minimises ``Σ x'Qx + R F²`` (discrete Riccati
equation, ``Q = diag(1, 1, 10, 1)`` on ``(x, ẋ, θ, θ̇)``, ``R = 0.01`` per N²): the force
stays well inside the 10 N limit for the env's start states, so saturation seldom binds.
The action is ``clip(−K x / force_mag, −1, 1)``, the agent's action space.
"""

from __future__ import annotations

import numpy as np

from rgsc.checks import check_positive
from rgsc.envs.cartpole import FORCE_MAG, cartpole_step


class CartPoleLQR:
    """Discrete LQR for one (cart, pole) mass setting; ``policy(obs) -> actions in [-1, 1]``."""

    def __init__(
        self,
        cart_mass: float = 1.0,
        pole_mass: float = 0.1,
        *,
        q: tuple[float, float, float, float] = (1.0, 1.0, 10.0, 1.0),
        r: float = 0.01,
    ):
        self.cart_mass = check_positive("cart_mass", cart_mass)
        self.pole_mass = check_positive("pole_mass", pole_mass)
        self.A, self.B = self.linearise()
        Q = np.diag(np.asarray(q, dtype=np.float64))
        R = np.array([[float(r)]])
        import scipy.linalg  # here: a report with its ceilings cached never builds one

        P = scipy.linalg.solve_discrete_are(self.A, self.B, Q, R)
        self.K = np.linalg.solve(self.B.T @ P @ self.B + R, self.B.T @ P @ self.A).ravel()

    def _step(self, x: np.ndarray, force: float) -> np.ndarray:
        new, _ = cartpole_step(tuple(x), force, self.cart_mass, self.pole_mass)
        return np.array(new, dtype=np.float64)

    def linearise(self, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the env's step at upright, by central differences (force in N)."""
        A = np.empty((4, 4))
        zero = np.zeros(4)
        for j in range(4):
            d = np.zeros(4)
            d[j] = eps
            A[:, j] = (self._step(zero + d, 0.0) - self._step(zero - d, 0.0)) / (2 * eps)
        B = ((self._step(zero, eps) - self._step(zero, -eps)) / (2 * eps)).reshape(4, 1)
        return A, B

    def force(self, obs: np.ndarray) -> np.ndarray:
        """Unclipped LQR force (N) for observations ``(n, 4)``."""
        return -(np.asarray(obs, dtype=np.float64) @ self.K)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 1:
            obs = obs[None]
        a = np.clip(self.force(obs) / FORCE_MAG, -1.0, 1.0)
        return a.astype(np.float32).reshape(-1, 1)
