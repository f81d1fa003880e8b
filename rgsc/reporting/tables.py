"""The paper's tables from the run store, beside the paper's own numbers.

* :func:`grid_report` — Tables 1, 2, 6, 7: train setting × test setting, row ``Avg``, and a
  ``ceiling`` row (the reference controllers of :mod:`rgsc.controllers`).
* :func:`method_report` — Tables 3, 4, 5: test setting × method (``oracle``: the grid's best
  row), an ``Avg`` row, and a ``ceiling`` column.

A :class:`TableReport` shows ours, the paper's and the difference (ours − paper) side by side,
shaded like the paper (darker is worse), plus a bootstrap interval over trials of each row's
(grid) or method's (comparison) average. Every number comes from the store; the paper's come
from ``data/paper``. Nothing here trains. Labels and headings: :mod:`rgsc.reporting.labels`;
shading: :mod:`rgsc.reporting.table_style`; the ceilings: :mod:`rgsc.reporting.ceilings`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.experiments.plan import columns, experiment_specs
from rgsc.experiments.profiles import get_experiment, get_profile
from rgsc.experiments.results import (
    HIGHER_IS_BETTER,
    bootstrap_ci,
    collect,
    grid_table,
    method_table,
    oracle_label,
    trial_scores,
)
from rgsc.reporting.ceilings import ceiling_values, random_ceiling_values
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import (
    AVG,
    CEILING,
    CEILING_ROWS,
    setting_labels,
)
from rgsc.reporting.paper import PAPER_TABLE_NAMES, load_paper_table
from rgsc.reporting.table_report import TableReport


def _interval_rows(groups: dict[str, np.ndarray], seed: int = 0) -> pd.DataFrame:
    rows = []
    for name, vals in groups.items():
        mean, lo, hi = bootstrap_ci(vals, seed=seed)
        rows.append({"row": name, "mean": mean, "ci_low": lo, "ci_high": hi, "n_trials": len(vals)})
    df = pd.DataFrame(rows, columns=["row", "mean", "ci_low", "ci_high", "n_trials"])
    return df.set_index("row")


def _paper_frame(name: str) -> pd.DataFrame | None:
    return load_paper_table(name).frame if name in PAPER_TABLE_NAMES else None


def _run_counts(name: str, ctx: ReportContext) -> tuple[int, int]:
    specs = {s.hash for s in experiment_specs(name, ctx.profile)}
    return len(specs & ctx.store.done_hashes()), len(specs)


def _ceiling_notes(
    paper: pd.DataFrame | None, ceiling: pd.Series, kind: str, metric: str
) -> list[str]:
    """Cells where the paper reports better than our measured ceiling."""
    if paper is None:
        return []
    hits = []
    for r in paper.index:
        for c in paper.columns:
            test = c if kind == "grid" else r
            if test == AVG or test not in ceiling.index:
                continue
            p, ceil = paper.loc[r, c], ceiling[test]
            if not (np.isfinite(p) and np.isfinite(ceil)):
                continue
            if (p > ceil + 1e-9) if HIGHER_IS_BETTER[metric] else (p < ceil - 1e-9):
                hits.append(f"{r}/{c}: paper {p:.2f} vs ceiling {ceil:.2f}")
    if not hits:
        return ["the paper reports nothing better than our measured ceiling"]
    what = "success above" if HIGHER_IS_BETTER[metric] else "error below"
    shown = "; ".join(hits[:12]) + (f"; … ({len(hits) - 12} more)" if len(hits) > 12 else "")
    return [f"the paper reports a {what} our measured ceiling in {len(hits)} cell(s): {shown}"]


def _tie_note(grid: pd.DataFrame, metric: str) -> list[str]:
    avg = grid[AVG].dropna()
    if avg.empty:
        return []
    best = avg.max() if HIGHER_IS_BETTER[metric] else avg.min()
    tied = list(avg.index[np.isclose(avg, best)])
    if len(tied) < 2:
        return []
    return [
        f"{len(tied)} rows tie for the best average ({', '.join(tied)}); the oracle is the "
        f"first of them"
    ]


def grid_report(name: str, ctx: ReportContext) -> TableReport:
    """Tables 1, 2, 6, 7: train × test grid, ours (+ ceiling row) beside the paper's."""
    exp = get_experiment(name)
    if exp.kind != "grid":
        raise ValueError(f"{name} is a {exp.kind} experiment, not a grid")
    df = collect(name, ctx.profile, ctx.store)
    rows, cols = setting_labels(exp.train_settings), [*setting_labels(exp.test_settings), AVG]
    ours = grid_table(df, exp) if len(df) else pd.DataFrame(index=rows, columns=cols)
    ours = ours.reindex(index=rows, columns=cols).astype(float)
    ours.index.name, ours.columns.name = "train", "test"
    done, total = _run_counts(name, ctx)
    oracle = (
        oracle_label(ours.dropna(subset=[AVG]), exp.metric) if ours[AVG].notna().any() else None
    )

    ceiling, status = ceiling_values(exp, ctx.profile)
    ours.loc[CEILING] = ceiling.reindex(cols)
    randoms, random_status = random_ceiling_values(exp, ctx)
    for row, values in randoms.items():
        ours.loc[row] = values.reindex(cols)
    status = "; ".join(s for s in (status, random_status) if s)
    paper = _paper_frame(name)
    diff = None
    if paper is not None:
        order = [r for r in paper.index if r in ours.index]
        ours = ours.reindex([*order, *[r for r in ours.index if r not in order]])
        diff = ours.drop(index=list(CEILING_ROWS), errors="ignore") - paper.reindex(columns=cols)
        diff = diff.reindex(index=order, columns=cols)
    scores = trial_scores(df[df["method"] == "fixed"], exp.metric) if len(df) else None
    groups = {}
    if scores is not None:
        for r in rows:
            v = scores.loc[scores["train"] == r, "value"].to_numpy(dtype=float)
            if v.size:
                groups[r] = v
    trials = (
        scores
        if scores is not None
        else pd.DataFrame(columns=["method", "train", "trial", "value"])
    )
    notes = (
        []
        if done == total
        else [f"{total - done} of {total} runs are not finished: missing cells are blank"]
    )
    notes += _tie_note(ours.drop(index=list(CEILING_ROWS), errors="ignore"), exp.metric)
    notes += _ceiling_notes(paper, ceiling, "grid", exp.metric)
    return TableReport(
        name,
        exp,
        ctx,
        ours,
        paper,
        diff,
        _interval_rows(groups),
        trials,
        done,
        total,
        status,
        oracle,
        notes,
    )


