"""Training seen as curves, from the run store.

* :func:`learning_curves` — training return per method and setting, mean ± 95% bootstrap
  interval over trials (episodes binned so runs line up).
* :func:`checkpoint_curves` — the test metric at training checkpoints (profiles with
  ``eval_every``), mean ± interval over trials.

Both draw seaborn's bootstrap interval, computed by :class:`PercentileCI`.
"""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.experiments.results import HIGHER_IS_BETTER, collect_curves
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import _empty, save_figure
from rgsc.reporting.labels import METHOD_NAMES, pretty_label


class PercentileCI:
    """seaborn's ``errorbar=("ci", level)`` with ``n_boot`` and ``seed``, to the bit, as the
    callable ``errorbar`` seaborn also takes: the same resamples, drawn one by one from a
    generator seeded afresh per group, as seaborn's ``bootstrap`` draws them; their means
    taken at once, where seaborn takes them in a Python loop (most of a learning-curve
    figure's time). A test holds it to seaborn's own bootstrap."""

    def __init__(self, level: float = 95, n_boot: int = 500, seed: int = 0) -> None:
        self.level, self.n_boot, self.seed = level, n_boot, seed

    def __call__(self, values) -> np.ndarray:
        a = np.asarray(values)
        rng = np.random.default_rng(self.seed)
        # One draw per resample, never one for all: numpy's generator draws small ranges
        # in 32-bit halves of its 64-bit output, and drops the unused half at a call's end.
        at = np.stack([rng.integers(0, len(a), len(a), dtype=np.intp) for _ in range(self.n_boot)])
        mean = np.nanmean if np.isnan(np.sum(a)) else np.mean
        edge = (100 - self.level) / 2
        return np.nanpercentile(mean(a[at], axis=1), (edge, 100 - edge))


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
    # one label per setting drawn, not per row (a cart-pole table has 400,000 rows)
    first = curves.drop_duplicates(keys)[keys]
    label = {tuple(r): setting_label(dict(zip(keys, r, strict=True))) for _, r in first.iterrows()}
    curves = curves.assign(drawn=[label[t] for t in zip(*(curves[k] for k in keys), strict=True)])
    kw = {"errorbar": PercentileCI(95, n_boot=500, seed=0), "marker": "o", "markersize": 3}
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
        errorbar=PercentileCI(95, n_boot=500, seed=0),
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
