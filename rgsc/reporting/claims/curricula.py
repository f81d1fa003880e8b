"""The claims on the curricula (Figure 1): the RGSC runs' π_t against what the same bandit
does when no setting pays more than another (:func:`null_curricula`)."""

from __future__ import annotations

import io
from functools import cache

import numpy as np
import pandas as pd

from rgsc.curriculum.exp3s import DEFAULT_ETA
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.reporting.claims.statistics import _boot_means, _quantiles
from rgsc.reporting.claims.trials import Trials, _done_runs
from rgsc.reporting.claims.verdicts import (
    CONTRADICTED,
    INCONCLUSIVE,
    INSUFFICIENT,
    LEVEL,
    N_BOOT,
    NULL_RUNS,
    SUPPORTED,
    Claim,
    _insufficient,
    eta_of,
)
from rgsc.reporting.context import ReportContext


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


#: The code a no-preference bandit's curricula depend on (:mod:`rgsc.reporting.build_cache`).
NULL_CODE = ("rgsc/curriculum",)


@cache
def null_curricula(variables: tuple, params: tuple, steps: int, runs: int = NULL_RUNS,
                   seed: int = 0) -> np.ndarray:  # fmt: skip
    """π_t of ``runs`` simulated bandits like the RGSC runs' whose payoffs are the same for
    every setting (independent standard normals): (runs, steps, arms). What the curriculum
    does when no setting teaches more than another. Simulated once per rebuild (the
    curricula's notebook and the summary both ask), then read from ``build/cache``."""
    from rgsc.files import atomic_write_bytes
    from rgsc.reporting import build_cache

    def simulate() -> np.ndarray:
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

    def write(path, pi: np.ndarray) -> None:
        buf = io.BytesIO()
        np.save(buf, pi)
        atomic_write_bytes(path, buf.getvalue())

    key = [variables, params, steps, runs, seed]
    path = build_cache.entry("null_curricula", key, NULL_CODE, suffix=".npy")
    return build_cache.computed_once(path, simulate, write, np.load)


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
