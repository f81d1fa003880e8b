"""Model-based reference controllers and the physical ceilings they measure.

A reference controller reads the *true* physics setting of one environment, uses the agent's
action limits, and is called like a trained policy: ``policy(obs) -> actions`` on a batch of
observations, vectorised with numpy. Since it knows one setting, it is evaluated one test
setting at a time (:func:`rgsc.controllers.ceiling.ceiling_rows`), which gives the "ceiling"
row beside learned policies.

=========================== ================================= =========================
env id                      controller                        physics keywords
=========================== ================================= =========================
rgsc/Pendulum-v0            energy pumping + LQR (gym model)   mass
rgsc/PymunkPendulum-v0      energy pumping + LQR (pymunk)      mass
rgsc/CartPoleContinuous-v0  discrete LQR on the env's step     cart_mass, pole_mass
rgsc/BallPush-v0            velocity profile + drag cancel     mass
=========================== ================================= =========================

On the gym pendulum, :mod:`rgsc.controllers.swing_up` gives the fastest possible swing-up
(with the energies of :mod:`rgsc.controllers.energy`), and :mod:`rgsc.controllers.bound`
whether the protocol can be met at all on each test mass.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from rgsc.checks import check_positive
from rgsc.controllers.ball_push import BallPushController
from rgsc.controllers.cartpole import CartPoleLQR
from rgsc.controllers.pendulum import ENGINES, PendulumController
from rgsc.rollout import Policy

#: env id -> physics keywords and their defaults (the envs' ``PHYSICS_DEFAULTS``).
CONTROLLED_ENVS: dict[str, dict[str, float]] = {
    "rgsc/Pendulum-v0": {"mass": 1.0},
    "rgsc/PymunkPendulum-v0": {"mass": 1.0},
    "rgsc/CartPoleContinuous-v0": {"cart_mass": 1.0, "pole_mass": 0.1},
    "rgsc/BallPush-v0": {"mass": 2.0},
}


def check_physics(env_id: str, physics: Mapping[str, Any] | None) -> dict[str, float]:
    """``physics`` completed with the env's defaults; ``ValueError`` naming any bad value."""
    if env_id not in CONTROLLED_ENVS:
        known = ", ".join(CONTROLLED_ENVS)
        raise ValueError(f"no reference controller for env {env_id!r} (known: {known})")
    if physics is None:
        physics = {}
    if not isinstance(physics, Mapping):
        raise ValueError(f"physics must be a mapping of parameter -> value, got {physics!r}")
    defaults = CONTROLLED_ENVS[env_id]
    out = dict(defaults)
    for name, value in physics.items():
        if name not in defaults:
            known = ", ".join(defaults)
            raise ValueError(f"unknown physics parameter {name!r} for {env_id} (known: {known})")
        out[name] = check_positive(name, value)
    return out


def make_controller(env_id: str, physics: Mapping[str, Any] | None = None) -> Policy:
    """The reference controller of ``env_id`` for one physics setting (missing keys: defaults)."""
    p = check_physics(env_id, physics)
    if env_id in ENGINES:
        return PendulumController(p["mass"], ENGINES[env_id])
    if env_id == "rgsc/CartPoleContinuous-v0":
        return CartPoleLQR(p["cart_mass"], p["pole_mass"])
    return BallPushController(p["mass"])


__all__ = [
    "CONTROLLED_ENVS",
    "BallPushController",
    "CartPoleLQR",
    "PendulumController",
    "check_physics",
    "make_controller",
]
