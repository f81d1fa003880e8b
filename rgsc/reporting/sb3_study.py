"""The Stable-Baselines3 study's tables and figure (notebook ``10_sb3_integration``).

The runs, their sizes and their records are :mod:`rgsc.experiments.sb3_study`'s;
:func:`sb3_study` reads a profile's records into a :class:`Study`, which makes the tables
(success per test setting, bootstrap intervals) and the heatmap of the RGSC curricula.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rgsc.curriculum.loop import CurriculumResult
from rgsc.experiments.results import bootstrap_ci
from rgsc.experiments.sb3_study import (
    METHODS,
    TASKS,
    Run,
    load_record,
    result_of,
    runs_folder,
    runs_of,
    sizes,
    train_missing,
)
from rgsc.paths import ROOT
from rgsc.reporting.context import ReportContext
from rgsc.reporting.curriculum_figures import result_heatmaps


def sizes_frame(profile: str) -> pd.DataFrame:
    """The profile's sizes, one row per task."""
    rows = []
    for name, s in sizes(profile).items():
        t = TASKS[name]
        rows.append(
            {
                "task": name,
                "env": t.env_id,
                "learner": t.algo,
                "variable": t.variable,
                "train values": ", ".join(f"{v:g}" for v in t.train_values),
                **{k: v for k, v in dataclasses.asdict(s).items() if k != "algo_kwargs"},
                "algo_kwargs": dict(s.algo_kwargs),
            }
        )
    return pd.DataFrame(rows).set_index("task")


class Study:
    """The finished runs of one profile, and the tables and figure made from them."""

    def __init__(
        self,
        ctx: ReportContext,
        records: list[dict[str, Any]],
        wanted: list[Run],
        shown_from: str | None = None,
    ):
        self.records = records
        self.wanted = wanted
        self.shown_from = shown_from
        """The profile these runs are from, where it is not ``ctx``'s (nothing is saved)."""
        total = len(wanted)
        stamps = [r["finished_utc"] for r in records]
        runs = {
            "done": len(records),
            "total": total,
            "first": min(stamps, default=None),
            "last": max(stamps, default=None),
            "per_machine": dict(sorted(Counter(r["machine"] for r in records).items())),
        }
        # Outputs describe these runs, not the run store's (the label on every figure).
        self.ctx = dataclasses.replace(ctx, runs=runs)
        if shown_from:  # labelled as the profile they are from; drawn away from its outputs
            scratch = ROOT / "build" / "shown" / f"{ctx.profile}_from_{shown_from}"
            scratch.mkdir(parents=True, exist_ok=True)
            self.ctx = dataclasses.replace(
                self.ctx, profile=shown_from, results_dir=scratch, figures_dir=scratch
            )

    def __bool__(self) -> bool:
        return bool(self.records)

    def status(self) -> pd.DataFrame:
        """One row per finished run: what it trained, and its cost."""
        rows = []
        for r in self.records:
            c, h = r["config"], r["result"]
            rows.append(
                {
                    "task": c["task"]["name"],
                    "learner": c["task"]["algo"],
                    "method": c["method"],
                    "seed": c["seed"],
                    "env_steps": h["env_steps"],
                    "episodes": len(r["curve"]),
                    "bandit_steps": len(h["bandit_steps"]),
                    "train_s": round(h["timings"]["train_s"], 2),
                    "curriculum_eval_s": round(h["timings"]["curriculum_eval_s"], 2),
                }
            )
        cols = [
            "task",
            "learner",
            "method",
            "seed",
            "env_steps",
            "episodes",
            "bandit_steps",
            "train_s",
            "curriculum_eval_s",
        ]
        return pd.DataFrame(rows, columns=cols)

    def progress(self, task: str) -> tuple[int, int]:
        """(finished, wanted) runs of one task."""
        wanted = [r for r in self.wanted if r.task == task]
        return len(self._of(task)), len(wanted)

    def complete(self, task: str) -> bool:
        done, total = self.progress(task)
        return total > 0 and done == total

    def _of(self, task: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["config"]["task"]["name"] == task]

    def _not_finished(self, task: str) -> pd.DataFrame:
        """What a table shows until all of its task's runs are in: a count, not numbers."""
        done, total = self.progress(task)
        return pd.DataFrame({"runs": [f"{done} of {total} runs finished"]}, index=[task])

    def table(self, task: str, metric: str = "success") -> pd.DataFrame:
        """Test setting × method: ``metric`` averaged over trials (success: a rate), and Avg;
        until all of the task's runs are finished, how many are."""
        if not self.complete(task):
            return self._not_finished(task)
        t = TASKS[task]
        rows = []
        for r in self._of(task):
            for e in r["eval"]:
                if e["metric"] == metric:
                    rows.append(
                        {
                            "test": f"{t.variable}={e['test'][t.variable]:g}",
                            "method": r["config"]["method"],
                            "value": e["value"],
                        }
                    )
        if not rows:
            return pd.DataFrame()
        df = pd.DataFrame(rows).pivot_table(
            index="test", columns="method", values="value", aggfunc="mean", sort=False
        )
        df = df[[m for m in METHODS if m in df.columns]]
        df.loc["Avg"] = df.mean()
        df.columns.name = f"{t.algo} {metric}"
        return df

    def intervals(self, task: str, metric: str = "success") -> pd.DataFrame:
        """Per method: the mean over trials of each trial's average over test settings, with
        a percentile-bootstrap 95% interval (as the tables of rgsc's own runs give)."""
        if not self.complete(task):
            return self._not_finished(task)
        per_trial: dict[str, list[float]] = {}
        for r in self._of(task):
            vals = [e["value"] for e in r["eval"] if e["metric"] == metric]
            per_trial.setdefault(r["config"]["method"], []).append(float(np.mean(vals)))
        rows = []
        for m in [m for m in METHODS if m in per_trial]:
            mean, lo, hi = bootstrap_ci(np.asarray(per_trial[m]))
            rows.append({"method": m, "mean": mean, "ci_low": lo, "ci_high": hi,
                         "n_trials": len(per_trial[m])})  # fmt: skip
        return pd.DataFrame(rows).set_index("method")

    def save(self) -> list[Path]:
        """``sb3_runs.csv``, and per task whose runs are all finished its table and intervals
        (nothing for runs shown from another profile)."""
        if self.shown_from:
            return []
        paths = [self.ctx.save_table(self.status(), "sb3_runs", index=False)]
        for task in TASKS:
            if self.complete(task):
                paths.append(self.ctx.save_table(self.table(task), f"sb3_{task}"))
                paths.append(self.ctx.save_table(self.intervals(task), f"sb3_{task}_intervals"))
        return paths

    def results(self, task: str, method: str = "rgsc") -> list[CurriculumResult]:
        return [
            result_of(r)
            for r in self.records
            if r["config"]["task"]["name"] == task and r["config"]["method"] == method
        ]

    def heatmaps(self):
        """The RGSC curricula (π per setting × bandit step), one panel per run."""
        panels = []
        for name, task in TASKS.items():
            panels += [
                (f"{name} ({task.algo}), seed {r.seed}", r, task.settings, task.env_id)
                for r in self.results(name)
            ]
        return result_heatmaps(
            panels, self.ctx, "sb3_curricula", "SB3 learners under RGSC: curriculum probability"
        )


