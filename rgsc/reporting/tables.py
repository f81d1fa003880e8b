"""The paper's tables from the run store, beside the paper's own numbers.

* :func:`grid_report` — Tables 1, 2, 6, 7: train setting × test setting, row ``Avg``, and a
  ``ceiling`` row (the reference controllers of :mod:`rgsc.controllers`, when importable).
* :func:`method_report` — Tables 3, 4, 5: test setting × method (``oracle``: the grid's best
  row), an ``Avg`` row, and a ``ceiling`` column.

A :class:`TableReport` shows ours, the paper's and the difference (ours − paper) side by side,
shaded like the paper (darker is worse), plus a bootstrap interval over trials of each row's
(grid) or method's (comparison) average. Every number comes from the store; the paper's come
from ``data/paper``. Nothing here trains.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from rgsc.experiments.profiles import (
    Experiment,
    columns,
    experiment_specs,
    get_experiment,
    get_profile,
)
from rgsc.experiments.results import (
    HIGHER_IS_BETTER,
    bootstrap_ci,
    collect,
    grid_table,
    method_table,
    oracle_label,
    trial_scores,
)
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.paper import PAPER_TABLE_NAMES, load_paper_table

CEILING = "ceiling"
#: The pendulum ceiling over random draws of start states (:mod:`rgsc.reporting.random_ceiling`):
#: the fraction of draws a controller meets, and of draws no controller is excluded from.
CEILING_MET = "ceiling_random_met"
CEILING_OPEN = "ceiling_random_open"
CEILING_ROWS = (CEILING, CEILING_MET, CEILING_OPEN)
AVG = "Avg"
METHOD_NAMES = {
    "oracle": "Oracle",
    "fixed": "Fixed",
    "joint": "Joint",
    "per": "PER",
    "td": "TD-error-guided",
    "rgsc": "RGSC (reward-guided)",
    "rgsc_eta1": "RGSC, η = 1 (as written)",
    "rgsc_k1": "RGSC, K = 1",
    CEILING: "Ceiling",
    CEILING_MET: "Ceiling, random starts: met",
    CEILING_OPEN: "Ceiling, random starts: not excluded",
}
#: Heading order of two-variable settings, as the paper writes them: (pole, cart).
DISPLAY_KEYS = {"rgsc/CartPoleContinuous-v0": ("pole_mass", "cart_mass")}
#: A comparison's test settings as heading columns, one per variable, in the paper's order
#: (Table 4: cart mass, then pole mass); the grids keep the paper's "(pole,cart)" labels.
METHOD_KEYS = {"rgsc/CartPoleContinuous-v0": ("cart_mass", "pole_mass")}


# -- labels ------------------------------------------------------------------------------------
def parse_label(label: str) -> dict[str, float]:
    """``"cart_mass=1,pole_mass=0.1"`` -> ``{"cart_mass": 1.0, "pole_mass": 0.1}``."""
    out = {}
    for part in str(label).split(","):
        k, sep, v = part.partition("=")
        if not sep:
            raise ValueError(f"not a setting label: {label!r}")
        out[k] = float(v)
    return out


def pretty_label(label: str, env_id: str) -> str:
    """The paper's heading for one of our labels: ``4``, ``(0.1,1)``; other labels unchanged."""
    try:
        s = parse_label(label)
    except ValueError:
        return METHOD_NAMES.get(label, label)
    if len(s) == 1:
        return f"{next(iter(s.values())):g}"
    keys = DISPLAY_KEYS.get(env_id, tuple(sorted(s)))
    return "(" + ",".join(f"{s[k]:g}" for k in keys) + ")"


def key_heading(env_id: str, keys: list[str]) -> str:
    """``mass``, or ``(pole, cart)`` for cart-pole (the paper's order)."""
    keys = list(DISPLAY_KEYS.get(env_id, sorted(keys)))
    if len(keys) == 1:
        return keys[0]
    return "(" + ", ".join(k.removesuffix("_mass") for k in keys) + ")"


def heading_columns(labels: pd.Index, keys: tuple[str, ...]) -> pd.MultiIndex:
    """One heading column per variable (``test cart``, ``test pole``) from setting labels;
    other labels (``Avg``) go in the first column, the others left blank."""
    rows = []
    for label in labels:
        try:
            s = parse_label(label)
        except ValueError:
            rows.append((label, *[""] * (len(keys) - 1)))
            continue
        rows.append(tuple(f"{s[k]:g}" for k in keys))
    names = [f"test {k.removesuffix('_mass')}" for k in keys]
    return pd.MultiIndex.from_tuples(rows, names=names)


