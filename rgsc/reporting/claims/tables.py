"""The claims read off the paper's Tables 1–7: a trend over a physics variable, the stronger
of two effects, the heaviest row's successes, one method against another, and closeness to
the oracle; :func:`table_claims` makes every one of them from a trial source."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.experiments.profiles import VARIANTS, get_experiment
from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.reporting.claims.statistics import (
    _n_min,
    _point_and_boots,
    _quantiles,
    _row_means,
    _trend,
)
from rgsc.reporting.claims.trials import Trials, _test_labels
from rgsc.reporting.claims.verdicts import (
    CONTRADICTED,
    INCONCLUSIVE,
    INSUFFICIENT,
    LEVEL,
    MAJORITY,
    SUPPORTED,
    Claim,
    _insufficient,
    eta_of,
    verdict_greater,
    verdict_within,
)
from rgsc.reporting.labels import parse_label


def ceiling_of(source: Trials, name: str) -> pd.Series | None:
    """The reference controller's score per test setting of ``name`` under the source's
    protocol: ``source.ceiling(name)`` where the source has one, else the printed protocol's
    (:func:`rgsc.reporting.ceilings.ceiling_values`, paper profile: the paper's own protocol);
    None where no ceiling can be computed."""
    fn = getattr(source, "ceiling", None)
    if fn is not None:
        return fn(name)
    from rgsc.reporting.ceilings import ceiling_values
    from rgsc.reporting.labels import AVG

    values, _ = ceiling_values(get_experiment(name), "paper")
    return None if values is None else values.drop(index=[AVG], errors="ignore")


def reachable_tests(source: Trials, name: str) -> tuple[list[str] | None, str]:
    """The test settings of ``name`` where the ceiling is above 0 under the source's
    protocol (None: all, where no ceiling is known), and a note naming them."""
    ceiling = ceiling_of(source, name)
    tests = _test_labels(name)
    if ceiling is None:
        return None, ""
    keep = [t for t in tests if float(ceiling.get(t, 0.0)) > 0]
    if len(keep) == len(tests):
        return None, "the ceiling is above 0 on every test setting"
    return keep, (
        f"on the {len(keep)} of {len(tests)} test settings where the ceiling is above 0"
        + (f" ({keep[0]} to {keep[-1]})" if keep else "")
    )


def trend_claim(cid: str, text: str, name: str, key: str, source: Trials, *,
                within: str | None = None, tests: list[str] | None = None,
                seed: int = 0, reachable: bool = False) -> Claim:  # fmt: skip
    """Spearman ρ between a physics variable of the train setting and the row average (over
    ``tests``, default all), within strata of ``within`` when given; > 0.

    ``reachable``: judged on the test settings where the ceiling is above 0 under the
    source's protocol (:func:`reachable_tests`), with an effect size beside ρ in the note:
    the row average of the largest ``key`` minus that of the smallest."""
    reach_note = ""
    if reachable:
        tests, reach_note = reachable_tests(source, name)
        if tests == []:
            return _insufficient(
                cid,
                text,
                name,
                f"Spearman ρ({key}, row-average success)",
                "ρ > 0",
                "the ceiling is 0 on every test setting",
            )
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
    if reachable:
        top, bottom = labels[int(np.argmax(x))], labels[int(np.argmin(x))]
        effect = round(float(groups[top].mean() - groups[bottom].mean()), 3) + 0.0  # no -0
        extra = f"effect: {top} − {bottom} row average {effect:+.3f}"
        note = "; ".join(v for v in (reach_note, extra, note) if v)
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
    from scipy.stats import beta as beta_dist  # here: scipy.stats costs ~1 s to import

    alpha = 1 - LEVEL
    lower = np.where(k > 0, beta_dist.ppf(alpha, np.maximum(k, 1), n - k + 1), 0.0)
    upper = np.where(k < n, beta_dist.ppf(1 - alpha, k + 1, np.maximum(n - k, 1)), 1.0)
    return lower, upper


def heaviest_row_claim(cid: str, text: str, name: str, key: str, source: Trials) -> Claim:
    """The policy trained on the largest ``key`` succeeds (most trials) on every smaller test
    value where the ceiling is above 0 under the source's protocol (:func:`reachable_tests`;
    a setting no controller meets tests nothing): exact binomial bounds per test setting
    (per-trial scores in [0, 1], as under independent starts: 95% one-sided bootstrap bounds
    of their mean), all above (supported) or one below (contradicted) :data:`MAJORITY`."""
    stat = f"lowest success rate of the heaviest-trained policy on lighter test {key}"
    threshold = f"every lighter test: success rate > {MAJORITY:g} (95% exact bound)"
    grid = source.grid(name)
    if not grid:
        return _insufficient(cid, text, name, stat, threshold, "no finished runs")
    top = max(grid, key=lambda t: parse_label(t)[key])
    frame = grid[top]
    reach, reach_note = reachable_tests(source, name)
    lighter = [t for t in frame.columns if parse_label(t)[key] < parse_label(top)[key]
               and (reach is None or t in reach)]  # fmt: skip
    if not lighter:
        return _insufficient(cid, text, name, stat, threshold,
                             "the ceiling is 0 on every lighter test setting")  # fmt: skip
    values = frame[lighter].to_numpy(dtype=float)
    n = values.shape[0]
    if np.isin(values, (0.0, 1.0)).all():
        k = values.sum(axis=0)
        lower, upper = _binomial_bounds(k, n)
        rate = k / n
    else:
        rng = np.random.default_rng(0)
        boots = values[rng.integers(0, n, size=(2000, n))].mean(axis=1)
        lower = np.quantile(boots, 1 - LEVEL, axis=0)
        upper = np.quantile(boots, LEVEL, axis=0)
        rate = values.mean(axis=0)
    worst = int(np.argmin(rate))
    if n < 2:
        verdict = INSUFFICIENT
    elif lower.min() > MAJORITY:
        verdict = SUPPORTED
    elif upper.min() < MAJORITY:
        verdict = CONTRADICTED
    else:
        verdict = INCONCLUSIVE
    note = f"train {top}; weakest test {lighter[worst]}: success rate {rate[worst]:.2f}, {n} trials"
    if reach_note.startswith("on the"):
        note += f"; judged {reach_note}"
    elif reach_note:
        note += f"; {reach_note}"
    return Claim(cid, text, name, stat, threshold, np.nan, float(rate.min()),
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

    frames = source.grid(get_experiment(name).grid)
    grid = _row_means(frames)
    col = _row_means(source.methods(name)).get(column)
    if not grid or col is None:
        c = _insufficient(cid, text, name, stat, threshold, "no finished grid or RGSC runs")
        c.eta = eta_of(column)
        return c
    held = _held_out_oracle(frames, higher)
    if held is None or held.size < 2:
        c = _insufficient(cid, text, name, stat, threshold, "fewer than 2 seeds in the grid")
        c.eta = eta_of(column)
        return c

    def held_gap(m: np.ndarray) -> np.ndarray:
        """Per resample: m[:, 0] the held-out oracle's mean, m[:, 1] the column's."""
        if higher:
            return m[:, 0] - m[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(m[:, 0] > 0, m[:, 1] / m[:, 0], np.inf)

    point, boots = _point_and_boots(held_gap, [held, col], seed)
    lo, hi = _quantiles(boots)
    n_min = min(col.size, held.size)
    pick = max if higher else min
    best = pick(grid, key=lambda t: grid[t].mean())
    note = (
        f"held-out (cross-fitted) oracle {held.mean():.3f} over {held.size} seeds, each "
        f"scored on a row chosen without it; in-sample best row {best} "
        f"({grid[best].mean():.3f}); {who} {col.mean():.3f} (n={col.size})"
    )
    verdict = verdict_within(point, lo, bound, n_min)
    if higher and held.mean() == 0 and verdict == SUPPORTED:
        verdict = INCONCLUSIVE
        note += "; the oracle never succeeds, so closeness to it says nothing"
    return Claim(cid, text, name, stat, threshold, np.nan, point, lo, hi, n_min, verdict,
                 note, eta_of(column))  # fmt: skip


def _held_out_oracle(frames: dict[str, pd.DataFrame], higher: bool) -> np.ndarray | None:
    """The cross-fitted oracle's held-out trials (:func:`rgsc.protocols.cross_fitted_oracle`)
    from the grid's trials × tests frames: rows × trials of row averages (error negated, so
    the best row is the highest), one held-out score per trial id."""
    from rgsc.protocols import cross_fitted_oracle

    if not frames:
        return None
    means = {k: f.mean(axis=1) for k, f in frames.items()}
    ids = sorted(set().union(*(set(m.index) for m in means.values())))
    if len(ids) < 2:
        return None
    sign = 1.0 if higher else -1.0
    grid = np.array([[sign * float(m.get(i, np.nan)) for i in ids] for m in means.values()])
    cf = cross_fitted_oracle(grid, list(range(len(ids))), list(means))
    held = sign * cf.scores
    return held[np.isfinite(held)]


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
                    "table1", "mass", s, reachable=True),
        trend_claim("1b", "pendulum (second engine, pymunk for Unity): heavier train masses "
                    "generalise better", "table6", "mass", s, reachable=True),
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
