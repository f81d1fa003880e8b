"""The K ablation (not in the paper): RGSC with one initial state per bandit step beside the
profile's K, on the pendulum, at the same training budget.

The paper does not give Algorithm 1's K; rgsc uses 3 (``docs/decisions.md``). At an equal
budget of training episodes, K = 1 takes K times as many bandit steps, each payoff measured
from one initial state instead of K. :func:`ablation_report` gives, per K: the success rate per
test mass and its average, each with a bootstrap 95% interval over trials; the difference in
average (K = 1 minus the profile's K) with its interval; and the compute (env steps, the
curriculum's evaluation episodes included, and seconds). Until every run is finished it shows
how many are, and no numbers. The figure is :func:`rgsc.reporting.ablation_figures.ablation_figure`.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rgsc.experiments.plan import method_specs
from rgsc.experiments.profiles import get_experiment, get_profile
from rgsc.experiments.results import HIGHER_IS_BETTER, bootstrap_ci, collect
from rgsc.names import setting_label
from rgsc.reporting.claims import StoreTrials, compare_claim, curriculum_costs
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import METHOD_NAMES, pretty_label
from rgsc.reporting.table_report import TableReport
from rgsc.reporting.table_style import side_by_side, style_intervals, style_table
from rgsc.reporting.tables import method_report

NAME = "ablation_k"
INTERVAL_COLUMNS = ["mean", "ci_low", "ci_high", "n_trials"]
COMPUTE_COLUMNS = [
    "bandit_steps",
    "train_env_steps",
    "eval_env_steps",
    "env_steps",
    "train_s",
    "eval_s",
    "seconds",
    "n_trials",
]

#: Why the compute table gives env steps beside seconds.
COMPUTE_NOTE = (
    "env steps are a property of the runs; seconds also of the load on the machine that made "
    "each run, so they compare only runs made side by side"
)


def k_label(k: int) -> str:
    """A column's heading: ``K = 3``."""
    return f"K = {k}"


@dataclass
class AblationReport:
    """The K ablation of one profile: numbers per K, and how many of its runs are finished."""

    ctx: ReportContext
    table: TableReport
    """:func:`rgsc.reporting.tables.method_report` of the experiment (oracle, ceiling)."""
    ks: dict[str, int]
    """Comparison column -> its K, in increasing K."""
    per_test: pd.DataFrame
    """Index (K, test): success rate over trials and its bootstrap interval."""
    summary: pd.DataFrame
    """Index: each K's label, then the difference's: Avg and its bootstrap interval."""
    compute: pd.DataFrame
    """Index K: per trial, bandit steps, env steps (training, curriculum evaluations, both)
    and seconds (the same three)."""

    name: str = NAME

    @property
    def runs_done(self) -> int:
        return self.table.runs_done

    @property
    def runs_total(self) -> int:
        return self.table.runs_total

    @property
    def finished(self) -> bool:
        return self.runs_done == self.runs_total

    @property
    def status(self) -> str:
        """``n of N runs are finished`` and, while some are not, that numbers wait for them."""
        wait = "" if self.finished else ": numbers appear when all are"
        return f"{self.runs_done} of {self.runs_total} runs are finished{wait}"

    @property
    def title(self) -> str:
        """The experiment, the profile, the trials per K and the training budget they share."""
        prof = get_profile(self.ctx.profile)
        counts = prof.trials[self.name]
        assert isinstance(counts, dict)
        per_k = ", ".join(f"{k_label(k)}: {counts[c]} trials" for c, k in self.ks.items())
        spec = method_specs(get_experiment(self.name), prof, next(iter(self.ks)))[0]
        budget = (
            f"{spec.budget_steps} training env steps"
            if spec.budget_steps
            else f"{spec.budget_episodes} training episodes"
        )
        return f"K ablation, pendulum — profile {self.ctx.profile} ({per_k}; {budget} each)"

    @property
    def success(self) -> pd.DataFrame:
        """Test mass (and ``Avg``) × oracle, each K (increasing), ceiling columns."""
        ours = self.table.ours.rename(columns={c: k_label(k) for c, k in self.ks.items()})
        ks = [k_label(k) for k in self.ks.values()]
        rest = [c for c in ours.columns if c not in ks and c != "oracle"]
        return ours[["oracle", *ks, *rest]]

    def shown(self, frame: pd.DataFrame) -> pd.DataFrame:
        """``frame`` as the outputs show it: blank (every value NaN) until all runs finish."""
        return frame if self.finished else frame.astype(float) * np.nan

    # -- display -----------------------------------------------------------------------------
    def display_success(self) -> pd.DataFrame:
        """:attr:`success` with the paper's headings (test masses ``1`` .. ``10``)."""
        out = self.success.copy()
        out.index = [pretty_label(i, self.table.exp.env_id) for i in out.index]
        out.index.name = "test mass"
        out.columns = [METHOD_NAMES.get(c, c) for c in out.columns]
        return out

    def _repr_html_(self) -> str:
        head = (
            f"<h3>{html.escape(self.title)}</h3><p style='color:#555'>"
            f"{html.escape(self.ctx.label)}<br>{html.escape(self.status)}</p>"
        )
        if not self.finished:
            return head
        metric = self.table.metric
        parts = [
            ("success rate over trials", style_table(self.display_success(), metric)),
            ("Avg: mean and bootstrap 95% interval over trials", style_intervals(self.summary)),
        ]
        compute = self.compute.style.format("{:.1f}", na_rep="–").to_html()
        return (
            head
            + side_by_side(parts)
            + "<h4>compute per trial (training and the curriculum's evaluation episodes)</h4>"
            + compute
            + f"<p style='color:#555'>{html.escape(COMPUTE_NOTE)}</p>"
        )

    def __repr__(self) -> str:
        if not self.finished:
            return f"{self.title}\n{self.status}"
        return f"{self.title}\n{self.display_success().round(2)}\n{self.summary.round(3)}"

    # -- saving ------------------------------------------------------------------------------
    def save(self) -> list[Path]:
        """Write ``ablation_k.csv`` (success per test mass), ``_intervals``, ``_per_test`` and
        ``_compute`` (each with a ``.meta.json``) under the results folder; numbers blank
        until every run is finished."""
        meta = {
            "table": self.name,
            "title": self.title,
            "metric": self.table.metric,
            "runs_done": self.runs_done,
            "runs_total": self.runs_total,
            "status": self.status,
            "K": {k_label(k): c for c, k in self.ks.items()},
            "notes": [COMPUTE_NOTE],
        }
        frames = {
            self.name: self.success,
            f"{self.name}_intervals": self.summary,
            f"{self.name}_per_test": self.per_test,
            f"{self.name}_compute": self.compute,
        }
        return [self.ctx.save_table(self.shown(f), stem, **meta) for stem, f in frames.items()]


