"""Deterministic batched rollouts: the one place evaluation steps environments.

A *policy* here is anything callable as ``policy(obs) -> actions`` on a batch: ``obs`` of
shape ``(n, obs_dim)`` float32, actions of shape ``(n, act_dim)``. Trained DDPG policies,
loaded policies and the reference controllers all fit. One call per step acts for every
member of the batch, so evaluation costs one forward pass per step, not per episode.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from rgsc.envs.batch import make_batch

Policy = Callable[[np.ndarray], np.ndarray]


class StackedPolicy:
    """Several policies as one batch policy: each acts on its own consecutive rows of the batch
    (``rows[i]`` of them, in order), so every actor sees exactly the batch it would see alone
    and gives the same numbers, while the envs step once for all of them. Each policy must be a
    deterministic function of its batch (a saved actor): one asked about the same batch as at
    the step before, as when all its episodes have ended, is not asked again."""

    def __init__(self, policies: Sequence[Policy], rows: Sequence[int]):
        if len(policies) != len(rows):
            raise ValueError(f"got {len(policies)} policies but {len(rows)} row counts")
        self.policies, self.bounds = list(policies), np.cumsum([0, *rows])
        self._last: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(self.policies)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        parts = []
        for i, (p, a, b) in enumerate(
            zip(self.policies, self.bounds[:-1], self.bounds[1:], strict=True)
        ):
            x, last = obs[a:b], self._last[i]
            # A policy whose episodes have all ended sees the same frozen batch at every later
            # step: its last answer is what it would say again, to the bit.
            if last is None or not np.array_equal(x, last[0]):
                last = (x.copy(), np.asarray(p(x), dtype=np.float32).reshape(b - a, -1))
                self._last[i] = last
            parts.append(last[1])
        return np.concatenate(parts, axis=0)


class Rollout(NamedTuple):
    """A batch of episodes. ``T`` is the env's episode length; ``n`` the number of members."""

    obs: np.ndarray
    """``(n, T + 1, obs_dim)``: observations, ``obs[:, 0]`` the initial ones. Frozen after done."""
    actions: np.ndarray
    """``(n, T, act_dim)``: the actions taken (clipped to the action space)."""
    rewards: np.ndarray
    """``(n, T)``: rewards; 0 after a member is done."""
    alive: np.ndarray
    """``(n, T)`` bool: ``alive[i, t]`` is True when step ``t`` of member ``i`` really happened."""
    terminated: np.ndarray
    """``(n, T)`` bool: the termination flag each step returned."""

    @property
    def returns(self) -> np.ndarray:
        """``(n,)`` episode returns."""
        return self.rewards.sum(axis=1)

    @property
    def lengths(self) -> np.ndarray:
        """``(n,)`` episode lengths in steps."""
        return self.alive.sum(axis=1)


def rollout(
    policy: Policy,
    env_id: str,
    physics: Sequence[Mapping[str, Any]],
    seeds: Sequence[int],
    *,
    max_steps: int | None = None,
    time_limit: int | None = None,
    native: bool = True,
) -> Rollout:
    """Run one deterministic episode per (physics[i], seeds[i]) pair, all at once.

    ``time_limit`` replaces the env's registered episode length as the step at which members
    are truncated (longer test episodes, :mod:`rgsc.protocols`); ``max_steps`` defaults to the
    time limit.
    """
    if len(physics) != len(seeds):
        raise ValueError(f"got {len(physics)} physics settings but {len(seeds)} seeds")
    batch = make_batch(env_id, physics, native=native)
    if time_limit is not None:
        if int(time_limit) < 1:
            raise ValueError(f"time_limit must be >= 1, got {time_limit!r}")
        batch.max_episode_steps = int(time_limit)
    steps = batch.max_episode_steps if max_steps is None else int(max_steps)
    n = batch.num_envs
    obs_buf = np.zeros((n, steps + 1, batch.obs_dim), dtype=np.float32)
    act_buf = np.zeros((n, steps, batch.act_dim), dtype=np.float32)
    rew_buf = np.zeros((n, steps), dtype=np.float64)
    alive = np.zeros((n, steps), dtype=bool)
    term_buf = np.zeros((n, steps), dtype=bool)
    obs_buf[:, 0] = batch.reset(list(seeds))
    low, high = batch.action_low, batch.action_high
    for t in range(steps):
        alive[:, t] = ~batch.done
        if not alive[:, t].any():
            obs_buf[:, t + 1 :] = obs_buf[:, t : t + 1]
            break
        act = np.asarray(policy(obs_buf[:, t]), dtype=np.float32).reshape(n, batch.act_dim)
        act = np.clip(act, low, high, out=act_buf[:, t])
        obs, rew, term, _trunc = batch.step(act)
        obs_buf[:, t + 1] = obs
        rew_buf[:, t] = rew
        term_buf[:, t] = term
    return Rollout(obs_buf, act_buf, rew_buf, alive, term_buf)
