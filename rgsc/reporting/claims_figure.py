"""The two figures of RESULTS.md that are not the paper's: the claims at a glance, and the
physics check (the paper's cells against our reference controllers).

* :func:`claims_summary` — ``claims_summary.{png,svg}``: one row per claim, one panel per
  scoring protocol (the printed one first, the default). Each row shows our statistic with
  its 95% interval, the paper's value of the same statistic and the claim's threshold,
  coloured by the verdict. The claims' statistics have different units (a rank correlation,
  a difference of success rates, a ratio of compute), so each row has its own scale, shared
  by its panels; the numbers are printed beside it.
* :func:`physics_check` — ``physics_check.{png,svg}``: per pendulum table, the paper's cells
  against the reference controller's success at each test setting (on the protocol's own
  start states, and over random draws of as many starts).

Both are drawn from the frames the summary notebook already has (the verdicts, the physics
check) and the committed ``protocol_claims.csv``; saved by
:func:`rgsc.reporting.figures.save_figure`, so the same records give the same bytes.
"""

from __future__ import annotations

import re
import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import save_figure
from rgsc.reporting.labels import AVG, CEILING, CEILING_MET, CEILING_OPEN, pretty_label
from rgsc.reporting.table_report import TableReport
from rgsc.reporting.tables import report

#: Verdict colours (the verdict's first word; "waiting (…)" and "not re-scored" are grey).
COLOURS = {
    "supported": "#1b7837",
    "contradicted": "#c51b7d",
    "inconclusive": "#d08c00",
    "insufficient data": "#888888",
}
GREY = "#888888"
PAPER_COLOUR = "#222222"
#: The protocols of the panels, the printed one (the default) first.
PROTOCOLS = ("printed", "feasible_T", "independent_starts")
SUMMARY_STEM, PHYSICS_STEM = "claims_summary", "physics_check"


def _kind(verdict: object) -> str:
    return re.sub(r" \(.*", "", str(verdict))


def threshold_value(text: object) -> float:
    """The number a claim's threshold compares with (``ρ > 0`` → 0, ``< 0.015 (…)`` →
    0.015); NaN where it names none."""
    m = re.search(r"[<>≤≥]=?\s*(-?\d+(?:\.\d+)?)", str(text))
    return float(m.group(1)) if m else float("nan")


def summary_frame(verdicts: pd.DataFrame, protocol_claims: pd.DataFrame | None) -> pd.DataFrame:
    """One row per claim and protocol: ``ours``, ``ci_low``, ``ci_high``, ``verdict``,
    ``paper`` and ``threshold`` (a number). The printed protocol reads ``verdicts`` (the
    runs' own evaluations); the others ``protocol_claims`` (notebook 14), where a claim was
    re-scored; a claim that was not reads ``not re-scored``."""
    v = verdicts.copy()
    v.index = v.index.astype(str)
    rows = []
    wide = protocol_claims if protocol_claims is not None else pd.DataFrame()
    if len(wide) and "id" in wide.columns:
        wide = wide.set_index("id")
    wide.index = wide.index.astype(str)
    for p in PROTOCOLS:
        col = f"verdict {p}"
        if p != "printed" and (col not in v.columns or (v[col] == "not re-scored").all()):
            continue  # a protocol with no re-scored claim gets no panel
        for cid, c in v.iterrows():
            row = {"protocol": p, "id": cid, "claim": c["claim"], "paper": c["paper"],
                   "threshold": threshold_value(c["threshold"])}  # fmt: skip
            if p == "printed":
                row.update(ours=c["ours"], ci_low=c["ci_low"], ci_high=c["ci_high"],
                           verdict=str(c["verdict"]))  # fmt: skip
            elif cid in wide.index and str(c[f"verdict {p}"]) != "not re-scored":
                w = wide.loc[cid]
                row.update({k: w.get(f"{k} {p}", np.nan) for k in ("ours", "ci_low", "ci_high")})
                row["verdict"] = str(c[f"verdict {p}"])
            else:
                row.update(ours=np.nan, ci_low=np.nan, ci_high=np.nan, verdict="not re-scored")
            rows.append(row)
    return pd.DataFrame(rows)


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "–"
    return f"{x:.2f}" if abs(x) >= 0.095 or x == 0 else f"{x:.3f}"


def _row_scale(sub: pd.DataFrame) -> tuple[float, float]:
    vals = sub[["ours", "ci_low", "ci_high", "paper", "threshold"]].to_numpy(float).ravel()
    vals = vals[np.isfinite(vals)]
    if not len(vals):
        return 0.0, 1.0
    lo, hi = float(vals.min()), float(vals.max())
    if hi - lo < 1e-9:
        lo, hi = lo - 1, hi + 1
    pad = 0.08 * (hi - lo)
    return lo - pad, hi + pad


