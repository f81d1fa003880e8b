"""Figures from the run store (seaborn), saved as PNG and SVG under ``figures/<profile>/``.

* :func:`curriculum_heatmaps` — Figures 1 and 6: one panel per RGSC run, the probability the
  curriculum gave each setting (rows) at each bandit step (columns).
* :func:`curriculum_means` — the mean curriculum over every RGSC run of Tables 3–5 (cart-pole:
  one panel per variable's bandit, its marginal), per percentile of training.
* :func:`learning_curves` — training return per method and setting, mean ± 95% bootstrap
  interval over trials (episodes binned so runs line up).
* :func:`checkpoint_curves` — the test metric at training checkpoints (profiles with
  ``eval_every``), mean ± interval over trials.
* :func:`table_figure` — a table report drawn as heatmaps: ours | paper | ours − paper.
* :func:`ablation_figure` — the K ablation: success per test mass, one series per K.

Every figure carries the context's label (profile and machine) as a footer.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from rgsc.experiments.profiles import column_of, experiment_specs, get_experiment
from rgsc.experiments.results import HIGHER_IS_BETTER, collect_curves
from rgsc.experiments.runner import settings_of
from rgsc.names import setting_label
from rgsc.reporting.ablation import AblationReport, k_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.tables import (
    AVG,
    CEILING,
    METHOD_NAMES,
    TableReport,
    pretty_label,
    two_places,
)

FORMATS = ("png", "svg")


def save_figure(fig: plt.Figure, ctx: ReportContext, stem: str) -> list[Path]:
    """Add the context's label as a footer and write ``<figures>/<stem>.{png,svg}``."""
    add_footer(fig, ctx.label)
    paths = []
    # A fixed salt for the SVG's element ids and no date: the same records give the same bytes.
    with plt.rc_context({"svg.hashsalt": "rgsc"}):
        for fmt in FORMATS:
            p = ctx.figures_dir / f"{stem}.{fmt}"
            fig.savefig(p, dpi=130, bbox_inches="tight", metadata=_metadata(fmt, ctx, stem))
            paths.append(p)
    plt.close(fig)
    return paths


#: The footer's font size (points) and its gap (inches) below the figure's other artists.
FOOTER_SIZE, FOOTER_GAP = 7, 0.04


def add_footer(fig: plt.Figure, text: str) -> plt.Text:
    """``text`` under the figure's own artists (axis labels included), right-aligned to their
    right edge and wrapped to their width. Drawn below them, it never sits on an axis label;
    wrapped, the tight bounding box that :func:`save_figure` crops to never grows sideways to
    hold it (one long line wider than the axes would leave the panels in one part of the
    picture and the rest blank)."""
    fig.draw_without_rendering()  # tick labels and layouts in place, as savefig draws them
    renderer = fig.canvas.get_renderer()
    box = fig.get_tightbbox(renderer)  # inches
    w, h = fig.get_size_inches()
    footer = fig.text(
        box.x1 / w, (box.y0 - FOOTER_GAP) / h, "", ha="right", va="top",
        fontsize=FOOTER_SIZE, color="#666",
    )  # fmt: skip

    def fits(line: str) -> bool:
        footer.set_text(line)
        return footer.get_window_extent(renderer).width <= box.width * fig.dpi

    footer.set_text(_wrap(text, fits))
    return footer


def _wrap(text: str, fits) -> str:
    """``text`` in lines that ``fits``: broken where it lists (after ``;``, before ``·``),
    else between words, a word longer than a line left whole."""
    lines: list[str] = []
    for chunk in re.split(r"(?<=;) | (?=· )", text):
        for word in chunk.split(" ") if not fits(chunk) else [chunk]:
            if lines and fits(f"{lines[-1]} {word}"):
                lines[-1] = f"{lines[-1]} {word}"
            else:
                lines.append(word)
    return "\n".join(lines)


def _metadata(fmt: str, ctx: ReportContext, stem: str) -> dict[str, str]:
    desc = f"rgsc {stem}; {ctx.label}"
    if fmt == "png":
        return {"Title": stem, "Description": desc, "Software": "rgsc"}
    return {"Title": stem, "Description": desc, "Creator": "rgsc", "Date": None}


def _empty(ctx: ReportContext, stem: str, title: str, message: str) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(6, 2.2))
    ax.axis("off")
    ax.set_title(title)
    ax.text(0.5, 0.5, message, ha="center", va="center", transform=ax.transAxes, color="#a00")
    save_figure(fig, ctx, stem)
    return fig