def method_report(name: str, ctx: ReportContext) -> TableReport:
    """Tables 3, 4, 5: test setting × method (oracle from the grid), ours beside the paper's."""
    exp = get_experiment(name)
    if exp.kind != "methods":
        raise ValueError(f"{name} is a {exp.kind} experiment, not a method comparison")
    df = collect(name, ctx.profile, ctx.store)
    rows = [*setting_labels(exp.test_settings), AVG]
    methods = columns(exp, get_profile(ctx.profile))
    cols = ["oracle", *methods]
    ours = method_table(df, exp, df) if len(df) else pd.DataFrame(index=rows, columns=cols)
    ours = ours.reindex(index=rows, columns=cols).astype(float)
    ours.loc[AVG] = ours.drop(index=[AVG]).mean(axis=0)
    ours.index.name, ours.columns.name = "test", "method"
    done, total = _run_counts(name, ctx)

    grid_exp = get_experiment(exp.grid)
    grid_df = df[df["method"] == "fixed"] if len(df) else df
    oracle = None
    groups: dict[str, np.ndarray] = {}
    trial_frames = []
    if len(grid_df):
        grid = grid_table(grid_df, grid_exp)
        if grid[AVG].notna().any():
            oracle = oracle_label(grid.dropna(subset=[AVG]), exp.metric)
            sc = trial_scores(grid_df[grid_df["train"] == oracle], exp.metric)
            sc["method"] = "oracle"
            trial_frames.append(sc)
            groups[f"oracle ({oracle})"] = sc["value"].to_numpy(dtype=float)
    if len(df):
        for m in methods:
            sub = df[df["method"] == m]
            if len(sub):
                sc = trial_scores(sub, exp.metric)
                trial_frames.append(sc)
                groups[m] = sc["value"].to_numpy(dtype=float)
    trials = (
        pd.concat(trial_frames, ignore_index=True)
        if trial_frames
        else pd.DataFrame(columns=["method", "train", "trial", "value"])
    )

    ceiling, status = ceiling_values(exp, ctx.profile)
    ours[CEILING] = ceiling.reindex(rows)
    randoms, random_status = random_ceiling_values(exp, ctx)
    for col, values in randoms.items():
        ours[col] = values.reindex(rows)
    status = "; ".join(s for s in (status, random_status) if s)
    paper = _paper_frame(name)
    diff = None
    if paper is not None:
        order = [r for r in paper.index if r in ours.index]
        ours = ours.reindex(order + [r for r in ours.index if r not in order])
        shared = [c for c in cols if c in paper.columns]
        diff = ours[shared] - paper.reindex(index=order, columns=shared)
        diff = diff.reindex(index=order)
    notes = (
        []
        if done == total
        else [f"{total - done} of {total} runs are not finished: missing cells are blank"]
    )
    if oracle:
        notes.append(f"oracle = our grid's best row by average ({oracle}, from {exp.grid})")
        notes += _tie_note(grid, exp.metric)
    notes += _ceiling_notes(paper, ceiling, "methods", exp.metric)
    return TableReport(
        name,
        exp,
        ctx,
        ours,
        paper,
        diff,
        _interval_rows(groups),
        trials,
        done,
        total,
        status,
        oracle,
        notes,
    )


def report(name: str, ctx: ReportContext) -> TableReport:
    """:func:`grid_report` or :func:`method_report`, by the experiment's kind."""
    kind = get_experiment(name).kind
    if kind == "grid":
        return grid_report(name, ctx)
    if kind == "methods":
        return method_report(name, ctx)
    raise ValueError(f"{name} is a {kind} experiment: it has no table")


def overview(ctx: ReportContext, names: tuple[str, ...] = PAPER_TABLE_NAMES) -> pd.DataFrame:
    """One row per table: runs done, our vs the paper's headline numbers, cell differences."""
    return pd.DataFrame([report(n, ctx).summary() for n in names]).set_index("table")
