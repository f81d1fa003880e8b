"""The paper's evaluation protocols, run batched.

One function per protocol. Each steps every (test setting, test episode) pair of one policy
at once through :func:`rgsc.rollout.rollout`, so a whole protocol costs one actor forward
per time step.

Test initial states come from fixed evaluation seeds, ``EVAL_SEED + j`` for episode ``j``,
identical for every policy and every test setting (the paper's "fair comparison"). They are
disjoint from training seeds, which are drawn below ``EVAL_SEED`` (see ``docs/decisions.md``).

*Pendulum (Table 1 caption, both engines).* For each test mass run 6 episodes of 300 steps;
for each take the maximum deviation from upright over the last 100 steps; a trial (one
trained policy) succeeds on a test mass when the mean of those 6 maxima is below 15°. The
success *rate* of a training configuration is the fraction of its trials that succeed, which
the experiment layer computes over trials.

*CartPole.* The paper says only "maintaining the pole steady". rgsc's rule: a trial
succeeds on a test setting when the pole stays up (no termination) for the full 500 steps
in at least ``min_fraction`` (default all) of its test episodes.

*Ball-push (Table 2 caption).* 50 pre-defined (start, goal) tests per test mass; the error
is the mean final Euclidean ball–goal distance.

:func:`tidy_eval_rows` turns :func:`evaluate`'s rows into the rows of a record's ``eval.csv``
and ``checkpoints.csv`` (a sweep's runs and ``rgsc train`` alike).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from rgsc.checks import check_choice, check_fraction, check_int
from rgsc.envs import ENVS
from rgsc.names import setting_label
from rgsc.rollout import Policy, rollout

#: Evaluation episode j starts from ``reset(seed=EVAL_SEED + j)``. Training seeds are < EVAL_SEED.
EVAL_SEED = 1_000_000_000

PENDULUM_ENVS = {"gym": "rgsc/Pendulum-v0", "pymunk": "rgsc/PymunkPendulum-v0"}

# The protocols' constants: every other module (the controllers' bound, the profiles, the
# benchmarks) takes them from here.
#: Test episodes per test setting (pendulums and cart-pole), from ``eval_seeds(N_EPISODES)``.
N_EPISODES = 6
#: Ball-push's pre-defined (start, goal) tests per test mass.
N_BALLPUSH_TESTS = 50
#: Steps of a pendulum test episode (both engines: the registered episode length).
PENDULUM_EPISODE_STEPS = ENVS[PENDULUM_ENVS["gym"]][1]
#: The pendulum criterion: the max |deviation| over the last ``WINDOW`` steps of an episode,
#: averaged over the test episodes, must be below ``THRESHOLD_DEG``.
WINDOW = 100
THRESHOLD_DEG = 15.0
#: Steps a cart-pole test episode must last (the registered episode length).
CARTPOLE_STEPS = ENVS["rgsc/CartPoleContinuous-v0"][1]


def eval_seeds(n: int, offset: int = 0) -> list[int]:
    """The ``n`` fixed evaluation seeds, shared by every policy and test setting."""
    if n < 1:
        raise ValueError(f"number of evaluation episodes must be >= 1, got {n!r}")
    return [EVAL_SEED + offset + j for j in range(n)]


def pendulum_angle(obs: np.ndarray, engine: str) -> np.ndarray:
    """Deviation from upright in radians, wrapped to [-π, π), from observations (..., obs_dim)."""
    if engine == "gym":  # (cos θ, sin θ, θ̇)
        return np.arctan2(obs[..., 1], obs[..., 0])
    if engine == "pymunk":  # (θ, θ̇), θ already wrapped
        return obs[..., 0]
    raise ValueError(f"unknown pendulum engine {engine!r} (known: gym, pymunk)")


def _grid(settings: Sequence[Mapping[str, float]], n_episodes: int) -> tuple[list[dict], list[int]]:
    """Every (setting, episode) pair, setting-major, with the shared evaluation seeds."""
    seeds = eval_seeds(n_episodes)
    physics = [dict(s) for s in settings for _ in range(n_episodes)]
    return physics, seeds * len(settings)


class PendulumEval(NamedTuple):
    test_masses: list[float]
    max_deviation_deg: np.ndarray
    """``(n_masses, n_episodes)``: max |deviation| over the window, per episode, in degrees."""
    mean_max_deviation_deg: np.ndarray
    """``(n_masses,)``: the mean of those maxima, the quantity compared with the threshold."""
    success: dict[float, bool]
    """test mass -> success of this trial."""
    returns: np.ndarray
    """``(n_masses, n_episodes)`` episode returns, for learning curves."""


def max_deviation_deg(angles: np.ndarray, window: int) -> np.ndarray:
    """Max |angle| in degrees over the last ``window`` steps of each row of ``angles`` (n, T)."""
    check_int("window", window, at_least=1, at_most=angles.shape[-1])
    return np.degrees(np.abs(angles[..., -window:]).max(axis=-1))


def pendulum_success(
    policy: Policy,
    test_masses: Sequence[float],
    engine: str = "gym",
    *,
    n_episodes: int = N_EPISODES,
    threshold_deg: float = THRESHOLD_DEG,
    window: int = WINDOW,
) -> PendulumEval:
    """Table 1's protocol for one trained policy (one trial)."""
    check_choice("pendulum engine", engine, PENDULUM_ENVS)
    masses = [float(m) for m in test_masses]
    physics, seeds = _grid([{"mass": m} for m in masses], n_episodes)
    ro = rollout(policy, PENDULUM_ENVS[engine], physics, seeds)
    # obs[:, 1:] are the states after each of the T steps: the episode's 300 states.
    angles = pendulum_angle(ro.obs[:, 1:], engine)
    dev = max_deviation_deg(angles, window).reshape(len(masses), n_episodes)
    mean_dev = dev.mean(axis=1)
    success = {m: bool(d < threshold_deg) for m, d in zip(masses, mean_dev, strict=True)}
    return PendulumEval(masses, dev, mean_dev, success, ro.returns.reshape(len(masses), -1))


