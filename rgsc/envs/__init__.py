"""Gymnasium environments whose physics change between episodes.

Registered on ``import rgsc``:

========================== ======================== ==========================
id                         physics keywords         paper's values
========================== ======================== ==========================
rgsc/Pendulum-v0           mass                     1..10
rgsc/CartPoleContinuous-v0 cart_mass, pole_mass     cart {1,3,5}, pole {.1,.25,.5,1}
rgsc/PymunkPendulum-v0     mass                     1..10
rgsc/BallPush-v0           mass                     2..10
========================== ======================== ==========================
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from rgsc.checks import check_choice

#: id -> (entry point, max episode steps, physics keywords)
ENVS: dict[str, tuple[str, int, tuple[str, ...]]] = {
    "rgsc/Pendulum-v0": ("rgsc.envs.pendulum:PendulumEnv", 300, ("mass",)),
    "rgsc/CartPoleContinuous-v0": (
        "rgsc.envs.cartpole:ContinuousCartPoleEnv",
        500,
        ("cart_mass", "pole_mass"),
    ),
    "rgsc/PymunkPendulum-v0": ("rgsc.envs.pymunk_pendulum:PymunkPendulumEnv", 300, ("mass",)),
    "rgsc/BallPush-v0": ("rgsc.envs.ball_push:BallPushEnv", 200, ("mass",)),
}


def register_envs() -> None:
    """Register every rgsc env with Gymnasium (idempotent)."""
    for env_id, (entry_point, steps, _) in ENVS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


def physics_keys(env_id: str) -> tuple[str, ...]:
    """The physics keywords of ``env_id``; ``ValueError`` naming it if it is unknown."""
    return ENVS[check_choice("env", env_id, ENVS)][2]


register_envs()

from rgsc.envs.batch import BatchEnv, SerialBatch, make_batch  # noqa: E402

__all__ = ["ENVS", "BatchEnv", "SerialBatch", "make_batch", "physics_keys", "register_envs"]