def _labels(settings: list[dict[str, float]]) -> list[str]:
    return [setting_label(s) for s in settings]


# -- the ceiling -------------------------------------------------------------------------------
def _ceiling_function():
    """``ceiling_rows`` from :mod:`rgsc.controllers` (or its ``ceiling`` module), or the reason
    it is not available."""
    try:
        import rgsc.controllers as controllers
    except ImportError as e:
        return None, f"ceiling not available: rgsc.controllers cannot be imported ({e})"
    fn = getattr(controllers, "ceiling_rows", None)
    if fn is None:
        try:
            from rgsc.controllers.ceiling import ceiling_rows as fn
        except ImportError as e:
            return None, f"ceiling not available: no rgsc.controllers.ceiling_rows ({e})"
    return fn, ""


@lru_cache(maxsize=32)
def _ceiling_cached(env_id: str, tests: tuple, n_episodes: int) -> tuple[tuple[str, str, float]]:
    fn, _ = _ceiling_function()
    rows = fn(env_id, [dict(t) for t in tests], n_episodes=n_episodes)
    return tuple((setting_label(r["test"]), str(r["metric"]), float(r["value"])) for r in rows)


def ceiling_values(exp: Experiment, profile: str) -> tuple[pd.Series | None, str]:
    """The reference controller's metric per test setting (and ``Avg``), or None and why not.

    Evaluated with the profile's test protocol (same test settings and episode count).
    """
    fn, why = _ceiling_function()
    if fn is None:
        return None, why
    n = get_profile(profile).eval_episodes[exp.env_id]
    tests = tuple(tuple(sorted(s.items())) for s in exp.test_settings)
    rows = _ceiling_cached(exp.env_id, tests, n)
    values = {label: v for label, metric, v in rows if metric == exp.metric}
    s = pd.Series(values, dtype=float).reindex(_labels(exp.test_settings))
    s[AVG] = s.mean()
    return s, f"ceiling: rgsc.controllers reference controller, {n} episodes per test setting"


def random_ceiling_values(exp: Experiment, ctx: ReportContext) -> tuple[dict[str, pd.Series], str]:
    """The pendulums' random-start ceiling per test setting (and ``Avg``), by row name
    (:data:`CEILING_MET`, and on gym, which has a bound, :data:`CEILING_OPEN`), and a status
    line; nothing for other envs."""
    from rgsc.reporting import random_ceiling as rc

    engine = next((e for e, (env, _) in rc.ENGINES.items() if env == exp.env_id), None)
    if engine is None:
        return {}, ""
    df = rc.random_start_ceiling(ctx, engine)
    labels = [setting_label({"mass": m}) for m in df["mass"]]
    wanted = {CEILING_MET: "p_met"} | ({CEILING_OPEN: "p_not_excluded"} if engine == "gym" else {})
    out = {}
    for row, col in wanted.items():
        s = pd.Series(df[col].to_numpy(dtype=float), index=labels).reindex(
            _labels(exp.test_settings)
        )
        s[AVG] = s.mean()
        out[row] = s
    r = df.iloc[0]
    bound = "" if engine == "gym" else "; no bound for this engine, so nothing is excluded"
    status = (
        f"random-start ceiling: {int(r['n_starts'])} random starts per test mass, "
        f"{int(r['n_draws'])} resampled draws of {int(r['n_episodes'])}; met = the reference "
        f"controller meets the protocol, not excluded = the bound allows it{bound}"
    )
    return out, status


