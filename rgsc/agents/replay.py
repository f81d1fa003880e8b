"""Replay buffers: uniform and proportional prioritized (Schaul et al., 2016).

Both are preallocated numpy ring buffers. ``sample`` gathers into preallocated staging
arrays and returns torch tensors that *share memory with them* on the CPU: a batch is valid
until the next ``sample`` call (clone it to keep it). The training loop therefore allocates
nothing per step for replay.

The prioritized buffer sits on the segment trees of :mod:`rgsc.agents.trees`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

from rgsc.agents.trees import MinTree, SumTree
from rgsc.checks import check_fraction


class Batch(NamedTuple):
    """A sampled minibatch; every field is a tensor on the buffer's device."""

    obs: torch.Tensor
    """``(B, obs_dim)`` float32."""
    actions: torch.Tensor
    """``(B, act_dim)`` float32."""
    rewards: torch.Tensor
    """``(B, 1)`` float32."""
    next_obs: torch.Tensor
    """``(B, obs_dim)`` float32."""
    dones: torch.Tensor
    """``(B, 1)`` float32: 1.0 where the episode *terminated* (never for a time-limit cut)."""
    weights: torch.Tensor
    """``(B, 1)`` float32 importance weights (all ones for the uniform buffer)."""
    indices: torch.Tensor
    """``(B,)`` int64 slots the batch came from (for ``update_priorities``)."""


# ----------------------------------------------------------------------------------------
# Buffers
# ----------------------------------------------------------------------------------------