def claims_summary(
    verdicts: pd.DataFrame, ctx: ReportContext, protocol_claims: pd.DataFrame | None = None
) -> plt.Figure:
    """Draw and save ``claims_summary.{png,svg}`` (see the module docstring)."""
    frame = summary_frame(verdicts, protocol_claims)
    protocols = list(dict.fromkeys(frame["protocol"]))
    ids = list(dict.fromkeys(frame["id"]))
    n = len(ids)
    widths = [1.35 if p == "printed" else 1.0 for p in protocols]
    fig, axes = plt.subplots(
        1, len(protocols), figsize=(5.2 + 4.6 * sum(widths), 1.6 + 0.34 * n),
        sharey=True, gridspec_kw={"width_ratios": widths, "wspace": 0.04}, squeeze=False,
    )  # fmt: skip
    axes = axes[0]
    scales = {cid: _row_scale(frame[frame["id"] == cid]) for cid in ids}
    for ax, p in zip(axes, protocols, strict=True):
        sub = frame[frame["protocol"] == p].set_index("id")
        _panel(ax, sub, ids, scales, p)
    texts = frame.drop_duplicates("id").set_index("id")["claim"]
    labels = [f"{cid}  {textwrap.shorten(str(texts[cid]), 58, placeholder='…')}" for cid in ids]
    axes[0].set_yticks(range(n), labels, fontsize=9)
    axes[0].set_ylim(n - 0.4, -0.8)
    handles = [
        plt.Line2D([], [], color=c, marker="o", lw=2.5, label=k) for k, c in COLOURS.items()
    ] + [
        plt.Line2D([], [], color=PAPER_COLOUR, marker="D", mfc="white", ls="",
                   label="the paper's value"),
        plt.Line2D([], [], color="#555", marker="|", ms=12, mew=1.6, ls="", label="threshold"),
    ]  # fmt: skip
    height = fig.get_size_inches()[1]
    fig.subplots_adjust(top=1 - 1.0 / height, bottom=0.15 / height, left=0.2, right=0.99)
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=9,
               frameon=False, bbox_to_anchor=(0.6, 1 - 0.32 / height))  # fmt: skip
    fig.suptitle(
        f"Claims of the paper, profile {ctx.profile}: our statistic (95% interval over trials) "
        "beside the paper's value and the claim's threshold; each row on its own scale",
        fontsize=11, x=0.6, y=1 - 0.08 / height,
    )  # fmt: skip
    save_figure(fig, ctx, SUMMARY_STEM)
    return fig


def _panel(ax, sub: pd.DataFrame, ids: list[str], scales: dict, protocol: str) -> None:
    """One protocol's column: per row the interval, the point, the paper's value, the
    threshold on ``[0, 1]`` (the row's scale), and the numbers at the right, in ``[1.05, 2]``."""
    title = protocol + (" (default)" if protocol == "printed" else "")
    ax.set_title(title, fontsize=10, fontweight="bold" if protocol == "printed" else None)
    ax.set_xlim(-0.03, 2.0)
    ax.set_xticks([])
    for side in ("top", "right", "bottom"):
        ax.spines[side].set_visible(False)
    ax.axvspan(-0.03, 1.03, color="#f4f4f4", zorder=0)
    families = [re.match(r"\d+", cid).group(0) if re.match(r"\d+", cid) else cid for cid in ids]
    for y, cid in enumerate(ids):
        if y and families[y] != families[y - 1]:
            ax.axhline(y - 0.5, color="#cccccc", lw=0.6)
        r = sub.loc[cid]
        lo, hi = scales[cid]

        def at(x: float, lo: float = lo, hi: float = hi) -> float:
            return (x - lo) / (hi - lo)

        kind = _kind(r["verdict"])
        colour = COLOURS.get(kind, GREY)
        if kind == "not re-scored":  # the printed panel has this claim; nothing to compare
            ax.text(1.07, y, kind, va="center", fontsize=8, color=GREY, style="italic")
            continue
        if np.isfinite(r["threshold"]):
            ax.plot([at(r["threshold"])] * 2, [y - 0.32, y + 0.32], color="#555", lw=1.6)
        if np.isfinite(r["ci_low"]) and np.isfinite(r["ci_high"]):
            ax.plot([at(r["ci_low"]), at(r["ci_high"])], [y, y], color=colour, lw=2.5,
                    solid_capstyle="butt")  # fmt: skip
        if np.isfinite(r["ours"]):
            ax.plot(at(r["ours"]), y, "o", color=colour, ms=6, zorder=3)
        if np.isfinite(r["paper"]):
            ax.plot(at(r["paper"]), y, "D", color=PAPER_COLOUR, mfc="white", ms=5, zorder=4)
        if np.isfinite(r["ours"]):
            iv = (f" [{_fmt(r['ci_low'])}, {_fmt(r['ci_high'])}]"
                  if np.isfinite(r["ci_low"]) and np.isfinite(r["ci_high"]) else "")  # fmt: skip
            text = f"{_fmt(r['ours'])}{iv} · paper {_fmt(r['paper'])}"
            style = "normal"
        else:
            text = textwrap.shorten(str(r["verdict"]), 34, placeholder="…")
            if kind == "inconclusive":  # no number: the statistic is undefined on these trials
                text = "inconclusive: statistic undefined"
            style = "italic"
        ax.text(1.07, y, text, va="center", fontsize=8, color=colour if style == "normal" else GREY,
                style=style)  # fmt: skip