def ablation_report(ctx: ReportContext, name: str = NAME) -> AblationReport:
    """The K ablation on ``ctx``'s store: :class:`AblationReport`."""
    exp = get_experiment(name)
    prof = get_profile(ctx.profile)
    table = method_report(name, ctx)
    ks = {c: method_specs(exp, prof, c)[0].curriculum.K for c in exp.methods}
    ks = dict(sorted(ks.items(), key=lambda item: item[1]))
    return AblationReport(
        ctx,
        table,
        ks,
        _per_test(name, ctx, ks),
        _summary(name, ctx, table, ks),
        _compute(name, ctx, ks),
        name,
    )


def _per_test(name: str, ctx: ReportContext, ks: dict[str, int]) -> pd.DataFrame:
    """Per K and test setting: the mean metric over trials and its bootstrap interval."""
    exp = get_experiment(name)
    df = collect(name, ctx.profile, ctx.store)
    df = df[df["metric"] == exp.metric]
    rows = []
    for column, k in ks.items():
        sub = df[df["method"] == column]
        for test in (setting_label(s) for s in exp.test_settings):
            values = sub.loc[sub["test"] == test, "value"].to_numpy(dtype=float)
            mean, lo, hi = bootstrap_ci(values)
            rows.append({"K": k, "test": test, "mean": mean, "ci_low": lo, "ci_high": hi,
                         "n_trials": len(values)})  # fmt: skip
    return pd.DataFrame(rows, columns=["K", "test", *INTERVAL_COLUMNS]).set_index(["K", "test"])


def difference_label(ks: dict[str, int], name: str = NAME) -> str:
    """``(K = 1) − (K = 3)``: the experiment's second column minus its first."""
    base, other = get_experiment(name).methods
    return f"({k_label(ks[other])}) − ({k_label(ks[base])})"


def _summary(name: str, ctx: ReportContext, table: TableReport, ks: dict[str, int]):
    """Each K's average over test settings with its interval (the table's own), then the
    difference of the experiment's second column minus its first, with its interval."""
    exp = get_experiment(name)
    base, other = exp.methods
    rows = table.intervals.reindex(list(ks))[INTERVAL_COLUMNS]
    rows.index = [k_label(k) for k in ks.values()]
    # claims' difference of averages: its sign says "better", so undo it for an error metric
    diff = compare_claim("K", difference_label(ks, name), name, other, base, StoreTrials(ctx))
    sign = 1.0 if HIGHER_IS_BETTER[exp.metric] else -1.0
    lo, hi = sorted((sign * diff.ci_low, sign * diff.ci_high))
    rows.loc[difference_label(ks, name)] = [sign * diff.ours, lo, hi, diff.n_trials]
    rows.index.name = "Avg"
    return rows.astype(float)


def _compute(name: str, ctx: ReportContext, ks: dict[str, int]) -> pd.DataFrame:
    """Per K: each trial's bandit steps, env steps and seconds (training, the curriculum's
    evaluations, both), averaged over the finished trials."""
    rows = []
    for column, k in ks.items():
        c = curriculum_costs(name, ctx, column)
        rows.append(
            {
                "K": k,
                "bandit_steps": c["bandit_steps"].mean(),
                "train_env_steps": c["train_steps"].mean(),
                "eval_env_steps": c["eval_steps"].mean(),
                "env_steps": (c["train_steps"] + c["eval_steps"]).mean(),
                "train_s": c["train_s"].mean(),
                "eval_s": c["eval_s"].mean(),
                "seconds": (c["train_s"] + c["eval_s"]).mean(),
                "n_trials": len(c),
            }
        )
    return pd.DataFrame(rows, columns=["K", *COMPUTE_COLUMNS]).set_index("K").astype(float)