# -- curricula -----------------------------------------------------------------------------
def curriculum_frame(names: list[str] | str, ctx: ReportContext) -> pd.DataFrame:
    """Tidy curriculum histories of the finished RGSC/TD runs of ``names``.

    One row per (run, bandit step, arm): ``experiment``, ``run`` (hash), ``trial``, ``step``,
    ``env_step`` (env steps trained when this bandit step ended, from the run's learning
    curve), ``variable`` (``joint`` for the distribution over settings, else the physics key
    of a per-variable bandit's marginal), ``setting`` (label), ``probability``, ``drawn``
    (whether this arm's setting was drawn at this step).
    """
    names = [names] if isinstance(names, str) else list(names)
    done = ctx.store.done_hashes()
    rows = []
    for name in names:
        for spec in experiment_specs(name, ctx.profile):
            if spec.method not in ("rgsc", "td") or spec.hash not in done:
                continue
            hist = ctx.store.load_json(spec, "curriculum.json").get("history", [])
            settings = settings_of(spec)
            var_names = [k for k, _ in spec.variables]
            ends = ctx.store.load_curve(spec).groupby("bandit_step")["env_step"].max()
            for h in hist:
                probs = h["probabilities"]
                if len(probs) != len(settings):
                    raise ValueError(
                        f"run {spec.hash}: {len(probs)} probabilities for {len(settings)} settings"
                    )
                drawn = settings[int(h["index"])]
                if int(h["step"]) not in ends.index:
                    raise ValueError(
                        f"run {spec.hash}: bandit step {h['step']} has no episode in its curve"
                    )
                step = {"experiment": name, "run": spec.hash, "method": column_of(spec),
                        "trial": spec.seed, "step": int(h["step"]),
                        "env_step": int(ends[int(h["step"])])}  # fmt: skip
                for i, p in enumerate(probs):
                    label, hit = setting_label(settings[i]), i == int(h["index"])
                    rows.append(
                        dict(step, variable="joint", setting=label, probability=float(p), drawn=hit)
                    )
                marg = h.get("marginals") or []
                if len(var_names) > 1:
                    for k, m in zip(var_names, marg, strict=False):
                        values = dict(spec.variables)[k]
                        for v, p in zip(values, m, strict=True):
                            label, hit = setting_label({k: v}), drawn[k] == v
                            rows.append(
                                dict(
                                    step, variable=k, setting=label, probability=float(p), drawn=hit
                                )
                            )
    cols = [
        "experiment",
        "run",
        "method",
        "trial",
        "step",
        "env_step",
        "variable",
        "setting",
        "probability",
        "drawn",
    ]
    return pd.DataFrame(rows, columns=cols)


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