class CartPoleEval(NamedTuple):
    test_settings: list[dict[str, float]]
    lengths: np.ndarray
    """``(n_settings, n_episodes)`` steps survived."""
    survived_fraction: np.ndarray
    """``(n_settings,)`` fraction of episodes that lasted the full episode."""
    success: list[bool]
    """per test setting, in ``test_settings`` order."""
    returns: np.ndarray


def cartpole_success(
    policy: Policy,
    test_settings: Sequence[Mapping[str, float]],
    *,
    n_episodes: int = N_EPISODES,
    min_fraction: float = 1.0,
    steps: int = CARTPOLE_STEPS,
) -> CartPoleEval:
    """CartPole protocol for one trial: survive all ``steps`` in ≥ ``min_fraction`` of episodes."""
    check_fraction("min_fraction", min_fraction, low_open=True)
    settings = [dict(s) for s in test_settings]
    physics, seeds = _grid(settings, n_episodes)
    ro = rollout(policy, "rgsc/CartPoleContinuous-v0", physics, seeds, max_steps=steps)
    lengths = ro.lengths.reshape(len(settings), n_episodes)
    survived = (lengths >= steps).mean(axis=1)
    success = [bool(f >= min_fraction - 1e-12) for f in survived]
    return CartPoleEval(settings, lengths, survived, success, ro.returns.reshape(len(settings), -1))


class BallPushEval(NamedTuple):
    test_masses: list[float]
    final_distance: np.ndarray
    """``(n_masses, n_tests)`` final ball–goal distance per test."""
    error: dict[float, float]
    """test mass -> mean final distance (the paper's error)."""
    returns: np.ndarray


def ball_distance(obs: np.ndarray) -> np.ndarray:
    """Ball–goal Euclidean distance from observations (x_g, y_g, x_b, y_b, vx, vy)."""
    return np.hypot(obs[..., 0] - obs[..., 2], obs[..., 1] - obs[..., 3])


