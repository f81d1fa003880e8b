"""Replay buffers and segment trees: uniform ring, proportional PER, and their edge cases."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rgsc.agents.replay import PrioritizedReplayBuffer, ReplayBuffer
from rgsc.agents.trees import MinTree, SumTree

CAPACITIES = [1, 2, 3, 5, 8, 1000]


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def fill(buf: ReplayBuffer, n: int) -> None:
    """Add ``n`` transitions whose obs encode their insertion number."""
    for k in range(n):
        o = np.full(buf.obs_dim, k, dtype=np.float32)
        a = np.full(buf.act_dim, -k, dtype=np.float32)
        buf.add(o, a, float(k), o + 0.5, terminated=(k % 7 == 3))


# -- SumTree / MinTree ---------------------------------------------------------------------


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_sum_tree_matches_brute_force(capacity):
    r = rng(capacity)
    tree = SumTree(capacity)
    values = r.uniform(0.1, 2.0, size=capacity)
    tree.set(np.arange(capacity), values)
    assert tree.total() == pytest.approx(values.sum(), rel=1e-12)
    np.testing.assert_array_equal(tree[np.arange(capacity)], values)
    # Interior prefix sums map to the leaf whose cumulative interval contains them.
    cum = np.cumsum(values)
    s = r.uniform(0, values.sum(), size=500)
    expected = np.searchsorted(cum, s, side="right")
    far = np.min(np.abs(s[:, None] - np.r_[0.0, cum][None, :]), axis=1) > 1e-9
    np.testing.assert_array_equal(tree.find(s)[far], expected[far])


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_sum_tree_prefix_equal_to_total_is_a_valid_filled_leaf(capacity):
    tree = SumTree(capacity)
    n_filled = max(1, capacity // 2)
    tree.set(np.arange(n_filled), np.arange(1, n_filled + 1, dtype=float))
    total = tree.total()
    # s == total, and overshoot from rounding or a caller bug, never reach empty leaves.
    for s in (total, np.nextafter(total, np.inf), total * (1 + 1e-9), total + 10.0):
        idx = tree.find([s])
        assert 0 <= idx[0] < n_filled
        assert tree[idx][0] > 0
    assert tree.find([0.0])[0] == 0
    assert tree.find([-1.0])[0] == 0


@pytest.mark.parametrize("capacity", [5, 6, 1000])
def test_sum_tree_skips_zero_leaves_inside(capacity):
    tree = SumTree(capacity)
    values = np.zeros(capacity)
    values[[1, capacity - 2]] = [2.0, 3.0]
    tree.set(np.arange(capacity), values)
    s = np.linspace(0.0, 5.0, 101)
    idx = tree.find(s)
    assert set(idx.tolist()) <= {1, capacity - 2}
    assert np.all(tree[idx] > 0)


def test_sum_tree_empty_raises_and_bounds_checked():
    tree = SumTree(4)
    with pytest.raises(ValueError):
        tree.find([0.0])
    with pytest.raises(IndexError):
        tree.set([4], [1.0])
    with pytest.raises(IndexError):
        tree.set_one(-1, 1.0)
    with pytest.raises(ValueError):
        SumTree(0)


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_set_one_and_set_agree_and_duplicates_last_wins(capacity):
    r = rng(1)
    a, b = SumTree(capacity), SumTree(capacity)
    idx = r.integers(0, capacity, size=3 * capacity)
    val = r.uniform(0.1, 1.0, size=idx.size)
    for i, v in zip(idx, val, strict=True):
        a.set_one(int(i), float(v))
    b.set(idx, val)
    np.testing.assert_array_equal(a[np.arange(capacity)], b[np.arange(capacity)])
    assert a.total() == pytest.approx(b.total(), rel=1e-12)


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_min_tree(capacity):
    tree = MinTree(capacity)
    assert tree.min() == np.inf
    values = rng(2).uniform(1.0, 5.0, size=capacity)
    tree.set(np.arange(capacity), values)
    assert tree.min() == values.min()
    tree.set_one(capacity - 1, 0.25)
    assert tree.min() == 0.25


# -- uniform buffer ------------------------------------------------------------------------


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_uniform_buffer_samples_only_filled_slots(capacity):
    buf = ReplayBuffer(capacity, obs_dim=3, act_dim=2, rng=rng())
    with pytest.raises(ValueError):
        buf.sample(4)
    n = max(1, capacity // 2)
    fill(buf, n)
    assert len(buf) == n
    b = buf.sample(64)
    assert b.obs.shape == (64, 3) and b.obs.dtype == torch.float32
    assert b.actions.shape == (64, 2)
    assert b.rewards.shape == b.dones.shape == b.weights.shape == (64, 1)
    assert b.indices.dtype == torch.int64
    idx = b.indices.numpy()
    assert idx.min() >= 0 and idx.max() < n
    # Fields come from the same transition.
    np.testing.assert_array_equal(b.obs[:, 0].numpy(), idx.astype(np.float32))
    np.testing.assert_array_equal(b.next_obs[:, 0].numpy(), idx + 0.5)
    np.testing.assert_array_equal(b.rewards[:, 0].numpy(), idx.astype(np.float32))
    np.testing.assert_array_equal(b.dones[:, 0].numpy(), (idx % 7 == 3).astype(np.float32))
    assert torch.all(b.weights == 1)


def test_uniform_buffer_ring_overwrites_oldest_and_covers_all():
    buf = ReplayBuffer(5, obs_dim=1, act_dim=1, rng=rng())
    fill(buf, 12)  # slots now hold transitions 10, 11, 7, 8, 9
    assert len(buf) == 5 and buf.pos == 2
    np.testing.assert_array_equal(buf.obs[:, 0], [10, 11, 7, 8, 9])
    seen = np.concatenate([buf.sample(64).indices.numpy().copy() for _ in range(20)])
    assert set(seen.tolist()) == set(range(5))


def test_uniform_buffer_state_dict_round_trip():
    a = ReplayBuffer(8, obs_dim=2, act_dim=1, rng=rng(3))
    fill(a, 6)
    state = a.state_dict()
    b = ReplayBuffer(8, obs_dim=2, act_dim=1, rng=rng(99))
    b.load_state_dict(state)
    x, y = a.sample(16), b.sample(16)
    for u, v in zip(x, y, strict=True):
        assert torch.equal(u, v)
    with pytest.raises(ValueError):
        ReplayBuffer(9, obs_dim=2, act_dim=1, rng=rng()).load_state_dict(state)


# -- prioritized buffer --------------------------------------------------------------------


def per(capacity: int, seed: int = 0, **kw) -> PrioritizedReplayBuffer:
    return PrioritizedReplayBuffer(capacity, obs_dim=2, act_dim=1, rng=rng(seed), **kw)


def test_per_capacity_one():
    buf = per(1)
    fill(buf, 3)  # overwrites the single slot
    b = buf.sample(32, beta=0.4)
    assert torch.all(b.indices == 0)
    assert torch.all(b.weights == 1)
    assert torch.all(b.obs == 2)
    buf.update_priorities(b.indices, np.full(32, 5.0))
    assert buf.sum_tree.total() == pytest.approx((5.0 + buf.eps) ** buf.alpha)


@pytest.mark.parametrize("capacity", [2, 5, 1000])
def test_per_single_item_in_bigger_buffer(capacity):
    buf = per(capacity)
    fill(buf, 1)
    for beta in (0.0, 0.4, 1.0):
        b = buf.sample(64, beta=beta)
        assert torch.all(b.indices == 0)
        assert torch.all(b.weights == 1)


@pytest.mark.parametrize("capacity", CAPACITIES)
def test_per_never_samples_unfilled_slots(capacity):
    buf = per(capacity, seed=capacity)
    n = max(1, (capacity * 3) // 5)
    fill(buf, n)
    r = rng(5)
    for _ in range(30):
        b = buf.sample(64, beta=0.5)
        idx = b.indices.numpy().copy()
        assert idx.min() >= 0 and idx.max() < n
        w = b.weights.numpy()
        assert np.all((w > 0) & (w <= 1 + 1e-6))
        buf.update_priorities(idx, r.exponential(1.0, size=idx.size))


def test_per_sampling_frequency_proportional_to_priority():
    buf = per(5, seed=7, alpha=1.0, eps=1e-6)
    fill(buf, 5)
    td = np.array([0.5, 1.0, 2.0, 3.0, 3.5])
    buf.update_priorities(np.arange(5), td)
    counts = np.zeros(5)
    n_batches, batch = 400, 50
    for _ in range(n_batches):
        counts += np.bincount(buf.sample(batch, beta=1.0).indices.numpy(), minlength=5)
    p = (td + 1e-6) / (td + 1e-6).sum()
    expected = p * n_batches * batch
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < 25.0, (counts, expected, chi2)  # 4 dof: p(chi2 > 25) ~ 5e-5


def test_per_alpha_and_importance_weights():
    buf = per(4, alpha=0.5, eps=1e-6)
    fill(buf, 4)
    td = np.array([1.0, 4.0, 9.0, 16.0])
    buf.update_priorities(np.arange(4), td)
    pa = (td + 1e-6) ** 0.5
    assert buf.sum_tree.total() == pytest.approx(pa.sum())
    assert buf.min_tree.min() == pytest.approx(pa.min())
    beta = 0.4
    b = buf.sample(64, beta=beta)
    idx = b.indices.numpy()
    n, prob = 4, pa / pa.sum()
    w = (n * prob[idx]) ** (-beta)
    w_max = (n * prob.min()) ** (-beta)
    np.testing.assert_allclose(b.weights[:, 0].numpy(), w / w_max, rtol=1e-5)
    assert b.weights.max() <= 1.0 + 1e-6


def test_per_update_priorities_changes_sum_correctly():
    buf = per(1000, alpha=0.6)
    fill(buf, 10)
    # New transitions enter at the max priority (1 at the start).
    assert buf.sum_tree.total() == pytest.approx(10.0)
    buf.update_priorities([2, 5], [3.0, 0.0])
    expected = 8.0 + (3.0 + buf.eps) ** 0.6 + buf.eps**0.6
    assert buf.sum_tree.total() == pytest.approx(expected, rel=1e-12)
    # The max priority is tracked for the next new transition.
    assert buf.max_priority == pytest.approx(3.0 + buf.eps)
    fill(buf, 1)  # lands in slot 10
    assert buf.sum_tree[[10]][0] == pytest.approx((3.0 + buf.eps) ** 0.6)
    # Duplicated indices in one update: one of the values wins, the sum stays consistent.
    buf.update_priorities([1, 1], [2.0, 2.0])
    leaves = buf.sum_tree[np.arange(1000)]
    assert buf.sum_tree.total() == pytest.approx(leaves.sum(), rel=1e-12)
    with pytest.raises(ValueError):
        buf.update_priorities([0], [np.nan])
    with pytest.raises(IndexError):
        buf.update_priorities([11], [1.0])
    with pytest.raises(ValueError):
        buf.update_priorities([0, 1], [1.0])


def test_per_stratified_sampling_covers_segments():
    buf = per(8, alpha=1.0)
    fill(buf, 8)  # all priorities 1: stratified sampling must return every slot once
    b = buf.sample(8, beta=1.0)
    assert sorted(b.indices.tolist()) == list(range(8))


def test_per_state_dict_round_trip():
    a = per(16, seed=1)
    fill(a, 10)
    a.update_priorities(np.arange(10), np.arange(10, dtype=float))
    b = per(16, seed=2)
    b.load_state_dict(a.state_dict())
    x, y = a.sample(32, beta=0.7), b.sample(32, beta=0.7)
    for u, v in zip(x, y, strict=True):
        assert torch.equal(u, v)
    assert a.max_priority == b.max_priority


def test_per_bad_arguments():
    with pytest.raises(ValueError):
        per(4, alpha=-1.0)
    with pytest.raises(ValueError):
        per(4, eps=0.0)
    buf = per(4)
    fill(buf, 2)
    with pytest.raises(ValueError):
        buf.sample(4, beta=1.5)