# -- reports -----------------------------------------------------------------------------------
@dataclass
class TableReport:
    """One of the paper's tables, ours beside the paper's."""

    name: str
    exp: Experiment
    ctx: ReportContext
    ours: pd.DataFrame
    """Our table, rgsc labels; grid: train × test (+ ``ceiling`` row); methods: test × method
    (+ ``ceiling`` column); ``Avg`` as in the paper."""
    paper: pd.DataFrame | None
    diff: pd.DataFrame | None
    """ours − paper, on the cells both have."""
    intervals: pd.DataFrame
    """Bootstrap 95% interval over trials of each row's (grid) / method's average."""
    trials: pd.DataFrame
    """Per-trial averages over test settings (what the intervals resample)."""
    runs_done: int
    runs_total: int
    ceiling_status: str
    oracle: str | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def metric(self) -> str:
        return self.exp.metric

    @property
    def caption(self) -> str:
        better = "higher" if HIGHER_IS_BETTER[self.metric] else "lower"
        return f"{self.exp.title} — {self.metric}, {better} is better; darker is worse"

    # -- summaries ---------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """Headline numbers: our vs the paper's best row / RGSC average, and cell differences."""
        d = self.diff
        cells = d.drop(columns=[AVG], errors="ignore") if self.exp.kind == "grid" else d
        cells = cells.drop(index=[AVG], errors="ignore") if cells is not None else None
        vals = cells.to_numpy(dtype=float).ravel() if cells is not None else np.array([])
        vals = vals[np.isfinite(vals)]
        out: dict[str, Any] = {
            "table": self.name,
            "metric": self.metric,
            "runs_done": self.runs_done,
            "runs_total": self.runs_total,
            "cells_compared": int(vals.size),
            "mean_abs_diff": float(np.abs(vals).mean()) if vals.size else float("nan"),
            "max_abs_diff": float(np.abs(vals).max()) if vals.size else float("nan"),
            "ceiling": self.ceiling_status.split(":")[0],
        }
        if self.exp.kind == "grid":
            avg = self.ours[AVG].drop(index=list(CEILING_ROWS), errors="ignore").dropna()
            out["ours_best"] = self.oracle
            out["ours_best_avg"] = (
                float(avg.max() if HIGHER_IS_BETTER[self.metric] else avg.min())
                if len(avg)
                else float("nan")
            )
            if self.paper is not None:
                pbest = oracle_label(self.paper, self.metric)
                out["paper_best"], out["paper_best_avg"] = pbest, float(self.paper.loc[pbest, AVG])
        else:
            for m in ("oracle", "rgsc"):
                out[f"ours_{m}_avg"] = (
                    float(self.ours.loc[AVG, m]) if m in self.ours else float("nan")
                )
                if self.paper is not None and m in self.paper:
                    out[f"paper_{m}_avg"] = float(self.paper.loc[AVG, m])
        return out

    # -- display -----------------------------------------------------------------------------
    def display_frame(self, frame: pd.DataFrame) -> pd.DataFrame:
        """``frame`` with the paper's headings (``4``, ``(0.1,1)``, method names)."""
        out = frame.copy()
        env = self.exp.env_id
        out.index = [pretty_label(i, env) for i in out.index]
        out.columns = [pretty_label(c, env) for c in out.columns]
        keys = key_heading(env, sorted(self.exp.test_settings[0]))
        if self.exp.kind == "grid":
            out.index.name = f"train \\ test {keys}"
        elif env in METHOD_KEYS:
            out.index = heading_columns(frame.index, METHOD_KEYS[env])
        else:
            out.index.name = f"test {keys}"
        return out

    def styled(self, which: str = "ours"):
        """A pandas Styler of ``ours``, ``paper`` or ``diff``, shaded like the paper."""
        frame = {"ours": self.ours, "paper": self.paper, "diff": self.diff}[which]
        if frame is None:
            return None
        return style_table(
            self.display_frame(frame),
            self.metric,
            diff=which == "diff",
            vmax=self.shared_vmax(),
        )

    def shared_vmax(self) -> float:
        """The colour scale's top, shared by ours and the paper's: 1, or the larger error."""
        if HIGHER_IS_BETTER[self.metric]:
            return 1.0
        frames = [f for f in (self.ours, self.paper) if f is not None]
        vals = np.concatenate([f.to_numpy(dtype=float).ravel() for f in frames])
        vals = vals[np.isfinite(vals)]
        return float(vals.max()) if vals.size else 1.0

    def _repr_html_(self) -> str:
        parts = [(f"ours ({self.runs_done}/{self.runs_total} runs)", self.styled("ours"))]
        if self.paper is not None:
            parts += [("paper", self.styled("paper")), ("ours − paper", self.styled("diff"))]
        head = (
            f"<h3>{html.escape(self.caption)}</h3>"
            f"<p style='color:#555'>{html.escape(self.ctx.label)}<br>"
            f"{html.escape(self.ceiling_status)}"
            + (f"<br>oracle (our best row): {html.escape(self.oracle)}" if self.oracle else "")
            + "</p>"
        )
        notes = "".join(f"<li>{html.escape(n)}</li>" for n in self.notes)
        notes = f"<ul>{notes}</ul>" if notes else ""
        ci = (
            style_intervals(self.intervals).to_html()
            if len(self.intervals)
            else ("<p>no finished runs: no intervals</p>")
        )
        return (
            head
            + notes
            + side_by_side(parts)
            + "<h4>bootstrap 95% interval over trials of the average over test settings</h4>"
            + ci
        )

    def __repr__(self) -> str:
        return f"{self.caption}\n{self.ctx.label}\n{self.display_frame(self.ours).round(2)}"

    # -- saving ------------------------------------------------------------------------------
    def save(self) -> list[Any]:
        """Write ``<name>.csv`` (ours), ``<name>_paper_diff.csv``, ``<name>_intervals.csv``,
        ``<name>_trials.csv`` (each with a ``.meta.json``) under the results folder."""
        meta = {
            "table": self.name,
            "title": self.exp.title,
            "metric": self.metric,
            "runs_done": self.runs_done,
            "runs_total": self.runs_total,
            "ceiling": self.ceiling_status,
            "oracle": self.oracle,
            "notes": self.notes,
        }
        paths = [self.ctx.save_table(self.ours, self.name, **meta)]
        diff = self.diff if self.diff is not None else self.ours.iloc[0:0]
        paths.append(self.ctx.save_table(diff, f"{self.name}_paper_diff", **meta))
        paths.append(self.ctx.save_table(self.intervals, f"{self.name}_intervals", **meta))
        paths.append(self.ctx.save_table(self.trials, f"{self.name}_trials", index=False, **meta))
        return paths


