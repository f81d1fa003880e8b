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

import html
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from rgsc.experiments.plan import columns, experiment_specs
from rgsc.experiments.profiles import Experiment, get_experiment, get_profile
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
    METHOD_KEYS,
    heading_columns,
    key_heading,
    pretty_label,
    setting_labels,
)
from rgsc.reporting.paper import PAPER_TABLE_NAMES, load_paper_table
from rgsc.reporting.table_style import side_by_side, style_intervals, style_table


@dataclass
class TableReport:
    """One of the paper's tables, ours beside the paper's."""

    name: str
    exp: Experiment
    ctx: ReportContext
    ours: pd.DataFrame
    """Our table, rgsc labels; grid: train × test (+ ``ceiling`` row); methods: test × method
    (+ ``ceiling`` column); ``Avg`` as in the paper."""
    paper: pd.DataFrame | None
    diff: pd.DataFrame | None
    """ours − paper, on the cells both have."""
    intervals: pd.DataFrame
    """Bootstrap 95% interval over trials of each row's (grid) / method's average."""
    trials: pd.DataFrame
    """Per-trial averages over test settings (what the intervals resample)."""
    runs_done: int
    runs_total: int
    ceiling_status: str
    oracle: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def metric(self) -> str:
        return self.exp.metric

    @property
    def caption(self) -> str:
        better = "higher" if HIGHER_IS_BETTER[self.metric] else "lower"
        return f"{self.exp.title} — {self.metric}, {better} is better; darker is worse"

    # -- summaries ---------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """Headline numbers: our vs the paper's best row / RGSC average, and cell differences."""
        d = self.diff
        cells = d.drop(columns=[AVG], errors="ignore") if self.exp.kind == "grid" else d
        cells = cells.drop(index=[AVG], errors="ignore") if cells is not None else None
        vals = cells.to_numpy(dtype=float).ravel() if cells is not None else np.array([])
        vals = vals[np.isfinite(vals)]
        out: dict[str, Any] = {
            "table": self.name,
            "metric": self.metric,
            "runs_done": self.runs_done,
            "runs_total": self.runs_total,
            "cells_compared": int(vals.size),
            "mean_abs_diff": float(np.abs(vals).mean()) if vals.size else float("nan"),
            "max_abs_diff": float(np.abs(vals).max()) if vals.size else float("nan"),
            "ceiling": self.ceiling_status.split(":")[0],
        }
        if self.exp.kind == "grid":
            avg = self.ours[AVG].drop(index=list(CEILING_ROWS), errors="ignore").dropna()
            out["ours_best"] = self.oracle
            out["ours_best_avg"] = (
                float(avg.max() if HIGHER_IS_BETTER[self.metric] else avg.min())
                if len(avg)
                else float("nan")
            )
            if self.paper is not None:
                pbest = oracle_label(self.paper, self.metric)
                out["paper_best"], out["paper_best_avg"] = pbest, float(self.paper.loc[pbest, AVG])
        else:
            for m in ("oracle", "rgsc"):
                out[f"ours_{m}_avg"] = (
                    float(self.ours.loc[AVG, m]) if m in self.ours else float("nan")
                )
                if self.paper is not None and m in self.paper:
                    out[f"paper_{m}_avg"] = float(self.paper.loc[AVG, m])
        return out

    # -- display -----------------------------------------------------------------------------
    def display_frame(self, frame: pd.DataFrame) -> pd.DataFrame:
        """``frame`` with the paper's headings (``4``, ``(0.1,1)``, method names)."""
        out = frame.copy()
        env = self.exp.env_id
        out.index = [pretty_label(i, env) for i in out.index]
        out.columns = [pretty_label(c, env) for c in out.columns]
        keys = key_heading(env, sorted(self.exp.test_settings[0]))
        if self.exp.kind == "grid":
            out.index.name = f"train \\ test {keys}"
        elif env in METHOD_KEYS:
            out.index = heading_columns(frame.index, METHOD_KEYS[env])
        else:
            out.index.name = f"test {keys}"
        return out

    def styled(self, which: str = "ours"):
        """A pandas Styler of ``ours``, ``paper`` or ``diff``, shaded like the paper."""
        frame = {"ours": self.ours, "paper": self.paper, "diff": self.diff}[which]
        if frame is None:
            return None
        return style_table(
            self.display_frame(frame),
            self.metric,
            diff=which == "diff",
            vmax=self.shared_vmax(),
        )

    def shared_vmax(self) -> float:
        """The colour scale's top, shared by ours and the paper's: 1, or the larger error."""
        if HIGHER_IS_BETTER[self.metric]:
            return 1.0
        frames = [f for f in (self.ours, self.paper) if f is not None]
        vals = np.concatenate([f.to_numpy(dtype=float).ravel() for f in frames])
        vals = vals[np.isfinite(vals)]
        return float(vals.max()) if vals.size else 1.0

    def _repr_html_(self) -> str:
        parts = [(f"ours ({self.runs_done}/{self.runs_total} runs)", self.styled("ours"))]
        if self.paper is not None:
            parts += [("paper", self.styled("paper")), ("ours − paper", self.styled("diff"))]
        head = (
            f"<h3>{html.escape(self.caption)}</h3>"
            f"<p style='color:#555'>{html.escape(self.ctx.label)}<br>"
            f"{html.escape(self.ceiling_status)}"
            + (f"<br>oracle (our best row): {html.escape(self.oracle)}" if self.oracle else "")
            + "</p>"
        )
        notes = "".join(f"<li>{html.escape(n)}</li>" for n in self.notes)
        notes = f"<ul>{notes}</ul>" if notes else ""
        ci = (
            style_intervals(self.intervals).to_html()
            if len(self.intervals)
            else ("<p>no finished runs: no intervals</p>")
        )
        return (
            head
            + notes
            + side_by_side(parts)
            + "<h4>bootstrap 95% interval over trials of the average over test settings</h4>"
            + ci
        )

    def __repr__(self) -> str:
        return f"{self.caption}\n{self.ctx.label}\n{self.display_frame(self.ours).round(2)}"

    # -- saving ------------------------------------------------------------------------------
    def save(self) -> list[Any]:
        """Write ``<name>.csv`` (ours), ``<name>_paper_diff.csv``, ``<name>_intervals.csv``,
        ``<name>_trials.csv`` (each with a ``.meta.json``) under the results folder."""
        meta = {
            "table": self.name,
            "title": self.exp.title,
            "metric": self.metric,
            "runs_done": self.runs_done,
            "runs_total": self.runs_total,
            "ceiling": self.ceiling_status,
            "oracle": self.oracle,
            "notes": self.notes,
        }
        paths = [self.ctx.save_table(self.ours, self.name, **meta)]
        diff = self.diff if self.diff is not None else self.ours.iloc[0:0]
        paths.append(self.ctx.save_table(diff, f"{self.name}_paper_diff", **meta))
        paths.append(self.ctx.save_table(self.intervals, f"{self.name}_intervals", **meta))
        paths.append(self.ctx.save_table(self.trials, f"{self.name}_trials", index=False, **meta))
        return paths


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
