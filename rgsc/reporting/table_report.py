"""One of the paper's tables, ours beside the paper's: :class:`TableReport`, as the table
notebooks show it (ours, the paper's and the difference side by side, shaded like the
paper; the interval of each row's or method's average) and save it. Made by
:func:`rgsc.reporting.tables.grid_report` and :func:`~rgsc.reporting.tables.method_report`.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from rgsc.experiments.profiles import Experiment
from rgsc.experiments.results import HIGHER_IS_BETTER, oracle_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import (
    AVG,
    CEILING_ROWS,
    METHOD_KEYS,
    heading_columns,
    key_heading,
    pretty_label,
)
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