# -- learning curves -----------------------------------------------------------------------
def _binned(curves: pd.DataFrame, by: list[str], n_bins: int) -> pd.DataFrame:
    ep_max = int(curves["episode"].max())
    width = max(1, int(np.ceil(ep_max / n_bins)))
    c = curves.assign(bin=(curves["episode"] - 1) // width)
    out = c.groupby([*by, "trial", "bin"], as_index=False)["return"].mean()
    out["episode"] = (out["bin"] + 0.5) * width
    return out


def learning_curves(name: str, ctx: ReportContext, n_bins: int = 25) -> plt.Figure:
    """Training return, mean ± 95% bootstrap interval over trials.

    Grid experiments: one panel, one line per train setting. Comparisons: one panel per
    training setting drawn, one line per method (the oracle's grid runs are left out).
    """
    exp = get_experiment(name)
    stem = f"{name}_curves"
    curves = collect_curves(name, ctx.profile, ctx.store)
    if exp.kind == "methods" and len(curves):
        curves = curves[curves["method"].isin(exp.methods)]
    if curves.empty:
        return _empty(ctx, stem, exp.title, "no finished runs in the store")
    keys = sorted(exp.train_settings[0])
    curves = curves.assign(
        drawn=[setting_label({k: r[k] for k in keys}) for _, r in curves[keys].iterrows()]
    )
    kw = {"errorbar": ("ci", 95), "n_boot": 500, "seed": 0, "marker": "o", "markersize": 3}
    if exp.kind == "grid":
        data = _binned(curves, ["train"], n_bins)
        order = [setting_label(s) for s in exp.train_settings]
        data["train setting"] = [pretty_label(t, exp.env_id) for t in data["train"]]
        hue_order = [pretty_label(t, exp.env_id) for t in order if t in set(data["train"])]
        fig, ax = plt.subplots(figsize=(7.5, 4.2))
        sns.lineplot(
            data=data,
            x="episode",
            y="return",
            hue="train setting",
            hue_order=hue_order,
            palette="viridis",
            ax=ax,
            **kw,
        )
        ax.set_title(f"{exp.title}: training return")
        ax.legend(title="train setting", fontsize=7, ncol=2 if len(hue_order) > 6 else 1)
    else:
        data = _binned(curves, ["method", "drawn"], n_bins)
        data["method"] = [METHOD_NAMES.get(m, m) for m in data["method"]]
        order = [setting_label(s) for s in exp.train_settings]
        data["setting"] = pd.Categorical(
            [pretty_label(d, exp.env_id) for d in data["drawn"]],
            [pretty_label(o, exp.env_id) for o in order],
        )
        col_wrap = min(4, data["setting"].nunique())
        g = sns.relplot(
            data=data,
            x="episode",
            y="return",
            hue="method",
            col="setting",
            col_wrap=col_wrap,
            kind="line",
            height=2.4,
            aspect=1.35,
            facet_kws={"sharey": False},
            **kw,
        )
        g.set_titles("setting {col_name}")
        g.figure.suptitle(f"{exp.title}: training return per setting drawn", y=1.02)
        fig = g.figure
    save_figure(fig, ctx, stem)
    return fig


def checkpoint_frame(name: str, ctx: ReportContext) -> pd.DataFrame:
    """Tidy checkpoint evaluations (``checkpoints.csv``) of the finished runs of ``name``."""
    done = ctx.store.done_hashes()
    frames = []
    for spec in experiment_specs(name, ctx.profile):
        if spec.hash in done and ctx.store.has(spec, "checkpoints.csv"):
            ck = ctx.store.load_csv(spec, "checkpoints.csv")
            frames.append(ck.assign(method=column_of(spec)))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def checkpoint_curves(name: str, ctx: ReportContext) -> plt.Figure | None:
    """The table's metric (averaged over test settings) at training checkpoints, per train
    setting / method, mean ± 95% interval over trials. None (nothing saved) when the profile
    records no checkpoints."""
    exp = get_experiment(name)
    ck = checkpoint_frame(name, ctx)
    if ck.empty:
        print(f"{name}: no checkpoint evaluations in profile {ctx.profile!r} (eval_every = 0)")
        return None
    ck = ck[ck["metric"] == exp.metric]
    if exp.kind == "methods":
        ck = ck[ck["method"].isin(exp.methods)]
    per_run = ck.groupby(["method", "train", "trial", "episode"], as_index=False)["value"].mean()
    hue = "train" if exp.kind == "grid" else "method"
    # The experiment's own order (train settings by value, methods as the paper lists them),
    # not seaborn's: it would sort the labels as strings (10 before 2).
    levels = [setting_label(t) for t in exp.train_settings] if hue == "train" else exp.methods
    present = set(per_run[hue])
    hue_order = [pretty_label(v, exp.env_id) for v in levels if v in present]
    per_run[hue] = [pretty_label(v, exp.env_id) for v in per_run[hue]]
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    sns.lineplot(
        data=per_run,
        x="episode",
        y="value",
        hue=hue,
        hue_order=hue_order,
        ax=ax,
        errorbar=("ci", 95),
        n_boot=500,
        seed=0,
        palette="viridis" if hue == "train" else None,
        marker="o",
        markersize=3,
    )
    better = "higher" if HIGHER_IS_BETTER[exp.metric] else "lower"
    ax.set_ylabel(f"{exp.metric}, mean over tests ({better} is better)")
    ax.set_title(textwrap.fill(f"{exp.title}: test {exp.metric} during training", 70))
    fig.tight_layout()
    save_figure(fig, ctx, f"{name}_checkpoints")
    return fig


# -- tables as pictures --------------------------------------------------------------------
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


def compute_figure(compute: pd.DataFrame, ctx: ReportContext, stem: str = "compute") -> plt.Figure:
    """RGSC (one policy and its curriculum) against the oracle's grid (∏N policies), per task:
    env steps, and seconds where one machine ran both (``seconds_on``)."""
    # A store without a finished grid and RGSC pair (a sweep under way) has no such columns.
    if compute.empty or compute.get("oracle_env_steps", pd.Series(dtype=float)).isna().all():
        return _empty(ctx, stem, "compute cost", "no finished runs in the store")
    df = compute.reset_index()
    df["rgsc_steps"] = df["rgsc_env_steps"] + df["rgsc_eval_env_steps"]
    for col in ("oracle_train_s", "rgsc_s"):
        if col not in df:
            df[col] = np.nan
    names = {"oracle": "oracle grid (∏N policies)", "rgsc": "RGSC (1 policy + curriculum)"}
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    panels = (
        ("env steps per trial", {"oracle_env_steps": "oracle", "rgsc_steps": "rgsc"}),
        ("seconds per trial, on one machine", {"oracle_train_s": "oracle", "rgsc_s": "rgsc"}),
    )
    for ax, (label, cols) in zip(axes, panels, strict=True):
        data = df.melt(id_vars=["task"], value_vars=list(cols), var_name="what", value_name="v")
        data["what"] = data["what"].map(lambda c, cols=cols: names[cols[c]])
        sns.barplot(data=data, x="task", y="v", hue="what", hue_order=list(names.values()), ax=ax)
        ax.set_ylabel(label)
        ax.set_xlabel("")
    for ax in axes:
        ax.set_ylim(bottom=0)
        for i, row in df.iterrows():
            why = ("runs not finished" if pd.isna(row["oracle_env_steps"]) else
                   "not compared:\nthe grid and RGSC\nran on different\nmachines"
                   if ax is axes[1] and pd.isna(row["oracle_train_s"]) else "")  # fmt: skip
            ax.text(i, 0.5, why, ha="center", va="center", fontsize=8, color="#a00",
                    transform=ax.get_xaxis_transform())  # fmt: skip
    # One legend for both panels, between the title and the axes: inside one, it would
    # cover a bar (the oracle's cart-pole steps reach the top of theirs).
    handles, labels = axes[0].get_legend_handles_labels()
    for ax in axes:
        ax.get_legend().remove()
    fig.suptitle("Compute: RGSC vs the oracle's grid search")
    fig.legend(handles, labels, loc="upper center", ncol=2, frameon=False,
               bbox_to_anchor=(0.5, 0.93))  # fmt: skip
    fig.tight_layout(rect=(0, 0, 1, 0.88))
    save_figure(fig, ctx, stem)
    return fig


def ablation_figure(report: AblationReport) -> plt.Figure:
    """The K ablation (``<figures>/ablation_k``): success rate per test mass, one series per
    K (increasing) with its bootstrap 95% interval over trials, and the reference
    controller's ceiling; until every run is finished, only how many are."""
    ctx, stem = report.ctx, report.name
    if not report.finished:
        return _empty(ctx, stem, report.title, report.status)
    exp = report.table.exp
    tests = [setting_label(s) for s in exp.test_settings]
    masses = np.array([s["mass"] for s in exp.test_settings], dtype=float)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    # Side by side, so that the interval bars of equal values do not hide each other.
    offsets = np.linspace(-0.12, 0.12, len(report.ks))
    handles = []  # in drawing order: matplotlib's own puts plain lines before error bars
    for k, dx in zip(report.ks.values(), offsets, strict=True):
        pt = report.per_test.loc[k].reindex(tests)
        avg = report.summary.loc[k_label(k)]
        err = np.vstack([pt["mean"] - pt["ci_low"], pt["ci_high"] - pt["mean"]])
        label = (f"{k_label(k)} ({int(avg['n_trials'])} trials): Avg {avg['mean']:.2f} "
                 f"[{avg['ci_low']:.2f}, {avg['ci_high']:.2f}]")  # fmt: skip
        handles.append(
            ax.errorbar(masses + dx, pt["mean"], yerr=err, marker="o", capsize=3, label=label)
        )
    if CEILING in report.success:
        ceiling = report.success[CEILING].reindex(tests)
        ceiling_label = METHOD_NAMES[CEILING]
        handles += ax.plot(masses, ceiling, color="#888", ls="--", lw=1, label=ceiling_label)
    ax.set_xticks(masses, [f"{m:g}" for m in masses])
    ax.set_xlabel("test mass")
    ax.set_ylabel(f"{exp.metric} rate over trials")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(handles=handles, title="initial states per bandit step", fontsize=8,
              loc="upper right")  # fmt: skip
    ax.set_title(textwrap.fill(report.title, 75), fontsize=10)
    fig.tight_layout()
    save_figure(fig, ctx, stem)
    return fig
