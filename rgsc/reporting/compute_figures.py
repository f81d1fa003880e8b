"""The compute cost (:func:`compute_figure`): RGSC against the oracle's grid search, per task."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import _empty, save_figure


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
