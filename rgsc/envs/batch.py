"""Batched environments for evaluation: many episodes, each with its own physics, stepped at once.

Evaluation runs hundreds of episodes per policy. Stepping them one by one in Python, with
one actor forward each, costs far more than the physics. A batch holds ``n`` members, each
with its own physics setting and initial-state seed, and steps them together so the policy
can act on all observations with one forward pass.

Contract (every batch, native or serial):

* ``reset(seeds)`` -> observations ``(n, obs_dim)`` float32. Member ``i`` starts exactly
  where ``gymnasium.make(env_id, **physics[i]).reset(seed=seeds[i])`` starts.
* ``step(actions)`` with ``actions`` of shape ``(n, act_dim)`` -> ``(obs, reward,
  terminated, truncated)``, arrays with leading dimension ``n``. Member ``i`` follows the
  single env's trajectory exactly (to float tolerance).
* Once a member has terminated or been truncated it is *frozen*: its observation repeats,
  its reward is 0 and its flags stay ``True``. ``done`` gives the mask.

Pendulum and CartPole have native numpy batches (one vectorised update for all members);
the pymunk envs use :class:`SerialBatch`, which holds one env (one ``pymunk.Space``) per
member; the pymunk step dominates there, not Python overhead.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding


class BatchEnv(Protocol):
    """What :func:`make_batch` returns."""

    num_envs: int
    obs_dim: int
    act_dim: int
    max_episode_steps: int
    action_low: np.ndarray
    action_high: np.ndarray
    done: np.ndarray

    def reset(self, seeds: Sequence[int]) -> np.ndarray: ...

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...


class SerialBatch:
    """Fallback batch: one single env per member, stepped in a Python loop."""

    def __init__(self, env_id: str, physics: Sequence[Mapping[str, Any]]):
        self.env_id = env_id
        self.envs = [gym.make(env_id, **dict(p)).unwrapped for p in physics]
        spec = gym.spec(env_id)
        self.max_episode_steps = int(spec.max_episode_steps)
        self.num_envs = len(self.envs)
        first = self.envs[0]
        self.obs_dim = int(np.prod(first.observation_space.shape))
        self.act_dim = int(np.prod(first.action_space.shape))
        self.action_low = np.asarray(first.action_space.low, dtype=np.float32)
        self.action_high = np.asarray(first.action_space.high, dtype=np.float32)
        self.done = np.ones(self.num_envs, dtype=bool)
        self._obs = np.zeros((self.num_envs, self.obs_dim), dtype=np.float32)
        self._t = 0

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        if len(seeds) != self.num_envs:
            raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
        for i, (env, s) in enumerate(zip(self.envs, seeds, strict=True)):
            obs, _ = env.reset(seed=int(s))
            self._obs[i] = obs
        self._term = np.zeros(self.num_envs, dtype=bool)
        self._trunc = np.zeros(self.num_envs, dtype=bool)
        self.done = np.zeros(self.num_envs, dtype=bool)
        self._t = 0
        return self._obs.copy()

    def step(self, actions: np.ndarray):
        actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, self.act_dim)
        reward = np.zeros(self.num_envs, dtype=np.float64)
        self._t += 1
        for i, env in enumerate(self.envs):
            if self.done[i]:
                continue  # frozen: obs repeats, reward 0
            obs, r, term, _trunc, _ = env.step(actions[i])
            self._obs[i] = obs
            reward[i] = r
            self._term[i] = term
        # The time limit is the batch's, so members truncate together, as under TimeLimit.
        self._trunc |= ~self._term & (self._t >= self.max_episode_steps)
        self.done = self._term | self._trunc
        return self._obs.copy(), reward, self._term.copy(), self._trunc.copy()


class NativeBatch:
    """The bookkeeping every numpy batch shares: seeded resets, the time limit, frozen members.

    A subclass sets ``env_id``, ``obs_dim``, ``act_dim``, ``state_dim`` and the action
    bounds, and defines the physics: :meth:`_initial_state` (one member's start, drawn from
    the generator its single env would get from ``reset(seed)``), :meth:`_advance` (one step
    of the live members) and :meth:`_obs`.
    """

    env_id: str
    obs_dim: int
    act_dim: int
    state_dim: int
    action_low: np.ndarray
    action_high: np.ndarray

    def __init__(self, num_envs: int):
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(gym.spec(self.env_id).max_episode_steps)
        self.done = np.ones(self.num_envs, dtype=bool)
        self._state: np.ndarray | None = None
        self._t = 0

    # -- the physics: subclasses --------------------------------------------------------
    def _initial_state(self, rng: np.random.Generator) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def _advance(self, actions: np.ndarray, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step the ``alive`` members of ``self._state`` (others unchanged) with ``actions``
        ``(n, act_dim)`` float64; return ``(reward, terminated)``, reward 0 where not alive."""
        raise NotImplementedError  # pragma: no cover

    def _obs(self) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    # -- the shared part ----------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """``(n, state_dim)`` copy of every member's physical state."""
        if self._state is None:
            raise RuntimeError("call reset() first")
        return self._state.copy()

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        if len(seeds) != self.num_envs:
            raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
        state = np.empty((self.num_envs, self.state_dim), dtype=np.float64)
        for i, s in enumerate(seeds):
            state[i] = self._initial_state(seeding.np_random(int(s))[0])
        self._state = state
        self._term = np.zeros(self.num_envs, dtype=bool)
        self._trunc = np.zeros(self.num_envs, dtype=bool)
        self.done = np.zeros(self.num_envs, dtype=bool)
        self._t = 0
        return self._obs()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions, dtype=np.float64)
        if a.size != self.num_envs * self.act_dim:
            raise ValueError(
                f"actions must have shape ({self.num_envs}, {self.act_dim}), got shape {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be finite, got {actions!r}")
        alive = ~self.done
        reward, terminated = self._advance(a.reshape(self.num_envs, self.act_dim), alive)
        self._term |= alive & terminated
        self._t += 1
        # The time limit is the batch's, so members truncate together, as under TimeLimit.
        self._trunc |= ~self._term & (self._t >= self.max_episode_steps)
        self.done = self._term | self._trunc
        return self._obs(), reward, self._term.copy(), self._trunc.copy()


#: env id -> "module:Class" of a native batch. Anything not listed uses SerialBatch.
NATIVE_BATCHES: dict[str, str] = {
    "rgsc/Pendulum-v0": "rgsc.envs.pendulum:PendulumBatch",
    "rgsc/CartPoleContinuous-v0": "rgsc.envs.cartpole:CartPoleBatch",
}


def make_batch(
    env_id: str, physics: Sequence[Mapping[str, Any]], *, native: bool = True
) -> BatchEnv:
    """Build a batch of ``len(physics)`` members of ``env_id``, member ``i`` with ``physics[i]``.

    ``native=False`` forces the serial fallback (used by the tests that check equality).
    """
    if not physics:
        raise ValueError("make_batch needs at least one physics setting")
    if env_id not in gym.registry:
        raise ValueError(f"unknown env {env_id!r}")
    if native and env_id in NATIVE_BATCHES:
        module, cls = NATIVE_BATCHES[env_id].split(":")
        return getattr(importlib.import_module(module), cls)(physics)
    return SerialBatch(env_id, physics)
