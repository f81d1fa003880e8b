"""DDPG (Lillicrap et al., 2016) as the paper ran it: Patrick Emami's DDPG, with optional PER.

Per env step: act with the actor plus exploration noise (clipped to the action bounds),
store ``(s, a, r, s', terminated)``, and once the buffer holds ``learning_starts``
transitions run ``updates_per_step`` updates (:meth:`DDPG.reference_update`):

* critic: minimise ``w · (y − Q(s, a))²`` with ``y = r + γ (1 − terminated) Q'(s', μ'(s'))``
  (``w = 1`` unless prioritized). A time-limit truncation is *not* terminal, so it never
  cuts the bootstrap;
* actor: maximise ``Q(s, μ(s))``, i.e. follow ``∇_a Q · ∇_θ μ`` averaged over the batch;
* targets: ``θ' ← τ θ + (1 − τ) θ'``.

The same update also exists in C++ (:mod:`rgsc.agents.native`), bit-identical, used on the
CPU where it builds. Everything random is drawn from generators owned by the agent (a
``torch.Generator`` for the initial weights, ``numpy`` Generators for noise and replay), so
the same config and seed give bit-identical weights on the same machine. The config is
:mod:`rgsc.agents.config`, the networks :mod:`rgsc.agents.networks`, the optimiser
:mod:`rgsc.agents.optim`.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch

from rgsc.agents import native
from rgsc.agents.config import DDPGConfig, resolve_device
from rgsc.agents.networks import Actor, Critic
from rgsc.agents.noise import make_noise
from rgsc.agents.optim import FastAdam
from rgsc.agents.policy import Policy, save_policy
from rgsc.agents.replay import Batch, PrioritizedReplayBuffer, ReplayBuffer
from rgsc.checks import check_int


class TrainResult(NamedTuple):
    """What :meth:`DDPG.train_episodes` did."""

    episode_returns: np.ndarray
    """``(n_episodes,)`` float64 undiscounted training returns (with exploration noise)."""
    episode_lengths: np.ndarray
    """``(n_episodes,)`` int64."""
    td_errors: np.ndarray
    """|TD errors| of every transition used in the updates, before each update (1-d
    float64, concatenated in update order; empty if no update ran)."""
    env_steps: int
    """Env steps taken."""
    updates: int
    """Gradient updates made."""


#: The agent's torch parts, as :meth:`DDPG.state_dict` names them.
_TORCH_PARTS = ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt")


def _episode_cap(env: gym.Env) -> int | None:
    """The registered episode length of ``env`` (wrapped or unwrapped), if any."""
    spec = env.spec
    if spec is not None and spec.max_episode_steps is not None:
        return int(spec.max_episode_steps)
    spec = env.unwrapped.spec
    if spec is not None and spec.id in gym.registry:
        steps = gym.spec(spec.id).max_episode_steps
        return None if steps is None else int(steps)
    return None


class DDPG:
    """A DDPG agent: actor, critic, their targets and optimisers, replay and noise.

    ``action_high`` (and optionally ``action_low``, default ``-action_high``) are the
    bounds actions are scaled and clipped to.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        action_high: np.ndarray,
        config: DDPGConfig,
        seed: int,
        *,
        action_low: np.ndarray | None = None,
    ):
        if not isinstance(config, DDPGConfig):
            raise TypeError(f"config must be a DDPGConfig, got {type(config).__name__}")
        self.config = config
        self.seed = check_int("seed", seed, at_least=0)
        self.obs_dim = int(obs_dim)
        self.act_dim = int(act_dim)
        high = np.asarray(action_high, dtype=np.float32).reshape(self.act_dim)
        low = -high if action_low is None else np.asarray(action_low, np.float32).reshape(-1)
        if low.shape != high.shape or not np.all(np.isfinite(low) & np.isfinite(high)):
            raise ValueError(f"action bounds must be finite, shape ({act_dim},): {low}, {high}")
        if not np.all(high > low):
            raise ValueError(f"action_high must exceed action_low, got {low} and {high}")
        self.action_low, self.action_high = low, high

        # Process-wide torch settings for fast small-net CPU training.
        torch.set_num_threads(config.torch_threads)
        torch.set_flush_denormal(True)  # denormals in Adam's state slow CPU steps ~3x
        self.device = resolve_device(config.device)

        # Networks: initialised on the CPU from a seeded generator, then moved.
        gen = torch.Generator().manual_seed(self.seed)
        hs = config.hidden_sizes
        self.actor = Actor(self.obs_dim, self.act_dim, low, high, hs, generator=gen)
        self.critic = Critic(self.obs_dim, self.act_dim, hs, generator=gen)
        self.actor.to(self.device)
        self.critic.to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        self._actor_params = list(self.actor.parameters())
        self._critic_params = list(self.critic.parameters())
        self._online = self._actor_params + self._critic_params
        self._target = [*self.actor_target.parameters(), *self.critic_target.parameters()]
        self.actor_opt = FastAdam(self._actor_params, config.actor_lr, 0.0, self.device)
        self.critic_opt = FastAdam(
            self._critic_params, config.critic_lr, config.critic_weight_decay, self.device
        )
        self._native: native.NativeLearner | None = None  # the C++ update, at the first one

        # numpy generators for noise and replay, independent streams from the one seed.
        noise_ss, replay_ss = np.random.SeedSequence(self.seed).spawn(2)
        self.noise = make_noise(
            config.noise,
            self.act_dim,
            np.random.Generator(np.random.PCG64(noise_ss)),
            ou_theta=config.ou_theta,
            ou_sigma=config.ou_sigma,
            ou_dt=config.ou_dt,
            gaussian_sigma=config.gaussian_sigma,
        )
        self._noise_scale = (high - low) / 2.0 if config.noise_relative else np.ones_like(high)
        replay_rng = np.random.Generator(np.random.PCG64(replay_ss))
        shape = (config.buffer_size, self.obs_dim, self.act_dim, replay_rng, self.device)
        if config.prioritized:
            self.buffer: ReplayBuffer = PrioritizedReplayBuffer(
                *shape, alpha=config.per_alpha, eps=config.per_eps
            )
        else:
            self.buffer = ReplayBuffer(*shape)

        self.global_step = 0
        """Env steps taken by :meth:`train_episodes` so far."""
        self.num_updates = 0
        """Gradient updates so far."""

        # Preallocated buffers for the per-step acting path.
        self._obs_np = np.zeros((1, self.obs_dim), dtype=np.float32)
        self._obs_t = torch.from_numpy(self._obs_np)
        self._act_np = np.zeros(self.act_dim, dtype=np.float32)
        self._td_np = np.zeros(config.batch_size, dtype=np.float64)

    @classmethod
    def for_env(cls, env_id: str, config: DDPGConfig, seed: int) -> DDPG:
        """An agent sized for ``env_id``'s observation and (Box) action spaces."""
        env = gym.make(env_id)
        try:
            obs_space, act_space = env.observation_space, env.action_space
        finally:
            env.close()
        if not isinstance(act_space, gym.spaces.Box):
            raise ValueError(f"DDPG needs a Box action space; {env_id} has {act_space}")
        return cls(
            int(np.prod(obs_space.shape)),
            int(np.prod(act_space.shape)),
            np.asarray(act_space.high, dtype=np.float32).reshape(-1),
            config,
            seed,
            action_low=np.asarray(act_space.low, dtype=np.float32).reshape(-1),
        )

    # -- acting ----------------------------------------------------------------------------

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """Actions for a batch ``(n, obs_dim) -> (n, act_dim)``, clipped to the bounds.

        ``explore=True`` adds the noise process (one OU state per row, drawn from the agent's
        noise generator, so it advances the training noise stream).
        """
        x = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs_dim)
        with torch.inference_mode():
            a = self.actor(torch.from_numpy(x).to(self.device)).cpu().numpy()
        if explore:
            a = a + self.noise.sample(a.shape[0]) * self._noise_scale
        return np.clip(a, self.action_low, self.action_high).astype(np.float32, copy=False)

    def _explore_one(self, obs: np.ndarray) -> np.ndarray:
        """The training loop's ``act(obs[None], explore=True)[0]`` without allocations.

        The actor's forward is the C++ one once the agent's C++ update exists (the same
        ops as :meth:`Actor.forward`, so the same bits), else the actor itself.
        """
        self._obs_np[0] = obs
        if self._native is not None:  # CPU only: no copies
            a = self._native.act(self._obs_t).numpy()
        else:
            with torch.inference_mode():
                a = self.actor(self._obs_t.to(self.device)).cpu().numpy()
        noise = self.noise.sample(1)
        out = self._act_np
        np.multiply(noise[0], self._noise_scale, out=out, casting="same_kind")
        out += a[0]
        np.clip(out, self.action_low, self.action_high, out=out)
        return out

    def policy(self) -> Policy:
        """The deterministic policy, sharing this agent's live actor weights."""
        return Policy(self.actor, {"env_id": None, "config": self.config.to_dict()})

    # -- learning --------------------------------------------------------------------------

    def beta(self) -> float:
        """PER importance exponent now: linear from ``per_beta0`` to 1 over ``per_beta_steps``."""
        c = self.config
        frac = min(1.0, self.global_step / c.per_beta_steps)
        return c.per_beta0 + (1.0 - c.per_beta0) * frac

    def _update(self) -> np.ndarray:
        """One DDPG update on a replay minibatch; returns the batch's |TD| (a reused view)."""
        c = self.config
        b = self.buffer.sample(c.batch_size, self.beta())
        fast = self._fast_update()
        td = self.reference_update(b) if fast is None else fast.learn(b)
        self.num_updates += 1
        np.abs(td.detach().reshape(-1).cpu().numpy(), out=self._td_np, casting="same_kind")
        if c.prioritized:
            self.buffer.update_priorities(b.indices, self._td_np)
        return self._td_np

    def reference_update(self, b: Batch) -> torch.Tensor:
        """The gradient step on minibatch ``b``, with autograd; returns its TD errors ``y − Q``.

        This is the algorithm. The C++ update computes the same bits without autograd.
        """
        c = self.config
        # Critic: regress Q(s, a) onto the bootstrapped target from the target networks.
        with torch.no_grad():
            q_next = self.critic_target(b.next_obs, self.actor_target(b.next_obs))
            y = torch.addcmul(b.rewards, 1.0 - b.dones, q_next, value=c.gamma)
        td = y - self.critic(b.obs, b.actions)
        sq = td.square()
        critic_loss = (b.weights * sq).mean() if c.prioritized else sq.mean()
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        # Actor: ascend Q(s, μ(s)); gradients flow through the critic into the actor only.
        actor_loss = -self.critic(b.obs, self.actor(b.obs)).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward(inputs=self._actor_params)
        self.actor_opt.step()

        # Targets: θ' ← θ' + τ (θ − θ').
        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, c.tau)
        return td

    def _fast_update(self) -> native.NativeLearner | None:
        """The C++ update over this agent's current optimiser state, or None for autograd.

        Built at the first update; built anew when an optimiser's state tensors were
        replaced (a loaded state), so it never steps tensors the agent no longer holds.
        """
        c, ao, co = self.config, self.actor_opt.fused, self.critic_opt.fused
        nat = self._native
        if nat is not None and nat.tensors.actor_opt is ao and nat.tensors.critic_opt is co:
            return nat
        self._native = None
        if c.grad != "manual" or c.batch_size == 1 or self.device.type != "cpu":
            return None
        if ao is None or co is None or native.extension() is None:
            return None
        actors = [native.actor_tensors(a) for a in (self.actor, self.actor_target)]
        critics = [native.critic_tensors(q) for q in (self.critic, self.critic_target)]
        tensors = native.UpdateTensors(
            actors[0], critics[0], actors[1], critics[1], self._online, self._target,
            ao, co, c.gamma, c.tau, c.prioritized,
        )  # fmt: skip
        self._native = native.NativeLearner(tensors, c.batch_size)
        return self._native

    def train_episodes(
        self,
        env: gym.Env,
        n_episodes: int,
        seeds: Sequence[int] | None = None,
        progress: Any = None,
    ) -> TrainResult:
        """Run ``n_episodes`` training episodes on ``env`` with its physics as set.

        ``env`` is a Gymnasium env, from ``gym.make`` (its ``TimeLimit`` truncates) or
        unwrapped: either way episodes are also cut at the registered
        ``max_episode_steps``. Truncation is not termination: only ``terminated`` is
        stored as the done flag. ``seeds[i]`` seeds the reset of episode ``i``; ``None``
        resets without a seed, continuing the env's RNG. The noise process is reset at each
        episode start. ``progress``: optional tqdm-like bar, ``update(1)`` per episode with
        the return as postfix.
        """
        check_int("n_episodes", n_episodes, at_least=0)
        if seeds is not None and len(seeds) != n_episodes:
            raise ValueError(f"got {len(seeds)} seeds for {n_episodes} episodes")
        c = self.config
        cap = _episode_cap(env)
        returns = np.zeros(n_episodes, dtype=np.float64)
        lengths = np.zeros(n_episodes, dtype=np.int64)
        td_log: list[np.ndarray] = []
        steps0, updates0 = self.global_step, self.num_updates
        buffer = self.buffer

        for ep in range(n_episodes):
            seed = None if seeds is None else int(seeds[ep])
            obs, _ = env.reset(seed=seed)
            self.noise.reset()
            ep_return, ep_len = 0.0, 0
            while True:
                action = self._explore_one(obs)
                next_obs, reward, terminated, truncated, _ = env.step(action.copy())
                ep_len += 1
                truncated = truncated or (cap is not None and ep_len >= cap)
                buffer.add(obs, action, reward, next_obs, terminated)
                self.global_step += 1
                ep_return += float(reward)
                if len(buffer) >= c.learning_starts:
                    for _ in range(c.updates_per_step):
                        td_log.append(self._update().copy())
                if terminated or truncated:
                    break
                obs = next_obs
            returns[ep], lengths[ep] = ep_return, ep_len
            if progress is not None:
                progress.update(1)
                progress.set_postfix(ret=f"{ep_return:.1f}", refresh=False)

        td = np.concatenate(td_log) if td_log else np.zeros(0)
        steps, updates = self.global_step - steps0, self.num_updates - updates0
        return TrainResult(returns, lengths, td, steps, updates)

    def td_errors(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> np.ndarray:
        """``|r + γ (1 − terminated) Q'(s', μ'(s')) − Q(s, a)|`` per transition (float64, 1-d)."""

        def t(x: Any, width: int) -> torch.Tensor:
            a = np.asarray(x, dtype=np.float32).reshape(-1, width)
            return torch.from_numpy(np.ascontiguousarray(a)).to(self.device)

        o, a = t(obs, self.obs_dim), t(actions, self.act_dim)
        r, o2, d = t(rewards, 1), t(next_obs, self.obs_dim), t(terminated, 1)
        if not (o.shape[0] == a.shape[0] == r.shape[0] == o2.shape[0] == d.shape[0]):
            raise ValueError("td_errors inputs must all have the same number of transitions")
        with torch.inference_mode():
            q_next = self.critic_target(o2, self.actor_target(o2))
            y = r + self.config.gamma * (1.0 - d) * q_next
            td = (y - self.critic(o, a)).abs()
        return td.reshape(-1).cpu().numpy().astype(np.float64)

    # -- persistence -----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """A snapshot (deep copy) of everything needed to resume bit-exactly: networks,
        optimisers, replay contents, noise state and RNG states, counters and config."""
        torch_state = copy.deepcopy({k: getattr(self, k).state_dict() for k in _TORCH_PARTS})
        return {
            "config": self.config.to_dict(),
            "seed": self.seed,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "action_low": self.action_low.copy(),
            "action_high": self.action_high.copy(),
            **torch_state,
            "buffer": self.buffer.state_dict(),  # copies
            "noise": copy.deepcopy(self.noise.state_dict()),
            "global_step": self.global_step,
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output into this agent.

        The agent must have the same dimensions and the same config (``device`` and
        ``torch_threads`` may differ); otherwise ``ValueError`` names what differs.
        """
        for key in ("obs_dim", "act_dim"):
            if int(d[key]) != getattr(self, key):
                raise ValueError(f"state has {key}={d[key]}, agent has {getattr(self, key)}")
        cfg = DDPGConfig.from_dict(d["config"])
        # Where it runs may change; what it learns with may not.
        local = ("device", "torch_threads")
        diff = [
            f.name
            for f in dataclasses.fields(DDPGConfig)
            if f.name not in local and getattr(cfg, f.name) != getattr(self.config, f.name)
        ]
        if diff:
            raise ValueError(f"state was saved with a different config: {', '.join(diff)}")
        self.seed = int(d["seed"])
        for k in _TORCH_PARTS:
            getattr(self, k).load_state_dict(d[k])
        self.buffer.load_state_dict(d["buffer"])
        self.noise.load_state_dict(d["noise"])
        self.global_step = int(d["global_step"])
        self.num_updates = int(d["num_updates"])

    def save_policy(self, path: Any, *, env_id: str, physics: Any) -> None:
        """Save the actor as a policy folder (``actor.pt`` + ``policy.json``)."""
        meta = {
            "algorithm": "ddpg",
            "env_id": env_id,
            "physics": physics,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "global_step": self.global_step,
        }
        save_policy(path, self.actor, metadata=meta)