def ballpush_error(
    policy: Policy, test_masses: Sequence[float], *, n_tests: int = N_BALLPUSH_TESTS
) -> BallPushEval:
    """Table 2's protocol for one trial: mean final distance over ``n_tests`` fixed tests."""
    masses = [float(m) for m in test_masses]
    physics, seeds = _grid([{"mass": m} for m in masses], n_tests)
    ro = rollout(policy, "rgsc/BallPush-v0", physics, seeds)
    final = ball_distance(ro.obs[:, -1]).reshape(len(masses), n_tests)
    error = {m: float(e) for m, e in zip(masses, final.mean(axis=1), strict=True)}
    return BallPushEval(masses, final, error, ro.returns.reshape(len(masses), -1))


def evaluate(
    env_id: str,
    policy: Policy,
    test_settings: Sequence[Mapping[str, float]],
    n_episodes: int | None = None,
) -> list[dict[str, Any]]:
    """Run ``env_id``'s protocol and return tidy rows: {test setting, metric, value}.

    ``n_episodes`` is the number of test episodes per test setting (the ball-push protocol's
    ``n_tests``); None keeps each protocol's default (:data:`N_EPISODES`, or
    :data:`N_BALLPUSH_TESTS` for ball-push).
    Metrics: ``success`` (0/1) and ``mean_max_dev_deg`` for pendulums, ``success`` and
    ``survived_fraction`` for cart-pole, ``error`` for ball-push; ``mean_return`` for all.
    """
    settings = [dict(s) for s in test_settings]
    kw: dict[str, Any] = {}
    if n_episodes is not None:
        kw["n_tests" if env_id == "rgsc/BallPush-v0" else "n_episodes"] = int(n_episodes)
    rows: list[dict[str, Any]] = []
    if env_id in PENDULUM_ENVS.values():
        engine = "gym" if env_id == PENDULUM_ENVS["gym"] else "pymunk"
        res = pendulum_success(policy, [s["mass"] for s in settings], engine, **kw)
        for i, s in enumerate(settings):
            m = float(s["mass"])
            rows += [
                {"test": s, "metric": "success", "value": float(res.success[m])},
                {
                    "test": s,
                    "metric": "mean_max_dev_deg",
                    "value": float(res.mean_max_deviation_deg[i]),
                },
                {"test": s, "metric": "mean_return", "value": float(res.returns[i].mean())},
            ]
    elif env_id == "rgsc/CartPoleContinuous-v0":
        res = cartpole_success(policy, settings, **kw)
        for i, s in enumerate(settings):
            rows += [
                {"test": s, "metric": "success", "value": float(res.success[i])},
                {
                    "test": s,
                    "metric": "survived_fraction",
                    "value": float(res.survived_fraction[i]),
                },
                {"test": s, "metric": "mean_return", "value": float(res.returns[i].mean())},
            ]
    elif env_id == "rgsc/BallPush-v0":
        res = ballpush_error(policy, [s["mass"] for s in settings], **kw)
        for i, s in enumerate(settings):
            rows += [
                {"test": s, "metric": "error", "value": res.error[float(s["mass"])]},
                {"test": s, "metric": "mean_return", "value": float(res.returns[i].mean())},
            ]
    else:
        raise ValueError(f"no evaluation protocol for env {env_id!r}")
    return rows


def tidy_eval_rows(
    method: str, train: str, trial: int, rows: list[dict[str, Any]], **extra: Any
) -> list[dict[str, Any]]:
    """:func:`evaluate`'s rows as a record's ``eval.csv`` / ``checkpoints.csv``
    rows: method, training label, test label, trial, ``extra`` (episode, env step), metric,
    value, then the test setting's values as ``test_<name>``."""
    out = []
    for r in rows:
        row = {
            "method": method,
            "train": train,
            "test": setting_label(r["test"]),
            "trial": trial,
            **extra,
            "metric": r["metric"],
            "value": r["value"],
        }
        row.update({f"test_{k}": v for k, v in r["test"].items()})
        out.append(row)
    return out
