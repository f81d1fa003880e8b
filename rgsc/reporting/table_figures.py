"""A table report drawn as heatmaps (:func:`table_figure`): ours | paper | ours − paper."""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import save_figure
from rgsc.reporting.labels import AVG
from rgsc.reporting.table_report import TableReport
from rgsc.reporting.table_style import two_places


def table_figure(report: TableReport, ctx: ReportContext | None = None) -> plt.Figure:
    """Ours, the paper's and ours − paper as heatmaps stacked top to bottom (darker is worse),
    saved as ``<name>_table``; stacked, each panel is as wide as one table, so its numbers
    stay readable inline."""
    ctx = ctx or report.ctx
    higher = HIGHER_IS_BETTER[report.metric]
    frames = [("ours", report.ours)]
    if report.paper is not None:
        frames += [("paper", report.paper), ("ours − paper", report.diff)]
    vmax = report.shared_vmax()
    width = max(5.0, 0.62 * report.ours.shape[1] + 2.4)
    height = max(2.6, 0.42 * report.ours.shape[0] + 1.6)
    fig, axes = plt.subplots(len(frames), 1, figsize=(width, height * len(frames)), squeeze=False)
    for ax, (title, frame) in zip(axes.ravel(), frames, strict=True):
        disp = report.display_frame(frame)
        is_diff = title.startswith("ours −")
        if is_diff:
            vals = disp.to_numpy(dtype=float)
            m = max(float(np.nanmax(np.abs(vals))) if np.isfinite(vals).any() else 1.0, 0.1)
            cmap, vmin, vm = ("RdBu" if higher else "RdBu_r"), -m, m
        elif higher:  # darker is worse: 0 is dark grey, 1 white
            cmap, vmin, vm = "Greys_r", -0.3, vmax
        else:  # 0 white, the largest error dark grey
            cmap, vmin, vm = "Greys", 0.0, 1.3 * vmax
        values = disp.astype(float)
        sns.heatmap(
            values,
            ax=ax,
            annot=values.map(two_places).to_numpy(),
            fmt="",
            cmap=cmap,
            vmin=vmin,
            vmax=vm,
            cbar=False,
            linewidths=0.5,
            linecolor="#ddd",
            annot_kws={"fontsize": 7},
        )
        ax.set_title(title)
        ax.set_ylabel(disp.index.name)
        ax.set_xlabel("")
        ax.tick_params(axis="y", labelrotation=0)
        if isinstance(disp.index, pd.MultiIndex):
            _heading_columns(ax, disp.index)
        if max(len(str(c)) for c in disp.columns) > 4:  # method names, (pole,cart) pairs
            ax.tick_params(axis="x", labelrotation=35)
            for label in ax.get_xticklabels():
                label.set_horizontalalignment("right")
        if AVG in frame.columns:
            ax.axvline(list(frame.columns).index(AVG), color="k", lw=1)
    title = textwrap.fill(report.caption, int(width * 9))
    fig.suptitle(title)
    inches = 0.3 * (title.count("\n") + 1) + 0.2  # room for the title above the panels
    fig.tight_layout(rect=(0, 0, 1, 1 - inches / fig.get_figheight()))
    save_figure(fig, ctx, f"{report.name}_table")
    return fig


def _heading_columns(ax, index: pd.MultiIndex) -> None:
    """Draw a two-level row index as two heading columns left of a heatmap, as the paper
    prints Table 4: the last level as the tick labels, the first as a column further left,
    written where its value changes, each column with its name on top."""
    ax.set_yticklabels(list(index.get_level_values(-1)), rotation=0)
    ax.set_ylabel("")
    where = ("axes fraction", "data")
    first = list(index.get_level_values(0))
    for i, value in enumerate(first):
        if i == 0 or value != first[i - 1]:
            ax.annotate(
                value,
                (0, i + 0.5),
                xycoords=where,
                xytext=(-50, 0),
                textcoords="offset points",
                ha="right",
                va="center",
                fontsize=9,
            )
    for offset, name in ((-50, index.names[0]), (-4, index.names[-1])):
        ax.annotate(
            name,
            (0, 0),
            xycoords=where,
            xytext=(offset, 2),
            textcoords="offset points",
            ha="right",
            va="bottom",
            fontsize=8,
            color="#444",
        )
