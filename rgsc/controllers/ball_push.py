"""Goal-seeking controller for ``rgsc/BallPush-v0`` that knows the ball's mass and the drag.

The ball obeys ``m v̇ = F − m c v`` (linear drag ``c = 0.5`` /s, pymunk's ``Space.damping``;
the force ``F = 10 · action`` per axis, the agent's action box). The controller tracks a
velocity profile towards the goal that a time-optimal mover would follow, then cancels
the drag:

* distance ``d = |g − p|`` along the direction ``ê`` to the goal; the braking deceleration
  that full force guarantees is ``a_b = F_max / m`` (the box contains the unit disc), of which
  ``brake_fraction = 0.7`` is budgeted, the rest being margin for the discrete steps;
* reference speed ``v_ref = min(√(2 a_b d), k_p d)``: the largest speed from which the ball
  can still stop at the goal, blended into a proportional approach (``k_p = 2`` /s) so that
  it settles without chattering;
* force ``F = m (k_v (v_ref ê − v) + c v)`` with ``k_v = 8`` /s (``k_v · dt = 0.4``), i.e. a
  velocity servo whose gain scales with the mass, plus drag compensation;
* the action ``F / F_max`` is scaled down as a whole (direction kept) if a component would
  leave ``[−1, 1]``.
"""

from __future__ import annotations

import numpy as np

from rgsc.checks import check_positive
from rgsc.envs.ball_push import BallPushEnv


class BallPushController:
    """Velocity-profile goal seeking for one ball mass; ``policy(obs) -> actions (n, 2)``."""

    def __init__(
        self,
        mass: float = 2.0,
        *,
        drag: float = 0.5,
        k_p: float = 2.0,
        k_v: float = 8.0,
        brake_fraction: float = 0.7,
    ):
        self.mass = check_positive("mass", mass)
        if not np.isfinite(drag) or drag < 0:
            raise ValueError(f"drag must be a finite number >= 0, got {drag!r}")
        self.drag = float(drag)
        self.max_force = BallPushEnv.MAX_FORCE
        self.k_p, self.k_v = float(k_p), float(k_v)
        self.brake = float(brake_fraction) * self.max_force / self.mass

    def force(self, obs: np.ndarray) -> np.ndarray:
        """The unlimited force ``(n, 2)`` the profile asks for."""
        obs = np.asarray(obs, dtype=np.float64)
        err = obs[:, 0:2] - obs[:, 2:4]
        vel = obs[:, 4:6]
        d = np.hypot(err[:, 0], err[:, 1])
        unit = err / np.maximum(d, 1e-9)[:, None]
        v_ref = np.minimum(np.sqrt(2.0 * self.brake * d), self.k_p * d)
        v_des = unit * v_ref[:, None]
        return self.mass * (self.k_v * (v_des - vel) + self.drag * vel)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 1:
            obs = obs[None]
        a = self.force(obs) / self.max_force
        scale = np.maximum(1.0, np.abs(a).max(axis=1))
        return (a / scale[:, None]).astype(np.float32)
