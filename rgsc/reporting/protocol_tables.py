"""The pendulum tables (1, 6 and 3) under the declared protocols (:mod:`rgsc.protocols`), from
the saved actors re-scored without training, and :func:`build`, what notebook 14 runs.

The modules, each importing only those before it:

* :mod:`rgsc.reporting.protocol_scoring`: :func:`~rgsc.reporting.protocol_scoring.rescore`,
  the saved actors and the ceilings scored under every protocol (batched), its cache
  ``protocol_scores.csv.gz`` and its measured cost ``protocol_cost.csv``.
* :mod:`rgsc.reporting.protocol_trials`: those scores read as each table's trials, ceilings
  and oracle rows under one protocol.
* :mod:`rgsc.reporting.protocol_claims`: the pendulum claims under each protocol.
* :mod:`rgsc.reporting.protocol_figures`: success against the test-episode length T.
* this module:

  * :func:`printed_check`: the printed protocol checked against each run's committed
    ``eval.csv`` (``protocol_printed_check.csv``): it must reproduce them exactly.
  * :func:`side_by_side`: each protocol's Table 1, 6 and 3 beside the printed one, each
    with the ceiling under that protocol; :func:`draw_summary`: under
    ``independent_starts`` also the mean and spread of the per-row / per-method means
    across draws.
  * :func:`method_comparisons`: Table 3's methods against each other with
    :func:`rgsc.protocols.compare`, on the test settings where the protocol's ceiling is
    above 0, and the cross-fitted oracle beside the in-sample one.
  * :func:`build`: every output, with :data:`RUN_DRAWS` the independent-start draws run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from rgsc import protocols as pr
from rgsc.experiments.profiles import get_experiment
from rgsc.experiments.results import collect
from rgsc.reporting.context import ReportContext
from rgsc.reporting.protocol_claims import claims_wide, protocol_claims
from rgsc.reporting.protocol_figures import T_curves, protocol_T_figure
from rgsc.reporting.protocol_scoring import METHOD_TABLE, TABLES, rescore, runs_to_score
from rgsc.reporting.protocol_trials import (
    AVG,
    _as_grid,
    _tests,
    available,
    ceiling_scores,
    grid_frame,
    oracle_rows,
    trials_frame,
)

#: The protocols shown (the printed one first, the default).
SHOWN = ("printed", "feasible_T", "independent_starts", "per_episode")
CHECK_STEM = "protocol_printed_check"


# ------------------------------------------------------------------------- printed check
def printed_check(
    ctx: ReportContext, scores: pd.DataFrame, names: Sequence[str] = TABLES
) -> pd.DataFrame:
    """Per table: the printed protocol's re-scored success and mean window maximum against
    the runs' committed ``eval.csv``, cell by cell (exact equality)."""
    rows = []
    pr_rows = scores[scores["protocol"] == "printed"]
    for n in names:
        df = collect(n, ctx.profile, ctx.store)
        specs = {s.hash for s in runs_to_score(ctx, [n])}
        if len(df):
            df = df[df["hash"].isin(specs)]
        cells = mism_s = mism_d = 0
        worst = 0.0
        if len(df):
            ev = df.pivot_table(
                index=["hash", "test_mass"], columns="metric", values="value", aggfunc="first"
            )
            mine = pr_rows.set_index(["run", "test_mass"])
            for (h, m), r in ev.iterrows():
                if (h, float(m)) not in mine.index:
                    continue
                got = mine.loc[(h, float(m))]
                cells += 1
                mism_s += int(float(got["score"]) != float(r["success"]))
                d = abs(float(got["mean_max_dev_deg"]) - float(r["mean_max_dev_deg"]))
                mism_d += int(d != 0.0)
                worst = max(worst, d)
        rows.append(
            {
                "table": n,
                "runs_with_actor": len(specs),
                "cells": cells,
                "success_mismatches": mism_s,
                "deviation_mismatches": mism_d,
                "max_abs_deviation_diff_deg": worst,
                "reproduces": bool(cells and not mism_s and not mism_d),
            }
        )
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ tables
def method_frame(
    ctx: ReportContext, scores: pd.DataFrame, protocol: str
) -> tuple[pd.DataFrame, str | None]:
    """Table 3 under ``protocol``: test × (in-sample oracle, cross-fitted oracle, methods)."""
    name = METHOD_TABLE
    tests = _tests(name)
    trials = trials_frame(ctx, scores, name, protocol)
    ceil = ceiling_scores(ctx, scores, name, protocol)
    grid_trials = trials[trials["group"] == "fixed"]
    grid_trials = _as_grid(ctx, scores, protocol, grid_trials)
    best, cf = oracle_rows(grid_trials, tests, ceil)
    out = pd.DataFrame(index=tests)
    if best is not None:
        out["oracle (in-sample)"] = grid_frame(grid_trials, get_experiment(name).grid).loc[
            best, tests
        ]
        out["oracle (cross-fitted)"] = cf.mean(axis=0)
    methods = [m for m in get_experiment(name).methods if m != "fixed"]
    from rgsc.experiments.plan import columns
    from rgsc.experiments.profiles import get_profile

    for m in [
        c
        for c in columns(get_experiment(name), get_profile(ctx.profile))
        if c in set(trials["group"]) or c in methods
    ]:
        sub = trials[trials["group"] == m]
        out[m] = sub.groupby("test")["score"].mean().reindex(tests) if len(sub) else np.nan
    out["ceiling"] = ceil.reindex(tests)
    out.loc[AVG] = out.mean(axis=0)
    out.index.name = "test"
    return out, best


