"""The curricula RGSC learned, drawn from the run store as heatmaps of the probability the
curriculum gave each setting.

* :func:`curriculum_heatmaps` — Figures 1 and 6: one panel per RGSC run, the probability the
  curriculum gave each setting (rows) at each bandit step (columns).
* :func:`curriculum_means` — the mean curriculum over every RGSC run of Tables 3–5 (cart-pole:
  one panel per variable's bandit, its marginal), per percentile of training.
* :func:`result_heatmaps` — Figure 1's heatmaps for curriculum results outside the run store.

:func:`curriculum_frame` and :func:`progress_frame` give the tidy rows they draw.
"""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.experiments.runner import settings_of
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import _empty, save_figure
from rgsc.reporting.labels import pretty_label

#: :func:`curriculum_frame`'s columns.
CURRICULUM_COLUMNS = ["experiment", "run", "method", "trial", "step", "env_step", "variable",
                      "setting", "probability", "drawn"]  # fmt: skip


def curriculum_frame(names: list[str] | str, ctx: ReportContext) -> pd.DataFrame:
    """Tidy curriculum histories of the finished RGSC/TD runs of ``names``.

    One row per (run, bandit step, arm): ``experiment``, ``run`` (hash), ``trial``, ``step``,
    ``env_step`` (env steps trained when this bandit step ended, from the run's learning
    curve), ``variable`` (``joint`` for the distribution over settings, else the physics key
    of a per-variable bandit's marginal), ``setting`` (label), ``probability``, ``drawn``
    (whether this arm's setting was drawn at this step).

    Each experiment's rows are built once per report (:meth:`CachedRunStore.memo`): Figures 1
    and 6, the mean curricula and the saved table all draw on them.
    """
    names = [names] if isinstance(names, str) else list(names)
    frames = [
        ctx.store.memo(("curriculum_frame", ctx.profile, name), lambda n=name: _curricula(n, ctx))
        for name in names
    ]
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame([], columns=CURRICULUM_COLUMNS)
    return pd.concat(frames, ignore_index=True)


def _curricula(name: str, ctx: ReportContext) -> pd.DataFrame:
    done = ctx.store.done_hashes()
    runs = [
        _run_curricula(spec, ctx, name)
        for spec in experiment_specs(name, ctx.profile)
        if spec.method in ("rgsc", "td") and spec.hash in done
    ]
    if not runs:
        return pd.DataFrame([], columns=CURRICULUM_COLUMNS)
    return pd.DataFrame({c: np.concatenate([r[c] for r in runs]) for c in CURRICULUM_COLUMNS})


