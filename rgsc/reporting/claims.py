"""The paper's claims (Sections 1, 2 and 5), each checked against the run store with a verdict
and a 95% interval over trials; and the same checks on the paper's own tables
(:func:`paper_self_test`), which every claim must pass.

=====  ==========================================================================================
id     claim (where the paper makes it): statistic, rule
=====  ==========================================================================================
1a/1b  pendulum policies trained on heavier masses generalise better (Table 1 gym, Table 6
       second engine): Spearman ρ(train mass, row average) > 0
1c     trained on the heaviest pendulum, it succeeds on every lighter test mass (Section 1,
       Table 1): on each lighter test mass a majority of trials succeed (exact binomial bound)
2a/2b  cart-pole: heavier carts / heavier poles generalise better (Table 7): ρ within strata of
       the other mass, averaged over the strata, > 0
2c     cart-pole: the cart mass has the stronger influence (Section 2): the cart's range effect
       on the row average minus the pole's > 0
3      ball-push: lighter balls generalise better (Table 2): ρ(train mass, row error) > 0
3b     ball-push: lighter balls do better even on the heavier test balls (Section 2): the same ρ
       on the test masses above the median
4a-d   pendulum (Table 3): RGSC better than joint, PER and TD-guided; joint better than
       TD-guided (Section 5): difference of average success > 0
5a-d   close to the oracle: RGSC within 1% (pendulum), 4% (cart-pole) of its success, within
       2× of its error (ball-push), joint within 3× (ball-push) (Section 5): the paper's
       arithmetic, rounded as the paper rounds, with the interval beside it
6a-c   RGSC better than joint on cart-pole and ball-push, and than PER on ball-push
7a-c   RGSC costs less than the oracle's ∏N policies: its training plus curriculum evaluations
       over the grid's training, in seconds and in env steps, < 1
7d-f   "minimal additional overhead" (Section 6): curriculum evaluation seconds / training
       seconds of an RGSC run ≤ 0.10
8      the RGSC curricula are not uniform (Figure 1): mean total-variation distance of π_t from
       uniform, above what the same bandit reaches when no setting pays more than another
8b     different runs follow different curricula, yet succeed equally (Figure 1): pairwise
       distance of the curricula above that null, success within one test setting
=====  ==========================================================================================

The rule of each, and why, is in ``docs/decisions.md`` ("Claims"). Verdicts: ``supported``,
``contradicted``, ``inconclusive`` (including a statistic the data leave undefined),
``insufficient data`` (fewer than 2 trials in a group, or no finished runs). Intervals are 95%
percentile bootstraps over trials, resampled within each group (grid row, method); the oracle
is re-selected in every resample. A resample in which a statistic is undefined (a Spearman ρ of
rows that are all equal) counts as showing no effect, never dropped. Every bootstrap is seeded.

Claims on tables read their data through a *source*: :class:`StoreTrials` (the run store) or
:class:`rgsc.reporting.paper_trials.PaperTrials` (the paper's tables as trials), both giving,
per group, a trials × test-settings frame; the ``paper`` column of :func:`check_claims` is the
same statistic on the paper's trials. The paper's reported cells that beat our reference
controllers are a physics check (:func:`ceiling_check`), not a claim of the paper.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from math import prod
from typing import Protocol

import numpy as np
import pandas as pd
from scipy.stats import beta as beta_dist
from scipy.stats import rankdata

from rgsc.curriculum.exp3s import DEFAULT_ETA
from rgsc.envs import ENVS
from rgsc.experiments.profiles import (
    VARIANTS,
    column_of,
    columns,
    experiment_specs,
    get_experiment,
    get_profile,
)
from rgsc.experiments.results import HIGHER_IS_BETTER, collect
from rgsc.experiments.runner import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.paper import load_paper_table
from rgsc.reporting.paper_trials import PaperTrials
from rgsc.reporting.tables import AVG, ceiling_values, parse_label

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


def _quantiles(samples: np.ndarray) -> tuple[float, float]:
    s = np.asarray(samples, dtype=float)
    if s.size == 0 or not np.all(np.isfinite(s)):
        return float("nan"), float("nan")
    lo, hi = np.quantile(s, [(1 - LEVEL) / 2, 1 - (1 - LEVEL) / 2])
    return float(lo), float(hi)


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


# -- where a claim's numbers come from ---------------------------------------------------------
class Trials(Protocol):
    """Per group of an experiment, a frame of trials (rows) × test settings (columns)."""

    def grid(self, name: str) -> dict[str, pd.DataFrame]: ...

    def methods(self, name: str) -> dict[str, pd.DataFrame]: ...


class StoreTrials:
    """The finished runs of ``ctx``'s store, each experiment read once."""

    def __init__(self, ctx: ReportContext):
        self.ctx = ctx
        self._memo: dict[str, pd.DataFrame] = {}

    def _rows(self, name: str) -> pd.DataFrame:
        if name not in self._memo:
            self._memo[name] = collect(name, self.ctx.profile, self.ctx.store)
        return self._memo[name]

    def _groups(self, name: str, by: str, keep: tuple[str, ...]) -> dict[str, pd.DataFrame]:
        exp = get_experiment(name)
        df = self._rows(name)
        df = df[(df["metric"] == exp.metric) & df["method"].isin(keep)]
        tests = [t for t in _test_labels(name) if t in set(df["test"])]
        return {
            key: g.pivot_table(index="trial", columns="test", values="value").reindex(columns=tests)
            for key, g in df.groupby(by, sort=False)
        }

    def grid(self, name: str) -> dict[str, pd.DataFrame]:
        return self._groups(name, "train", ("fixed",))

    def methods(self, name: str) -> dict[str, pd.DataFrame]:
        return self._groups(name, "method", get_experiment(name).methods)