def protocol_table(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocol: str
) -> pd.DataFrame:
    """Table ``name`` under ``protocol``, with that protocol's ceiling (row for Tables 1 and
    6, column for Table 3)."""
    if name == METHOD_TABLE:
        return method_frame(ctx, scores, protocol)[0]
    t = grid_frame(trials_frame(ctx, scores, name, protocol), name)
    ceil = ceiling_scores(ctx, scores, name, protocol).reindex(_tests(name))
    t.loc["ceiling"] = [*ceil.to_numpy(), ceil.mean()]
    t.index.name, t.columns.name = "train", "test"
    return t


def side_by_side(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocols: Sequence[str] = SHOWN
) -> pd.DataFrame:
    """Each protocol's table ``name`` stacked beside the printed one: a ``protocol`` level
    first, printed first."""
    parts = {
        p: protocol_table(ctx, scores, name, p)
        for p in protocols
        if available(scores, name, p, ctx)
    }
    if not parts:
        return pd.DataFrame()
    return pd.concat(parts, names=["protocol"])


def draw_summary(ctx: ReportContext, scores: pd.DataFrame, name: str) -> pd.DataFrame:
    """Under ``independent_starts``: per row (or method) the mean over draws of the per-draw
    mean (over trials and test settings) and its spread across draws
    (:func:`rgsc.protocols.draw_spread`), beside the 95% interval over trials."""
    from rgsc.experiments.results import bootstrap_ci

    trials = trials_frame(ctx, scores, name, "independent_starts")
    out = []
    if not len(trials):
        return pd.DataFrame(
            columns=[
                "group",
                "draws",
                "trials",
                "mean",
                "spread_low",
                "spread_high",
                "ci_low",
                "ci_high",
            ]
        )
    if name == METHOD_TABLE:  # the grid's runs are the oracle's candidates, not a method
        trials = trials[trials["group"] != "fixed"]
    for g, sub in trials.groupby("group", sort=False):
        bits = np.array([[c == "1" for c in s] for s in sub["draws"]], dtype=float)
        per_draw = bits.mean(axis=0)  # over this group's trials and tests
        mean, lo, hi = pr.draw_spread(per_draw)
        by_trial = sub.groupby("trial")["score"].mean().to_numpy()
        ci = bootstrap_ci(by_trial)
        out.append([g, bits.shape[1], by_trial.size, mean, lo, hi, ci[1], ci[2]])
    frame = pd.DataFrame(
        out,
        columns=[
            "group",
            "draws",
            "trials",
            "mean",
            "spread_low",
            "spread_high",
            "ci_low",
            "ci_high",
        ],
    )
    order = {
        g: i
        for i, g in enumerate([*grid_frame(trials, name).index] if name != METHOD_TABLE else [])
    }
    return frame.sort_values("group", key=lambda s: s.map(lambda g: order.get(g, 99))).reset_index(
        drop=True
    )


# ------------------------------------------------------------------------- comparisons
#: Table 3's comparisons (the claims' pairs) and each method against the oracles.
PAIRS = (
    ("rgsc", "joint"),
    ("rgsc", "per"),
    ("rgsc", "td"),
    ("joint", "td"),
    ("rgsc_eta1", "joint"),
    ("rgsc_eta1", "per"),
    ("rgsc_eta1", "td"),
)
ORACLES = ("oracle (cross-fitted)", "oracle (in-sample)")


def method_trial_scores(
    ctx: ReportContext, scores: pd.DataFrame, protocol: str
) -> tuple[dict[str, np.ndarray], list[str]]:
    """Per method (and oracle) of Table 3, each trial's score averaged over the test settings
    where the protocol's ceiling is above 0 (:func:`rgsc.protocols.trial_scores`), and those
    settings."""
    tests = _tests(METHOD_TABLE)
    ceil = ceiling_scores(ctx, scores, METHOD_TABLE, protocol).reindex(tests).fillna(0.0)
    used = [t for t in tests if ceil[t] > 0]
    trials = trials_frame(ctx, scores, METHOD_TABLE, protocol)
    out: dict[str, np.ndarray] = {}
    if not used or not len(trials):
        return out, used
    for g, sub in trials.groupby("group", sort=True):
        if g == "fixed":
            continue
        per = sub.pivot_table(index="trial", columns="test", values="score").reindex(columns=tests)
        out[g] = pr.trial_scores(per.to_numpy(), ceil.to_numpy())
    grid = _as_grid(ctx, scores, protocol, trials[trials["group"] == "fixed"])
    best, cf = oracle_rows(grid, tests, ceil)
    if best is not None:
        out["oracle (cross-fitted)"] = cf[used].mean(axis=1).to_numpy()
        ins = grid[grid["group"] == best].pivot_table(index="trial", columns="test", values="score")
        out["oracle (in-sample)"] = ins.reindex(columns=used).mean(axis=1).to_numpy()
    return out, used


