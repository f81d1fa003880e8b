"""Stable-Baselines3's DDPG, set up as rgsc's: the peer learner of the learner check.

The learner check (``rgsc run learner_check``) asks whether the cart-pole runs that never
learn are a fault of rgsc's DDPG or of DDPG on this task. This module trains SB3's DDPG (its
TD3 with the twin critics, target smoothing and delayed updates off) on one fixed physics
setting with the settings of a run spec's :class:`rgsc.agents.DDPGConfig`: the same network
widths, learning rates, batch size, γ, τ, replay capacity, learning start and OU noise (SB3's
``OrnsteinUhlenbeckActionNoise`` with the same θ, σ and dt, reset at every episode's end).

Where SB3 cannot express one of rgsc's choices (``docs/decisions.md``, "Learner check"):

* **Critic shape.** rgsc's critic (Lillicrap's) joins the action at the second layer; SB3's
  ``ContinuousCritic`` concatenates it with the observation at the input.
* **Initialisation.** SB3 keeps PyTorch's default ``Linear`` init; rgsc uses Lillicrap's
  fan-in uniform with ``U[-3e-3, 3e-3]`` output layers.
* **Warm-up.** SB3 takes uniformly random actions for its first ``learning_starts`` steps;
  rgsc acts with actor + noise from the first step (updates start at the same count).
* **Budget.** SB3 stops at exactly the budget's env step; rgsc finishes the episode in which
  the count reaches it.
* **Learning rates.** SB3 gives actor and critic one rate; :class:`_DDPG` sets each its own.

Checkpoints and the final test use :func:`rgsc.evaluation.evaluate` on SB3's actor copied
into an rgsc :class:`~rgsc.agents.networks.Actor` (the same layers: ReLU, then ``tanh``), so
both learners are scored by one protocol, and the saved policy loads like any other.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from rgsc.agents import DDPGConfig
from rgsc.agents.config import resolve_device
from rgsc.agents.networks import Actor
from rgsc.agents.policy import Policy
from rgsc.names import setting_label


def _unsupported(config: DDPGConfig) -> list[str]:
    """The config's settings this peer does not reproduce (they must stay at rgsc's defaults)."""
    defaults = DDPGConfig()
    out = []
    for name in ("noise", "prioritized", "critic_weight_decay", "updates_per_step",
                 "noise_relative"):  # fmt: skip
        if getattr(config, name) != getattr(defaults, name):
            out.append(f"{name}={getattr(config, name)!r}")
    return out


def _make_ddpg_class():
    from stable_baselines3 import DDPG

    class _DDPG(DDPG):
        """SB3's DDPG with an actor and a critic learning rate of their own (SB3 sets one
        rate on both optimisers before every update)."""

        actor_lr: float = 1e-4
        critic_lr: float = 1e-3

        def _update_learning_rate(self, optimizers) -> None:
            for opt, lr in zip(optimizers, (self.actor_lr, self.critic_lr), strict=True):
                for group in opt.param_groups:
                    group["lr"] = lr

    return _DDPG


def actor_of(model: Any, env: gym.Env) -> Actor:
    """SB3's deterministic actor as an rgsc :class:`Actor` (a copy of its weights)."""
    layers = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)]
    space = env.action_space
    actor = Actor(
        int(np.prod(env.observation_space.shape)),
        int(np.prod(space.shape)),
        space.low,
        space.high,
        [layer.out_features for layer in layers[:-1]],
    )
    with torch.no_grad():
        for mine, theirs in zip([*actor.hidden, actor.out], layers, strict=True):
            mine.weight.copy_(theirs.weight.detach().cpu())
            mine.bias.copy_(theirs.bias.detach().cpu())
    actor.eval()
    return actor


@dataclass
class PeerResult:
    """What one SB3 run gives the run recorder (the shapes rgsc's trainer gives)."""

    policy: Policy
    curve: list[dict[str, Any]] = field(default_factory=list)
    env_steps: int = 0


def train_sb3_ddpg(
    env_id: str,
    physics: dict[str, float],
    config: DDPGConfig,
    *,
    seed: int,
    budget_steps: int = 0,
    budget_episodes: int = 0,
    eval_every_steps: int = 0,
    eval_every_episodes: int = 0,
    eval_hook: Callable[[Policy, int, int], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> PeerResult:
    """Train SB3's DDPG on ``env_id`` with ``physics`` fixed; return its policy and curve.

    ``eval_hook(policy, episode, env_step)`` is called at the end of the episode in which the
    env-step (or episode) count passes each multiple of the checkpoint spacing, as rgsc's
    trainer does.
    """
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    bad = _unsupported(config)
    if bad:
        raise ValueError(f"the SB3 peer trains rgsc's default DDPG only; got {', '.join(bad)}")
    if bool(budget_steps) == bool(budget_episodes):
        raise ValueError(
            f"give budget_steps or budget_episodes, got {budget_steps!r} and {budget_episodes!r}"
        )
    env = gym.make(env_id, **physics)
    act_dim = int(np.prod(env.action_space.shape))
    noise = OrnsteinUhlenbeckActionNoise(
        mean=np.zeros(act_dim),
        sigma=config.ou_sigma * np.ones(act_dim),
        theta=config.ou_theta,
        dt=config.ou_dt,
    )
    cls = _make_ddpg_class()
    cls.actor_lr, cls.critic_lr = config.actor_lr, config.critic_lr
    model = cls(
        "MlpPolicy",
        env,
        learning_rate=config.critic_lr,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        train_freq=1,
        gradient_steps=1,
        action_noise=noise,
        policy_kwargs={"net_arch": list(config.hidden_sizes)},
        seed=seed,
        device=resolve_device(config.device),
        verbose=0,
    )
    result = PeerResult(policy=Policy(actor_of(model, env)))
    label = setting_label(physics)
    t_start = time.perf_counter()
    train_env = model.get_env()

    class _Record(BaseCallback):
        """Logs each finished episode as a curve row and runs the checkpoints."""

        def __init__(self) -> None:
            super().__init__()
            self.mark = eval_every_steps or eval_every_episodes

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if not done:
                    continue
                ep = info["episode"]
                n = len(result.curve) + 1
                result.curve.append({
                    "episode": n, "env_step": int(self.num_timesteps), "setting_index": 0,
                    "setting": label, **{k: float(v) for k, v in physics.items()},
                    "return": float(ep["r"]), "length": int(ep["l"]), "bandit_step": 0,
                    "wall_time": time.perf_counter() - t_start,
                })  # fmt: skip
                count = self.num_timesteps if eval_every_steps else n
                if eval_hook is not None and self.mark and count >= self.mark:
                    eval_hook(Policy(actor_of(model, env)), n, int(self.num_timesteps))
                    while self.mark <= count:
                        self.mark += eval_every_steps or eval_every_episodes
                if budget_episodes and n >= budget_episodes:
                    return False
            if progress is not None and self.num_timesteps % 1000 == 0:
                progress(int(self.num_timesteps), budget_steps or budget_episodes)
            return True

    # An episode budget has no step count: learn() stops when the callback says so.
    total = budget_steps or 10**12
    model.learn(total, callback=_Record(), progress_bar=False)
    train_env.close()
    result.policy = Policy(actor_of(model, env))
    result.env_steps = int(model.num_timesteps)
    env.close()
    return result
