"""The two DDPGs under test, built alike: rgsc's and Stable-Baselines3's, on the pendulum."""

from __future__ import annotations

from typing import Any

from benchmarks.bench.config import (
    ACTOR_LR,
    BATCH,
    BUFFER,
    CRITIC_LR,
    ENV_ID,
    GAMMA,
    HIDDEN,
    LEARNING_STARTS,
    OU_DT,
    OU_SIGMA,
    OU_THETA,
    TAU,
)


def make_env(ep_len: int | None):
    import gymnasium as gym

    import rgsc  # noqa: F401  (registers the envs)

    kw: dict[str, Any] = {"mass": 1.0}
    if ep_len:
        kw["max_episode_steps"] = int(ep_len)
    return gym.make(ENV_ID, **kw)


def rgsc_agent(seed: int):
    from rgsc.agents import DDPG, DDPGConfig

    cfg = DDPGConfig(
        actor_lr=ACTOR_LR,
        critic_lr=CRITIC_LR,
        tau=TAU,
        gamma=GAMMA,
        batch_size=BATCH,
        buffer_size=BUFFER,
        hidden_sizes=HIDDEN,
        noise="ou",
        ou_sigma=OU_SIGMA,
        ou_theta=OU_THETA,
        ou_dt=OU_DT,
        learning_starts=LEARNING_STARTS,
        updates_per_step=1,
        device="cpu",
        torch_threads=1,
    )
    return DDPG.for_env(ENV_ID, cfg, seed)


def sb3_model(env, seed: int, flush_denormal: bool = False):
    """SB3's DDPG with rgsc's hyper-parameters, as far as SB3 allows.

    Same: net_arch [400, 300] for actor and critic, batch 64, buffer 1e6, train_freq 1,
    gradient_steps 1, learning_starts 64, γ, τ, OU θ and dt, and the two learning rates
    (SB3 has one ``learning_rate``; a two-line subclass gives the actor 1e-4 and the critic
    1e-3 as rgsc). Different, by SB3's design: SB3 works in actions rescaled to [-1, 1] and
    adds the noise there, so σ = 0.3 N·m is σ = 0.15 for the pendulum's ±2 torque; its
    critic takes the action at the input layer (rgsc: at the second layer, as the paper);
    its first ``learning_starts`` actions are uniform random (rgsc: the noisy actor);
    PyTorch's default init (rgsc: fan-in uniform); Adam with default (for-loop) kernels.
    """
    import numpy as np
    import torch
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.utils import update_learning_rate

    torch.set_num_threads(1)
    if flush_denormal:
        torch.set_flush_denormal(True)

    class TwoRateDDPG(SB3DDPG):
        def _update_learning_rate(self, optimizers) -> None:  # noqa: ARG002
            update_learning_rate(self.actor.optimizer, ACTOR_LR)
            update_learning_rate(self.critic.optimizer, CRITIC_LR)

    half_range = float((env.action_space.high - env.action_space.low)[0] / 2.0)
    noise = OrnsteinUhlenbeckActionNoise(
        mean=np.zeros(1),
        sigma=np.full(1, OU_SIGMA / half_range),
        theta=OU_THETA,
        dt=OU_DT,
    )
    return TwoRateDDPG(
        "MlpPolicy",
        env,
        learning_rate=CRITIC_LR,
        buffer_size=BUFFER,
        learning_starts=LEARNING_STARTS,
        batch_size=BATCH,
        tau=TAU,
        gamma=GAMMA,
        train_freq=1,
        gradient_steps=1,
        action_noise=noise,
        policy_kwargs={"net_arch": {"pi": list(HIDDEN), "qf": list(HIDDEN)}},
        device="cpu",
        seed=seed,
        verbose=0,
    )
