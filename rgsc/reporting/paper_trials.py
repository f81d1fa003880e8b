"""Per-trial values consistent with the paper's printed tables, so that the claims code can be
run on the paper's own numbers (:func:`rgsc.reporting.claims.paper_self_test`).

The paper prints one number per cell: a success rate (a fraction of trials) or a mean error.
The claims resample trials, so each cell is turned into one value per trial:

* **Trial counts** are the ``paper`` profile's (the paper's captions and the denominators its
  success rates imply, ``docs/decisions.md``). A row whose cells are not all multiples of
  ``1/n`` at the printed two decimals (Table 7 has rows in fifths and quarters) gets the
  largest count below ``n`` that fits every cell. A row no count fits keeps ``n``, each cell
  read as the nearest ``k/n`` (one cell in the paper: Table 7's (0.1, 5) policy on (1, 5) is
  printed 0.82, between 4/5 and 5/6; read as 5/6).
* **Success cells** with ``k`` of ``n`` trials become ``k`` ones and ``n − k`` zeros. Which
  trials fail is not printed: ``spread`` (the default) deals each row's failures to its trials
  in turn, so trials differ by at most one failure (the trials as alike as the cells allow);
  ``nested`` fails the last trials in every cell, so one trial collects the failures (the
  trials as unlike as the cells allow: the widest spread of trial averages, the hardest case
  for a bootstrap over trials).
* **Error cells** (Tables 2 and 5, whose spread over trials is not printed) become
  ``mean · (1 + cv · z_j)`` with ``z`` the normal quantiles at ``(j + ½)/n``, scaled to mean 0
  and standard deviation 1, the same ``z_j`` for trial ``j`` in every cell of a row (a trial
  that is worse is worse everywhere, the wider reading). ``cv`` is a stated assumption.

Every cell mean is kept: ``k/n`` equals the printed rate to its two decimals, and the error
cells average to the printed value exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pandas as pd

from rgsc.checks import check_choice
from rgsc.experiments.profiles import VARIANTS, get_experiment, get_profile
from rgsc.reporting.labels import AVG
from rgsc.reporting.paper import load_paper_table

ALLOCATIONS = ("spread", "nested")
DEFAULT_ERROR_CV = 0.1
"""Coefficient of variation of the synthesised error trials (the paper prints none)."""
PRINTED = 0.005 + 1e-9
"""Half of the printed tables' last decimal: a rate fits ``k/n`` when this close."""


def trial_count(values: np.ndarray, stated: int) -> int:
    """The largest ``n ≤ stated`` with every printed rate a multiple of ``1/n``; ``stated``
    where none is."""
    v = np.asarray(values, dtype=float)
    if np.any((v < 0) | (v > 1)) or not np.all(np.isfinite(v)):
        raise ValueError(f"success rates must lie in [0, 1], got {v.tolist()}")
    for n in range(stated, 0, -1):
        if np.all(np.abs(v * n - np.round(v * n)) <= PRINTED * n):
            return n
    return stated


def success_trials(rates: pd.Series, n: int, allocation: str = "spread") -> pd.DataFrame:
    """Trials × tests of 0/1 with ``round(rate · n)`` ones per test (see the module docstring)."""
    check_choice("allocation", allocation, ALLOCATIONS)
    out = np.ones((n, rates.size))
    start = 0
    for t, k in enumerate(np.round(rates.to_numpy(dtype=float) * n).astype(int)):
        fails = n - k
        if allocation == "nested":
            out[k:, t] = 0.0
        else:  # deal the failures on from where the previous test's stopped
            out[(start + np.arange(fails)) % n, t] = 0.0
            start = (start + fails) % n
    return pd.DataFrame(out, columns=rates.index)


def error_trials(means: pd.Series, n: int, cv: float = DEFAULT_ERROR_CV) -> pd.DataFrame:
    """Trials × tests with each test's mean kept and a spread of ``cv`` (module docstring)."""
    if not (np.isfinite(cv) and cv >= 0):
        raise ValueError(f"cv must be finite and >= 0, got {cv!r}")
    from scipy.stats import norm  # here: scipy.stats costs ~1 s to import

    z = norm.ppf((np.arange(n) + 0.5) / n)
    z = (z - z.mean()) / z.std() if n > 1 else np.zeros(1)
    m = means.to_numpy(dtype=float)
    return pd.DataFrame(m[None, :] * (1 + cv * z[:, None]), columns=means.index)


@dataclass(frozen=True)
class PaperTrials:
    """The paper's tables as per-group trial frames, read like the run store's
    (:class:`rgsc.reporting.claims.StoreTrials`)."""

    allocation: str = "spread"
    error_cv: float = DEFAULT_ERROR_CV

    def grid(self, name: str) -> dict[str, pd.DataFrame]:
        """Per train setting: trials × test settings."""
        return _groups(name, self)

    def methods(self, name: str) -> dict[str, pd.DataFrame]:
        """Per comparison column (a variant reads its method's column): trials × tests."""
        return _groups(name, self)


def _trials(cells: pd.Series, stated: int, metric: str, how: PaperTrials) -> pd.DataFrame:
    if metric == "error":
        return error_trials(cells, stated, how.error_cv)
    return success_trials(cells, trial_count(cells.to_numpy(), stated), how.allocation)


@cache
def _groups(name: str, how: PaperTrials) -> dict[str, pd.DataFrame]:
    """A grid's rows (train settings) or a comparison's columns, each as trials × tests
    (cached: callers must not modify the frames)."""
    exp = get_experiment(name)
    table = load_paper_table(name).frame
    stated = get_profile("paper").trials[name]
    if exp.kind == "grid":
        frame = table.drop(columns=AVG)
        return {t: _trials(frame.loc[t], stated, exp.metric, how) for t in frame.index}
    frame = table.drop(index=AVG)
    out = {}
    for column in exp.methods:
        cells = frame[VARIANTS.get(column, (column, {}))[0]].rename_axis("test")
        out[column] = _trials(cells, stated[column], exp.metric, how)
    return out
