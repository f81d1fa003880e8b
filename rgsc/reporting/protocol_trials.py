"""The re-scored pendulum tables read as trials under one protocol: each run's group (train
row or method column), trial (seed), test setting and score; the ceiling under that protocol;
a grid table's train × test means; and Table 3's oracle rows, in-sample and cross-fitted.

Read from the scores of :func:`rgsc.reporting.protocol_scoring.rescore`; the tables
(:mod:`rgsc.reporting.protocol_tables`), the claims (:mod:`rgsc.reporting.protocol_claims`)
and the T curves (:mod:`rgsc.reporting.protocol_figures`) are built on them.
"""

from __future__ import annotations

import pandas as pd

from rgsc import protocols as pr
from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.reporting.context import ReportContext
from rgsc.reporting.protocol_scoring import CEILING_RUN, METHOD_TABLE, table_specs

AVG = "Avg"


def _label(m: float) -> str:
    return f"mass={m:g}"


def trials_frame(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocol: str
) -> pd.DataFrame:
    """``name``'s re-scored trials under ``protocol``: group (train row, or method column),
    trial (seed), test, score, draws."""
    specs = {s.hash: s for s in table_specs(ctx, name)}
    sub = scores[(scores["protocol"] == protocol) & scores["run"].isin(list(specs))]
    kind = get_experiment(name).kind
    group = [specs[h].train_label if kind == "grid" else column_of(specs[h]) for h in sub["run"]]
    return pd.DataFrame(
        {
            "group": group,
            "trial": sub["seed"].astype(int).to_numpy(),
            "test": [_label(m) for m in sub["test_mass"]],
            "score": sub["score"].astype(float).to_numpy(),
            "draws": sub["draws"].astype(str).to_numpy(),
        }
    )


def ceiling_scores(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocol: str, T: int | None = None
) -> pd.Series:
    """The reference controller's score per test label under ``protocol`` (independent
    starts: averaged over the table's trial seeds); ``protocol="T_grid"`` needs ``T``."""
    specs = experiment_specs(name, ctx.profile)
    env_id, seeds = specs[0].env_id, sorted({s.seed for s in specs})
    sub = scores[(scores["run"] == CEILING_RUN) & (scores["env_id"] == env_id)]
    sub = sub[sub["protocol"] == protocol]
    if T is not None:
        sub = sub[sub["T"] == T]
    if protocol == "independent_starts":
        sub = sub[sub["seed"].isin(seeds)]
    out = sub.groupby("test_mass")["score"].mean()
    out.index = [_label(m) for m in out.index]
    return out


def _tests(name: str) -> list[str]:
    return [_label(float(dict(t)["mass"])) for t in get_experiment(name).test_settings]


def grid_frame(trials: pd.DataFrame, name: str) -> pd.DataFrame:
    """Train row × test mean score (+ Avg), rows in the experiment's order."""
    exp = get_experiment(name)
    rows = [_label(float(dict(t)["mass"])) for t in exp.train_settings]
    if not len(trials):
        return pd.DataFrame(index=rows, columns=[*_tests(name), AVG], dtype=float)
    t = trials.pivot_table(index="group", columns="test", values="score", aggfunc="mean")
    t = t.reindex(index=rows, columns=_tests(name)).astype(float)
    t[AVG] = t.mean(axis=1)
    return t


def oracle_rows(
    grid_trials: pd.DataFrame, tests: list[str], keep: pd.Series
) -> tuple[str | None, pd.DataFrame]:
    """The in-sample oracle row (the best row by its average over the ``keep`` tests) and
    the cross-fitted one: per seed, the row chosen without that seed
    (:func:`rgsc.protocols.cross_fitted_oracle`), its trial's score per test."""
    if not len(grid_trials):
        return None, pd.DataFrame(columns=tests)
    per = grid_trials.pivot_table(index=["group", "trial"], columns="test", values="score")
    per = per.reindex(columns=tests)
    used = [t for t in tests if keep.get(t, 0) > 0] or tests
    avg = per[used].mean(axis=1).unstack("trial")
    best = avg.mean(axis=1).idxmax()
    if avg.shape[1] < 2:  # one seed: nothing to hold out
        return str(best), pd.DataFrame(columns=tests)
    cf = pr.cross_fitted_oracle(avg.to_numpy(), list(avg.columns), list(avg.index))
    rows = {}
    for seed, chosen in zip(cf.seeds, cf.chosen, strict=True):
        if chosen:
            rows[seed] = per.loc[[(avg.index[r], seed) for r in chosen]].mean(axis=0)
    return str(best), pd.DataFrame(rows).T.reindex(columns=tests)


def _as_grid(
    ctx: ReportContext, scores: pd.DataFrame, protocol: str, grid_trials: pd.DataFrame
) -> pd.DataFrame:
    """Table 3's grid runs (its oracle's candidates) with their train rows as groups."""
    specs = {s.hash: s for s in table_specs(ctx, METHOD_TABLE) if s.method == "fixed"}
    sub = scores[(scores["protocol"] == protocol) & scores["run"].isin(list(specs))]
    return pd.DataFrame(
        {
            "group": [specs[h].train_label for h in sub["run"]],
            "trial": sub["seed"].astype(int).to_numpy(),
            "test": [_label(m) for m in sub["test_mass"]],
            "score": sub["score"].astype(float).to_numpy(),
            "draws": sub["draws"].astype(str).to_numpy(),
        }
    )


def available(scores: pd.DataFrame, name: str, protocol: str, ctx: ReportContext) -> bool:
    hashes = {s.hash for s in table_specs(ctx, name)}
    sub = scores[(scores["protocol"] == protocol) & scores["run"].isin(list(hashes))]
    return bool(len(sub))