def _interval_rows(groups: dict[str, np.ndarray], seed: int = 0) -> pd.DataFrame:
    rows = []
    for name, vals in groups.items():
        mean, lo, hi = bootstrap_ci(vals, seed=seed)
        rows.append({"row": name, "mean": mean, "ci_low": lo, "ci_high": hi, "n_trials": len(vals)})
    df = pd.DataFrame(rows, columns=["row", "mean", "ci_low", "ci_high", "n_trials"])
    return df.set_index("row")


def _paper_frame(name: str) -> pd.DataFrame | None:
    return load_paper_table(name).frame if name in PAPER_TABLE_NAMES else None


def _run_counts(name: str, ctx: ReportContext) -> tuple[int, int]:
    specs = {s.hash for s in experiment_specs(name, ctx.profile)}
    return len(specs & ctx.store.done_hashes()), len(specs)


def _ceiling_notes(
    paper: pd.DataFrame | None, ceiling: pd.Series | None, kind: str, metric: str
) -> list[str]:
    """Cells where the paper reports better than our measured ceiling."""
    if paper is None or ceiling is None:
        return []
    hits = []
    for r in paper.index:
        for c in paper.columns:
            test = c if kind == "grid" else r
            if test == AVG or test not in ceiling.index:
                continue
            p, ceil = paper.loc[r, c], ceiling[test]
            if not (np.isfinite(p) and np.isfinite(ceil)):
                continue
            if (p > ceil + 1e-9) if HIGHER_IS_BETTER[metric] else (p < ceil - 1e-9):
                hits.append(f"{r}/{c}: paper {p:.2f} vs ceiling {ceil:.2f}")
    if not hits:
        return ["the paper reports nothing better than our measured ceiling"]
    what = "success above" if HIGHER_IS_BETTER[metric] else "error below"
    shown = "; ".join(hits[:12]) + (f"; … ({len(hits) - 12} more)" if len(hits) > 12 else "")
    return [f"the paper reports a {what} our measured ceiling in {len(hits)} cell(s): {shown}"]


def _tie_note(grid: pd.DataFrame, metric: str) -> list[str]:
    avg = grid[AVG].dropna()
    if avg.empty:
        return []
    best = avg.max() if HIGHER_IS_BETTER[metric] else avg.min()
    tied = list(avg.index[np.isclose(avg, best)])
    if len(tied) < 2:
        return []
    return [
        f"{len(tied)} rows tie for the best average ({', '.join(tied)}); the oracle is the "
        f"first of them"
    ]


