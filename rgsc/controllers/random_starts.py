"""The pendulum ceiling under random start states: would other evaluation seeds change it?

The protocol (:func:`rgsc.evaluation.pendulum_success`) scores every trial on the same ``n``
fixed start states, and on the gym pendulum the ceiling at masses 6–10 rests on 3 of the 6
starting near the bottom. Here the ceiling is measured on the distribution those starts come
from: the env's own ``reset`` (θ ~ U[−π, π], θ̇ ~ U[−1, 1]), on seeds
``EVAL_SEED + RANDOM_START_OFFSET + j``, disjoint from every protocol's seeds.

**Per start** (:func:`start_scores`), for one mass, two numbers bracket the best score any
controller can get from that start (the episode's max deviation over the window):

* ``controller_dev_deg``: what the reference controller (:mod:`rgsc.controllers.pendulum`)
  scores: an upper bracket, reached by one state-feedback policy for all starts;
* ``bound_dev_deg`` (gym only): the lower bound of :func:`rgsc.controllers.bound.bound_for_states`,
  computed where the controller scores at least the threshold; where it scores below, 0 is
  used, which is a valid lower bound (and cannot turn a draw the controller meets into one
  excluded). pymunk has no bound: NaN.

**Per draw** of ``n`` starts (:func:`draw_ceiling`), the protocol compares the mean of the
``n`` scores with the threshold, so a draw is

* *met* when the mean of the controller's scores is below it (a controller succeeds),
* *excluded* when the mean of the lower bounds is at least it (no controller can), and
* *undecided* otherwise: counted apart, never as 0 or 1.

Every trial of a training configuration sees the same draw, so the best success rate any
controller can reach on it is 1 (met) or 0 (excluded); over draws its expectation lies in
``[P(met), 1 − P(excluded)]``. Draws are resampled from the per-start scores (the starts are
i.i.d., so a draw of ``n`` of them is a draw of ``n`` seeds); the 95% interval is a percentile
bootstrap over the starts, from the 2.5% point of ``P(met)`` to the 97.5% point of
``1 − P(excluded)``, so it covers both the sampling error and the undecided draws.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd

from rgsc.checks import check_positive
from rgsc.controllers import make_controller
from rgsc.controllers.bound import bound_for_states, eval_start_states
from rgsc.controllers.pendulum import ENGINES
from rgsc.evaluation import (
    N_EPISODES,
    THRESHOLD_DEG,
    WINDOW,
    eval_seeds,
    max_deviation_deg,
    pendulum_angle,
)
from rgsc.evaluation import PENDULUM_EPISODE_STEPS as EPISODE_STEPS
from rgsc.rollout import rollout

#: Random starts use ``eval_seeds(n, offset=RANDOM_START_OFFSET)``: far above every protocol's
#: own seeds (at most 50 a setting), so no start of the tables is reused.
RANDOM_START_OFFSET = 1_000_000
#: Defaults: starts per test mass, resampled draws, bootstrap resamples.
N_STARTS = 600
N_DRAWS = 20_000
N_BOOT = 200

START_COLUMNS = ["mass", "seed", "theta", "theta_dot", "controller_dev_deg", "bound_dev_deg"]
CEILING_COLUMNS = [
    "mass",
    "n_episodes",
    "n_starts",
    "p_start",
    "p_start_low",
    "p_start_high",
    "n_draws",
    "n_met",
    "n_excluded",
    "n_undecided",
    "p_met",
    "p_not_excluded",
    "ci_low",
    "ci_high",
]


def _engine(env_id: str) -> str:
    if env_id not in ENGINES:
        known = ", ".join(ENGINES)
        raise ValueError(f"no random-start ceiling for env {env_id!r} (known: {known})")
    return ENGINES[env_id]


def start_scores(
    env_id: str,
    mass: float,
    n_starts: int = N_STARTS,
    *,
    offset: int = RANDOM_START_OFFSET,
    threshold_deg: float = THRESHOLD_DEG,
    window: int = WINDOW,
) -> pd.DataFrame:
    """Per random start at one mass: the controller's score and (gym) the bound on any score.

    Columns :data:`START_COLUMNS`; ``theta`` (0 upright) and ``theta_dot`` are the start state
    (float64 on gym; pymunk's float32 observation).
    """
    engine = _engine(env_id)
    m = check_positive("mass", mass)
    if int(n_starts) < 1:
        raise ValueError(f"n_starts must be >= 1, got {n_starts!r}")
    seeds = eval_seeds(int(n_starts), offset=int(offset))
    ro = rollout(make_controller(env_id, {"mass": m}), env_id, [{"mass": m}] * len(seeds), seeds)
    # obs[:, 1:] are the episode's states after each step, as in the protocol.
    dev = max_deviation_deg(pendulum_angle(ro.obs[:, 1:], engine), window)
    if engine == "gym":
        states = eval_start_states(len(seeds), offset=int(offset))
        bound = np.zeros(len(seeds))
        late = dev >= threshold_deg
        if late.any():
            # max_steps = the window's first step: a start that cannot reach upright energy
            # by then is handled by the max-energy bound either way, and it is far cheaper.
            b = bound_for_states(
                states[late], m, threshold_deg=threshold_deg, window=window,
                max_steps=EPISODE_STEPS - window + 1,
            )  # fmt: skip
            bound[late] = b.min_window_deviation_deg
    else:
        th = pendulum_angle(ro.obs[:, 0], engine).astype(np.float64)
        states = np.stack([th, ro.obs[:, 0, 1].astype(np.float64)], axis=1)
        bound = np.full(len(seeds), np.nan)
    return pd.DataFrame(
        {
            "mass": m,
            "seed": seeds,
            "theta": states[:, 0],
            "theta_dot": states[:, 1],
            "controller_dev_deg": dev,
            "bound_dev_deg": bound,
        },
        columns=START_COLUMNS,
    )


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95% by default) for ``k`` successes in ``n`` trials."""
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n and n >= 1, got k={k!r}, n={n!r}")
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return float(max(0.0, mid - half)), float(min(1.0, mid + half))


def _draw_fractions(ctrl: np.ndarray, low: np.ndarray, idx: np.ndarray, thr: float):
    met = ctrl[idx].mean(axis=1) < thr
    excluded = low[idx].mean(axis=1) >= thr  # NaN (no bound) compares False: never excluded
    return met, excluded


def draw_ceiling(
    scores: pd.DataFrame,
    n_episodes: int = N_EPISODES,
    *,
    n_draws: int = N_DRAWS,
    n_boot: int = N_BOOT,
    threshold_deg: float = THRESHOLD_DEG,
    seed: int = 0,
) -> dict[str, Any]:
    """The ceiling over random draws of ``n_episodes`` starts, from one mass's start scores.

    Returns one row of :data:`CEILING_COLUMNS` (see the module docstring): ``p_start`` is the
    fraction of single starts the controller meets alone (Wilson interval), ``p_met`` and
    ``p_not_excluded`` bracket the expected best success rate, ``ci_low``/``ci_high`` its 95%
    interval. Seeded: the same scores give the same numbers.
    """
    n = int(n_episodes)
    if n < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes!r}")
    if len(scores) == 0:
        raise ValueError("no start scores to draw from")
    masses = scores["mass"].unique()
    if len(masses) != 1:
        raise ValueError(f"scores of one mass expected, got masses {list(masses)!r}")
    ctrl = scores["controller_dev_deg"].to_numpy(dtype=float)
    low = scores["bound_dev_deg"].to_numpy(dtype=float)
    rng = np.random.default_rng(seed)
    N = len(ctrl)
    met, excl = _draw_fractions(ctrl, low, rng.integers(N, size=(int(n_draws), n)), threshold_deg)
    boot_met, boot_open = np.empty(int(n_boot)), np.empty(int(n_boot))
    per = max(1, int(n_draws) // 4)  # draws per bootstrap resample: enough for its quantiles
    for b in range(int(n_boot)):
        pick = rng.integers(N, size=N)
        bm, be = _draw_fractions(
            ctrl[pick], low[pick], rng.integers(N, size=(per, n)), threshold_deg
        )
        boot_met[b], boot_open[b] = bm.mean(), (~be).mean()
    k_start = int((ctrl < threshold_deg).sum())
    p_lo, p_hi = wilson_interval(k_start, N)
    return {
        "mass": float(masses[0]),
        "n_episodes": n,
        "n_starts": N,
        "p_start": k_start / N,
        "p_start_low": p_lo,
        "p_start_high": p_hi,
        "n_draws": int(n_draws),
        "n_met": int(met.sum()),
        "n_excluded": int(excl.sum()),
        "n_undecided": int((~met & ~excl).sum()),
        "p_met": float(met.mean()),
        "p_not_excluded": float((~excl).mean()),
        "ci_low": float(np.quantile(boot_met, 0.025)),
        "ci_high": float(np.quantile(boot_open, 0.975)),
    }


def random_start_ceiling(
    env_id: str,
    test_masses: Iterable[float],
    n_episodes: int = N_EPISODES,
    *,
    n_starts: int = N_STARTS,
    scores: pd.DataFrame | None = None,
    **kwargs: Any,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(ceiling, scores)``: one :func:`draw_ceiling` row per test mass, and the start scores.

    ``scores`` (a previous result's second element) skips the rollouts and bounds.
    ``kwargs`` go to :func:`draw_ceiling`.
    """
    masses = [check_positive("mass", m) for m in test_masses]
    if scores is None:
        scores = pd.concat([start_scores(env_id, m, n_starts) for m in masses], ignore_index=True)
    rows = [draw_ceiling(scores[scores["mass"] == m], n_episodes, **kwargs) for m in masses]
    return pd.DataFrame(rows, columns=CEILING_COLUMNS), scores
