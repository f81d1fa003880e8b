"""Reading the re-scored tables: method comparisons and the cross-fitted oracle.

The equivalence margin :data:`DELTA` and :func:`compare` (different / equivalent /
inconclusive) on each trial's :func:`trial_scores`; the cross-fitted oracle
(:func:`cross_fitted_oracle`); and the spread of a table across the draws of independent
starts (:func:`draw_spread`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

#: How a table is read under independent starts: draw ``d`` is one replicate of the whole
#: table, in which every trial met its own 6 starts (its draw ``d``). The per-row (train
#: setting) and per-method means are computed on each draw; the report gives their mean over
#: draws and the spread across draws, the central :data:`DRAW_SPREAD_LEVEL` range (2.5th and
#: 97.5th percentiles), beside the interval over trials.
DRAW_SPREAD_LEVEL = 0.95


def draw_spread(values: np.ndarray, level: float = DRAW_SPREAD_LEVEL) -> tuple[float, float, float]:
    """``(mean, low, high)`` of per-draw values ``(n_draws,)``: their mean and the central
    ``level`` range (percentiles) across draws."""
    v = np.asarray(values, dtype=float)
    lo, hi = np.quantile(v, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(v.mean()), float(lo), float(hi)


#: The equivalence margin for method comparisons, in success rate (the score averaged over
#: the test settings where the protocol's ceiling is above 0, then over trials). 0.10 is one
#: test setting in ten for every trial: the smallest difference the paper's pendulum tables
#: resolve per trial, and below the 1-2 test masses by which one converged policy's set of
#: successes moves between checkpoints (``shared/findings/pendulum-physics.md``), i.e. within
#: the noise of a single training run rather than a property of the method.
DELTA = 0.10
#: Two-sided level of the "different" interval and of the "equivalent" interval (two one-sided
#: 95 % tests, so a 90 % two-sided interval). Bootstraps as the claims': 2,000 resamples of the
#: trials within each group, seeded.
LEVEL_DIFFERENT = 0.95
LEVEL_EQUIVALENT = 0.90
N_BOOT = 2000
DIFFERENT, EQUIVALENT, INCONCLUSIVE, INSUFFICIENT = (
    "different",
    "equivalent",
    "inconclusive",
    "insufficient data",
)


class Comparison(NamedTuple):
    difference: float
    """mean(a) − mean(b)."""
    ci95: tuple[float, float]
    ci90: tuple[float, float]
    verdict: str
    n_a: int
    n_b: int


def equivalence_verdict(
    ci95: tuple[float, float], ci90: tuple[float, float], delta: float = DELTA
) -> str:
    """Different if the 95 % interval excludes 0; else equivalent if the 90 % interval lies
    inside ±``delta``; else inconclusive (checked in that order)."""
    lo95, hi95 = ci95
    lo90, hi90 = ci90
    if not all(np.isfinite(v) for v in (lo95, hi95, lo90, hi90)):
        return INCONCLUSIVE
    if lo95 > 0 or hi95 < 0:
        return DIFFERENT
    if -delta < lo90 and hi90 < delta:
        return EQUIVALENT
    return INCONCLUSIVE


def trial_scores(scores: np.ndarray, ceiling_scores: Sequence[float]) -> np.ndarray:
    """Each trial's score averaged over the test settings where the ceiling is above 0:
    ``scores`` ``(n_trials, n_tests)``, ``ceiling_scores`` ``(n_tests,)``."""
    s = np.asarray(scores, dtype=float)
    keep = np.asarray(ceiling_scores, dtype=float) > 0
    if s.ndim != 2 or s.shape[1] != keep.size:
        raise ValueError(f"scores must be (n_trials, {keep.size}), got shape {s.shape}")
    if not keep.any():
        raise ValueError("the ceiling is 0 on every test setting: nothing to compare")
    return s[:, keep].mean(axis=1)


def _interval(samples: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.quantile(samples, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def compare(
    a: Sequence[float],
    b: Sequence[float],
    *,
    delta: float = DELTA,
    n_boot: int = N_BOOT,
    seed: int = 0,
) -> Comparison:
    """Method ``a`` against method ``b`` from their trials' scores (:func:`trial_scores`):
    bootstrap (trials resampled within each group) of mean(a) − mean(b), and the verdict of
    :func:`equivalence_verdict`. Fewer than 2 trials in either group: insufficient data."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        nan = (float("nan"), float("nan"))
        diff = float(x.mean() - y.mean()) if x.size and y.size else float("nan")
        return Comparison(diff, nan, nan, INSUFFICIENT, int(x.size), int(y.size))
    rng = np.random.default_rng(seed)
    bx = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    by = y[rng.integers(0, y.size, size=(n_boot, y.size))].mean(axis=1)
    d = bx - by
    ci95, ci90 = _interval(d, LEVEL_DIFFERENT), _interval(d, LEVEL_EQUIVALENT)
    verdict = equivalence_verdict(ci95, ci90, delta)
    return Comparison(float(x.mean() - y.mean()), ci95, ci90, verdict, int(x.size), int(y.size))


@dataclass(frozen=True)
class CrossFitted:
    """The held-out oracle: per seed, the row chosen without it and that row's score on it."""

    seeds: tuple[int, ...]
    scores: np.ndarray
    """``(n_seeds,)`` held-out scores, one per seed (NaN where no row could be scored)."""
    chosen: tuple[tuple[int, ...], ...]
    """Per seed, the rows chosen (several when tied; their held-out scores are averaged)."""
    rows: tuple[str, ...] = field(default=())

    @property
    def mean(self) -> float:
        return float(np.nanmean(self.scores))


def cross_fitted_oracle(
    scores: np.ndarray, seeds: Sequence[int] | None = None, rows: Sequence[str] = ()
) -> CrossFitted:
    """Leave-one-seed-out oracle over a grid ``scores`` ``(n_rows, n_seeds)`` (each trial's
    :func:`trial_scores`; NaN: no such trial).

    For each seed ``s`` the oracle row is the one with the highest mean score over the other
    seeds, among the rows that have a trial with seed ``s``; that row's trial ``s`` is scored.
    So every seed is scored exactly once, never by a choice it took part in. Rows tied for
    the highest mean (to 1e-12) are all chosen and their trial-``s`` scores averaged, so the
    grid's order never decides.
    """
    s = np.asarray(scores, dtype=float)
    if s.ndim != 2:
        raise ValueError(f"scores must be (n_rows, n_seeds), got shape {s.shape}")
    n_rows, n_seeds = s.shape
    if n_seeds < 2:
        raise ValueError("a cross-fitted oracle needs at least 2 seeds")
    seed_ids = tuple(range(n_seeds)) if seeds is None else tuple(int(v) for v in seeds)
    if len(seed_ids) != n_seeds:
        raise ValueError(f"got {len(seed_ids)} seeds for {n_seeds} columns")
    held = np.full(n_seeds, np.nan)
    chosen: list[tuple[int, ...]] = []
    have = np.isfinite(s)
    for j in range(n_seeds):
        others = np.delete(s, j, axis=1)
        counts = np.isfinite(others).sum(axis=1)
        sel = np.where(counts > 0, np.nansum(others, axis=1) / np.maximum(counts, 1), np.nan)
        ok = have[:, j] & np.isfinite(sel)
        if not ok.any():
            chosen.append(())
            continue
        best = sel[ok].max()
        tied = np.flatnonzero(ok & (sel >= best - 1e-12))
        chosen.append(tuple(int(r) for r in tied))
        held[j] = s[tied, j].mean()
    return CrossFitted(seed_ids, held, tuple(chosen), tuple(rows))