def grid_report(name: str, ctx: ReportContext) -> TableReport:
    """Tables 1, 2, 6, 7: train × test grid, ours (+ ceiling row) beside the paper's."""
    exp = get_experiment(name)
    if exp.kind != "grid":
        raise ValueError(f"{name} is a {exp.kind} experiment, not a grid")
    df = collect(name, ctx.profile, ctx.store)
    rows, cols = _labels(exp.train_settings), [*_labels(exp.test_settings), AVG]
    ours = grid_table(df, exp) if len(df) else pd.DataFrame(index=rows, columns=cols)
    ours = ours.reindex(index=rows, columns=cols).astype(float)
    ours.index.name, ours.columns.name = "train", "test"
    done, total = _run_counts(name, ctx)
    oracle = (
        oracle_label(ours.dropna(subset=[AVG]), exp.metric) if ours[AVG].notna().any() else None
    )

    ceiling, status = ceiling_values(exp, ctx.profile)
    if ceiling is not None:
        ours.loc[CEILING] = ceiling.reindex(cols)
    randoms, random_status = random_ceiling_values(exp, ctx)
    for row, values in randoms.items():
        ours.loc[row] = values.reindex(cols)
    status = "; ".join(s for s in (status, random_status) if s)
    paper = _paper_frame(name)
    diff = None
    if paper is not None:
        order = [r for r in paper.index if r in ours.index]
        ours = ours.reindex([*order, *[r for r in ours.index if r not in order]])
        diff = ours.drop(index=list(CEILING_ROWS), errors="ignore") - paper.reindex(columns=cols)
        diff = diff.reindex(index=order, columns=cols)
    scores = trial_scores(df[df["method"] == "fixed"], exp.metric) if len(df) else None
    groups = {}
    if scores is not None:
        for r in rows:
            v = scores.loc[scores["train"] == r, "value"].to_numpy(dtype=float)
            if v.size:
                groups[r] = v
    trials = (
        scores
        if scores is not None
        else pd.DataFrame(columns=["method", "train", "trial", "value"])
    )
    notes = (
        []
        if done == total
        else [f"{total - done} of {total} runs are not finished: missing cells are blank"]
    )
    notes += _tie_note(ours.drop(index=list(CEILING_ROWS), errors="ignore"), exp.metric)
    notes += _ceiling_notes(paper, ceiling, "grid", exp.metric)
    return TableReport(
        name,
        exp,
        ctx,
        ours,
        paper,
        diff,
        _interval_rows(groups),
        trials,
        done,
        total,
        status,
        oracle,
        notes,
    )


def method_report(name: str, ctx: ReportContext) -> TableReport:
    """Tables 3, 4, 5: test setting × method (oracle from the grid), ours beside the paper's."""
    exp = get_experiment(name)
    if exp.kind != "methods":
        raise ValueError(f"{name} is a {exp.kind} experiment, not a method comparison")
    df = collect(name, ctx.profile, ctx.store)
    rows = [*_labels(exp.test_settings), AVG]
    methods = columns(exp, get_profile(ctx.profile))
    cols = ["oracle", *methods]
    ours = method_table(df, exp, df) if len(df) else pd.DataFrame(index=rows, columns=cols)
    ours = ours.reindex(index=rows, columns=cols).astype(float)
    ours.loc[AVG] = ours.drop(index=[AVG]).mean(axis=0)
    ours.index.name, ours.columns.name = "test", "method"
    done, total = _run_counts(name, ctx)

    grid_exp = get_experiment(exp.grid)
    grid_df = df[df["method"] == "fixed"] if len(df) else df
    oracle = None
    groups: dict[str, np.ndarray] = {}
    trial_frames = []
    if len(grid_df):
        grid = grid_table(grid_df, grid_exp)
        if grid[AVG].notna().any():
            oracle = oracle_label(grid.dropna(subset=[AVG]), exp.metric)
            sc = trial_scores(grid_df[grid_df["train"] == oracle], exp.metric)
            sc["method"] = "oracle"
            trial_frames.append(sc)
            groups[f"oracle ({oracle})"] = sc["value"].to_numpy(dtype=float)
    if len(df):
        for m in methods:
            sub = df[df["method"] == m]
            if len(sub):
                sc = trial_scores(sub, exp.metric)
                trial_frames.append(sc)
                groups[m] = sc["value"].to_numpy(dtype=float)
    trials = (
        pd.concat(trial_frames, ignore_index=True)
        if trial_frames
        else pd.DataFrame(columns=["method", "train", "trial", "value"])
    )

    ceiling, status = ceiling_values(exp, ctx.profile)
    if ceiling is not None:
        ours[CEILING] = ceiling.reindex(rows)
    randoms, random_status = random_ceiling_values(exp, ctx)
    for col, values in randoms.items():
        ours[col] = values.reindex(rows)
    status = "; ".join(s for s in (status, random_status) if s)
    paper = _paper_frame(name)
    diff = None
    if paper is not None:
        order = [r for r in paper.index if r in ours.index]
        ours = ours.reindex(order + [r for r in ours.index if r not in order])
        shared = [c for c in cols if c in paper.columns]
        diff = ours[shared] - paper.reindex(index=order, columns=shared)
        diff = diff.reindex(index=order)
    notes = (
        []
        if done == total
        else [f"{total - done} of {total} runs are not finished: missing cells are blank"]
    )
    if oracle:
        notes.append(f"oracle = our grid's best row by average ({oracle}, from {exp.grid})")
        notes += _tie_note(grid, exp.metric)
    notes += _ceiling_notes(paper, ceiling, "methods", exp.metric)
    return TableReport(
        name,
        exp,
        ctx,
        ours,
        paper,
        diff,
        _interval_rows(groups),
        trials,
        done,
        total,
        status,
        oracle,
        notes,
    )


