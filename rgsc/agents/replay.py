"""Replay buffers: uniform and proportional prioritized (Schaul et al., 2016).

Both are preallocated numpy ring buffers. ``sample`` gathers into preallocated staging
arrays and returns torch tensors that *share memory with them* on the CPU: a batch is valid
until the next ``sample`` call (clone it to keep it). The training loop therefore allocates
nothing per step for replay.

The prioritized buffer sits on array-based segment trees (:class:`SumTree`,
:class:`MinTree`). Their capacity need not be a power of two, and the prefix-sum search
never returns an empty leaf, even for a prefix equal to the total (see :meth:`SumTree.find`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch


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
# Segment trees
# ----------------------------------------------------------------------------------------


class _SegmentTree:
    """Array-based complete binary tree over ``capacity`` leaves.

    Node 1 is the root, node ``k`` has children ``2k`` and ``2k + 1``, and leaf ``i`` is
    node ``size + i`` where ``size`` is the next power of two ≥ ``capacity``. Padding leaves
    (``i ≥ capacity``) and unset leaves hold the neutral element. Parents are always
    recomputed from their children (never updated by deltas), so no rounding drift builds up.
    """

    _neutral: float = 0.0
    _combine = staticmethod(np.add)

    def __init__(self, capacity: int):
        capacity = int(capacity)
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._size = 1 << (capacity - 1).bit_length()  # next power of two >= capacity
        self._depth = self._size.bit_length() - 1
        self._tree = np.full(2 * self._size, self._neutral, dtype=np.float64)

    def __getitem__(self, idx: Any) -> np.ndarray:
        idx = np.asarray(idx, dtype=np.int64)
        return self._tree[idx + self._size]

    def _check(self, idx: np.ndarray) -> None:
        if idx.size and (idx.min() < 0 or idx.max() >= self.capacity):
            raise IndexError(f"leaf index out of range [0, {self.capacity}): {idx}")

    def set_one(self, idx: int, value: float) -> None:
        """Set a single leaf (the per-env-step path: a short Python loop, no arrays)."""
        if not 0 <= idx < self.capacity:
            raise IndexError(f"leaf index {idx} out of range [0, {self.capacity})")
        tree = self._tree
        node = idx + self._size
        tree[node] = value
        combine = self._combine
        node >>= 1
        while node >= 1:
            tree[node] = combine(tree[2 * node], tree[2 * node + 1])
            node >>= 1

    def set(self, indices: Any, values: Any) -> None:
        """Set many leaves at once; with duplicate indices the last value wins."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        val = np.broadcast_to(np.asarray(values, dtype=np.float64), idx.shape)
        self._check(idx)
        if idx.size == 0:
            return
        nodes = idx + self._size
        self._tree[nodes] = val
        tree = self._tree
        for _ in range(self._depth):
            nodes = np.unique(nodes >> 1)
            tree[nodes] = self._combine(tree[2 * nodes], tree[2 * nodes + 1])

    def reduce(self) -> float:
        """The reduction over all leaves (the root)."""
        return float(self._tree[1])

    def state_dict(self) -> dict[str, Any]:
        return {"capacity": self.capacity, "tree": self._tree.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"tree capacity mismatch: state has {state['capacity']}, tree has {self.capacity}"
            )
        self._tree[...] = state["tree"]


class SumTree(_SegmentTree):
    """Sums over leaves with prefix-sum search (for proportional sampling)."""

    _neutral = 0.0
    _combine = staticmethod(np.add)

    def total(self) -> float:
        return self.reduce()

    def find(self, prefix_sums: Any) -> np.ndarray:
        """Leaf indices ``i`` with ``sum(p[:i]) <= s < sum(p[:i + 1])`` for each prefix ``s``.

        Robust where OpenAI-baselines' version is not: ``s`` is clipped to ``[0, total]``,
        and the descent only enters a right child whose sum is positive. Starting from a
        root with positive total, every visited subtree therefore has a positive sum, so the
        returned leaf always has a positive value: never an unset slot, a padding leaf, or an
        out-of-range index, even for ``s == total`` or rounding overshoot.
        """
        total = self._tree[1]
        if not total > 0.0:
            raise ValueError(f"cannot search a sum tree whose total is {total} (empty?)")
        v = np.clip(np.asarray(prefix_sums, dtype=np.float64).reshape(-1), 0.0, total)
        node = np.ones(v.shape, dtype=np.int64)
        tree = self._tree
        for _ in range(self._depth):
            left = 2 * node
            left_sum = tree[left]
            right = (v >= left_sum) & (tree[left + 1] > 0.0)
            v = np.where(right, v - left_sum, v)
            node = left + right
        return node - self._size


class MinTree(_SegmentTree):
    """Minimum over leaves (unset leaves are +inf)."""

    _neutral = float("inf")
    _combine = staticmethod(np.minimum)

    def min(self) -> float:
        return self.reduce()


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
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta must be in [0, 1], got {beta!r}")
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