def method_comparisons(
    ctx: ReportContext, scores: pd.DataFrame, protocols: Sequence[str] = SHOWN
) -> pd.DataFrame:
    """Table 3's methods compared with :func:`rgsc.protocols.compare` under each protocol:
    the claims' pairs and each oracle against ``rgsc`` and ``rgsc_eta1``."""
    rows = []
    for p in protocols:
        if not available(scores, METHOD_TABLE, p, ctx):
            continue
        groups, used = method_trial_scores(ctx, scores, p)
        pairs = [*PAIRS, *((o, m) for o in ORACLES for m in ("rgsc", "rgsc_eta1"))]
        for a, b in pairs:
            if a not in groups or b not in groups:
                continue
            c = pr.compare(groups[a], groups[b])
            rows.append(
                {
                    "protocol": p,
                    "a": a,
                    "b": b,
                    "mean_a": float(np.mean(groups[a])),
                    "mean_b": float(np.mean(groups[b])),
                    "difference": c.difference,
                    "ci95_low": c.ci95[0],
                    "ci95_high": c.ci95[1],
                    "ci90_low": c.ci90[0],
                    "ci90_high": c.ci90[1],
                    "verdict": c.verdict,
                    "n_a": c.n_a,
                    "n_b": c.n_b,
                    "tests": " ".join(used),
                }
            )
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ build
#: What is run of ``independent_starts`` per profile and engine (:func:`rescore`'s
#: ``independent_draws``; None: every draw the protocol declares, 200 on gym and the first 10
#: on pymunk). The paper profile runs every declared draw. Other profiles' saved actors (smoke:
#: a test of the pipeline, retrained each time) run :data:`TEST_DRAWS`, the first draws on the
#: same seeds, so the pipeline's test stays short; their reports say what was run.
RUN_DRAWS: dict[str, dict[str, int | None]] = {"paper": {pr.GYM: None, pr.PYMUNK: None}}
TEST_DRAWS: dict[str, int | None] = {pr.GYM: 10, pr.PYMUNK: 0}


def draws_for(profile: str) -> dict[str, int | None]:
    """The ``independent_draws`` the notebook runs for ``profile`` (:data:`RUN_DRAWS`)."""
    return dict(RUN_DRAWS.get(profile, TEST_DRAWS))


def build(
    ctx: ReportContext, *, independent_draws: dict[str, int | None] | None = None
) -> dict[str, Any]:
    """Re-score (or reuse the scores), then write every output: the side-by-side tables
    (``protocol_<table>.csv``), the draws' summaries, the comparisons, the T curves and
    figure, the printed check and the cost."""
    from rgsc.reporting.figures import save_figure

    scores, cost = rescore(ctx, independent_draws=independent_draws)
    check = printed_check(ctx, scores)
    ctx.save_table(
        check,
        CHECK_STEM,
        index=False,
        about="the printed protocol re-scored from the saved actors against each "
        "run's committed eval.csv, cell by cell",
    )
    out: dict[str, Any] = {"scores": scores, "cost": cost, "check": check}
    for name in TABLES:
        t = side_by_side(ctx, scores, name)
        out[name] = t
        ctx.save_table(
            t,
            f"protocol_{name}",
            about=f"{name} under each protocol (printed first), with that "
            "protocol's ceiling; Table 3's oracle in-sample and cross-fitted",
        )
        d = draw_summary(ctx, scores, name)
        out[f"{name}_draws"] = d
        ctx.save_table(
            d,
            f"protocol_{name}_draws",
            index=False,
            about="independent_starts: mean over draws of the per-draw mean, the "
            "spread across draws (2.5-97.5 percentiles) and the 95% interval over "
            "trials",
        )
    comp = method_comparisons(ctx, scores)
    out["comparisons"] = comp
    ctx.save_table(
        comp,
        "protocol_comparisons",
        index=False,
        about="Table 3's methods compared by rgsc.protocols.compare (margin "
        f"{pr.DELTA}) on the test settings where the protocol's ceiling is above 0",
    )
    wide = claims_wide(protocol_claims(ctx, scores))
    out["claims"] = wide
    ctx.save_table(
        wide,
        "protocol_claims",
        about="the pendulum claims under each protocol, on the re-scored tables",
    )
    curves = T_curves(ctx, scores)
    out["curves"] = curves
    ctx.save_table(
        curves,
        "protocol_T",
        index=False,
        about="mean success over trials and test masses against T (shared starts)",
    )
    save_figure(protocol_T_figure(ctx, curves), ctx, "protocol_T")
    return out
