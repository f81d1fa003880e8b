"""The statistics of the claims: Spearman ρ (alone, or averaged within strata), bootstrap
means of trials, and percentile intervals, all over NumPy arrays of trials."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from rgsc.reporting.claims.verdicts import LEVEL, N_BOOT


def _quantiles(samples: np.ndarray) -> tuple[float, float]:
    s = np.asarray(samples, dtype=float)
    if s.size == 0 or not np.all(np.isfinite(s)):
        return float("nan"), float("nan")
    lo, hi = np.quantile(s, [(1 - LEVEL) / 2, 1 - (1 - LEVEL) / 2])
    return float(lo), float(hi)


def _spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray | float:
    """Spearman ρ of ``x`` (n,) with ``y`` (n,) or with each row of ``y`` (B, n); NaN where
    either has no variation (or n < 3)."""
    y2 = np.atleast_2d(np.asarray(y, dtype=float))
    out = np.full(y2.shape[0], np.nan)
    x = np.asarray(x, dtype=float)
    if x.size >= 3 and np.ptp(x) > 0:
        from scipy.stats import rankdata  # here: scipy.stats costs ~1 s to import

        rx = rankdata(x)
        rx = rx - rx.mean()
        ry = rankdata(y2, axis=1)
        ry = ry - ry.mean(axis=1, keepdims=True)
        den = np.sqrt((rx**2).sum() * (ry**2).sum(axis=1))
        ok = den > 0
        out[ok] = (ry[ok] @ rx) / den[ok]
    return float(out[0]) if np.ndim(y) == 1 else out


def _trend(x: np.ndarray, strata: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per row of ``y`` (B, n): the mean over strata of Spearman ρ(x, y) within each stratum,
    an undefined ρ counting as 0 (no trend). NaN where it is undefined in every stratum."""
    y = np.atleast_2d(y)
    rhos = np.stack([_spearman(x[strata == s], y[:, strata == s]) for s in np.unique(strata)])
    undefined = np.isnan(rhos).all(axis=0)
    return np.where(undefined, np.nan, np.nan_to_num(rhos, nan=0.0).mean(axis=0))


def _boot_means(rng: np.random.Generator, v: np.ndarray, n_boot: int = N_BOOT) -> np.ndarray:
    """``n_boot`` bootstrap means of ``v`` (resampling its trials)."""
    v = np.asarray(v, dtype=float)
    return v[rng.integers(0, v.size, size=(n_boot, v.size))].mean(axis=1)


def _row_means(groups: dict[str, pd.DataFrame], tests: list[str] | None = None):
    """Per group: each trial's metric averaged over ``tests`` (default: every test setting)."""
    return {
        k: (f if tests is None else f[tests]).mean(axis=1).to_numpy(dtype=float)
        for k, f in groups.items()
    }


def _point_and_boots(
    stat: Callable[[np.ndarray], np.ndarray], trials: list[np.ndarray], seed: int
) -> tuple[float, np.ndarray]:
    """``stat`` of the groups' means (columns of a (B, groups) array): at the data, and in
    ``N_BOOT`` resamples of each group's trials."""
    rng = np.random.default_rng(seed)
    point = stat(np.array([[v.mean() for v in trials]]))[0]
    boots = stat(np.stack([_boot_means(rng, v) for v in trials], axis=1))
    return float(point), boots


def _n_min(trials) -> int:
    return min((np.asarray(v).shape[0] for v in trials), default=0)
