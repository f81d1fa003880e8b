"""A claim's record (:class:`Claim`, one row of the claims table), the four verdicts and the
rules that give them from an interval, and the constants the claims share: the bootstrap's
size and level and the thresholds that no single claim's wording fixes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgsc.curriculum.exp3s import DEFAULT_ETA
from rgsc.experiments.profiles import VARIANTS

N_BOOT = 2000
LEVEL = 0.95
SUPPORTED, CONTRADICTED, INCONCLUSIVE, INSUFFICIENT = (
    "supported",
    "contradicted",
    "inconclusive",
    "insufficient data",
)
COLUMNS = [
    "id",
    "claim",
    "source",
    "statistic",
    "threshold",
    "paper",
    "ours",
    "ci_low",
    "ci_high",
    "n_trials",
    "verdict",
    "note",
    "eta",
]
MAJORITY = 0.5
"""Claim 1c: a policy "succeeds" on a test setting when most of its trials do."""
OVERHEAD = 0.10
"""Claims 7d–f: "minimal" overhead is at most a tenth of the training it is added to."""
NULL_RUNS = 200
"""Claims 8, 8b: simulated no-preference bandit runs the thresholds are taken from."""


@dataclass
class Claim:
    id: str
    claim: str
    source: str
    statistic: str
    threshold: str
    paper: float
    ours: float
    ci_low: float
    ci_high: float
    n_trials: int
    verdict: str
    note: str = ""
    eta: str = ""
    """The Exp3.S step size of the RGSC runs the verdict rests on (empty: no RGSC runs)."""


def _insufficient(cid: str, text: str, source: str, stat: str, threshold: str, note: str,
                  n: int = 0) -> Claim:  # fmt: skip
    """A claim that cannot be checked yet (no runs, or too few)."""
    nan = float("nan")
    return Claim(cid, text, source, stat, threshold, nan, nan, nan, nan, n, INSUFFICIENT, note)


def verdict_greater(lo: float, hi: float, threshold: float, n_min: int) -> str:
    """Verdict for 'statistic > threshold' from its interval."""
    if n_min < 2:
        return INSUFFICIENT
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return INCONCLUSIVE
    if lo > threshold:
        return SUPPORTED
    if hi < threshold:
        return CONTRADICTED
    return INCONCLUSIVE


def verdict_at_most(lo: float, hi: float, threshold: float, n_min: int) -> str:
    """Verdict for 'statistic ≤ threshold' from its interval."""
    if n_min < 2:
        return INSUFFICIENT
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return INCONCLUSIVE
    if hi <= threshold:
        return SUPPORTED
    if lo > threshold:
        return CONTRADICTED
    return INCONCLUSIVE


def verdict_within(point: float, lo: float, bound: float, n_min: int) -> str:
    """Verdict for 'within ``bound``' judged on the point estimate (the paper's arithmetic):
    supported below it, contradicted when the whole interval is at or above it."""
    if n_min < 2:
        return INSUFFICIENT
    if not np.isfinite(point):
        return INCONCLUSIVE
    if point < bound:
        return SUPPORTED
    if np.isfinite(lo) and lo >= bound:
        return CONTRADICTED
    return INCONCLUSIVE


def eta_of(column: str) -> str:
    """Which η a comparison column's RGSC runs used, for the claims table."""
    method, overrides = VARIANTS.get(column, (column, {}))
    if method != "rgsc":
        return ""
    if "eta" in overrides:
        return f"{overrides['eta']:g} (as printed)"
    return f"{DEFAULT_ETA:g} (default)"
