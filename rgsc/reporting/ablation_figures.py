"""The K ablation (:func:`ablation_figure`): success per test mass, one series per K."""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np

from rgsc.names import setting_label
from rgsc.reporting.ablation import AblationReport, k_label
from rgsc.reporting.figures import _empty, save_figure
from rgsc.reporting.labels import CEILING, METHOD_NAMES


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
