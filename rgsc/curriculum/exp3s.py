"""Exp3.S bandits in the form of Graves et al. (2017), paper eqs. 1-3 (single) and 5-6 (multi).

Single bandit over ``N`` arms, bandit step ``t = 1, 2, ...``, weights ``w_1 = 0``:

* eq. 1: ``π_t(i) = (1 − ε) · softmax(w_t)_i + ε / N``;
* eq. 3: ``r̂_{t,i} = (r_t · 𝟙[a_t = i] + β) / π_t(i)``;
* eq. 2: ``w_{t+1,i} = log[(1 − α_t) · exp(w_{t,i} + η r̂_{t,i})
  + α_t / (N − 1) · Σ_{j≠i} exp(w_{t,j} + η r̂_{t,j})]``, ``α_t = 1 / t``.

The paper writes ``r̂_{t−1,i}`` in the first term of eq. 2 (and eq. 6); that is a typo for
``r̂_{t,i}`` (Graves et al. 2017, and the index used in the second term of the same equation).
The paper also drops the learning rate ``η`` (i.e. writes ``η = 1``); rgsc keeps it as a
parameter, defaulting to :data:`DEFAULT_ETA` (reasoning there).

Numerics: the update runs entirely in log space (``logsumexp``), so the weights never
overflow however long the run. After every update the weights are shifted so their maximum
is 0. That is exact, not an approximation: ``π`` is a softmax, hence invariant to adding a
constant ``c`` to every weight, ``r̂`` depends on the weights only through ``π``, and eq. 2
is shift-*equivariant* (``w_t + c`` maps to ``w_{t+1} + c``), so the shifted run produces
the same ``π`` at every step as the unshifted one. Thanks to the mixing term every weight
stays within about ``log(t (N − 1)) + η max|r̂|`` of the maximum, so nothing underflows to
``-inf`` either.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rgsc.checks import check_choice, check_fraction, check_int, check_nonnegative, check_positive

#: Default learning rate η of eq. 2 (the paper leaves it out, i.e. η = 1; Graves et al. use
#: 1e-3 over ~10^5 bandit steps).
#:
#: *Effective learning rate.* Because ``r̂`` is importance weighted, ``E[r̂_{t,i}] = r̄_i +
#: β / π_t(i)`` at *every* step, whether or not arm ``i`` was drawn, so (ignoring the α
#: mixing) the log-odds between arms ``i`` and ``j`` drift by ``η [(r̄_i − r̄_j) + β (1/π_i −
#: 1/π_j)]`` per bandit step. The β term pushes back towards arms with small π, so π settles
#: where ``β (1/π_j − 1/π_i) ≈ r̄_i − r̄_j`` — an equilibrium that does *not* depend on η
#: (N = 10, ε = β = 0.05: π(best) ≈ 0.72 for payoffs ±1, ≈ 0.2-0.3 for a contrast of 0.3-0.6).
#: η only sets how fast π gets there and how much one noisy payoff shakes it: one draw moves
#: the drawn arm's weight by ``η (r + β) / π(i)``, about ``η N`` at the uniform distribution
#: and up to ``η N (1 + β) / ε`` for an arm at the floor ``ε / N``.
#:
#: *Horizon.* An rgsc run has a few hundred bandit steps (budget / K training episodes), not
#: Graves et al.'s 10^5. With η = 1e-3 the log-odds move by at most ``2 η T ≈ 0.6`` in T = 300
#: steps even with perfectly separated payoffs: the curriculum would stay uniform, unlike the
#: paper's Figure 1. With the literal η = 1 every floor arm gains ``β / (ε / N) = 10`` per step
#: from the β term alone (N = 10) and a single payoff moves a weight by up to 210: π is thrown
#: from arm to arm and, in simulation, never settles even on an arm paying +1 against −1 for
#: all others (π(best) ≈ 0.03 after 300 steps). η = 0.03 is the standard Exp3 tuning
#: ``sqrt(2 ln N / (N T))`` (Bubeck & Cesa-Bianchi 2012, Thm 3.1, payoff range 1; our range
#: 2 halves it), which gives 0.015-0.043 for N = 3..10 arms and T = 100..500 steps. Simulated
#: (N = 10, ε = β = 0.05, payoff contrast 0.6, noise sd 0.5, 30 seeds), π(best) after 300 steps
#: is 0.16 ± 0.02 for η = 0.01, 0.22 ± 0.06 for 0.03, 0.23 ± 0.10 for 0.1 and 0.11 ± 0.17 for
#: 1: 0.03 gets close to the equilibrium within the horizon with half the spread of 0.1.
DEFAULT_ETA = 0.03
#: Defaults for ε and β: the paper's values for Pendulum and Ball-push (Appendix B;
#: Cart-Pole uses 0.2 for both).
DEFAULT_EPS = 0.05
#: How :class:`MultiExp3S` importance-weights a payoff: eq. 5 as rgsc reads it, or per bandit.
IMPORTANCE_MODES = ("joint", "marginal")
DEFAULT_BETA = 0.05


def _check_params(eps: Any, beta: Any, eta: Any) -> tuple[float, float, float]:
    # ε = 0 is refused: π must stay bounded away from 0, or β / π (eq. 3) is unbounded.
    eps_f = check_fraction("eps", eps, low_open=True)
    return eps_f, check_nonnegative("beta", beta), check_positive("eta", eta)


def _check_reward(reward: Any) -> float:
    try:
        r = float(reward)
    except (TypeError, ValueError):
        raise ValueError(f"reward must be a number in [-1, 1], got {reward!r}") from None
    if isinstance(reward, bool) or not math.isfinite(r) or not -1.0 <= r <= 1.0:
        raise ValueError(
            f"reward must be in [-1, 1] (scale payoffs with RewardScaler), got {reward!r}"
        )
    return r


def exp3s_probabilities(weights: np.ndarray, eps: float) -> np.ndarray:
    """Eq. 1: ``(1 − ε) softmax(w) + ε / N``. Entries are ``>= ε / N``; they sum to 1."""
    w = np.asarray(weights, dtype=np.float64)
    z = np.exp(w - w.max())  # softmax is shift invariant; this cannot overflow
    return (1.0 - eps) * (z / z.sum()) + eps / w.size


@functools.cache
def _diagonal(n: int) -> np.ndarray:
    eye = np.eye(n, dtype=bool)
    eye.setflags(write=False)
    return eye


def exp3s_mix(u: np.ndarray, t: int) -> np.ndarray:
    """Eq. 2 given ``u_i = w_{t,i} + η r̂_{t,i}``: the new weights, in log space, max 0.

    ``w_i = log[(1 − α) e^{u_i} + α / (N − 1) Σ_{j≠i} e^{u_j}]``, ``α = 1 / t``. The sum
    over ``j ≠ i`` is a logsumexp with the diagonal masked (``O(N²)``; N is small), which
    avoids the cancellation of ``Σ_j e^{u_j} − e^{u_i}`` when arm ``i`` dominates.
    """
    u = np.asarray(u, dtype=np.float64)
    n = u.size
    if n == 1:
        return np.zeros(1)
    alpha = 1.0 / t
    # Row i holds u with u_i masked out; a row-wise logsumexp (max-shifted by hand, which is
    # cheaper than scipy's for these tiny arrays) gives log Σ_{j≠i} e^{u_j} for every i.
    others = np.where(_diagonal(n), -np.inf, u[None, :])
    m = others.max(axis=1)  # finite: every row has n - 1 >= 1 finite entries
    log_others = m + np.log(np.exp(others - m[:, None]).sum(axis=1)) + math.log(alpha / (n - 1))
    if alpha >= 1.0:  # t = 1: the own term has weight 1 − α = 0
        w = log_others
    else:
        w = np.logaddexp(math.log1p(-alpha) + u, log_others)
    # Shift so max(w) = 0: exact, see the module docstring (π unchanged, eq. 2 equivariant).
    return w - w.max()


def _sample_index(rng: np.random.Generator, p: np.ndarray) -> int:
    """Inverse-CDF draw from ``p`` with one ``rng.random()`` call."""
    cdf = np.cumsum(p)
    return int(min(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"), p.size - 1))


def _rng_from(seed: int | None) -> np.random.Generator:
    return np.random.default_rng(seed)


class Exp3S:
    """One Exp3.S bandit over ``n_arms`` arms (eqs. 1-3).

    ``t`` is the paper's 1-based bandit step: the step whose π is :meth:`probabilities` and
    whose α is used by the next :meth:`update` (``t = 1`` before any update). With
    ``n_arms = 1`` the bandit is degenerate: it always returns arm 0 and updates only ``t``.
    """

    def __init__(
        self,
        n_arms: int,
        eps: float = DEFAULT_EPS,
        beta: float = DEFAULT_BETA,
        eta: float = DEFAULT_ETA,
        seed: int | None = None,
    ):
        self.n_arms = check_int("n_arms", n_arms, at_least=1)
        self.eps, self.beta, self.eta = _check_params(eps, beta, eta)
        self._w = np.zeros(self.n_arms)
        self._p = exp3s_probabilities(self._w, self.eps)  # π_t, refreshed by every update
        self._t = 1
        self._rng = _rng_from(seed)

    @property
    def t(self) -> int:
        return self._t

    @property
    def weights(self) -> np.ndarray:
        """A copy of the log-weights (shifted so their max is 0)."""
        return self._w.copy()

    def probabilities(self) -> np.ndarray:
        """π_t (eq. 1), a fresh array summing to 1."""
        return self._p.copy()

    def sample(self) -> int:
        """Draw an arm from π_t with the bandit's own generator."""
        if self.n_arms == 1:
            return 0
        return _sample_index(self._rng, self._p)

    def importance_weighted(self, arm: int, reward: float) -> np.ndarray:
        """Eq. 3: ``r̂_{t,i}`` for every arm ``i`` given the drawn ``arm`` and scaled ``reward``."""
        arm = check_int("arm", arm, at_least=0, at_most=self.n_arms - 1)
        reward = _check_reward(reward)
        hit = np.zeros(self.n_arms)
        hit[arm] = reward
        return (hit + self.beta) / self._p

    def update(self, arm: int, reward: float) -> None:
        """Eq. 2 with the payoff ``reward`` in [-1, 1] of the drawn ``arm``; advances ``t``."""
        r_hat = self.importance_weighted(arm, reward)
        self._apply(r_hat)

    def _apply(self, r_hat: np.ndarray) -> None:
        self._w = exp3s_mix(self._w + self.eta * r_hat, self._t)
        self._p = exp3s_probabilities(self._w, self.eps)
        self._t += 1

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume, JSON-serialisable (the RNG state included)."""
        return {
            "n_arms": self.n_arms,
            "eps": self.eps,
            "beta": self.beta,
            "eta": self.eta,
            "t": self._t,
            "weights": self._w.tolist(),
            "rng": self._rng.bit_generator.state,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if int(state["n_arms"]) != self.n_arms:
            raise ValueError(f"state has n_arms={state['n_arms']!r}, this bandit has {self.n_arms}")
        self.eps, self.beta, self.eta = _check_params(state["eps"], state["beta"], state["eta"])
        weights = np.asarray(state["weights"], dtype=np.float64)
        if weights.shape != (self.n_arms,) or not np.all(np.isfinite(weights)):
            raise ValueError(f"state weights must be {self.n_arms} finite numbers")
        self._w = weights.copy()
        self._p = exp3s_probabilities(self._w, self.eps)
        self._t = int(state["t"])
        self._rng.bit_generator.state = state["rng"]


class MultiExp3S:
    """One Exp3.S bandit per environment variable (eqs. 5-6); arms grow linearly.

    Sampling: every bandit draws independently from its own π (eq. 1), in variable order,
    all from one shared generator. The joint setting is the tuple of arms.

    Importance weight (eq. 5), read as the joint probability of the joint setting that
    arm ``i`` of bandit ``m`` stands for, with the other variables at their drawn values:

        ``r̂_{m,t,i} = (r_t 𝟙[i = a_{m,t}] + β) / (π_{m,t}(i) ∏_{m'≠m} π_{m',t}(a_{m',t}))``.

    The indicator product ``∏_m 𝟙[a_{m,t} = i_m]`` of eq. 5 is evaluated at ``i_{m'} =
    a_{m',t}`` for the other bandits, where it is 1, so it reduces to ``𝟙[i = a_{m,t}]``.
    Each bandit then updates by eq. 6 (= eq. 2 with this ``r̂``), all with the π of step
    ``t`` (every π is taken before any bandit updates). With one variable this is exactly
    :class:`Exp3S`.

    Consequence worth knowing: ``E[r̂_{m,t,i}] = Σ_{a_{-m}} r̄(i, a_{-m}) + (∏_{m'≠m} N_{m'})
    β / π_m(i)`` — the *unweighted sum* over the other variables' values, i.e.
    ``∏_{m'≠m} N_{m'}`` times their uniform average. Bandit ``m``'s effective learning rate is
    therefore ``η ∏_{m'≠m} N_{m'}`` (e.g. 4η for the cart bandit of Cart-Pole's 3 × 4 grid),
    and the variance of ``r̂`` grows with ``1 / ∏_{m'≠m} π_{m'}(a_{m'})``.

    ``importance="marginal"`` (not the paper; an option) divides by ``π_{m,t}(i)`` alone, i.e.
    runs M independent Exp3.S bandits fed the same payoff; its expectation is the π-weighted
    marginal payoff. In simulation (payoff +1 at one joint setting, −1 elsewhere, 3 × 4 arms,
    default η, 400 steps, 20 seeds) the marginal form found the good setting in 20/20 runs,
    the joint form in 12/20; for separable payoffs both work on 2 variables, while on 3
    variables the joint form needs a smaller η (≈ η / 6).
    """

    def __init__(
        self,
        arm_counts: Sequence[int],
        eps: float = DEFAULT_EPS,
        beta: float = DEFAULT_BETA,
        eta: float = DEFAULT_ETA,
        seed: int | None = None,
        importance: str = "joint",
    ):
        self.importance = check_choice("importance", importance, IMPORTANCE_MODES)
        if isinstance(arm_counts, int | np.integer) or len(arm_counts) == 0:
            raise ValueError(f"arm_counts must be a non-empty sequence, got {arm_counts!r}")
        counts = [check_int(f"arm_counts[{m}]", n, at_least=1) for m, n in enumerate(arm_counts)]
        self.arm_counts = tuple(counts)
        self.eps, self.beta, self.eta = _check_params(eps, beta, eta)
        # Member bandits hold the weights and t; their own generators are never used.
        self.bandits = [Exp3S(n, self.eps, self.beta, self.eta, seed=0) for n in counts]
        self._rng = _rng_from(seed)

    @property
    def t(self) -> int:
        return self.bandits[0].t

    @property
    def weights(self) -> list[np.ndarray]:
        return [b.weights for b in self.bandits]

    def probabilities(self) -> list[np.ndarray]:
        """π_{m,t} for every variable ``m`` (the marginals of the product distribution)."""
        return [b.probabilities() for b in self.bandits]

    def joint_probabilities(self) -> np.ndarray:
        """The product distribution over joint settings, shape ``arm_counts``."""
        out = np.ones(())
        for p in self.probabilities():
            out = np.multiply.outer(out, p)
        return out

    def sample(self) -> tuple[int, ...]:
        return tuple(0 if b.n_arms == 1 else _sample_index(self._rng, b._p) for b in self.bandits)

    def _check_arms(self, arms: Sequence[int]) -> tuple[int, ...]:
        if isinstance(arms, int | np.integer) or len(arms) != len(self.bandits):
            raise ValueError(f"arms must be a tuple of {len(self.bandits)} arms, got {arms!r}")
        return tuple(
            check_int(f"arms[{m}]", a, at_least=0, at_most=n - 1)
            for m, (a, n) in enumerate(zip(arms, self.arm_counts, strict=True))
        )

    def importance_weighted(self, arms: Sequence[int], reward: float) -> list[np.ndarray]:
        """Eq. 5: ``r̂_{m,t,i}`` for every bandit ``m`` and arm ``i`` (see the class docstring)."""
        arms = self._check_arms(arms)
        reward = _check_reward(reward)
        probs = self.probabilities()
        chosen = np.array([p[a] for p, a in zip(probs, arms, strict=True)])
        out = []
        for m, (p, a) in enumerate(zip(probs, arms, strict=True)):
            others = float(np.prod(np.delete(chosen, m))) if self.importance == "joint" else 1.0
            hit = np.zeros(p.size)
            hit[a] = reward
            out.append((hit + self.beta) / (p * others))
        return out

    def update(self, arms: Sequence[int], reward: float) -> None:
        """Eq. 6 for every bandit, with the joint importance weight of eq. 5."""
        r_hats = self.importance_weighted(arms, reward)  # all π taken before any update
        for b, r_hat in zip(self.bandits, r_hats, strict=True):
            b._apply(r_hat)

    def state_dict(self) -> dict[str, Any]:
        return {
            "arm_counts": list(self.arm_counts),
            "importance": self.importance,
            "bandits": [b.state_dict() for b in self.bandits],
            "rng": self._rng.bit_generator.state,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if tuple(int(n) for n in state["arm_counts"]) != self.arm_counts:
            raise ValueError(
                f"state has arm_counts={state['arm_counts']!r}, this bandit has {self.arm_counts}"
            )
        if state.get("importance", "joint") != self.importance:
            raise ValueError(
                f"state has importance={state.get('importance')!r}, this bandit {self.importance!r}"
            )
        for b, s in zip(self.bandits, state["bandits"], strict=True):
            b.load_state_dict(s)
        self.eps, self.beta, self.eta = (
            self.bandits[0].eps,
            self.bandits[0].beta,
            self.bandits[0].eta,
        )
        self._rng.bit_generator.state = state["rng"]