class ReplayBuffer:
    """Uniform replay: a preallocated ring of ``capacity`` transitions.

    ``sample`` draws indices uniformly with replacement from the filled part using the
    buffer's own ``numpy.random.Generator``.
    """

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        act_dim: int,
        rng: np.random.Generator,
        device: str | torch.device = "cpu",
    ):
        capacity = int(capacity)
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.obs_dim = int(obs_dim)
        self.act_dim = int(act_dim)
        self.rng = rng
        self.device = torch.device(device)
        self.obs = np.zeros((capacity, self.obs_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, self.act_dim), dtype=np.float32)
        self.rewards = np.zeros((capacity, 1), dtype=np.float32)
        self.next_obs = np.zeros((capacity, self.obs_dim), dtype=np.float32)
        self.dones = np.zeros((capacity, 1), dtype=np.float32)
        self.pos = 0  # next slot to write
        self.size = 0  # filled slots
        self._stage_size = -1

    def __len__(self) -> int:
        return self.size

    def add(self, obs: Any, action: Any, reward: float, next_obs: Any, terminated: bool) -> int:
        """Store one transition; returns its slot. ``terminated`` only (not truncated)."""
        i = self.pos
        self.obs[i] = obs
        self.actions[i] = action
        self.rewards[i, 0] = reward
        self.next_obs[i] = next_obs
        self.dones[i, 0] = 1.0 if terminated else 0.0
        self.pos = (i + 1) % self.capacity
        if self.size < self.capacity:
            self.size += 1
        return i

    # -- staging ---------------------------------------------------------------------------

    def _stage(self, batch_size: int) -> None:
        """(Re)allocate the staging arrays and their tensor views for ``batch_size``."""
        b = batch_size
        self._u = np.zeros(b, dtype=np.float64)
        self._idx = np.zeros(b, dtype=np.int64)
        self._s_obs = np.zeros((b, self.obs_dim), dtype=np.float32)
        self._s_actions = np.zeros((b, self.act_dim), dtype=np.float32)
        self._s_rewards = np.zeros((b, 1), dtype=np.float32)
        self._s_next_obs = np.zeros((b, self.obs_dim), dtype=np.float32)
        self._s_dones = np.zeros((b, 1), dtype=np.float32)
        self._s_weights = np.ones((b, 1), dtype=np.float32)
        self._host = Batch(
            *(
                torch.from_numpy(a)
                for a in (
                    self._s_obs,
                    self._s_actions,
                    self._s_rewards,
                    self._s_next_obs,
                    self._s_dones,
                    self._s_weights,
                    self._idx,
                )
            )
        )
        self._stage_size = b

    def _gather(self) -> Batch:
        idx = self._idx
        # mode="clip" avoids numpy's internal buffering for out=; indices are valid anyway.
        np.take(self.obs, idx, axis=0, out=self._s_obs, mode="clip")
        np.take(self.actions, idx, axis=0, out=self._s_actions, mode="clip")
        np.take(self.rewards, idx, axis=0, out=self._s_rewards, mode="clip")
        np.take(self.next_obs, idx, axis=0, out=self._s_next_obs, mode="clip")
        np.take(self.dones, idx, axis=0, out=self._s_dones, mode="clip")
        if self.device.type == "cpu":
            return self._host
        return Batch(*(t.to(self.device, non_blocking=True) for t in self._host))

    def sample(self, batch_size: int, beta: float = 1.0) -> Batch:
        """A uniform minibatch (with replacement); ``beta`` is ignored here."""
        del beta
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        if batch_size != self._stage_size:
            self._stage(int(batch_size))
        self.rng.random(out=self._u)
        self._u *= self.size
        self._idx[...] = self._u  # floor (values are >= 0), in place
        np.minimum(self._idx, self.size - 1, out=self._idx)
        return self._gather()

    def update_priorities(self, indices: Any, td_errors: Any) -> None:
        """No-op for the uniform buffer (keeps the two interchangeable)."""

    # -- persistence -----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        n = self.size
        return {
            "capacity": self.capacity,
            "pos": self.pos,
            "size": n,
            "obs": self.obs[:n].copy(),
            "actions": self.actions[:n].copy(),
            "rewards": self.rewards[:n].copy(),
            "next_obs": self.next_obs[:n].copy(),
            "dones": self.dones[:n].copy(),
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"buffer capacity mismatch: state has {state['capacity']}, "
                f"buffer has {self.capacity}"
            )
        n = int(state["size"])
        self.size = n
        self.pos = int(state["pos"])
        for name in ("obs", "actions", "rewards", "next_obs", "dones"):
            getattr(self, name)[:n] = np.asarray(state[name])
        self.rng.bit_generator.state = state["rng"]


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay (Schaul et al., 2016).

    * ``P(i) = p_i^α / Σ_k p_k^α`` with ``p_i = |δ_i| + ε``; new transitions get the largest
      priority seen so far (1 at the start), so each is replayed at least once soon.
    * Stratified sampling: the total is cut into ``B`` equal segments and one prefix sum is
      drawn uniformly in each.
    * Importance weights ``w_i = (N P(i))^(-β) / max_j w_j`` where the max runs over the
      whole buffer, i.e. ``w_i = (p_i^α / min_k p_k^α)^(-β)`` ≤ 1. ``β`` comes from the caller
      (annealed to 1 there).
    """

    def __init__(
        self,
        capacity: int,
        obs_dim: int,
        act_dim: int,
        rng: np.random.Generator,
        device: str | torch.device = "cpu",
        *,
        alpha: float = 0.6,
        eps: float = 1e-6,
    ):
        super().__init__(capacity, obs_dim, act_dim, rng, device)
        if not alpha >= 0.0:
            raise ValueError(f"alpha must be >= 0, got {alpha!r}")
        if not eps > 0.0:
            raise ValueError(f"eps must be > 0, got {eps!r}")
        self.alpha = float(alpha)
        self.eps = float(eps)
        self.max_priority = 1.0
        self.sum_tree = SumTree(self.capacity)
        self.min_tree = MinTree(self.capacity)

    def add(self, obs: Any, action: Any, reward: float, next_obs: Any, terminated: bool) -> int:
        i = super().add(obs, action, reward, next_obs, terminated)
        p = self.max_priority**self.alpha
        self.sum_tree.set_one(i, p)
        self.min_tree.set_one(i, p)
        return i

    def _stage(self, batch_size: int) -> None:
        super()._stage(batch_size)
        self._offsets = np.arange(batch_size, dtype=np.float64)

    def sample(self, batch_size: int, beta: float = 1.0) -> Batch:
        """A stratified proportional minibatch with importance weights for exponent ``beta``."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        check_fraction("beta", beta)
        if batch_size != self._stage_size:
            self._stage(int(batch_size))
        total = self.sum_tree.total()
        self.rng.random(out=self._u)
        self._u += self._offsets
        self._u *= total / batch_size
        self._idx[...] = self.sum_tree.find(self._u)
        p = self.sum_tree[self._idx]
        w = (p / self.min_tree.min()) ** (-beta)
        self._s_weights[:, 0] = w
        return self._gather()

    def update_priorities(self, indices: Any, td_errors: Any) -> None:
        """Set ``p_i = |δ_i| + ε`` for the given slots (numpy arrays or CPU tensors)."""
        if isinstance(indices, torch.Tensor):
            indices = indices.detach().cpu().numpy()
        if isinstance(td_errors, torch.Tensor):
            td_errors = td_errors.detach().cpu().numpy()
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        pri = np.abs(np.asarray(td_errors, dtype=np.float64).reshape(-1)) + self.eps
        if idx.shape != pri.shape:
            raise ValueError(f"got {idx.size} indices but {pri.size} TD errors")
        if not np.all(np.isfinite(pri)):
            raise ValueError(f"TD errors must be finite, got {td_errors!r}")
        if idx.size and (idx.min() < 0 or idx.max() >= self.size):
            raise IndexError(f"indices must be filled slots in [0, {self.size}): {idx}")
        pa = pri**self.alpha
        self.sum_tree.set(idx, pa)
        self.min_tree.set(idx, pa)
        self.max_priority = max(self.max_priority, float(pri.max(initial=0.0)))

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "max_priority": self.max_priority,
            "sum_tree": self.sum_tree.state_dict(),
            "min_tree": self.min_tree.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.max_priority = float(state["max_priority"])
        self.sum_tree.load_state_dict(state["sum_tree"])
        self.min_tree.load_state_dict(state["min_tree"])
