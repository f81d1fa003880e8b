"""The budget study's figures (:mod:`rgsc.reporting.budgets` reads the study back):

* :func:`budget_figure` — ``budgets.png``: every test setting's metric against env steps;
* :func:`budget_mean_figure` — each probed setting's mean over the test settings.
"""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from rgsc.experiments.plan import budget_specs
from rgsc.experiments.profiles import EXPERIMENTS, get_profile
from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.names import setting_label
from rgsc.reporting.budgets import (
    _metric,
    _probe_of,
    _steps_per_episode,
    active_probes,
    budget_frame,
)
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import key_heading, pretty_label


def budget_figure(ctx: ReportContext, frame: pd.DataFrame | None = None) -> plt.Figure:
    """``budgets.png``: one panel per (env, probed setting), one row per test setting, the
    metric (mean over seeds) at each checkpoint, against env steps."""
    from rgsc.reporting.figures import _empty, save_figure

    frame = budget_frame(ctx) if frame is None else frame
    stem = "budgets"
    title = f"Budget study ({ctx.profile}): test metric against training env steps"
    if frame.empty:
        return _empty(ctx, stem, title, "no finished budget-study runs in the store")
    probes = [p for p in active_probes(ctx) if p.env_id in set(frame["env_id"])]
    ncol = max(len(p.settings) for p in probes)
    fig, axes = plt.subplots(
        len(probes), ncol, figsize=(6.2 * ncol, 2.6 * len(probes) + 0.8), squeeze=False
    )
    for row, probe in zip(axes, probes, strict=True):
        metric = _metric(probe.env_id)
        better = HIGHER_IS_BETTER[metric]
        exp = EXPERIMENTS[probe.grid]
        tests = [setting_label(s) for s in exp.test_settings]
        trains = [setting_label(dict(s)) for s in probe.settings]
        here = frame[
            (frame["env_id"] == probe.env_id)
            & (frame["metric"] == metric)
            & frame["train"].isin(trains)
        ]
        # One colour scale for the row, so a colour means one value in both panels.
        scale, ticks = _row_scale(here.groupby(["train", "test", "step"])["value"].mean(), better)
        for ax, train in zip(row, trains, strict=False):
            sub = here[here["train"] == train]
            if sub.empty:
                ax.axis("off")
                continue
            mat = sub.pivot_table(index="test", columns="step", values="value", aggfunc="mean")
            mat = mat.reindex([t for t in tests if t in mat.index])
            mat.index = [pretty_label(t, probe.env_id) for t in mat.index]
            mat.columns = [f"{c / 1000:g}k" for c in mat.columns]
            what = ("higher" if better else "lower") + " is better"
            what += ", log scale" if "norm" in scale else ""
            sns.heatmap(
                mat,
                ax=ax,
                cmap="viridis" if better else "viridis_r",
                **scale,
                # At most about 16 step labels (cart-pole has 64 checkpoints).
                xticklabels=max(1, int(np.ceil(mat.shape[1] / 16))),
                yticklabels=True,
                cbar_kws={"label": f"{metric} ({what};\nmean of {sub['trial'].nunique()} seeds)"},
            )
            cbar = ax.collections[0].colorbar
            if ticks is not None:
                cbar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
                cbar.ax.minorticks_off()
            if not better:  # the better end (yellow) on top, as on the success panels
                cbar.ax.invert_yaxis()
            ax.tick_params(axis="y", labelrotation=0, labelsize=8)
            ax.tick_params(axis="x", labelsize=8)
            ax.set_title(f"{probe.env_id}, trained on {train}",
                         fontsize=10)  # fmt: skip
            ax.set_xlabel("training env steps")
            keys = sorted(exp.test_settings[0])
            ax.set_ylabel(
                "test setting" + (f" {key_heading(probe.env_id, keys)}" if len(keys) > 1 else "")
            )
        for ax in row[len(probe.settings) :]:
            ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.02, 1, 1))  # room for the footer under the axis labels
    save_figure(fig, ctx, stem)
    return fig


#: Colour-bar ticks of an error's (log) scale, those inside its range.
LOG_TICKS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100)


def _row_scale(values: pd.Series, better: bool) -> tuple[dict, list[float] | None]:
    """The colour scale of one row of :func:`budget_figure` (heatmap keywords, colour-bar
    ticks or None): a success rate's 0–1; an error's from its smallest to its largest value
    over the row's panels, on a log scale (ball-push: 0.17 to 5.7, the first checkpoint's an
    order of magnitude above the rest; linear, every later checkpoint takes one colour)."""
    if better:
        return {"vmin": 0.0, "vmax": 1.0}, None
    positive = values[values > 0]
    if positive.empty:  # nothing for a log scale: linear from 0
        return {"vmin": 0.0, "vmax": float(values.max())}, None
    lo, hi = float(positive.min()), float(positive.max())
    hi = max(hi, lo * 1.01)
    ticks = [t for t in LOG_TICKS if lo <= t <= hi] or None
    return {"norm": mpl.colors.LogNorm(vmin=lo, vmax=hi)}, ticks


def _profile_budget_steps(env_id: str, ctx: ReportContext) -> float:
    """The profile's budget for ``env_id`` in env steps (episodes × measured steps each)."""
    prof = get_profile(ctx.profile)
    if env_id in prof.budget_steps:
        return float(prof.budget_steps[env_id])
    specs = [s for s in budget_specs(ctx.profile) if s.env_id == env_id]
    return prof.budget_episodes[env_id] * _steps_per_episode(specs, ctx)


def budget_mean_figure(ctx: ReportContext, frame: pd.DataFrame | None = None) -> plt.Figure:
    """``budgets_mean.png``: the metric averaged over test settings, per seed, against env
    steps; one panel per env, one colour per probed setting."""
    from rgsc.reporting.figures import _empty, save_figure

    frame = budget_frame(ctx) if frame is None else frame
    stem = "budgets_mean"
    title = f"Budget study ({ctx.profile}): mean over test settings, each seed"
    if frame.empty:
        return _empty(ctx, stem, title, "no finished budget-study runs in the store")
    envs = list(dict.fromkeys(frame["env_id"]))
    fig, axes = plt.subplots(1, len(envs), figsize=(4.4 * len(envs), 3.6), squeeze=False)
    for ax, env_id in zip(axes[0], envs, strict=True):
        metric = _metric(env_id)
        sub = frame[(frame["env_id"] == env_id) & (frame["metric"] == metric)]
        per = sub.groupby(["train", "trial", "step"], as_index=False)["value"].mean()
        order = [setting_label(dict(s)) for s in _probe_of(env_id, ctx).settings]
        per["train setting"] = [pretty_label(t, env_id) for t in per["train"]]
        per["seed"] = per["trial"].astype(str)
        sns.lineplot(
            data=per,
            x="step",
            y="value",
            hue="train setting",
            hue_order=[pretty_label(t, env_id) for t in order if t in set(per["train"])],
            style="seed",
            marker="o",
            markersize=3,
            ax=ax,
        )
        chosen = _profile_budget_steps(env_id, ctx)
        ax.axvline(chosen, color="#555", ls=":", lw=1.2, label=f"{ctx.profile} budget")
        ax.set_title(env_id, fontsize=10)
        ax.set_xlabel("training env steps")
        better = "higher" if HIGHER_IS_BETTER[metric] else "lower"
        ax.set_ylabel(f"{metric}, mean over tests ({better} is better)")
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.03, 1, 1))  # room for the footer under the axis labels
    save_figure(fig, ctx, stem)
    return fig
