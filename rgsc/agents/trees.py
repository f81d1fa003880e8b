"""Array-based segment trees for proportional prioritized replay
(:class:`rgsc.agents.replay.PrioritizedReplayBuffer`): :class:`SumTree` for the prefix-sum
search that samples in proportion to priority, :class:`MinTree` for the smallest priority
that scales the importance weights.

They are 32-ary, so that a batched operation is a handful of numpy calls. Their capacity
need not be a power of anything, and the prefix-sum search never returns an empty leaf, even
for a prefix equal to the total (see :meth:`SumTree.find`).
"""

from __future__ import annotations

from typing import Any

import numpy as np


class _SegmentTree:
    """Array-based complete ``B``-ary tree over ``capacity`` leaves (``B = branching``).

    ``levels[0]`` is the root (one node), ``levels[-1]`` the ``B**depth ≥ capacity`` leaves;
    the children of node ``i`` on level ``l`` are ``levels[l + 1][i*B : (i+1)*B]``. Padding
    leaves (``i ≥ capacity``) and unset leaves hold the neutral element. A wide tree (B = 32:
    depth 4 for a million leaves) keeps the number of numpy calls per batched operation
    small, which is what costs time here. Parents are always recomputed from their children
    (never updated by deltas), so no rounding drift builds up.
    """

    _neutral: float = 0.0

    @staticmethod
    def _reduce(x: np.ndarray, axis: int | None = None) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def __init__(self, capacity: int, branching: int = 32):
        capacity = int(capacity)
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        if int(branching) < 2:
            raise ValueError(f"branching must be >= 2, got {branching}")
        self.capacity = capacity
        self.branching = b = int(branching)
        depth, n = 0, 1
        while n < capacity:
            depth, n = depth + 1, n * b
        self.depth = depth
        self.levels = [np.full(b**lvl, self._neutral, dtype=np.float64) for lvl in range(depth + 1)]
        # Children blocks of each level as (parents, B) views, for gathers and reductions.
        self._blocks = [lv.reshape(-1, b) for lv in self.levels[1:]]

    @property
    def leaves(self) -> np.ndarray:
        return self.levels[-1]

    def __getitem__(self, idx: Any) -> np.ndarray:
        return self.leaves[np.asarray(idx, dtype=np.int64)]

    def _check(self, idx: np.ndarray) -> None:
        if idx.size and (idx.min() < 0 or idx.max() >= self.capacity):
            raise IndexError(f"leaf index out of range [0, {self.capacity}): {idx}")

    def set_one(self, idx: int, value: float) -> None:
        """Set a single leaf (the per-env-step path: no index arrays)."""
        if not 0 <= idx < self.capacity:
            raise IndexError(f"leaf index {idx} out of range [0, {self.capacity})")
        self.leaves[idx] = value
        b = self.branching
        for lvl in range(self.depth - 1, -1, -1):
            idx //= b
            self.levels[lvl][idx] = self._reduce(self._blocks[lvl][idx])

    def set(self, indices: Any, values: Any) -> None:
        """Set many leaves at once; with duplicate indices one of their values wins.

        Level by level, bottom up, each touched parent is recomputed from its (final)
        children; a parent listed twice just gets the same value twice.
        """
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        val = np.broadcast_to(np.asarray(values, dtype=np.float64), idx.shape)
        self._check(idx)
        if idx.size == 0:
            return
        self.leaves[idx] = val
        for lvl in range(self.depth - 1, -1, -1):
            idx = idx // self.branching
            self.levels[lvl][idx] = self._reduce(self._blocks[lvl][idx], axis=1)

    def reduce(self) -> float:
        """The reduction over all leaves (the root)."""
        return float(self.levels[0][0])

    def state_dict(self) -> dict[str, Any]:
        return {
            "capacity": self.capacity,
            "branching": self.branching,
            "levels": [lv.copy() for lv in self.levels],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if int(state["capacity"]) != self.capacity or int(state["branching"]) != self.branching:
            raise ValueError(
                f"tree mismatch: state has capacity {state['capacity']}, branching "
                f"{state['branching']}; tree has {self.capacity}, {self.branching}"
            )
        for lv, saved in zip(self.levels, state["levels"], strict=True):
            lv[...] = saved


class SumTree(_SegmentTree):
    """Sums over leaves with prefix-sum search (for proportional sampling)."""

    _neutral = 0.0
    _reduce = staticmethod(np.sum)

    def total(self) -> float:
        return self.reduce()

    def find(self, prefix_sums: Any) -> np.ndarray:
        """Leaf indices ``i`` with ``sum(p[:i]) <= s < sum(p[:i + 1])`` for each prefix ``s``.

        Robust where OpenAI-baselines' version is not. ``s`` is clipped to ``[0, total]``.
        At each node the descent takes the first child whose running sum exceeds ``s``;
        that child has a positive sum, so zero (unset or padding) children are skipped. If
        no child's running sum exceeds ``s`` (``s == total``, or rounding), it takes the last
        child with a positive sum. Starting from a positive total, every visited subtree
        therefore has a positive sum, and the returned leaf always has a positive value:
        never an unset slot, a padding leaf, or an out-of-range index.
        """
        total = self.levels[0][0]
        if not total > 0.0:
            raise ValueError(f"cannot search a sum tree whose total is {total} (empty?)")
        v = np.clip(np.asarray(prefix_sums, dtype=np.float64).reshape(-1), 0.0, total)
        n, b = v.shape[0], self.branching
        node = np.zeros(n, dtype=np.int64)
        rows = np.arange(n)
        cum = np.zeros((n, b + 1), dtype=np.float64)  # cum[:, k] = sum of the first k children
        for blocks in self._blocks:
            children = blocks[node]  # (n, B)
            np.cumsum(children, axis=1, out=cum[:, 1:])
            j = (cum[:, 1:] <= v[:, None]).sum(axis=1)
            over = j == b
            if over.any():
                # s at or past this node's total: the last child with a positive sum.
                positive = children[over] > 0.0
                j[over] = b - 1 - np.argmax(positive[:, ::-1], axis=1)
            v = v - cum[rows, j]
            node = node * b + j
        return node


class MinTree(_SegmentTree):
    """Minimum over leaves (unset leaves are +inf)."""

    _neutral = float("inf")
    _reduce = staticmethod(np.min)

    def min(self) -> float:
        return self.reduce()