# -- the physics check ---------------------------------------------------------------------------
def physics_check(
    ceiling: pd.DataFrame, ctx: ReportContext, reports: dict[str, TableReport] | None = None
) -> plt.Figure:
    """Draw and save ``physics_check.{png,svg}``: one panel per table with a paper cell better
    than the reference controller (``ceiling``, :func:`rgsc.reporting.claims.ceiling_check`):
    the paper's cells per test setting (red where above the ceiling), the ceiling on the
    protocol's start states, and where measured, how often a random draw of as many starts
    lets the reference controller meet the criterion (*met*) or is not ruled out by the bound
    (*not excluded*). ``reports``: the tables' reports where the caller has them."""
    hits = ceiling[~ceiling["status"].astype(str).str.startswith("ceiling not available")]
    names = list(dict.fromkeys(hits["table"]))
    if not names:
        fig, ax = plt.subplots(figsize=(7, 1.8))
        ax.axis("off")
        ax.text(0.5, 0.5, "No cell of the paper is better than our reference controllers "
                "on the same protocol.", ha="center", va="center", fontsize=10)  # fmt: skip
        save_figure(fig, ctx, PHYSICS_STEM)
        return fig
    fig, axes = plt.subplots(1, len(names), figsize=(4.8 * len(names), 3.9), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        rep = (reports or {}).get(name) or report(name, ctx)
        _physics_panel(ax, rep, hits[hits["table"] == name])
    axes[0][0].legend(fontsize=8, loc="lower left", frameon=True)
    fig.suptitle(
        "Physics check: the paper's cells against our reference controller (which knows the "
        "true physics), same protocol", fontsize=11,
    )  # fmt: skip
    fig.tight_layout()
    save_figure(fig, ctx, PHYSICS_STEM)
    return fig


def _physics_panel(ax, rep: TableReport, hits: pd.DataFrame) -> None:
    grid = rep.exp.kind == "grid"
    ours = rep.ours if grid else rep.ours.T  # rows: train settings / methods + ceilings
    tests = [t for t in ours.columns if t != AVG]
    x = np.arange(len(tests))
    above = set(zip(hits["row"].astype(str), hits["column"].astype(str), strict=True))
    paper = rep.paper if rep.paper is not None else pd.DataFrame()
    paper = paper if grid else paper.T
    rows = [r for r in paper.index if r != AVG]
    for i, r in enumerate(rows):
        dx = (i - (len(rows) - 1) / 2) * 0.5 / max(len(rows), 1)
        for j, t in enumerate(tests):
            if t not in paper.columns or not np.isfinite(paper.loc[r, t]):
                continue
            hit = ((r, t) if grid else (t, r)) in above
            ax.plot(j + dx, paper.loc[r, t], "o", ms=4, alpha=0.85,
                    color="#c51b7d" if hit else "#7a7a7a",
                    label=None)  # fmt: skip
    styles = ((CEILING, "-", "ceiling (protocol's starts)"),
              (CEILING_MET, "--", "random starts: met"),
              (CEILING_OPEN, ":", "random starts: not excluded"))  # fmt: skip
    for row, ls, label in styles:
        if row in ours.index:
            ax.step(x, ours.loc[row, tests].to_numpy(float), where="mid", ls=ls, color="black",
                    lw=1.6, label=label)  # fmt: skip
    ax.plot([], [], "o", color="#c51b7d", ms=4, label="paper, above the ceiling")
    ax.plot([], [], "o", color="#7a7a7a", ms=4, label="paper, other cells")
    env = rep.exp.env_id
    ax.set_xticks(x, [pretty_label(t, env) for t in tests], fontsize=8)
    ax.set_xlabel("test " + ("mass" if "mass" in str(tests[0]) else "setting"), fontsize=9)
    ax.set_ylabel(rep.metric, fontsize=9)
    ax.set_ylim(-0.05, 1.05)
    title = rep.exp.title.split(":")[0] + ": " + rep.exp.title.split(":", 1)[-1].split(",")[0]
    ax.set_title(f"{title.strip()}\n{len(hits)} of the paper's cells above the ceiling",
                 fontsize=10)  # fmt: skip
    ax.grid(axis="y", color="#eeeeee")