def _run_curricula(spec, ctx, name: str) -> dict[str, np.ndarray]:
    """One run's rows of :func:`curriculum_frame`, as columns: per bandit step, the joint
    distribution's rows, then each per-variable bandit's marginal, in the history's order."""
    hist = ctx.store.load_json(spec, "curriculum.json").get("history", [])
    settings = settings_of(spec)
    ends = ctx.store.load_curve(spec).groupby("bandit_step")["env_step"].max()
    for h in hist:
        if len(h["probabilities"]) != len(settings):
            raise ValueError(
                f"run {spec.hash}: {len(h['probabilities'])} probabilities for "
                f"{len(settings)} settings"
            )
        if int(h["step"]) not in ends.index:
            raise ValueError(
                f"run {spec.hash}: bandit step {h['step']} has no episode in its curve"
            )
    n = len(settings)
    steps = np.array([int(h["step"]) for h in hist], dtype=np.int64)
    drawn = np.array([int(h["index"]) for h in hist], dtype=np.int64)
    # Each row: (its bandit step's place in the history, its place within that step's rows),
    # sorted at the end so the rows interleave as the history reads.
    at = [np.repeat(np.arange(len(hist)), n)]
    within = [np.tile(np.arange(n), len(hist))]
    variable = [np.full(n * len(hist), "joint", dtype=object)]
    setting = [np.tile(np.array([setting_label(x) for x in settings], dtype=object), len(hist))]
    probability = [np.array([h["probabilities"] for h in hist], dtype=float).reshape(-1)]
    hit = [within[0] == np.repeat(drawn, n)]
    if len(spec.variables) > 1:
        offset = n
        for k_i, (k, values) in enumerate(spec.variables):
            labels = np.array([setting_label({k: v}) for v in values], dtype=object)
            value_of = np.array([settings[i][k] for i in range(n)], dtype=float)
            have = [j for j, h in enumerate(hist) if len(h.get("marginals") or []) > k_i]
            marg = [h["marginals"][k_i] for h in (hist[j] for j in have)]
            if any(len(m) != len(values) for m in marg):
                raise ValueError(f"run {spec.hash}: a marginal of {k} has not {len(values)} values")
            m = len(values)
            rows = np.repeat(np.array(have, dtype=np.int64), m)
            at.append(rows)
            within.append(offset + np.tile(np.arange(m), len(have)))
            variable.append(np.full(len(rows), k, dtype=object))
            setting.append(np.tile(labels, len(have)))
            probability.append(np.array(marg, dtype=float).reshape(-1))
            hit.append(np.tile(np.array(values, dtype=float), len(have)) == value_of[drawn[rows]])
            offset += m
    order = np.lexsort((np.concatenate(within), np.concatenate(at)))
    rows = np.concatenate(at)[order]
    return {
        "experiment": np.full(len(rows), name, dtype=object),
        "run": np.full(len(rows), spec.hash, dtype=object),
        "method": np.full(len(rows), column_of(spec), dtype=object),
        "trial": np.full(len(rows), spec.seed, dtype=np.int64),
        "step": steps[rows],
        "env_step": ends.reindex(steps).to_numpy(dtype=np.int64)[rows],
        "variable": np.concatenate(variable)[order],
        "setting": np.concatenate(setting)[order],
        "probability": np.concatenate(probability)[order],
        "drawn": np.concatenate(hit)[order],
    }


def _span(probabilities: pd.Series, n: int) -> float:
    """The largest distance from uniform (1/n) of any probability: the colour scale's half
    width, shared by a figure's panels."""
    return max(float((probabilities - 1.0 / n).abs().max()), 1e-3)


def _centred_cmap(name: str, vmin: float, vmax: float, centre: float) -> mpl.colors.Colormap:
    """Colormap ``name`` cut to [vmin, vmax] so that ``centre`` takes its middle colour: what
    seaborn's ``center=`` builds, made here because seaborn builds it with the deprecated
    ``Colormap.set_bad``."""
    base = mpl.colormaps[name]
    half = max(vmax - centre, centre - vmin)
    lo, hi = (np.array([vmin, vmax]) - (centre - half)) / (2 * half)
    bad = base(np.ma.masked_invalid([np.nan]))[0]
    return mpl.colors.ListedColormap(base(np.linspace(lo, hi, 256))).with_extremes(bad=bad)


#: A heatmap with more cells than this is drawn as an image inside the SVG: the vector form
#: holds one path per cell, megabytes for a curriculum of thousands of bandit steps.
RASTER_CELLS = 5000


def _heat(
    ax,
    sub: pd.DataFrame,
    order: list[str],
    env_id: str,
    cbar: bool,
    span: float,
    xlabel: str = "bandit step",
) -> None:
    """Probability per setting × ``step`` column, on a diverging scale centred on uniform
    (1/N): red is favoured, blue neglected, white the joint sampler's probability."""
    mat = sub.pivot_table(index="setting", columns="step", values="probability", aggfunc="mean")
    mat = mat.reindex([o for o in order if o in mat.index])
    mat.index = [pretty_label(i, env_id) for i in mat.index]
    uniform = 1.0 / len(mat)
    vmin, vmax = max(0.0, uniform - span), uniform + span
    sns.heatmap(
        mat,
        ax=ax,
        cmap=_centred_cmap("RdBu_r", vmin, vmax, centre=uniform),
        vmin=vmin,
        vmax=vmax,
        cbar=cbar,
        cbar_kws={"label": f"probability (white: uniform, 1/{len(mat)})"} if cbar else None,
        xticklabels="auto",
        rasterized=mat.size > RASTER_CELLS,
    )
    ax.set_xlabel(xlabel)


