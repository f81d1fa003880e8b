"""Exp3.S (eqs. 1-3), MultiExp3S (eqs. 5-6) and the payoff scaler (eq. 4)."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from rgsc.curriculum.exp3s import DEFAULT_ETA, Exp3S, MultiExp3S, exp3s_mix
from rgsc.curriculum.scaling import RewardScaler

# --------------------------------------------------------------------------------------------
# Slow, plain references, straight from the equations (no log-space tricks, no shifting).


class RefExp3S:
    def __init__(self, n, eps, beta, eta):
        self.n, self.eps, self.beta, self.eta = n, eps, beta, eta
        self.w = [0.0] * n
        self.t = 1

    def probs(self):
        z = [math.exp(wi) for wi in self.w]
        s = sum(z)
        return [(1 - self.eps) * zi / s + self.eps / self.n for zi in z]

    def r_hat(self, arm, r):
        p = self.probs()
        return [((r if i == arm else 0.0) + self.beta) / p[i] for i in range(self.n)]

    def apply(self, r_hat):
        a = 1.0 / self.t
        e = [math.exp(self.w[j] + self.eta * r_hat[j]) for j in range(self.n)]
        self.w = [
            math.log((1 - a) * e[i] + a / (self.n - 1) * sum(e[j] for j in range(self.n) if j != i))
            for i in range(self.n)
        ]
        self.t += 1

    def update(self, arm, r):
        self.apply(self.r_hat(arm, r))


class RefMulti:
    def __init__(self, counts, eps, beta, eta):
        self.b = [RefExp3S(n, eps, beta, eta) for n in counts]
        self.beta = beta

    def probs(self):
        return [b.probs() for b in self.b]

    def r_hats(self, arms, r):
        probs = self.probs()
        out = []
        for m, b in enumerate(self.b):
            others = 1.0
            for m2, a2 in enumerate(arms):
                if m2 != m:
                    others *= probs[m2][a2]
            out.append(
                [
                    ((r if i == arms[m] else 0.0) + self.beta) / (probs[m][i] * others)
                    for i in range(b.n)
                ]
            )
        return out

    def update(self, arms, r):
        for b, rh in zip(self.b, self.r_hats(arms, r), strict=True):
            b.apply(rh)


# --------------------------------------------------------------------------------------------
# Exp3S


def test_initial_state_is_uniform():
    b = Exp3S(4, eps=0.1, beta=0.0, eta=0.1, seed=0)
    np.testing.assert_allclose(b.probabilities(), 0.25)
    assert b.t == 1
    np.testing.assert_array_equal(b.weights, 0.0)


def test_first_step_by_hand():
    # N = 3, ε = 0.1, β = 0.05, η = 0.5, arm 1 drawn, payoff 0.8. π_1 = 1/3 each, so
    # r̂ = 3·(0.05, 0.85, 0.05) and u = η r̂ = (0.075, 1.275, 0.075). α_1 = 1: each weight
    # becomes the log-mean of the *other* arms' e^u (the own term has weight 1 − α = 0).
    b = Exp3S(3, eps=0.1, beta=0.05, eta=0.5, seed=0)
    np.testing.assert_allclose(b.importance_weighted(1, 0.8), [0.15, 2.55, 0.15])
    b.update(1, 0.8)
    w0 = math.log((math.exp(1.275) + math.exp(0.075)) / 2)
    w1 = 0.075
    expected = np.array([w0, w1, w0])
    np.testing.assert_allclose(b.weights - b.weights.max(), expected - expected.max(), atol=1e-12)
    z = np.exp(expected)
    np.testing.assert_allclose(b.probabilities(), 0.9 * z / z.sum() + 0.1 / 3, atol=1e-12)
    assert b.t == 2


def test_second_step_by_hand():
    # Continue the first step with t = 2 (α = 1/2), arm 0 drawn, payoff −0.5.
    b = Exp3S(3, eps=0.1, beta=0.05, eta=0.5, seed=0)
    b.update(1, 0.8)
    w = np.array([math.log((math.exp(1.275) + math.exp(0.075)) / 2), 0.075, 0.0])
    w[2] = w[0]
    z = np.exp(w)
    p = 0.9 * z / z.sum() + 0.1 / 3
    r_hat = (np.array([-0.5, 0.0, 0.0]) + 0.05) / p
    u = w + 0.5 * r_hat
    e = np.exp(u)
    new = np.log(0.5 * e + 0.5 / 2 * (e.sum() - e))
    b.update(0, -0.5)
    zn = np.exp(new)
    np.testing.assert_allclose(b.probabilities(), 0.9 * zn / zn.sum() + 0.1 / 3, atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_matches_reference_over_many_steps(n):
    rng = np.random.default_rng(n)
    eps, beta, eta = 0.2, 0.1, 0.2
    b = Exp3S(n, eps, beta, eta, seed=1)
    ref = RefExp3S(n, eps, beta, eta)
    for _ in range(60):
        arm = int(rng.integers(n))
        r = float(rng.uniform(-1, 1))
        np.testing.assert_allclose(b.importance_weighted(arm, r), ref.r_hat(arm, r), rtol=1e-12)
        b.update(arm, r)
        ref.update(arm, r)
        np.testing.assert_allclose(b.probabilities(), ref.probs(), rtol=1e-10, atol=1e-13)
    # The stored weights are the reference ones shifted by a constant (max 0).
    diff = b.weights - np.array(ref.w)
    np.testing.assert_allclose(diff, diff[0], atol=1e-9)
    assert b.weights.max() == 0.0


def test_mix_is_shift_equivariant_and_stable():
    u = np.array([0.3, -1.2, 2.0, 0.0])
    for t in (1, 2, 7, 1000):
        a = exp3s_mix(u, t)
        np.testing.assert_allclose(exp3s_mix(u + 1234.5, t), a, atol=1e-12)
        np.testing.assert_allclose(exp3s_mix(u - 1e6, t), a, atol=1e-9)
    # Huge spreads do not overflow or underflow to -inf.
    w = exp3s_mix(np.array([5000.0, -5000.0, 0.0]), 3)
    assert np.all(np.isfinite(w)) and w.max() == 0.0


def test_single_arm_is_degenerate():
    b = Exp3S(1, eps=0.05, beta=0.05, eta=1.0, seed=0)
    for r in (1.0, -1.0, 0.3):
        assert b.sample() == 0
        b.update(0, r)
    np.testing.assert_array_equal(b.probabilities(), [1.0])
    assert b.t == 4


def _check_distribution(p, eps, n):
    assert np.all(np.isfinite(p))
    assert abs(p.sum() - 1.0) < 1e-9
    assert p.min() >= eps / n - 1e-12


def test_1e5_extreme_updates_stay_valid():
    # 10^5 updates on one bandit, in four extreme phases of 25 000 steps each.
    n, eps, beta = 5, 0.05, 0.05
    b = Exp3S(n, eps, beta, eta=DEFAULT_ETA, seed=3)
    phases = [
        lambda i, a: (a, 1.0 if i % 2 else -1.0),  # ±1 alternating on the drawn arm
        lambda i, a: (0, 1.0),  # always +1 on arm 0 (forced)
        lambda i, a: (a, -1.0),  # always −1
        lambda i, a: (4, 1.0) if i % 3 else (a, -1.0),  # +1 on a (starved) arm 4
    ]
    for phase in phases:
        for i in range(25_000):
            arm, r = phase(i, b.sample())
            b.update(arm, r)
            if i % 5000 == 0:
                _check_distribution(b.probabilities(), eps, n)
                assert np.all(np.isfinite(b.weights))
        _check_distribution(b.probabilities(), eps, n)
    assert b.t == 100_001
    # Same with the paper's literal η = 1 (the harshest step size), fewer steps.
    b = Exp3S(n, eps, beta, eta=1.0, seed=4)
    for i in range(5000):
        a = b.sample()
        b.update(a, 1.0 if (a == 2) == (i % 2 == 0) else -1.0)
    _check_distribution(b.probabilities(), eps, n)
    assert np.all(np.isfinite(b.weights))


@pytest.mark.parametrize("n", [3, 10])
def test_concentrates_on_paying_arm(n):
    b = Exp3S(n, eps=0.05, beta=0.05, eta=DEFAULT_ETA, seed=7)
    for _ in range(300):
        a = b.sample()
        b.update(a, 1.0 if a == 2 else -1.0)
    p = b.probabilities()
    assert int(np.argmax(p)) == 2
    # β's exploration bonus caps π(2) near 0.95 (N = 3) and 0.72 (N = 10).
    assert p[2] > (0.8 if n == 3 else 0.6)


def test_same_seed_same_sequence():
    def run(seed):
        b = Exp3S(6, seed=seed)
        out = []
        for i in range(200):
            a = b.sample()
            out.append(a)
            b.update(a, math.sin(i + a))
        return out, b.probabilities()

    a1, p1 = run(11)
    a2, p2 = run(11)
    a3, _ = run(12)
    assert a1 == a2
    np.testing.assert_array_equal(p1, p2)
    assert a1 != a3


def test_state_dict_round_trip_continues_identically():
    b = Exp3S(4, seed=5)
    for i in range(50):
        b.update(b.sample(), (-1) ** i * 0.5)
    state = json.loads(json.dumps(b.state_dict()))  # JSON-serialisable
    c = Exp3S(4, seed=999)
    c.load_state_dict(state)
    for i in range(50):
        a, a2 = b.sample(), c.sample()
        assert a == a2
        b.update(a, 0.1 * (i % 7) - 0.3)
        c.update(a2, 0.1 * (i % 7) - 0.3)
    np.testing.assert_array_equal(b.probabilities(), c.probabilities())
    assert b.t == c.t
    with pytest.raises(ValueError, match="n_arms"):
        Exp3S(3).load_state_dict(state)


def test_weights_and_probabilities_are_copies():
    b = Exp3S(3, seed=0)
    b.weights[0] = 100.0
    b.probabilities()[0] = 100.0
    np.testing.assert_allclose(b.probabilities(), 1 / 3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_arms": 0}, "n_arms"),
        ({"n_arms": 2.5}, "n_arms"),
        ({"n_arms": True}, "n_arms"),
        ({"eps": 0.0}, "eps"),
        ({"eps": 1.5}, "eps"),
        ({"eps": float("nan")}, "eps"),
        ({"beta": -0.1}, "beta"),
        ({"beta": float("inf")}, "beta"),
        ({"eta": 0.0}, "eta"),
        ({"eta": -1.0}, "eta"),
        ({"eta": "big"}, "eta"),
    ],
)
def test_bad_parameters(kwargs, match):
    args = {"n_arms": 3, "eps": 0.05, "beta": 0.05, "eta": 0.1, "seed": 0} | kwargs
    with pytest.raises(ValueError, match=match):
        Exp3S(**args)


def test_bad_update_arguments():
    b = Exp3S(3, seed=0)
    for arm in (-1, 3, 1.0, True, "0"):
        with pytest.raises(ValueError, match="arm"):
            b.update(arm, 0.5)
    for r in (1.5, -1.0001, float("nan"), float("inf"), "x"):
        with pytest.raises(ValueError, match="reward") as e:
            b.update(0, r)
        assert repr(r) in str(e.value)
    assert b.t == 1  # nothing was applied


# --------------------------------------------------------------------------------------------
# MultiExp3S


def test_multi_shapes():
    m = MultiExp3S([2, 3, 4], seed=0)
    probs = m.probabilities()
    assert [p.shape for p in probs] == [(2,), (3,), (4,)]
    assert m.joint_probabilities().shape == (2, 3, 4)
    np.testing.assert_allclose(m.joint_probabilities().sum(), 1.0)
    arms = m.sample()
    assert isinstance(arms, tuple) and len(arms) == 3
    assert all(0 <= a < n for a, n in zip(arms, (2, 3, 4), strict=True))
    # Linear growth: 2 + 3 + 4 weights, not 24.
    assert sum(w.size for w in m.weights) == 9


def test_multi_joint_importance_weight_by_hand():
    m = MultiExp3S([2, 3], eps=0.1, beta=0.05, eta=0.3, seed=0)
    m.update((1, 2), 0.7)  # make the distributions non-uniform first
    m.update((0, 0), -0.2)
    p0, p1 = m.probabilities()
    arms, r = (1, 0), 0.4
    r0, r1 = m.importance_weighted(arms, r)
    # Bandit 0: arm i stands for setting (i, a_1 = 0).
    np.testing.assert_allclose(r0[0], 0.05 / (p0[0] * p1[0]))
    np.testing.assert_allclose(r0[1], (0.4 + 0.05) / (p0[1] * p1[0]))
    # Bandit 1: arm j stands for setting (a_0 = 1, j).
    np.testing.assert_allclose(r1[0], (0.4 + 0.05) / (p0[1] * p1[0]))
    np.testing.assert_allclose(r1[1], 0.05 / (p0[1] * p1[1]))
    np.testing.assert_allclose(r1[2], 0.05 / (p0[1] * p1[2]))


@pytest.mark.parametrize("counts", [(2, 3), (3, 2, 2)])
def test_multi_matches_reference(counts):
    rng = np.random.default_rng(len(counts))
    m = MultiExp3S(counts, eps=0.2, beta=0.1, eta=0.05, seed=0)
    ref = RefMulti(counts, 0.2, 0.1, 0.05)
    for _ in range(40):
        arms = tuple(int(rng.integers(n)) for n in counts)
        r = float(rng.uniform(-1, 1))
        for got, want in zip(m.importance_weighted(arms, r), ref.r_hats(arms, r), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12)
        m.update(arms, r)
        ref.update(arms, r)
        for got, want in zip(m.probabilities(), ref.probs(), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-13)


def test_multi_with_one_variable_is_exp3s():
    m = MultiExp3S([4], eps=0.1, beta=0.05, eta=0.1, seed=3)
    b = Exp3S(4, eps=0.1, beta=0.05, eta=0.1, seed=3)
    for i in range(100):
        (a,) = m.sample()
        assert a == b.sample()
        m.update((a,), math.cos(i))
        b.update(a, math.cos(i))
    np.testing.assert_allclose(m.probabilities()[0], b.probabilities(), rtol=1e-12)


def _run_multi(m, good, steps, payoff):
    for _ in range(steps):
        arms = m.sample()
        m.update(arms, payoff(arms, good))
    return m


def _separable(arms, good):
    # Each variable at its good value adds to the payoff: -1 (none) .. +1 (all).
    return 2.0 * float(np.mean([a == g for a, g in zip(arms, good, strict=True)])) - 1.0


def _needle(arms, good):
    return 1.0 if arms == good else -1.0


def _assert_concentrated(m, counts, good, threshold):
    for p, g in zip(m.probabilities(), good, strict=True):
        assert int(np.argmax(p)) == g
        assert p[g] > threshold
    joint = m.joint_probabilities()
    assert np.unravel_index(np.argmax(joint), counts) == good


def test_multi_two_variables_concentrates_on_good_joint_arm():
    # Default η; 20/20 seeds pass in simulation (min marginal π(good) ≈ 0.62 at 300 steps).
    counts, good = (3, 4), (2, 1)
    m = _run_multi(MultiExp3S(counts, seed=1), good, 300, _separable)
    _assert_concentrated(m, counts, good, 0.5)


def test_multi_three_variables_concentrates_on_good_joint_arm():
    # With the joint importance weight bandit m's effective step is η ∏_{m'≠m} N_{m'} (up to
    # 9η here) and the default η is too coarse for 3 variables (12/20 seeds at 300 steps);
    # η / 6 passes 20/20 seeds in simulation.
    counts, good = (3, 2, 3), (0, 1, 2)
    m = _run_multi(MultiExp3S(counts, eta=DEFAULT_ETA / 6, seed=1), good, 400, _separable)
    _assert_concentrated(m, counts, good, 0.4)


def test_multi_needle_joint_and_marginal_importance():
    # Payoff +1 only at one joint setting. The joint form needs a smaller η (20/20 seeds at
    # η = 0.01, 1000 steps); the marginal form finds it at the default η (20/20, 400 steps).
    counts, good = (3, 4), (2, 1)
    m = _run_multi(MultiExp3S(counts, eta=0.01, seed=2), good, 1000, _needle)
    _assert_concentrated(m, counts, good, 0.3)
    m = _run_multi(MultiExp3S(counts, seed=2, importance="marginal"), good, 400, _needle)
    _assert_concentrated(m, counts, good, 0.6)
    # Marginal importance weights divide by the bandit's own π only.
    m = MultiExp3S((2, 3), seed=0, importance="marginal")
    m.update((0, 1), 0.5)
    p0, p1 = m.probabilities()
    r0, r1 = m.importance_weighted((1, 2), 0.3)
    np.testing.assert_allclose(r0, (np.array([0.0, 0.3]) + 0.05) / p0)
    np.testing.assert_allclose(r1, (np.array([0.0, 0.0, 0.3]) + 0.05) / p1)
    with pytest.raises(ValueError, match="importance"):
        MultiExp3S((2, 3), importance="both")


def test_multi_extreme_updates_stay_valid():
    counts, eps = (3, 4), 0.05
    m = MultiExp3S(counts, eps=eps, beta=0.05, eta=DEFAULT_ETA, seed=2)
    for i in range(10_000):
        arms = m.sample()
        r = 1.0 if i % 2 else -1.0
        if i >= 5_000:
            arms, r = (0, 3), 1.0
        m.update(arms, r)
    for p, n in zip(m.probabilities(), counts, strict=True):
        _check_distribution(p, eps, n)


def test_multi_determinism_state_and_errors():
    def run(m):
        out = []
        for i in range(60):
            arms = m.sample()
            out.append(arms)
            m.update(arms, math.sin(i))
        return out

    a = MultiExp3S([2, 3], seed=4)
    b = MultiExp3S([2, 3], seed=4)
    assert run(a) == run(b)
    c = MultiExp3S([2, 3], seed=0)
    c.load_state_dict(json.loads(json.dumps(a.state_dict())))
    assert run(a) == run(c)
    with pytest.raises(ValueError, match="arm_counts"):
        MultiExp3S([2, 4]).load_state_dict(a.state_dict())
    with pytest.raises(ValueError, match="arm_counts"):
        MultiExp3S([])
    with pytest.raises(ValueError, match="arm_counts"):
        MultiExp3S([2, 0])
    with pytest.raises(ValueError, match="arms"):
        a.update((0,), 0.5)
    with pytest.raises(ValueError, match=r"arms\[1\]"):
        a.update((0, 3), 0.5)
    with pytest.raises(ValueError, match="reward"):
        a.update((0, 1), 2.0)


def test_multi_degenerate_variable():
    m = MultiExp3S([1, 3], seed=0)
    for _ in range(20):
        arms = m.sample()
        assert arms[0] == 0
        m.update(arms, 1.0 if arms[1] == 1 else -1.0)
    np.testing.assert_array_equal(m.probabilities()[0], [1.0])


# --------------------------------------------------------------------------------------------
# RewardScaler (eq. 4)


def test_scaler_first_step_and_equal_quantiles():
    s = RewardScaler()
    assert s.scale(5.0) == 0.0  # one payoff: μ20 = μ80
    assert s.scale(5.0) == 0.0  # still equal
    assert s.history == [5.0, 5.0]
    assert s.scale(7.0) == 1.0  # above μ80
    s2 = RewardScaler()
    for _ in range(4):
        s2.scale(1.0)
    assert s2.scale(1.0) == 0.0
    assert s2.scale(-3.0) == -1.0  # below μ20 of [1, 1, 1, 1, 1, -3]


def test_scaler_matches_definition():
    rng = np.random.default_rng(0)
    s = RewardScaler()
    raw = []
    for _ in range(300):
        x = float(rng.normal(0, 10))
        raw.append(x)
        got = s.scale(x)
        lo, hi = np.percentile(raw, [20, 80])  # numpy default: linear
        if x < lo:
            want = -1.0
        elif x > hi:
            want = 1.0
        elif hi == lo:
            want = 0.0
        else:
            want = 2 * (x - lo) / (hi - lo) - 1
        assert got == pytest.approx(want, abs=1e-12)
        assert -1.0 <= got <= 1.0
    assert s.history == raw  # raw payoffs are stored, not scaled ones


def test_scaler_small_cases_by_hand():
    s = RewardScaler()
    s.scale(0.0)
    # history [0, 10]: μ20 = 2, μ80 = 8 (linear); 10 > 8
    assert s.scale(10.0) == 1.0
    # history [0, 10, 5]: μ20 = 2, μ80 = 8; 5 -> 2·3/6 − 1 = 0
    assert s.scale(5.0) == pytest.approx(0.0)
    # history [0, 10, 5, 3]: μ20 = 1.8, μ80 = 7 -> 2·1.2/5.2 − 1
    assert s.scale(3.0) == pytest.approx(2 * 1.2 / 5.2 - 1)


def test_scaler_state_and_errors():
    s = RewardScaler()
    for x in (1.0, 2.0, -4.0, 0.5):
        s.scale(x)
    t = RewardScaler()
    t.load_state_dict(json.loads(json.dumps(s.state_dict())))
    assert t.history == s.history
    for x in (0.7, -2.0, 9.0):
        assert s.scale(x) == t.scale(x)
    for bad in (float("nan"), float("inf"), "x", None):
        with pytest.raises(ValueError, match="payoff"):
            RewardScaler().scale(bad)
    with pytest.raises(ValueError):
        RewardScaler(low=80, high=20)
    with pytest.raises(ValueError, match="window"):
        RewardScaler(window=0)


def test_scaler_window():
    s = RewardScaler(window=3)
    for x in (100.0, -100.0, 0.0, 1.0, 2.0):
        s.scale(x)
    assert s.quantiles() == tuple(np.percentile([0.0, 1.0, 2.0], [20, 80]))
    assert len(s.history) == 5


def test_scaled_payoffs_drive_bandit_without_error():
    # Arbitrary raw payoff magnitudes are fine once scaled.
    b, s = Exp3S(3, seed=0), RewardScaler()
    for i, x in zip(range(200), itertools.cycle([1e6, -1e6, 3.0, 0.0]), strict=False):
        b.update(b.sample(), s.scale(x * (i % 5)))
    _check_distribution(b.probabilities(), 0.05, 3)
