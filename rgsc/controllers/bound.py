r"""What the physics allows on ``rgsc/Pendulum-v0``: whether any controller can meet the
protocol on a test mass.

Under Gymnasium's pendulum dynamics with a torque limit of 2 whatever the mass, a heavy
pendulum that starts near the bottom cannot reach the top within the episode, whatever the
controller. From the fewest steps any controller needs to reach upright energy
(:mod:`rgsc.controllers.swing_up`) this module derives a lower bound on the maximum deviation
from upright over the protocol's success window, so a reproduction can tell failures of the
learner from failures of the physics. The energies and ``ẽ_min`` are those of
:mod:`rgsc.controllers.energy`.

**From energy to the success window.** The protocol (``rgsc.evaluation.pendulum_success``)
looks at the states after steps ``s₀ = 201, …, 300`` of each of the 6 test episodes: an
episode's score is the largest ``|θ|`` there, a trial succeeds on a test mass when the mean of
the 6 scores is below 15°. If ``ẽ*`` is the largest shadow energy any controller can have at a
step ≤ ``s₀`` (:func:`~rgsc.controllers.swing_up.max_energy`; at least ``a`` when upright
energy can be reached by then, and the bound is then 0), every reachable state at step ``s₀``
has ``ẽ_min(|θ|) ≤ ẽ ≤ ẽ*``, so ``|θ_{s₀}| ≥ ẽ_min⁻¹(ẽ* + margin)``, and the episode's score,
which includes step ``s₀``, is at least that angle. Since the swing-up search is a numerical
optimum, not a proof, :func:`bound_for_states` adds ``energy_margin`` (default 0.05 in ``ẽ``:
about 3× the drift of ``ẽ`` plus the worst shortfall seen against exhaustive search) before
turning energy into an angle, so that the deviation bound errs on the safe side.

A trial can only succeed if the mean of these per-episode lower bounds is below 15°:
``achievable``. All trials of a training configuration see the same 6 start states, so the
best success *rate* any controller can reach on that test mass is 0 when not achievable, and
at most 1 otherwise (``best_success_rate``); whether 1 is actually reached is for a controller
to show (:mod:`rgsc.controllers.pendulum`, measured by :mod:`rgsc.controllers.ceiling`).

The bound is only a necessary condition: reaching upright energy by step 201 does not make
holding the pendulum within 15° possible. On the protocol's start states the two agree: the
bound and the reference controller both give test masses 1–5 (``docs/decisions.md``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rgsc.checks import check_positive
from rgsc.controllers.energy import A_GRAV, _as_states, _inertia, min_angle_for_energy
from rgsc.controllers.swing_up import max_energy, steps_to_energy
from rgsc.evaluation import N_EPISODES, PENDULUM_EPISODE_STEPS, THRESHOLD_DEG, WINDOW, eval_seeds

ENV_ID = "rgsc/Pendulum-v0"


def eval_start_states(n_episodes: int = N_EPISODES, offset: int = 0) -> np.ndarray:
    """Start states ``(n, 2)`` of ``reset(seed)`` for ``eval_seeds(n, offset)`` (offset 0: the
    protocol's test starts)."""
    import gymnasium as gym

    import rgsc  # noqa: F401  (registers the envs)

    env = gym.make(ENV_ID).unwrapped
    out = []
    for seed in eval_seeds(n_episodes, offset):
        env.reset(seed=seed)
        out.append(np.array(env.state, dtype=np.float64))
    return np.stack(out)


@dataclass(frozen=True)
class PendulumBound:
    """What any controller can reach on one test mass from given start states."""

    mass: float
    start_states: np.ndarray
    """``(n, 2)`` ``(θ, θ̇)``, θ = 0 upright."""
    steps_to_upright: np.ndarray
    """``(n,)`` fewest steps to upright (shadow) energy; ``-1``: not within ``max_steps``."""
    max_energy_at_window: np.ndarray
    """``(n,)`` largest shadow energy (J) reachable by the window's first step."""
    min_window_deviation_deg: np.ndarray
    """``(n,)`` lower bound on each episode's max deviation over the window (degrees)."""
    mean_min_deviation_deg: float
    """The protocol's statistic (mean over episodes) for those lower bounds."""
    achievable: bool
    """Whether the protocol's mean can be below the threshold for some controller."""
    threshold_deg: float

    @property
    def best_success_rate(self) -> float:
        """Upper bound on the success rate of any controller over trials (same start states)."""
        return 1.0 if self.achievable else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "mass": self.mass,
            "steps_to_upright": [int(v) for v in self.steps_to_upright],
            "min_window_deviation_deg": [float(v) for v in self.min_window_deviation_deg],
            "mean_min_deviation_deg": self.mean_min_deviation_deg,
            "achievable": self.achievable,
            "best_success_rate": self.best_success_rate,
        }


def bound_for_states(
    states: Any,
    mass: float,
    *,
    threshold_deg: float = THRESHOLD_DEG,
    window: int = WINDOW,
    episode_steps: int = PENDULUM_EPISODE_STEPS,
    energy_margin: float = 0.05,
    max_steps: int = 2000,
) -> PendulumBound:
    """The bound for arbitrary start states ``(n, 2)`` on one mass (see the module docstring)."""
    s = _as_states(states)
    m = check_positive("mass", mass)
    if not 1 <= int(window) <= int(episode_steps):
        raise ValueError(f"window must be in 1..{episode_steps}, got {window!r}")
    first_window_step = int(episode_steps) - int(window) + 1
    steps = steps_to_energy(s, m, max_steps=max_steps)
    late = (steps < 0) | (steps > first_window_step)
    inertia = float(_inertia(m))
    e_star = np.full(len(s), A_GRAV * inertia)
    dev = np.zeros(len(s))
    if late.any():
        e_star[late] = max_energy(s[late], m, first_window_step)
        dev[late] = np.degrees(min_angle_for_energy(e_star[late] / inertia + energy_margin))
    mean_dev = float(dev.mean())
    return PendulumBound(
        mass=m,
        start_states=s,
        steps_to_upright=steps,
        max_energy_at_window=e_star,
        min_window_deviation_deg=dev,
        mean_min_deviation_deg=mean_dev,
        achievable=bool(mean_dev < threshold_deg),
        threshold_deg=float(threshold_deg),
    )


def pendulum_bound(
    test_masses: Iterable[float] = tuple(float(m) for m in range(1, 11)),
    n_episodes: int = N_EPISODES,
    **kwargs: Any,
) -> list[PendulumBound]:
    """:func:`bound_for_states` on the protocol's start states, for each test mass."""
    states = eval_start_states(n_episodes)
    return [bound_for_states(states, float(m), **kwargs) for m in test_masses]