def curriculum_heatmaps(name: str, ctx: ReportContext) -> plt.Figure:
    """Figure 1 / 6: one heatmap per RGSC run (probability per setting × bandit step)."""
    exp = get_experiment(name)
    stem = f"{name}_curricula"
    df = curriculum_frame(name, ctx)
    df = df[df["variable"] == "joint"]
    if df.empty:
        return _empty(ctx, stem, exp.title, "no finished RGSC runs in the store")
    runs = list(dict.fromkeys(df["run"]))
    n = len(runs)
    ncol = min(n, 3)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 2.9 * nrow), squeeze=False)
    order = [setting_label(s) for s in exp.train_settings]
    span = _span(df["probability"], len(order))
    for ax, run in zip(axes.ravel(), runs, strict=False):
        sub = df[df["run"] == run]
        _heat(ax, sub, order, exp.env_id, cbar=True, span=span)
        ax.set_title(f"trial {int(sub['trial'].iloc[0])} (run {run[:8]})", fontsize=10)
        ax.set_ylabel("train mass")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(f"{exp.title}: curriculum probability per setting over bandit steps")
    fig.tight_layout()
    save_figure(fig, ctx, stem)
    return fig


def history_tidy(history_frame: pd.DataFrame, settings: list[dict[str, float]]) -> pd.DataFrame:
    """A :meth:`~rgsc.curriculum.CurriculumResult.history_frame` (one column per setting,
    named by its label) as :func:`curriculum_frame`'s tidy rows: ``step``, ``setting``,
    ``probability``."""
    cols = [setting_label(s) for s in settings]
    missing = [c for c in cols if c not in history_frame.columns]
    if missing:
        raise ValueError(
            f"the history has no column {missing[0]!r} (its columns: {list(history_frame.columns)})"
        )
    tidy = history_frame.melt(
        id_vars=["step"], value_vars=cols, var_name="setting", value_name="probability"
    )
    return tidy[["step", "setting", "probability"]]


def result_heatmaps(panels: list[tuple], ctx: ReportContext, stem: str, title: str) -> plt.Figure:
    """Figure 1's heatmaps for curriculum results outside the run store.

    ``panels``: ``(panel title, CurriculumResult, its settings, env id)`` per panel.
    """
    if not panels:
        return _empty(ctx, stem, title, "no finished RGSC runs")
    ncol = min(len(panels), 3)
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 2.9 * nrow), squeeze=False)
    tidy = [history_tidy(r.history_frame(), settings) for _, r, settings, _ in panels]
    for ax, (name, _, settings, env_id), df in zip(axes.ravel(), panels, tidy, strict=False):
        order = [setting_label(s) for s in settings]
        _heat(ax, df, order, env_id, cbar=True, span=_span(df["probability"], len(order)))
        ax.set_title(name, fontsize=10)
        ax.set_ylabel(", ".join(sorted(settings[0])))
    for ax in axes.ravel()[len(panels) :]:
        ax.axis("off")
    fig.suptitle(f"{title} per setting over bandit steps")
    fig.tight_layout()
    save_figure(fig, ctx, stem)
    return fig


#: Columns of the mean-curriculum heatmaps: training progress in percent of each run's env steps.
PROGRESS_BINS = 100
#: The comparisons whose RGSC runs the mean-curriculum figure averages, one panel (or one per
#: variable's bandit) each.
MEAN_SOURCES = ("table3", "table4", "table5")