def _test_labels(name: str) -> list[str]:
    return [setting_label(s) for s in get_experiment(name).test_settings]


# -- statistics --------------------------------------------------------------------------------
def _spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray | float:
    """Spearman ρ of ``x`` (n,) with ``y`` (n,) or with each row of ``y`` (B, n); NaN where
    either has no variation (or n < 3)."""
    y2 = np.atleast_2d(np.asarray(y, dtype=float))
    out = np.full(y2.shape[0], np.nan)
    x = np.asarray(x, dtype=float)
    if x.size >= 3 and np.ptp(x) > 0:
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


# -- claims on the tables ----------------------------------------------------------------------
def trend_claim(cid: str, text: str, name: str, key: str, source: Trials, *,
                within: str | None = None, tests: list[str] | None = None,
                seed: int = 0) -> Claim:  # fmt: skip
    """Spearman ρ between a physics variable of the train setting and the row average (over
    ``tests``, default all), within strata of ``within`` when given; > 0."""
    exp = get_experiment(name)
    better = "error" if not HIGHER_IS_BETTER[exp.metric] else "success"
    stat = f"Spearman ρ({key.replace('_', ' ')}, row-average {better})"
    if within:
        stat += f" within each {within.replace('_', ' ')}, averaged"
    if tests:
        stat += f" on tests {', '.join(tests)}"
    groups = _row_means(source.grid(name), tests)
    if len(groups) < 3:
        n = _n_min(groups.values())
        return _insufficient(cid, text, name, stat, "ρ > 0", "fewer than 3 train settings", n)
    labels = list(groups)
    x = np.array([parse_label(t)[key] for t in labels])
    strata = np.array([parse_label(t)[within] if within else 0.0 for t in labels])
    rho, boots = _point_and_boots(lambda m: _trend(x, strata, m), list(groups.values()), seed)
    boots = np.nan_to_num(boots, nan=0.0)  # an undefined resample shows no trend
    lo, hi = _quantiles(boots)
    n_min = _n_min(groups.values())
    verdict = verdict_greater(lo, hi, 0.0, n_min) if np.isfinite(rho) else INCONCLUSIVE
    undefined = float(np.mean(boots == 0))
    note = f"ρ undefined in {undefined:.0%} of resamples (counted as 0)" if undefined else ""
    if not np.isfinite(rho):
        verdict = INSUFFICIENT if n_min < 2 else INCONCLUSIVE
        note = "no variation in the row averages"
    return Claim(cid, text, name, stat, "ρ > 0", np.nan, rho, lo, hi, n_min, verdict, note)


def _range_effect(labels: list[str], key: str, other: str, means: np.ndarray) -> np.ndarray:
    """Per row of ``means`` (B, rows): the mean over ``other``'s values of (row average at
    ``key``'s largest value − at its smallest)."""
    s = [parse_label(t) for t in labels]
    lo, hi = min(v[key] for v in s), max(v[key] for v in s)
    diffs = []
    for o in sorted({v[other] for v in s}):
        i_hi = next(i for i, v in enumerate(s) if v[key] == hi and v[other] == o)
        i_lo = next(i for i, v in enumerate(s) if v[key] == lo and v[other] == o)
        diffs.append(means[:, i_hi] - means[:, i_lo])
    return np.mean(diffs, axis=0)


def stronger_effect_claim(cid: str, text: str, name: str, strong: str, weak: str,
                          source: Trials, *, seed: int = 0) -> Claim:  # fmt: skip
    """``strong``'s range effect on the row average exceeds ``weak``'s (each averaged over
    the other variable's values); > 0."""
    stat = (
        f"range effect of {strong.replace('_', ' ')} − of {weak.replace('_', ' ')} "
        "(row-average success, heaviest − lightest)"
    )
    groups = _row_means(source.grid(name))
    labels = list(groups)
    if len(groups) != len(get_experiment(name).train_settings):
        return _insufficient(cid, text, name, stat, "> 0", "needs every train setting",
                             _n_min(groups.values()))  # fmt: skip

    def contrast(m: np.ndarray) -> np.ndarray:
        return _range_effect(labels, strong, weak, m) - _range_effect(labels, weak, strong, m)

    d, boots = _point_and_boots(contrast, list(groups.values()), seed)
    lo, hi = _quantiles(boots)
    means = np.array([[v.mean() for v in groups.values()]])
    note = (
        f"{strong} {_range_effect(labels, strong, weak, means)[0]:+.3f}, "
        f"{weak} {_range_effect(labels, weak, strong, means)[0]:+.3f}"
    )
    n = _n_min(groups.values())
    return Claim(cid, text, name, stat, "> 0", np.nan, d, lo, hi, n,
                 verdict_greater(lo, hi, 0.0, n), note)  # fmt: skip


