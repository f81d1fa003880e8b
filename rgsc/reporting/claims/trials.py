"""Where a claim's numbers come from: the :class:`Trials` protocol (per group of an
experiment, a trials × test-settings frame), :class:`StoreTrials`, which reads it off the run
store, and an experiment's finished runs."""

from __future__ import annotations

from typing import Protocol

import pandas as pd

from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.profiles import get_experiment
from rgsc.experiments.results import collect
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext


class Trials(Protocol):
    """Per group of an experiment, a frame of trials (rows) × test settings (columns)."""

    def grid(self, name: str) -> dict[str, pd.DataFrame]: ...

    def methods(self, name: str) -> dict[str, pd.DataFrame]: ...


class StoreTrials:
    """The finished runs of ``ctx``'s store, each experiment read once."""

    def __init__(self, ctx: ReportContext):
        self.ctx = ctx
        self._memo: dict[str, pd.DataFrame] = {}
        self._pivots: dict[tuple, dict[str, pd.DataFrame]] = {}

    def _rows(self, name: str) -> pd.DataFrame:
        if name not in self._memo:
            self._memo[name] = collect(name, self.ctx.profile, self.ctx.store)
        return self._memo[name]

    def _groups(self, name: str, by: str, keep: tuple[str, ...]) -> dict[str, pd.DataFrame]:
        """Each group's trials × tests frame, pivoted once per experiment and grouping (a
        table's claims ask for the same groups a few dozen times); a copy for each caller."""
        key = (name, by, keep)
        if key not in self._pivots:
            exp = get_experiment(name)
            df = self._rows(name)
            df = df[(df["metric"] == exp.metric) & df["method"].isin(keep)]
            tests = [t for t in _test_labels(name) if t in set(df["test"])]
            self._pivots[key] = {
                k: g.pivot_table(index="trial", columns="test", values="value").reindex(
                    columns=tests
                )
                for k, g in df.groupby(by, sort=False)
            }
        return {k: f.copy() for k, f in self._pivots[key].items()}

    def grid(self, name: str) -> dict[str, pd.DataFrame]:
        return self._groups(name, "train", ("fixed",))

    def methods(self, name: str) -> dict[str, pd.DataFrame]:
        return self._groups(name, "method", get_experiment(name).methods)


def _test_labels(name: str) -> list[str]:
    return [setting_label(s) for s in get_experiment(name).test_settings]


def _done_runs(name: str, ctx: ReportContext, methods: tuple[str, ...]):
    done = ctx.store.done_hashes()
    return [s for s in experiment_specs(name, ctx.profile) if s.hash in done
            and s.method in methods]  # fmt: skip