def report(name: str, ctx: ReportContext) -> TableReport:
    """:func:`grid_report` or :func:`method_report`, by the experiment's kind."""
    kind = get_experiment(name).kind
    if kind == "grid":
        return grid_report(name, ctx)
    if kind == "methods":
        return method_report(name, ctx)
    raise ValueError(f"{name} is a {kind} experiment: it has no table")


def overview(ctx: ReportContext, names: tuple[str, ...] = PAPER_TABLE_NAMES) -> pd.DataFrame:
    """One row per table: runs done, our vs the paper's headline numbers, cell differences."""
    return pd.DataFrame([report(n, ctx).summary() for n in names]).set_index("table")


# -- styling -----------------------------------------------------------------------------------
def two_places(v: float) -> str:
    """``v`` to two decimals, a value that rounds to zero as ``0.00`` (never ``-0.00``)."""
    text = f"{v:.2f}"
    return text.removeprefix("-") if text == "-0.00" else text


def style_table(frame: pd.DataFrame, metric: str, *, diff: bool = False, vmax: float | None = None):
    """Shade like the paper: darker is worse. A difference table is red where ours is worse."""
    higher = HIGHER_IS_BETTER[metric]
    sty = frame.style.format(two_places, na_rep="–")
    if diff:
        vals = frame.to_numpy(dtype=float)
        m = float(np.nanmax(np.abs(vals))) if np.isfinite(vals).any() else 1.0
        m = max(m, 0.1)
        cmap = "RdBu" if higher else "RdBu_r"
        sty = sty.background_gradient(cmap=cmap, vmin=-m, vmax=m, axis=None)
    else:
        cmap = "Greys_r" if higher else "Greys"
        lo, hi = (0.0, vmax if vmax is not None else 1.0)
        sty = sty.background_gradient(
            cmap=cmap,
            vmin=lo,
            vmax=hi,
            axis=None,
            low=0.0 if not higher else 0.35,
            high=0.35 if not higher else 0.0,
        )
    sty = sty.map(lambda v: "background-color: #fafafa; color: #999" if pd.isna(v) else "")
    return sty


def style_intervals(frame: pd.DataFrame):
    return frame.style.format(
        {"mean": "{:.3f}", "ci_low": "{:.3f}", "ci_high": "{:.3f}"}, na_rep="–"
    )


def side_by_side(parts: list[tuple[str, Any]]) -> str:
    """HTML: titled Stylers (or HTML strings) next to each other, wrapping when narrow."""
    cells = []
    for title, obj in parts:
        if obj is None:
            continue
        body = obj if isinstance(obj, str) else obj.to_html()
        cells.append(f"<div><h4>{html.escape(title)}</h4>{body}</div>")
    return (
        "<div style='display:flex;flex-wrap:wrap;gap:2em;align-items:flex-start'>"
        + "".join(cells)
        + "</div>"
    )
