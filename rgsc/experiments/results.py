"""From run records to the paper's tables: tidy rows, grids, the oracle, method comparisons.

Everything here reads the store and never trains. Rows are tidy: one row per (method, train
setting, test setting, trial, metric), so any table is a groupby away.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from rgsc.experiments.plan import budget_specs, experiment_specs, learner_check_specs
from rgsc.experiments.profiles import (
    EXPERIMENTS,
    Experiment,
    column_of,
    get_experiment,
    get_profile,
)
from rgsc.experiments.spec import RunSpec
from rgsc.experiments.store import RunStore
from rgsc.files import atomic_write_text
from rgsc.names import setting_label

HIGHER_IS_BETTER = {"success": True, "error": False}


def _done_specs(specs: list[RunSpec], store: RunStore) -> list[RunSpec]:
    done = store.done_hashes()
    return [s for s in specs if s.hash in done]


def collect(experiment: str, profile: str, store: RunStore | None = None) -> pd.DataFrame:
    """Tidy evaluation rows of every finished run an experiment uses."""
    store = store or RunStore()
    frames = []
    for spec in _done_specs(experiment_specs(experiment, profile), store):
        df = store.load_eval(spec)
        df["method"] = column_of(spec)  # a variant's column, e.g. rgsc_eta1
        df["hash"] = spec.hash
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=["method", "train", "test", "trial", "metric", "value", "hash"])
    return pd.concat(frames, ignore_index=True)


def collect_curves(experiment: str, profile: str, store: RunStore | None = None) -> pd.DataFrame:
    """Learning curves (one row per training episode) of every finished run, with labels."""
    store = store or RunStore()
    frames = []
    for spec in _done_specs(experiment_specs(experiment, profile), store):
        df = store.load_curve(spec)
        df["method"], df["train"], df["trial"] = column_of(spec), spec.train_label, spec.seed
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _labels(settings: list[dict[str, float]]) -> list[str]:
    return [setting_label(s) for s in settings]


def grid_table(df: pd.DataFrame, exp: Experiment) -> pd.DataFrame:
    """Train × test table of the mean metric over trials (a success rate, or a mean error)."""
    sub = df[(df["metric"] == exp.metric) & (df["method"] == "fixed")]
    table = sub.pivot_table(index="train", columns="test", values="value", aggfunc="mean")
    rows = [r for r in _labels(exp.train_settings) if r in table.index]
    cols = [c for c in _labels(exp.test_settings) if c in table.columns]
    table = table.reindex(index=rows, columns=cols)
    table["Avg"] = table.mean(axis=1)
    return table


def oracle_label(grid: pd.DataFrame, metric: str) -> str:
    """The best train setting by row average (the paper's oracle)."""
    avg = grid["Avg"]
    return str(avg.idxmax() if HIGHER_IS_BETTER[metric] else avg.idxmin())


def method_table(df: pd.DataFrame, exp: Experiment, grid_df: pd.DataFrame) -> pd.DataFrame:
    """Test setting × method table, with the oracle column taken from the grid's best row."""
    grid = grid_table(grid_df, get_experiment(exp.grid))
    cols = {}
    if len(grid):
        best = oracle_label(grid, exp.metric)
        cols["oracle"] = grid.loc[best].drop("Avg")
    sub = df[df["metric"] == exp.metric]
    for m in exp.methods:
        s = sub[sub["method"] == m].groupby("test")["value"].mean()
        if len(s):
            cols[m] = s
    table = pd.DataFrame(cols).reindex(_labels(exp.test_settings))
    table.loc["Avg"] = table.mean(axis=0)
    return table


def trial_scores(df: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per (method, train, trial): the metric averaged over test settings (for intervals)."""
    sub = df[df["metric"] == metric]
    return sub.groupby(["method", "train", "trial"], as_index=False)["value"].mean()


def bootstrap_ci(
    values: np.ndarray, *, n_boot: int = 2000, level: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """(mean, low, high): a percentile bootstrap interval of the mean over trials."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)
    means = rng.choice(v, size=(n_boot, v.size), replace=True).mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(v.mean()), float(lo), float(hi)


def status_table(profile: str, store: RunStore | None = None) -> pd.DataFrame:
    """Done / total runs per experiment, the training time spent on the done ones, and an
    estimate of the time the missing ones need; then the budget study, where the profile has
    one, and a total that counts each run once (a grid shared with its comparison, or Table
    3's runs drawn by the figures, are counted in each experiment above).

    ``hours_left`` is one worker's hours: each missing run costs the median finished run like
    it (same env, method, budget and protocol; failing that, any method on the same env and
    budget), as measured on whatever machines made those. It is blank where a missing run
    has nothing like it yet, and 0 when all are done."""
    get_profile(profile)
    store = store or RunStore()
    done = store.done_hashes()
    groups = [
        (name, exp.title, experiment_specs(name, profile)) for name, exp in EXPERIMENTS.items()
    ]
    groups.append(("budgets", "Budget study (the runs the budgets were chosen from)",
                   budget_specs(profile)))  # fmt: skip
    unique: dict[str, RunSpec] = {}
    for _, _, specs in groups:
        unique.update((s.hash, s) for s in specs)
    # Not in the total: a study of the learner, after the paper's runs (its first arm is
    # Table 7's runs, counted above).
    check = learner_check_specs(profile)
    extra = ("learner_check", "Learner check (cart-pole: rgsc's DDPG, SB3's, Gaussian noise; "
             "not in the total)", check)  # fmt: skip
    every = {**unique, **{s.hash: s for s in check}}
    seconds = {
        h: store.load_json(s, "timings.json")["total_s"] for h, s in every.items() if h in done
    }
    estimate = _cost_estimates([(every[h], t) for h, t in seconds.items()])
    rows = []
    for name, title, specs in groups:
        if not specs:  # a column this profile leaves out (quick has no η = 1 runs)
            continue
        rows.append(_status_row(name, title, specs, seconds, estimate))
    total = list(unique.values())
    rows.append(_status_row("total", "every run once", total, seconds, estimate))
    if check:
        rows.append(_status_row(*extra, seconds, estimate))
    return pd.DataFrame(rows)


def spec_kind(spec: RunSpec, *, method: bool = True) -> str:
    """A run's kind: its spec less the seed and the training setting (and, with
    ``method=False``, less the method and its curriculum). Runs of one kind run the same
    code and cost about the same: the status table estimates a missing run's hours from
    those like it, and ``benchmarks/replay_records.py`` replays one of each kind."""
    d = spec.to_json_dict()
    drop = ("seed", "variables") if method else ("seed", "variables", "method", "curriculum")
    return json.dumps({k: v for k, v in d.items() if k not in drop}, sort_keys=True)


def _cost_estimates(finished: list[tuple[RunSpec, float]]):
    """``estimate(spec)``: the median seconds of the finished runs like ``spec`` (see
    :func:`status_table`), or None where none is."""
    by: dict[tuple[bool, str], list[float]] = {}
    for spec, secs in finished:
        for method in (True, False):
            by.setdefault((method, spec_kind(spec, method=method)), []).append(secs)

    def estimate(spec: RunSpec) -> float | None:
        for method in (True, False):
            like = by.get((method, spec_kind(spec, method=method)))
            if like:
                return float(np.median(like))
        return None

    return estimate


def _status_row(name: str, title: str, specs: list[RunSpec], seconds: dict[str, float],
                estimate) -> dict[str, object]:  # fmt: skip
    secs = sum(seconds[s.hash] for s in specs if s.hash in seconds)
    left = [estimate(s) for s in specs if s.hash not in seconds]
    hours_left = np.nan if None in left else round(sum(left) / 3600, 3)
    return {"experiment": name, "done": sum(s.hash in seconds for s in specs),
            "total": len(specs), "hours": round(secs / 3600, 3), "hours_left": hours_left,
            "title": title}  # fmt: skip


def export(profile: str, out: str | Path, store: RunStore | None = None) -> list[Path]:
    """Write tidy CSVs (evaluation rows and learning curves) per experiment under ``out``."""
    get_profile(profile)
    store = store or RunStore()
    out = Path(out)
    written = []
    for name in EXPERIMENTS:
        df = collect(name, profile, store)
        p = out / f"{name}_eval.csv"
        atomic_write_text(p, df.to_csv(index=False))
        written.append(p)
        curves = collect_curves(name, profile, store)
        if len(curves):
            p = out / f"{name}_curves.csv"
            atomic_write_text(p, curves.to_csv(index=False))
            written.append(p)
    p = out / "status.json"
    atomic_write_text(p, json.dumps(status_table(profile, store).to_dict("records"), indent=1))
    written.append(p)
    return written