def sb3_study(ctx: ReportContext, train: bool = False) -> Study:
    """The profile's runs from ``<results>/sb3_runs/``; with ``train``, first train the
    missing ones (:func:`train_missing`). Reports never train: where ``paper`` has no run at
    all (its study is trained only on request), the ``quick`` profile's committed runs are
    shown instead, and it says so
    (as the table notebooks fall back to ``quick``); nothing is saved for the profile then."""
    if train:
        train_missing(ctx.profile, ctx.results_dir)
    wanted = runs_of(ctx.profile)
    folder = runs_folder(ctx.profile, ctx.results_dir)
    records = [r for r in (load_record(folder / f"{run.key}.json") for run in wanted) if r]
    missing = len(wanted) - len(records)
    if missing:
        print(
            f"{missing} of {len(wanted)} SB3 runs of profile {ctx.profile} are not in "
            f"{folder}: `rgsc run sb3 --profile {ctx.profile}` trains them"
        )
    if not records and ctx.profile == "paper":
        quick = runs_of("quick")
        qfolder = runs_folder("quick")
        shown = [r for r in (load_record(qfolder / f"{run.key}.json") for run in quick) if r]
        if shown:
            print(f"showing the quick profile's {len(shown)} committed SB3 runs instead")
            order = {r.key: i for i, r in enumerate(quick)}
            shown.sort(key=lambda r: order[r["key"]])
            return Study(ctx, shown, quick, shown_from="quick")
    order = {r.key: i for i, r in enumerate(wanted)}
    records.sort(key=lambda r: order[r["key"]])
    return Study(ctx, records, wanted)