def _binomial_bounds(k: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided 95% Clopper–Pearson lower and upper bounds of ``k`` successes of ``n``."""
    alpha = 1 - LEVEL
    lower = np.where(k > 0, beta_dist.ppf(alpha, np.maximum(k, 1), n - k + 1), 0.0)
    upper = np.where(k < n, beta_dist.ppf(1 - alpha, k + 1, np.maximum(n - k, 1)), 1.0)
    return lower, upper


def heaviest_row_claim(cid: str, text: str, name: str, key: str, source: Trials) -> Claim:
    """The policy trained on the largest ``key`` succeeds (most trials) on every smaller test
    value: exact binomial bounds per test setting, all above (supported) or one below
    (contradicted) :data:`MAJORITY`."""
    stat = f"lowest success rate of the heaviest-trained policy on lighter test {key}"
    threshold = f"every lighter test: success rate > {MAJORITY:g} (95% exact bound)"
    grid = source.grid(name)
    if not grid:
        return _insufficient(cid, text, name, stat, threshold, "no finished runs")
    top = max(grid, key=lambda t: parse_label(t)[key])
    frame = grid[top]
    lighter = [t for t in frame.columns if parse_label(t)[key] < parse_label(top)[key]]
    values = frame[lighter].to_numpy(dtype=float)
    if not np.isin(values, (0.0, 1.0)).all():
        raise ValueError(f"{name}: per-trial success must be 0 or 1, got {np.unique(values)}")
    n = values.shape[0]
    k = values.sum(axis=0)
    lower, upper = _binomial_bounds(k, n)
    worst = int(np.argmin(k))
    if n < 2:
        verdict = INSUFFICIENT
    elif lower.min() > MAJORITY:
        verdict = SUPPORTED
    elif upper.min() < MAJORITY:
        verdict = CONTRADICTED
    else:
        verdict = INCONCLUSIVE
    note = f"train {top}; weakest test {lighter[worst]}: {int(k[worst])} of {n} trials"
    return Claim(cid, text, name, stat, threshold, np.nan, float(k.min() / n),
                 float(lower.min()), float(upper.min()), n, verdict, note)  # fmt: skip


def compare_claim(cid: str, text: str, name: str, a: str, b: str, source: Trials, *,
                  seed: int = 0) -> Claim:  # fmt: skip
    """Method ``a`` better than ``b``: difference of their averages, positive = ``a`` better."""
    higher = HIGHER_IS_BETTER[get_experiment(name).metric]
    sign = 1.0 if higher else -1.0
    stat = f"{a} − {b}, average success" if higher else f"{b} − {a}, average error"
    groups = _row_means(source.methods(name))
    eta = eta_of(a) or eta_of(b)
    if a not in groups or b not in groups:
        c = _insufficient(cid, text, name, stat, "> 0", f"no finished {a} or {b} runs")
        c.eta = eta
        return c
    va, vb = groups[a], groups[b]
    d, boots = _point_and_boots(lambda m: sign * (m[:, 0] - m[:, 1]), [va, vb], seed)
    lo, hi = _quantiles(boots)
    n_min = min(va.size, vb.size)
    note = f"{a} {va.mean():.3f} (n={va.size}) vs {b} {vb.mean():.3f} (n={vb.size})"
    verdict = verdict_greater(lo, hi, 0.0, n_min)
    return Claim(cid, text, name, stat, "> 0", np.nan, d, lo, hi, n_min, verdict, note, eta)


def oracle_claim(cid: str, text: str, name: str, within: float, source: Trials, *,
                 seed: int = 0, column: str = "rgsc") -> Claim:  # fmt: skip
    """``column`` close to the oracle (the grid's best row): success gap (oracle − column)
    within ``within`` points, or error ratio (column / oracle) within ``within``×, as the
    paper rounds them (whole percentage points, whole multiples): the point estimate must be
    below ``within`` + half a unit (:func:`verdict_within`)."""
    higher = HIGHER_IS_BETTER[get_experiment(name).metric]
    who = "RGSC" if VARIANTS.get(column, (column,))[0] == "rgsc" else column
    if higher:
        bound = within + 0.005
        stat = f"oracle − {who}, average success"
        threshold = f"< {bound:g} (rounds to ≤ {within:.0%})"
    else:
        bound = within + 0.5
        stat = f"{who} / oracle, average error"
        threshold = f"< {bound:g} (rounds to ≤ {within:g}×)"

    def gap(m: np.ndarray) -> np.ndarray:
        """Per resample: m[:, :-1] the grid rows' means, m[:, -1] the column's."""
        grid_means, col = m[:, :-1], m[:, -1]
        if higher:
            return grid_means.max(axis=1) - col
        best = grid_means.min(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(best > 0, col / best, np.inf)

    grid = _row_means(source.grid(get_experiment(name).grid))
    col = _row_means(source.methods(name)).get(column)
    if not grid or col is None:
        c = _insufficient(cid, text, name, stat, threshold, "no finished grid or RGSC runs")
        c.eta = eta_of(column)
        return c
    point, boots = _point_and_boots(gap, [*grid.values(), col], seed)
    lo, hi = _quantiles(boots)
    n_min = min(col.size, _n_min(grid.values()))
    pick = max if higher else min
    best = pick(grid, key=lambda t: grid[t].mean())
    note = (
        f"oracle = {best} ({grid[best].mean():.3f}, re-selected in every resample); "
        f"{who} {col.mean():.3f} (n={col.size})"
    )
    verdict = verdict_within(point, lo, bound, n_min)
    if higher and grid[best].mean() == 0 and verdict == SUPPORTED:
        verdict = INCONCLUSIVE
        note += "; the oracle never succeeds, so closeness to it says nothing"
    return Claim(cid, text, name, stat, threshold, np.nan, point, lo, hi, n_min, verdict,
                 note, eta_of(column))  # fmt: skip


def _heavier_tests(name: str) -> list[str]:
    """The test settings above the median test mass."""
    tests = _test_labels(name)
    masses = np.array([parse_label(t)["mass"] for t in tests])
    return [t for t, m in zip(tests, masses, strict=True) if m > np.median(masses)]


def table_claims(source: Trials, variants: tuple[str, ...] = ()) -> list[Claim]:
    """Every claim read off the paper's tables, from ``source``; ``variants`` names the
    comparison columns beside ``rgsc`` (RGSC with η = 1) that get claims of their own."""
    s = source
    return [
        trend_claim("1a", "pendulum (gym): heavier train masses generalise better",
                    "table1", "mass", s),
        trend_claim("1b", "pendulum (second engine, pymunk for Unity): heavier train masses "
                    "generalise better", "table6", "mass", s),
        heaviest_row_claim("1c", "pendulum (gym): the policy trained on the heaviest mass "
                           "succeeds on every lighter test mass", "table1", "mass", s),
        trend_claim("2a", "cart-pole: heavier carts generalise better", "table7", "cart_mass",
                    s, within="pole_mass"),
        trend_claim("2b", "cart-pole: heavier poles generalise better", "table7", "pole_mass",
                    s, within="cart_mass"),
        stronger_effect_claim("2c", "cart-pole: the cart's mass has the stronger influence",
                              "table7", "cart_mass", "pole_mass", s),
        trend_claim("3", "ball-push: lighter balls generalise better (error grows with train "
                    "mass)", "table2", "mass", s),
        trend_claim("3b", "ball-push: lighter balls do better even on the heavier test balls",
                    "table2", "mass", s, tests=_heavier_tests("table2")),
        compare_claim("4a", "pendulum: RGSC ≥ joint", "table3", "rgsc", "joint", s),
        compare_claim("4b", "pendulum: RGSC ≥ PER", "table3", "rgsc", "per", s),
        compare_claim("4c", "pendulum: RGSC ≥ TD-error-guided curriculum", "table3", "rgsc",
                      "td", s),
        compare_claim("4d", "pendulum: the TD-error-guided curriculum does worse than joint",
                      "table3", "joint", "td", s),
        *(c for v in variants for c in _variant_comparisons(v, s)),
        oracle_claim("5a", "pendulum: RGSC within 1% of the oracle's success", "table3", 0.01,
                     s),
        *(oracle_claim(f"5a{_prime(v)}", f"pendulum: RGSC with {_eta_words(v)} within 1% of "
                       "the oracle's success", "table3", 0.01, s, column=v) for v in variants),
        oracle_claim("5b", "cart-pole: RGSC within 4% of the oracle's success", "table4", 0.04,
                     s),
        oracle_claim("5c", "ball-push: RGSC within 2× of the oracle's error", "table5", 2, s),
        oracle_claim("5d", "ball-push: joint within 3× of the oracle's error", "table5", 3, s,
                     column="joint"),
        compare_claim("6a", "cart-pole: RGSC ≥ joint", "table4", "rgsc", "joint", s),
        compare_claim("6b", "ball-push: RGSC ≥ joint", "table5", "rgsc", "joint", s),
        compare_claim("6c", "ball-push: RGSC ≥ PER", "table5", "rgsc", "per", s),
    ]  # fmt: skip


def _prime(variant: str) -> str:
    return "′" * (list(VARIANTS).index(variant) + 1)


def _eta_words(variant: str) -> str:
    return f"η = {VARIANTS[variant][1]['eta']:g}"


def _variant_comparisons(v: str, s: Trials) -> list[Claim]:
    """Claims 4a–c for an RGSC variant (4a′–4c′)."""
    p, words = _prime(v), _eta_words(v)
    return [
        compare_claim(f"4a{p}", f"pendulum: RGSC with {words} ≥ joint", "table3", v, "joint", s),
        compare_claim(f"4b{p}", f"pendulum: RGSC with {words} ≥ PER", "table3", v, "per", s),
        compare_claim(f"4c{p}", f"pendulum: RGSC with {words} ≥ TD-error-guided", "table3", v,
                      "td", s),
    ]  # fmt: skip


# -- compute -----------------------------------------------------------------------------------
TASKS = (("pendulum", "table3"), ("cart-pole", "table4"), ("ball-push", "table5"))


def _done_runs(name: str, ctx: ReportContext, methods: tuple[str, ...]):
    done = ctx.store.done_hashes()
    return [s for s in experiment_specs(name, ctx.profile) if s.hash in done
            and s.method in methods]  # fmt: skip


def eval_episode_lengths(env_id: str, returns: np.ndarray) -> np.ndarray:
    """Env steps of curriculum evaluation episodes, from their recorded returns: cart-pole
    pays exactly 1 per step it is alive (``rgsc.envs.cartpole``), so its return is its
    length; the other envs never terminate, so every episode has the registered length."""
    returns = np.asarray(returns, dtype=float)
    if env_id == "rgsc/CartPoleContinuous-v0":
        return np.rint(returns).astype(int)
    return np.full(returns.shape, ENVS[env_id][1], dtype=int)


def curriculum_eval_steps(history: dict) -> int:
    """Env steps of an RGSC run's pre- and post-training evaluations (Algorithm 1 lines 6
    and 12: K episodes each, every bandit step), from its ``curriculum.json``."""
    steps = 0
    for row in history.get("bandit_steps", []):
        for key in ("return_pre", "return_post"):
            if row.get(key) is not None:
                steps += int(eval_episode_lengths(history["env_id"], row[key]).sum())
    return steps


COST_COLUMNS = ["train_s", "eval_s", "train_steps", "eval_steps", "bandit_steps"]


def curriculum_costs(name: str, ctx: ReportContext, column: str = "rgsc") -> pd.DataFrame:
    """Per finished run of comparison column ``column`` of ``name`` (RGSC or a variant of it):
    training and curriculum-evaluation seconds and env steps, and its bandit steps."""
    rows = []
    for spec in _done_runs(name, ctx, ("rgsc",)):
        if column_of(spec) != column:  # a variant (η = 1) would count RGSC twice
            continue
        t = ctx.store.load_json(spec, "timings.json")
        h = ctx.store.load_json(spec, "curriculum.json")
        rows.append(
            {
                "train_s": t["train_s"],
                "eval_s": t.get("curriculum_eval_s", 0.0),
                "train_steps": t["env_steps"],
                "eval_steps": curriculum_eval_steps(h),
                "bandit_steps": len(h.get("bandit_steps", [])),
            }
        )
    return pd.DataFrame(rows, columns=COST_COLUMNS)


def compute_cost(ctx: ReportContext, *, seed: int = 0) -> pd.DataFrame:
    """Per task and trial: RGSC (training + curriculum evaluations) against the oracle's grid
    of ∏N fixed policies (training), in seconds (``timings.json``) and env steps (training
    from ``timings.json``, evaluations from ``curriculum.json``); bootstrap intervals."""
    rows = []
    for task, name in TASKS:
        exp = get_experiment(name)
        n_policies = prod(len(v) for v in _variable_values(exp.train_settings).values())
        grid: dict[str, list[dict]] = {}
        for spec in _done_runs(exp.grid, ctx, ("fixed",)):
            grid.setdefault(spec.train_label, []).append(ctx.store.load_json(spec, "timings.json"))
        rg = curriculum_costs(name, ctx)
        row = {"task": task, "grid": exp.grid, "methods": name, "policies_in_grid": n_policies,
               "grid_settings_done": len(grid), "rgsc_trials": len(rg)}  # fmt: skip
        if len(rg):
            row.update(_overhead(rg, seed))
        if grid and len(rg) and len(grid) == n_policies:
            row.update(_against_grid(grid, rg, seed))
        rows.append(row)
    return pd.DataFrame(rows).set_index("task")


def _overhead(rg: pd.DataFrame, seed: int) -> dict[str, float]:
    ratio = (rg["eval_s"] / rg["train_s"]).to_numpy()
    lo, hi = _quantiles(_boot_means(np.random.default_rng(seed), ratio))
    return {
        "rgsc_curriculum_eval_s": float(rg["eval_s"].mean()),
        "overhead_s": float(ratio.mean()),
        "overhead_ci_low": lo,
        "overhead_ci_high": hi,
        "rgsc_env_steps": float(rg["train_steps"].mean()),
        "rgsc_eval_env_steps": float(rg["eval_steps"].mean()),
        "overhead_steps": float((rg["eval_steps"] / rg["train_steps"]).mean()),
    }


def _against_grid(grid: dict[str, list[dict]], rg: pd.DataFrame, seed: int) -> dict:
    g_s = [np.array([t["train_s"] for t in v]) for v in grid.values()]
    g_steps = [np.array([t["env_steps"] for t in v], dtype=float) for v in grid.values()]
    r_s = (rg["train_s"] + rg["eval_s"]).to_numpy()
    r_steps = (rg["train_steps"] + rg["eval_steps"]).to_numpy(dtype=float)

    def ratio(rgsc: np.ndarray, cells: list[np.ndarray], s: int) -> tuple[float, float, float]:
        rng = np.random.default_rng(s)
        grid_b = np.sum([_boot_means(rng, v) for v in cells], axis=0)
        lo, hi = _quantiles(_boot_means(rng, rgsc) / grid_b)
        return float(rgsc.mean() / sum(v.mean() for v in cells)), lo, hi

    sec, sec_lo, sec_hi = ratio(r_s, g_s, seed)
    st, st_lo, st_hi = ratio(r_steps, g_steps, seed + 1)
    return {
        "oracle_train_s": float(sum(v.mean() for v in g_s)),
        "rgsc_s": float(r_s.mean()),
        "ratio": sec,
        "ratio_ci_low": sec_lo,
        "ratio_ci_high": sec_hi,
        "oracle_env_steps": float(sum(v.mean() for v in g_steps)),
        "steps_ratio": st,
        "steps_ratio_ci_low": st_lo,
        "steps_ratio_ci_high": st_hi,
        "n_trials": int(min(r_s.size, *(v.size for v in g_s))),
    }


def _variable_values(settings: list[dict[str, float]]) -> dict[str, list[float]]:
    keys = sorted(settings[0])
    return {k: sorted({s[k] for s in settings}) for k in keys}


def compute_claims(compute: pd.DataFrame) -> list[Claim]:
    """7a–c: RGSC against the grid (both ratios < 1); 7d–f: its curriculum overhead."""
    out = []
    for i, (task, row) in enumerate(compute.iterrows()):
        out.append(_grid_cost_claim(f"7{'abc'[i]}", task, row))
    for i, (task, row) in enumerate(compute.iterrows()):
        out.append(_overhead_claim(f"7{'def'[i]}", task, row))
    for c in out:
        c.eta = eta_of("rgsc")
    return out


def _grid_cost_claim(cid: str, task: str, row: pd.Series) -> Claim:
    text = f"RGSC needs less compute than the oracle's ∏N = {row['policies_in_grid']} " \
           f"policies ({task})"  # fmt: skip
    stat = "RGSC (training + curriculum evaluations) / oracle grid (training), seconds"
    source = f"{row['grid']}+{row['methods']}"
    if pd.isna(row.get("ratio", np.nan)):
        return _insufficient(
            cid,
            text,
            source,
            stat,
            "< 1 in seconds and env steps",
            "needs every grid setting and at least one RGSC run finished",
        )
    n = int(row["n_trials"])
    secs = verdict_at_most(row["ratio_ci_low"], row["ratio_ci_high"], 1.0, n)
    steps = verdict_at_most(row["steps_ratio_ci_low"], row["steps_ratio_ci_high"], 1.0, n)
    verdict = secs if secs == steps else (CONTRADICTED if CONTRADICTED in (secs, steps)
                                          else INCONCLUSIVE)  # fmt: skip
    note = (
        f"seconds: oracle grid {row['oracle_train_s']:.1f} vs RGSC {row['rgsc_s']:.1f} (of "
        f"which curriculum evaluations {row['rgsc_curriculum_eval_s']:.1f}); env steps: "
        f"{row['oracle_env_steps']:.0f} vs {row['rgsc_env_steps'] + row['rgsc_eval_env_steps']:.0f}"
        f" (of which evaluations {row['rgsc_eval_env_steps']:.0f}), ratio "
        f"{row['steps_ratio']:.3f} [{row['steps_ratio_ci_low']:.3f}, "
        f"{row['steps_ratio_ci_high']:.3f}]; paper column: 1/∏N (one policy instead of ∏N)"
    )
    return Claim(cid, text, source, stat, "< 1 in seconds and env steps",
                 1.0 / row["policies_in_grid"], row["ratio"], row["ratio_ci_low"],
                 row["ratio_ci_high"], n, verdict, note)  # fmt: skip


def _overhead_claim(cid: str, task: str, row: pd.Series) -> Claim:
    text = f"RGSC's curriculum adds minimal overhead to training one policy ({task})"
    stat = "curriculum evaluation seconds / training seconds, per RGSC run"
    threshold = f"≤ {OVERHEAD:g}"
    source = str(row["methods"])
    if pd.isna(row.get("overhead_s", np.nan)):
        return _insufficient(cid, text, source, stat, threshold, "no finished RGSC runs")
    n = int(row["rgsc_trials"])
    verdict = verdict_at_most(row["overhead_ci_low"], row["overhead_ci_high"], OVERHEAD, n)
    note = (
        f"{row['rgsc_curriculum_eval_s']:.1f} s of evaluations per run; in env steps the "
        f"evaluations are {row['overhead_steps']:.2f}× the training's "
        f"({row['rgsc_eval_env_steps']:.0f} vs {row['rgsc_env_steps']:.0f})"
    )
    return Claim(cid, text, source, stat, threshold, np.nan, row["overhead_s"],
                 row["overhead_ci_low"], row["overhead_ci_high"], n, verdict, note)  # fmt: skip


# -- curricula ---------------------------------------------------------------------------------
def _tv(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Total-variation distance along the last axis."""
    return 0.5 * np.abs(p - q).sum(axis=-1)


def _curricula(name: str, ctx: ReportContext) -> dict[str, np.ndarray]:
    """Per finished default-η RGSC run of ``name``: its π_t, (steps, arms)."""
    out = {}
    for spec in _done_runs(name, ctx, ("rgsc",)):
        if column_of(spec) != "rgsc":
            continue
        hist = ctx.store.load_json(spec, "curriculum.json").get("history", [])
        if hist:
            out[spec.hash] = np.array([h["probabilities"] for h in hist], dtype=float)
    return out


def _bandit_of(name: str, ctx: ReportContext) -> tuple[dict, dict]:
    """The variables and Exp3.S parameters of ``name``'s default-η RGSC runs."""
    spec = next(s for s in _done_runs(name, ctx, ("rgsc",)) if column_of(s) == "rgsc")
    c = spec.curriculum
    eta = DEFAULT_ETA if c.eta is None else c.eta
    return dict(spec.variables), {"eps": c.eps, "beta": c.beta, "eta": eta, "multi": c.multi,
                                  "importance": c.importance}  # fmt: skip


@cache
def null_curricula(variables: tuple, params: tuple, steps: int, runs: int = NULL_RUNS,
                   seed: int = 0) -> np.ndarray:  # fmt: skip
    """π_t of ``runs`` simulated bandits like the RGSC runs' whose payoffs are the same for
    every setting (independent standard normals): (runs, steps, arms). What the curriculum
    does when no setting teaches more than another."""
    from rgsc.curriculum.loop import make_curriculum

    rng = np.random.default_rng(seed)
    out = []
    for r in range(runs):
        cur = make_curriculum("rgsc", dict(variables), seed=seed * 100_003 + r, **dict(params))
        for _ in range(steps):
            i, _setting = cur.next_setting()
            cur.feedback(i, float(rng.normal()))
        out.append([h.probabilities for h in cur.history])
    return np.asarray(out)


def _null(name: str, ctx: ReportContext, steps: int) -> np.ndarray:
    variables, params = _bandit_of(name, ctx)
    key = tuple((k, tuple(v)) for k, v in variables.items())
    return null_curricula(key, tuple(sorted(params.items())), steps)


def _mean_tv_uniform(pi: np.ndarray) -> np.ndarray:
    """Mean over steps of TV(π_t, uniform), for (..., steps, arms)."""
    return _tv(pi, 1.0 / pi.shape[-1]).mean(axis=-1)


def uniformity_claim(ctx: ReportContext, *, seed: int = 0) -> Claim:
    """Figure 1: 'neither curriculum is uniform'. Per RGSC pendulum run, the mean over bandit
    steps of TV(π_t, uniform); their mean over runs must exceed the 95th percentile of the same
    mean over as many no-preference bandits (:func:`null_curricula`)."""
    text = "RGSC curricula are not uniform (pendulum, Figure 1)"
    stat = "mean over runs of mean TV distance of π_t from uniform"
    src = "table3 (fig1, fig6)"
    runs = _curricula("table3", ctx)
    if not runs:
        return _insufficient("8", text, src, stat, "> no-preference bandit's 95th percentile",
                             "no finished RGSC runs")  # fmt: skip
    steps = min(len(p) for p in runs.values())
    v = np.array([_mean_tv_uniform(p[:steps]) for p in runs.values()])
    null = _mean_tv_uniform(_null("table3", ctx, steps))
    rng = np.random.default_rng(seed)
    threshold = float(np.quantile(null[rng.integers(0, null.size, (N_BOOT, v.size))].mean(1),
                                  LEVEL))  # fmt: skip
    lo, hi = _quantiles(_boot_means(rng, v))
    if v.size < 2:
        verdict = INSUFFICIENT
    else:
        verdict = SUPPORTED if v.mean() > threshold else INCONCLUSIVE
    note = (
        f"{v.size} run(s), {steps} bandit steps; a bandit fed the same payoff for every "
        f"setting: median {np.median(null):.3f}, 95th percentile of a {v.size}-run mean "
        f"{threshold:.3f}; the paper shows the curricula as heatmaps only"
    )
    return Claim("8", text, src, stat, f"> {threshold:.3f} (no-preference bandit, 95%)",
                 np.nan, float(v.mean()), lo, hi, v.size, verdict, note,
                 eta_of("rgsc"))  # fmt: skip


def adapted_curricula_claim(ctx: ReportContext, source: Trials) -> Claim:
    """Figure 1's point: its runs' curricula differ (mean over steps of TV(π_t^a, π_t^b),
    averaged over pairs, above the 95th percentile of two no-preference bandits'), yet their
    average success differs by at most one test setting's worth (1 / number of tests)."""
    text = "different RGSC runs follow different curricula yet succeed equally (Figure 1)"
    stat = "mean pairwise TV distance between the runs' π_t"
    runs = _curricula("fig1", ctx)
    if len(runs) < 2:
        return _insufficient("8b", text, "fig1", stat, "> no-preference pairs' 95th percentile",
                             "needs 2 finished Figure 1 runs", len(runs))  # fmt: skip
    steps = min(len(p) for p in runs.values())
    pis = [p[:steps] for p in runs.values()]
    pairs = [(a, b) for i, a in enumerate(pis) for b in pis[i + 1 :]]
    dist = float(np.mean([_tv(a, b).mean() for a, b in pairs]))
    null = _null("table3", ctx, steps)
    half = null.shape[0] // 2
    threshold = float(np.quantile(_tv(null[:half], null[half : 2 * half]).mean(-1), LEVEL))
    success = _figure_success(ctx, source, set(runs))
    if success.size < 2:
        return _insufficient("8b", text, "fig1", stat, "> no-preference pairs' 95th percentile",
                             "no finished Figure 1 evaluations", success.size)  # fmt: skip
    n_tests = len(get_experiment("table3").test_settings)
    spread = float(success.max() - success.min())
    if spread > 1.0 / n_tests + 1e-9:
        verdict = CONTRADICTED
    else:
        verdict = SUPPORTED if dist > threshold else INCONCLUSIVE
    note = (
        f"{len(runs)} runs, {steps} bandit steps; no-preference pairs: 95th percentile "
        f"{threshold:.3f}; average success {', '.join(f'{s:.2f}' for s in success)} "
        f"(spread {spread:.2f}, at most 1/{n_tests} = {1 / n_tests:.2f} counts as equal)"
    )
    return Claim("8b", text, "fig1", stat, f"> {threshold:.3f}, success spread ≤ 1/{n_tests}",
                 np.nan, dist, np.nan, np.nan, len(runs), verdict, note,
                 eta_of("rgsc"))  # fmt: skip


def _figure_success(ctx: ReportContext, source: Trials, hashes: set[str]) -> np.ndarray:
    """Average success over the test settings of the Figure 1 runs (from Table 3's RGSC)."""
    seeds = [s.seed for s in _done_runs("fig1", ctx, ("rgsc",)) if s.hash in hashes]
    frame = source.methods("table3").get("rgsc", pd.DataFrame())
    return frame.loc[frame.index.isin(seeds)].mean(axis=1).to_numpy(dtype=float)


# -- the physics check (not a claim of the paper) ----------------------------------------------
def ceiling_check(ctx: ReportContext) -> pd.DataFrame:
    """Every cell of the paper's Tables 1–7 better than our reference controller's ceiling,
    one row each (``table``, ``row``, ``column``, ``paper``, ``ceiling``, ``status``); a table
    whose ceiling cannot be computed gets one row saying why."""
    rows = []
    for name in ("table1", "table2", "table3", "table4", "table5", "table6", "table7"):
        exp = get_experiment(name)
        ceiling, status = ceiling_values(exp, ctx.profile)
        paper = load_paper_table(name).frame
        if ceiling is None:
            rows.append({"table": name, "row": "", "column": "", "paper": np.nan,
                         "ceiling": np.nan, "status": status})  # fmt: skip
            continue
        higher = HIGHER_IS_BETTER[exp.metric]
        what = "success above ceiling" if higher else "error below ceiling"
        for r in paper.index:
            for c in paper.columns:
                test = c if exp.kind == "grid" else r
                if test == AVG or test not in ceiling.index:
                    continue
                pv, cv = float(paper.loc[r, c]), float(ceiling[test])
                if not (np.isfinite(pv) and np.isfinite(cv)):
                    continue
                if (pv > cv + 1e-9) if higher else (pv < cv - 1e-9):
                    rows.append({"table": name, "row": r, "column": c, "paper": pv,
                                 "ceiling": cv, "status": what})  # fmt: skip
    frame = pd.DataFrame(rows, columns=["table", "row", "column", "paper", "ceiling", "status"])
    return _with_random_starts(frame, ctx)


#: The pendulum tables and the engine of their random-start ceiling.
RANDOM_START_ENGINES = {"table1": "gym", "table3": "gym", "table6": "pymunk"}


def _with_random_starts(frame: pd.DataFrame, ctx: ReportContext) -> pd.DataFrame:
    """Beside each pendulum cell, the ceiling under random draws of the protocol's starts
    (:mod:`rgsc.reporting.random_ceiling`): ``random_met``, the fraction of draws the
    reference controller meets, and ``random_not_excluded``, the fraction the bound does not
    rule out (the pymunk pendulum has no bound: 1). The paper's cell is reachable on a
    draw of starts at most that often."""
    frame["random_met"] = np.nan
    frame["random_not_excluded"] = np.nan
    cells = frame["table"].isin(RANDOM_START_ENGINES) & frame["status"].str.contains("above")
    if not cells.any():
        return frame
    from rgsc.reporting.random_ceiling import random_start_ceiling

    rc = random_start_ceiling(ctx).set_index(["engine", "mass"])
    for i, r in frame[cells].iterrows():
        test = r["column"] if get_experiment(r["table"]).kind == "grid" else r["row"]
        key = (RANDOM_START_ENGINES[r["table"]], float(str(test).split("=")[1]))
        if key in rc.index:
            frame.loc[i, "random_met"] = rc.loc[key, "p_met"]
            frame.loc[i, "random_not_excluded"] = rc.loc[key, "p_not_excluded"]
    return frame


# -- the whole table ---------------------------------------------------------------------------
def _frame(claims: list[Claim]) -> pd.DataFrame:
    return pd.DataFrame([c.__dict__ for c in claims], columns=COLUMNS).set_index("id")


def _variants(ctx: ReportContext) -> tuple[str, ...]:
    """Table 3's comparison columns beside ``rgsc`` in ``ctx``'s profile (RGSC with η = 1)."""
    cols = columns(get_experiment("table3"), get_profile(ctx.profile))
    return tuple(v for v in VARIANTS if v in cols)


def _with_paper(frame: pd.DataFrame) -> pd.DataFrame:
    """Fill ``paper`` with the same statistic on the paper's own tables (4a′ reads 4a)."""
    paper = paper_self_test()["ours"]
    base = frame.index.str.rstrip("′")
    has = base.isin(paper.index)
    frame.loc[has, "paper"] = paper.reindex(base[has]).to_numpy()
    return frame


def check_claims(ctx: ReportContext, *, compute: pd.DataFrame | None = None) -> pd.DataFrame:
    """Every claim on ``ctx``'s store, one row each (see the module docstring); ``paper`` is
    the same statistic on the paper's own tables (:func:`paper_self_test`)."""
    source = StoreTrials(ctx)
    compute = compute_cost(ctx) if compute is None else compute
    claims = [
        *table_claims(source, _variants(ctx)),
        *compute_claims(compute),
        uniformity_claim(ctx),
        adapted_curricula_claim(ctx, source),
    ]
    return _with_paper(_frame(claims))


#: The experiments whose notebook shows the curricula's claims (8, 8b).
CURRICULUM_FIGURES = ("fig1", "fig6", "fig_eta1")


def claims_for(name: str, ctx: ReportContext) -> pd.DataFrame:
    """The claims read off experiment ``name`` (a table, or a curriculum figure), as
    :func:`check_claims` gives them: the verdicts a table's own notebook shows."""
    source = StoreTrials(ctx)
    if name in CURRICULUM_FIGURES:
        claims = [uniformity_claim(ctx), adapted_curricula_claim(ctx, source)]
    else:
        claims = [c for c in table_claims(source, _variants(ctx)) if c.source == name]
    return _with_paper(_frame(claims))


SELF_TEST_VARIANTS = {
    "nested": PaperTrials(allocation="nested"),
    "error cv 0.25": PaperTrials(error_cv=0.25),
}
"""Other readings of the paper's trials, reported beside the default (:class:`PaperTrials`)."""


def paper_self_test(reading: PaperTrials | None = None) -> pd.DataFrame:
    """The table claims on the paper's own tables as trials (``reading``), with the verdicts
    under the other readings of :data:`SELF_TEST_VARIANTS` beside them (``verdict
    <reading>``). Every claim the paper makes should be supported under the default reading."""
    return _self_test(reading or PaperTrials()).copy()


@cache
def _self_test(reading: PaperTrials) -> pd.DataFrame:
    frame = _frame(table_claims(reading)).drop(columns=["paper", "eta"])
    for name, other in SELF_TEST_VARIANTS.items():
        frame[f"verdict {name}"] = _frame(table_claims(other))["verdict"]
    return frame


VERDICT_COLOURS = {
    SUPPORTED: "background-color: #d8f0d8",
    CONTRADICTED: "background-color: #f6d5d5",
    INCONCLUSIVE: "background-color: #f6efd0",
    INSUFFICIENT: "background-color: #eeeeee",
}


def style_claims(frame: pd.DataFrame):
    """The claims table with verdicts coloured."""
    num = {c: "{:.3f}" for c in ("paper", "ours", "ci_low", "ci_high") if c in frame}
    verdicts = [c for c in frame.columns if str(c).startswith("verdict")]
    return (
        frame.style.format(num, na_rep="–")
        .map(lambda v: VERDICT_COLOURS.get(v, ""), subset=verdicts)
        .set_properties(subset=["note", "claim"], **{"text-align": "left"})
    )
