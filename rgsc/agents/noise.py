"""Exploration noise for DDPG, driven by an explicit ``numpy.random.Generator``.

Every process keeps its state in a preallocated array and draws into a preallocated
buffer, so sampling in the training loop allocates nothing. ``sample(n)`` returns an
``(n, act_dim)`` view that is overwritten by the next call: add it to the action at once.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np


class ActionNoise(Protocol):
    """What :class:`rgsc.agents.ddpg.DDPG` needs from a noise process."""

    def reset(self) -> None:
        """Start a new episode (OU: back to the mean)."""

    def sample(self, n: int = 1) -> np.ndarray:
        """``(n, act_dim)`` noise; a view valid until the next call."""

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class _NoiseBase:
    def __init__(self, act_dim: int, rng: np.random.Generator):
        self.act_dim = int(act_dim)
        self.rng = rng
        self._eps = np.zeros((1, self.act_dim), dtype=np.float64)

    def _draw(self, n: int) -> np.ndarray:
        if self._eps.shape[0] != n:
            self._eps = np.zeros((n, self.act_dim), dtype=np.float64)
        self.rng.standard_normal(out=self._eps)
        return self._eps

    def reset(self) -> None:
        pass

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]


class OrnsteinUhlenbeckNoise(_NoiseBase):
    """Ornstein-Uhlenbeck process, discretised as in Emami's DDPG (and OpenAI baselines).

    ``x ← x + θ (μ − x) dt + σ √dt · N(0, 1)``, starting at ``x = μ`` after each
    :meth:`reset`. With Emami's ``dt = 1e-2`` the noise is a slowly drifting offset
    (correlation time ``1 / (θ dt)`` ≈ 667 steps, stationary std ``σ / √(2θ)`` ≈ 0.55).
    """

    def __init__(
        self,
        act_dim: int,
        rng: np.random.Generator,
        *,
        theta: float = 0.15,
        sigma: float = 0.3,
        dt: float = 1e-2,
        mu: float = 0.0,
    ):
        super().__init__(act_dim, rng)
        self.theta = float(theta)
        self.sigma = float(sigma)
        self.dt = float(dt)
        self.mu = float(mu)
        self._decay = 1.0 - self.theta * self.dt
        self._scale = self.sigma * math.sqrt(self.dt)
        self.x = np.full((1, self.act_dim), self.mu, dtype=np.float64)

    def reset(self) -> None:
        self.x[...] = self.mu

    def sample(self, n: int = 1) -> np.ndarray:
        if self.x.shape[0] != n:
            self.x = np.full((n, self.act_dim), self.mu, dtype=np.float64)
        eps = self._draw(n)
        # x = μ + (1 − θ dt)(x − μ) + σ √dt ε, in place.
        self.x -= self.mu
        self.x *= self._decay
        self.x += self.mu
        eps *= self._scale
        self.x += eps
        return self.x

    def state_dict(self) -> dict[str, Any]:
        return {**super().state_dict(), "x": self.x.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.x = np.array(state["x"], dtype=np.float64).reshape(-1, self.act_dim)


class GaussianNoise(_NoiseBase):
    """Independent ``N(0, σ²)`` noise each step."""

    def __init__(self, act_dim: int, rng: np.random.Generator, *, sigma: float = 0.1):
        super().__init__(act_dim, rng)
        self.sigma = float(sigma)

    def sample(self, n: int = 1) -> np.ndarray:
        eps = self._draw(n)
        eps *= self.sigma
        return eps


class NoNoise(_NoiseBase):
    """No exploration noise (zeros)."""

    def sample(self, n: int = 1) -> np.ndarray:
        if self._eps.shape[0] != n:
            self._eps = np.zeros((n, self.act_dim), dtype=np.float64)
        return self._eps


def make_noise(
    kind: str,
    act_dim: int,
    rng: np.random.Generator,
    *,
    ou_theta: float = 0.15,
    ou_sigma: float = 0.3,
    ou_dt: float = 1e-2,
    gaussian_sigma: float = 0.1,
) -> _NoiseBase:
    """Build the noise process named ``kind`` (``"ou"``, ``"gaussian"`` or ``"none"``)."""
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(act_dim, rng, theta=ou_theta, sigma=ou_sigma, dt=ou_dt)
    if kind == "gaussian":
        return GaussianNoise(act_dim, rng, sigma=gaussian_sigma)
    if kind == "none":
        return NoNoise(act_dim, rng)
    raise ValueError(f"noise must be 'ou', 'gaussian' or 'none', got {kind!r}")