def progress_frame(curricula: pd.DataFrame, bins: int = PROGRESS_BINS) -> pd.DataFrame:
    """:func:`curriculum_frame`'s rows on a common axis: ``step`` becomes the percentile of
    training (1–``bins``) in which the bandit step ended, by env steps of its run, and each run
    counts once per percentile (its bandit steps there averaged). Runs budgeted in env steps
    take different numbers of bandit steps (cart-pole: one per episode, and episodes lengthen
    as the pole learns to balance), so a mean per bandit step would mix early training of one
    run with late training of another, and its last columns would hold the longest runs only.
    The gym pendulum's and ball-push's runs end a bandit step at every 1% of training: there
    the percentile is the bandit step."""
    total = curricula.groupby("run")["env_step"].transform("max")
    progress = (bins * curricula["env_step"] + total - 1) // total  # ceil, in integers
    keys = ["experiment", "run", "method", "variable", "setting"]
    return (
        curricula.assign(step=progress.clip(1, bins))
        .groupby([*keys, "step"], as_index=False, sort=False)["probability"]
        .mean()
    )


def curriculum_means(
    ctx: ReportContext,
    sources: tuple[str, ...] = MEAN_SOURCES,
    stem: str = "curricula_mean",
) -> plt.Figure:
    """The mean RGSC curriculum over trials per comparison (cart-pole: per-variable marginals),
    against training progress (:func:`progress_frame`)."""
    df = progress_frame(curriculum_frame(list(sources), ctx))
    df = df[df["method"] == "rgsc"]
    panels = []
    for name in sources:
        sub = df[df["experiment"] == name]
        if sub.empty:
            continue
        variables = [v for v in dict.fromkeys(sub["variable"]) if v != "joint"] or ["joint"]
        for v in variables:
            panels.append((name, v, sub[sub["variable"] == v]))
    if not panels:
        return _empty(ctx, stem, "mean RGSC curricula", "no finished RGSC runs in the store")
    # At most two panels a row: four in one row make a strip (2386 × 439 pixels) whose ticks
    # cannot be read once a page scales it to its width.
    ncol = min(len(panels), 2)
    nrow = int(np.ceil(len(panels) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.6 * ncol, 3.2 * nrow), squeeze=False)
    for ax in axes.ravel()[len(panels) :]:
        ax.axis("off")
    for ax, (name, v, sub) in zip(axes.ravel(), panels, strict=False):
        exp = get_experiment(name)
        order = list(dict.fromkeys(sub.sort_values("setting")["setting"]))
        order.sort(key=lambda s: list(_values(s)))
        mean = sub.groupby(["setting", "step"])["probability"].mean()
        env = exp.env_id if v == "joint" else ""
        _heat(ax, sub, order, env, True, _span(mean, len(order)), "% of training (env steps)")
        _progress_ticks(ax, sorted(set(sub["step"])))
        n = sub["run"].nunique()
        what = "setting" if v == "joint" else v.replace("_", " ")
        ax.set_title(
            f"{name} ({exp.env_id.split('/')[-1]}): {what}, mean of {n} run(s)", fontsize=9
        )
        ax.set_ylabel(what)
    fig.suptitle(
        "Mean RGSC curriculum over trials (probability per setting × percentile of training)"
    )
    fig.tight_layout()
    save_figure(fig, ctx, stem)
    return fig


def _progress_ticks(ax, steps: list[int], every: int = 25) -> None:
    """Label a percentile-of-training heatmap's columns (``steps``) at 1% and every
    ``every``% (the columns present), level, rather than seaborn's crowded rotated ticks; the
    row labels level too."""
    marks = [(i + 0.5, f"{s}") for i, s in enumerate(steps) if s == 1 or s % every == 0]
    ax.set_xticks([x for x, _ in marks], [t for _, t in marks], rotation=0)
    ax.tick_params(axis="y", labelrotation=0)


def _values(label: str) -> tuple[float, ...]:
    return tuple(float(p.split("=")[1]) for p in label.split(","))
