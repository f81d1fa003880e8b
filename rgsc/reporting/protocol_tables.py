"""The pendulum tables (1, 6 and 3) re-scored under the declared protocols (:mod:`rgsc.protocols`),
from the saved actors, without training.

* :func:`rescore`: every saved actor of the tables' runs, scored under every protocol and at
  every T of :data:`rgsc.protocols.T_GRID` (shared starts), plus the reference controllers
  (the ceilings) under the same protocols. Batched: the shared-start episodes of many actors
  step as one batch of one long rollout (T = max of the grid; its first T steps are the
  T-step episode), and each actor's independent-start draws as one batch. The result is kept
  as ``<results>/protocol_scores.csv.gz`` (one row per run, protocol, T and test mass); a
  rebuild that finds it with the same declaration and runs reuses it, so the same records
  give the same bytes, and its measured cost (``protocol_cost.csv``) is that of the scoring
  that made it.
* The printed protocol is checked against each run's committed ``eval.csv``
  (``protocol_printed_check.csv``): it must reproduce them exactly.
* :func:`protocol_tables`: each protocol's Table 1, 6 and 3 beside the printed one, each
  with the ceiling under that protocol; under ``independent_starts`` also the mean and spread
  of the per-row / per-method means across draws.
* :func:`method_comparisons`: Table 3's methods against each other with
  :func:`rgsc.protocols.compare`, on the test settings where the protocol's ceiling is above
  0, and the cross-fitted oracle beside the in-sample one.
* :func:`protocol_T_figure`: success against the test-episode length T.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from typing import Any

import numpy as np
import pandas as pd

from rgsc import protocols as pr
from rgsc.agents.policy import has_policy, torch_threads
from rgsc.evaluation import max_deviation_deg, pendulum_angle
from rgsc.experiments.profiles import column_of, experiment_specs, get_experiment
from rgsc.experiments.results import collect
from rgsc.experiments.spec import RunSpec
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.rollout import StackedPolicy, rollout

#: The tables re-scored: Table 1 (gym grid), Table 6 (pymunk grid), Table 3 (gym methods).
TABLES = ("table1", "table6", "table3")
GRID_TABLES = ("table1", "table6")
METHOD_TABLE = "table3"
#: The protocols shown (the printed one first, the default).
SHOWN = ("printed", "feasible_T", "independent_starts", "per_episode")
#: The protocols the claims are judged under (``per_episode`` changes the criterion).
CLAIM_PROTOCOLS = ("printed", "feasible_T", "independent_starts")
SCORES_STEM, COST_STEM, CHECK_STEM = "protocol_scores", "protocol_cost", "protocol_printed_check"
SCORE_COLUMNS = [
    "env_id",
    "run",
    "seed",
    "protocol",
    "T",
    "test_mass",
    "score",
    "mean_max_dev_deg",
    "draws",
]
CEILING_RUN = "ceiling"
#: Rows per batched rollout (memory: a 1,000-step gym batch of 6,000 rows is ~70 MB of states).
MAX_ROWS = 6000
AVG = "Avg"


# ------------------------------------------------------------------------------ declaration
def declaration() -> dict[str, Any]:
    """What the scores depend on besides the actors: the protocols and the T grid."""
    return {
        "protocols": {n: asdict(p) for n, p in pr.PROTOCOLS.items()},
        "T_grid": list(pr.T_GRID),
        "feasible_T": pr.FEASIBLE_T,
    }


def fingerprint() -> str:
    text = json.dumps(declaration(), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def table_specs(ctx: ReportContext, name: str) -> list[RunSpec]:
    """The finished runs of ``name`` in the context's store."""
    done = ctx.store.done_hashes()
    return [s for s in experiment_specs(name, ctx.profile) if s.hash in done]


def runs_to_score(ctx: ReportContext, names: Sequence[str] = TABLES) -> list[RunSpec]:
    """The finished runs of ``names`` with a saved actor, each once, by (env, hash)."""
    out: dict[str, RunSpec] = {}
    for n in names:
        for s in table_specs(ctx, n):
            if has_policy(ctx.store.run_dir(s)):
                out[s.hash] = s
    return sorted(out.values(), key=lambda s: (s.env_id, s.hash))


def _masses(spec: RunSpec) -> list[float]:
    return [float(dict(t)["mass"]) for t in spec.eval.test_settings]


# ------------------------------------------------------------------------------ batching
def _chunks(items: list, rows_each: int, max_rows: int = MAX_ROWS) -> list[list]:
    k = max(1, max_rows // max(1, rows_each))
    return [items[i : i + k] for i in range(0, len(items), k)]


def _window_maxima(
    policies: Sequence[Any], env_id: str, masses: Sequence[float], seeds: Sequence[int], steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per policy ``(n_masses, n_seeds)`` for the whole T grid, from one rollout of ``steps``:
    ``(n_policies, len(T_GRID) or 1, n_masses, n_seeds)`` window maxima and the episodes run."""
    n = len(masses) * len(seeds)
    physics = [{"mass": float(m)} for m in masses for _ in seeds] * len(policies)
    all_seeds = list(seeds) * len(masses) * len(policies)
    ro = rollout(
        StackedPolicy(policies, [n] * len(policies)), env_id, physics, all_seeds, time_limit=steps
    )
    angles = pendulum_angle(ro.obs[:, 1:], pr.ENGINE_OF[env_id])
    grid = [T for T in pr.T_GRID if T <= steps] if steps == max(pr.T_GRID) else [steps]
    out = np.stack([max_deviation_deg(angles[:, :T], pr.WINDOW) for T in grid])
    return out.reshape(len(grid), len(policies), len(masses), len(seeds)).swapaxes(0, 1), grid


# ------------------------------------------------------------------------------ scoring
def _shared_rows(env_id: str, run: str, seed: int, masses, dev_by_T, grid) -> list[list]:
    """Rows of the shared-start protocols (printed, feasible_T, per_episode, the T grid) from
    one trial's window maxima ``(len(grid), n_masses, 6)``."""
    rows = []
    feasible = pr.PROTOCOLS["feasible_T"].steps(env_id)
    for ti, T in enumerate(grid):
        dev = dev_by_T[ti]
        named = [("T_grid", pr.PROTOCOLS["printed"])]
        if T == pr.PROTOCOLS["printed"].steps(env_id):
            named += [
                ("printed", pr.PROTOCOLS["printed"]),
                ("per_episode", pr.PROTOCOLS["per_episode"]),
            ]
        if T == feasible:
            named += [("feasible_T", pr.PROTOCOLS["feasible_T"])]
        for name, p in named:
            mean, sc = pr.read_scores(p, dev)
            for i, m in enumerate(masses):
                rows.append([env_id, run, seed, name, T, m, float(sc[i]), float(mean[i, 0]), ""])
    return rows


def independent(env_id: str, draws: int | None = None) -> pr.Protocol:
    """``independent_starts`` as run on ``env_id``; ``draws``: only its first ``draws`` draws
    (a partial run, on the same seeds), None: all it declares."""
    p = pr.PROTOCOLS["independent_starts"].on(env_id)
    if draws is None or draws >= p.n_draws:
        return p
    return replace(p, n_draws=int(draws), draw_block=p.draw_block or p.n_draws)


def _independent_rows(env_id: str, run: str, seed: int, masses, dev, p: pr.Protocol) -> list[list]:
    """Rows of ``independent_starts`` from one trial's maxima ``(n_masses, n_draws * 6)``."""
    mean, sc = pr.read_scores(p, dev)
    rows = []
    for i, m in enumerate(masses):
        bits = "".join("1" if v < p.threshold_deg else "0" for v in mean[i])
        rows.append(
            [
                env_id,
                run,
                seed,
                p.name,
                p.steps(env_id),
                m,
                float(sc[i]),
                float(mean[i].mean()),
                bits,
            ]
        )
    return rows


def _score_shared(ctx: ReportContext, specs: list[RunSpec], cost: list[dict]) -> list[list]:
    """The shared-start protocols (printed, feasible_T, per_episode, the T grid) for the
    saved actors of ``specs`` (one env): many actors in one batch of one long rollout."""
    from rgsc.agents import load_policy

    if not specs:
        return []
    env_id, masses = specs[0].env_id, _check_masses(specs)
    rows: list[list] = []
    longest = max(pr.T_GRID)
    printed = pr.PROTOCOLS["printed"]
    n_shared = len(masses) * printed.n_episodes
    t0 = time.perf_counter()
    for chunk in _chunks(specs, n_shared):
        pols = [load_policy(ctx.store.run_dir(s)) for s in chunk]
        dev, grid = _window_maxima(pols, env_id, masses, printed.seeds(), longest)
        for s, d in zip(chunk, dev, strict=True):
            rows += _shared_rows(env_id, s.hash, s.seed, masses, d, grid)
    cost.append(
        _cost(env_id, "shared starts, T grid", len(specs), len(specs) * n_shared, longest, t0)
    )
    return rows


def _score_independent(
    ctx: ReportContext, specs: list[RunSpec], cost: list[dict], draws: int | None
) -> list[list]:
    """``independent_starts`` (its first ``draws`` draws where given) for ``specs``' actors."""
    from rgsc.agents import load_policy

    if not specs:
        return []
    env_id, masses = specs[0].env_id, _check_masses(specs)
    ind = independent(env_id, draws)
    n_ind = len(masses) * ind.n_draws * ind.n_episodes
    rows: list[list] = []
    t0 = time.perf_counter()
    for s in specs:  # one actor's draws are already a large batch
        pol = load_policy(ctx.store.run_dir(s))
        dev = pr.window_deviations(pol, env_id, masses, ind.seeds(s.seed), ind.steps(env_id))
        rows += _independent_rows(env_id, s.hash, s.seed, masses, dev, ind)
    part = f"independent starts ({ind.n_draws} draws)"
    cost.append(_cost(env_id, part, len(specs), len(specs) * n_ind, ind.steps(env_id), t0))
    return rows


def _check_masses(specs: list[RunSpec]) -> list[float]:
    masses = _masses(specs[0])
    if any(_masses(s) != masses for s in specs):
        raise ValueError(f"{specs[0].env_id}: the runs' test masses differ")
    return masses


def _ceiling_shared(env_id: str, masses: list[float], cost: list[dict]) -> list[list]:
    """The reference controllers (one per test mass) under the shared-start protocols."""
    from rgsc.controllers import make_controller

    rows: list[list] = []
    printed = pr.PROTOCOLS["printed"]
    t0 = time.perf_counter()
    for m in masses:
        ctl = make_controller(env_id, {"mass": m})
        dev, grid = _window_maxima([ctl], env_id, [m], printed.seeds(), max(pr.T_GRID))
        rows += _shared_rows(env_id, CEILING_RUN, -1, [m], dev[0], grid)
    cost.append(
        _cost(
            env_id,
            "ceiling, shared starts, T grid",
            len(masses),
            len(masses) * printed.n_episodes,
            max(pr.T_GRID),
            t0,
        )
    )
    return rows


def _ceiling_independent(
    env_id: str, masses: list[float], seeds: list[int], cost: list[dict], draws: int | None
) -> list[list]:
    """The reference controllers under independent starts, for each trial seed."""
    from rgsc.controllers import make_controller

    ind = independent(env_id, draws)
    rows: list[list] = []
    t0 = time.perf_counter()
    for m in masses:
        ctl = make_controller(env_id, {"mass": m})
        for k in seeds:
            dev = pr.window_deviations(ctl, env_id, [m], ind.seeds(k), ind.steps(env_id))
            rows += _independent_rows(env_id, CEILING_RUN, k, [m], dev, ind)
    n = len(masses) * len(seeds) * ind.n_draws * ind.n_episodes
    part = f"ceiling, independent starts ({ind.n_draws} draws)"
    cost.append(_cost(env_id, part, len(masses), n, ind.steps(env_id), t0))
    return rows


def _without_independent_cost(cost: pd.DataFrame, env_id: str) -> pd.DataFrame:
    """``cost`` without ``env_id``'s rows of independent starts (actors' and ceiling's)."""
    if not len(cost):
        return cost
    old = cost["env_id"].eq(env_id) & cost["part"].str.contains("independent starts (", regex=False)
    return cost[~old].reset_index(drop=True)


def _cost(env_id: str, part: str, policies: int, episodes: int, steps: int, t0: float) -> dict:
    return {
        "env_id": env_id,
        "part": part,
        "policies": policies,
        "episodes": episodes,
        "steps_per_episode": steps,
        "seconds": round(time.perf_counter() - t0, 1),
    }


def _sorted(frame: pd.DataFrame) -> pd.DataFrame:
    keys = ["env_id", "run", "seed", "protocol", "T", "test_mass"]
    return frame.sort_values(keys, kind="mergesort").reset_index(drop=True)


def _load_cached(ctx: ReportContext) -> tuple[pd.DataFrame | None, pd.DataFrame | None]:
    path = ctx.result_path(f"{SCORES_STEM}.csv.gz")
    meta_path = ctx.result_path(f"{SCORES_STEM}.meta.json")
    if not (path.is_file() and meta_path.is_file()):
        return None, None
    meta = json.loads(meta_path.read_text())
    if meta.get("declaration") != fingerprint():
        return None, None
    frame = pd.read_csv(path, keep_default_na=False, dtype={"draws": str})
    cost_path = ctx.result_path(f"{COST_STEM}.csv")
    cost = pd.read_csv(cost_path) if cost_path.is_file() else None
    return frame, cost


def rescore(
    ctx: ReportContext,
    names: Sequence[str] = TABLES,
    *,
    independent_draws: dict[str, int | None] | None = None,
    recompute: bool = False,
    save: bool = True,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The scores of every saved actor of ``names`` and of the ceilings, under every protocol
    (:data:`SCORE_COLUMNS`), and the measured cost per engine and part.

    ``independent_draws``: env_id -> how many of ``independent_starts``' draws to run there
    (None: all it declares; 0: none; missing env: all). Reuses
    ``<results>/protocol_scores.csv.gz`` where it was made under the same declaration
    (:func:`fingerprint`), scoring only what it lacks, and writes it and
    ``protocol_cost.csv`` back after each engine and part (so an interrupted scoring keeps
    what it did).
    """

    draws_of = dict(independent_draws or {})
    cached, cached_cost = (None, None) if recompute else _load_cached(ctx)
    frame = cached if cached is not None else pd.DataFrame(columns=SCORE_COLUMNS)
    cost_frame = cached_cost if cached_cost is not None else pd.DataFrame()
    specs = runs_to_score(ctx, names)
    all_specs = [s for n in names for s in experiment_specs(n, ctx.profile)]
    with torch_threads(1):
        for env_id in sorted({s.env_id for s in all_specs}):
            env_all = [s for s in all_specs if s.env_id == env_id]
            masses, seeds = _masses(env_all[0]), sorted({s.seed for s in env_all})
            env_runs = [s for s in specs if s.env_id == env_id]
            draws = draws_of.get(env_id)
            for part in ("shared", "independent"):
                if part == "independent" and (draws == 0 or not env_runs):
                    continue  # not run here, or no saved actor to compare a ceiling with
                proto = "printed" if part == "shared" else "independent_starts"
                mine = frame[(frame["env_id"] == env_id) & (frame["protocol"] == proto)]
                if part == "independent":  # rows of another number of draws are redone
                    n = independent(env_id, draws).n_draws
                    stale = mine["draws"].astype(str).str.len() != n
                    frame = frame.drop(index=mine.index[stale])
                    mine = mine[~stale]
                    if stale.any():  # their cost goes with them
                        cost_frame = _without_independent_cost(cost_frame, env_id)
                have = set(mine["run"])
                todo = [s for s in env_runs if s.hash not in have]
                cost: list[dict] = []
                if part == "shared":
                    rows = _score_shared(ctx, todo, cost)
                    if CEILING_RUN not in have:
                        rows += _ceiling_shared(env_id, masses, cost)
                else:
                    rows = _score_independent(ctx, todo, cost, draws)
                    if CEILING_RUN not in have:
                        rows += _ceiling_independent(env_id, masses, seeds, cost, draws)
                if not rows:
                    continue
                new = pd.DataFrame(rows, columns=SCORE_COLUMNS)
                frame = _sorted(pd.concat([f for f in (frame, new) if len(f)], ignore_index=True))
                cost_frame = pd.concat([cost_frame, pd.DataFrame(cost)], ignore_index=True)
                if save:
                    _save_scores(ctx, frame, cost_frame)
    if save and not ctx.result_path(f"{SCORES_STEM}.csv.gz").is_file():
        _save_scores(ctx, frame, cost_frame)
    return frame, cost_frame


def _save_scores(ctx: ReportContext, frame: pd.DataFrame, cost_frame: pd.DataFrame) -> None:
    ctx.save_table(
        frame,
        SCORES_STEM,
        index=False,
        compressed=True,
        declaration=fingerprint(),
        about="one row per run (or the ceiling), protocol, T and test mass; draws: "
        "independent_starts' per-draw successes, '1' met, in draw order",
    )
    ctx.save_table(
        cost_frame,
        COST_STEM,
        index=False,
        about="measured wall-clock seconds of the re-scoring, per engine and part, on the "
        "machine that made protocol_scores.csv.gz (reused, not re-measured, by rebuilds)",
    )


# ------------------------------------------------------------------------- printed check
def printed_check(
    ctx: ReportContext, scores: pd.DataFrame, names: Sequence[str] = TABLES
) -> pd.DataFrame:
    """Per table: the printed protocol's re-scored success and mean window maximum against
    the runs' committed ``eval.csv``, cell by cell (exact equality)."""
    rows = []
    pr_rows = scores[scores["protocol"] == "printed"]
    for n in names:
        df = collect(n, ctx.profile, ctx.store)
        specs = {s.hash for s in runs_to_score(ctx, [n])}
        if len(df):
            df = df[df["hash"].isin(specs)]
        cells = mism_s = mism_d = 0
        worst = 0.0
        if len(df):
            ev = df.pivot_table(
                index=["hash", "test_mass"], columns="metric", values="value", aggfunc="first"
            )
            mine = pr_rows.set_index(["run", "test_mass"])
            for (h, m), r in ev.iterrows():
                if (h, float(m)) not in mine.index:
                    continue
                got = mine.loc[(h, float(m))]
                cells += 1
                mism_s += int(float(got["score"]) != float(r["success"]))
                d = abs(float(got["mean_max_dev_deg"]) - float(r["mean_max_dev_deg"]))
                mism_d += int(d != 0.0)
                worst = max(worst, d)
        rows.append(
            {
                "table": n,
                "runs_with_actor": len(specs),
                "cells": cells,
                "success_mismatches": mism_s,
                "deviation_mismatches": mism_d,
                "max_abs_deviation_diff_deg": worst,
                "reproduces": bool(cells and not mism_s and not mism_d),
            }
        )
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ tables
def _label(m: float) -> str:
    return f"mass={m:g}"


def trials_frame(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocol: str
) -> pd.DataFrame:
    """``name``'s re-scored trials under ``protocol``: group (train row, or method column),
    trial (seed), test, score, draws."""
    specs = {s.hash: s for s in table_specs(ctx, name)}
    sub = scores[(scores["protocol"] == protocol) & scores["run"].isin(list(specs))]
    kind = get_experiment(name).kind
    group = [specs[h].train_label if kind == "grid" else column_of(specs[h]) for h in sub["run"]]
    return pd.DataFrame(
        {
            "group": group,
            "trial": sub["seed"].astype(int).to_numpy(),
            "test": [_label(m) for m in sub["test_mass"]],
            "score": sub["score"].astype(float).to_numpy(),
            "draws": sub["draws"].astype(str).to_numpy(),
        }
    )


def ceiling_scores(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocol: str, T: int | None = None
) -> pd.Series:
    """The reference controller's score per test label under ``protocol`` (independent
    starts: averaged over the table's trial seeds); ``protocol="T_grid"`` needs ``T``."""
    specs = experiment_specs(name, ctx.profile)
    env_id, seeds = specs[0].env_id, sorted({s.seed for s in specs})
    sub = scores[(scores["run"] == CEILING_RUN) & (scores["env_id"] == env_id)]
    sub = sub[sub["protocol"] == protocol]
    if T is not None:
        sub = sub[sub["T"] == T]
    if protocol == "independent_starts":
        sub = sub[sub["seed"].isin(seeds)]
    out = sub.groupby("test_mass")["score"].mean()
    out.index = [_label(m) for m in out.index]
    return out


def _tests(name: str) -> list[str]:
    return [_label(float(dict(t)["mass"])) for t in get_experiment(name).test_settings]


def grid_frame(trials: pd.DataFrame, name: str) -> pd.DataFrame:
    """Train row × test mean score (+ Avg), rows in the experiment's order."""
    exp = get_experiment(name)
    rows = [_label(float(dict(t)["mass"])) for t in exp.train_settings]
    if not len(trials):
        return pd.DataFrame(index=rows, columns=[*_tests(name), AVG], dtype=float)
    t = trials.pivot_table(index="group", columns="test", values="score", aggfunc="mean")
    t = t.reindex(index=rows, columns=_tests(name)).astype(float)
    t[AVG] = t.mean(axis=1)
    return t


def oracle_rows(
    grid_trials: pd.DataFrame, tests: list[str], keep: pd.Series
) -> tuple[str | None, pd.DataFrame]:
    """The in-sample oracle row (the best row by its average over the ``keep`` tests) and
    the cross-fitted one: per seed, the row chosen without that seed
    (:func:`rgsc.protocols.cross_fitted_oracle`), its trial's score per test."""
    if not len(grid_trials):
        return None, pd.DataFrame(columns=tests)
    per = grid_trials.pivot_table(index=["group", "trial"], columns="test", values="score")
    per = per.reindex(columns=tests)
    used = [t for t in tests if keep.get(t, 0) > 0] or tests
    avg = per[used].mean(axis=1).unstack("trial")
    best = avg.mean(axis=1).idxmax()
    if avg.shape[1] < 2:  # one seed: nothing to hold out
        return str(best), pd.DataFrame(columns=tests)
    cf = pr.cross_fitted_oracle(avg.to_numpy(), list(avg.columns), list(avg.index))
    rows = {}
    for seed, chosen in zip(cf.seeds, cf.chosen, strict=True):
        if chosen:
            rows[seed] = per.loc[[(avg.index[r], seed) for r in chosen]].mean(axis=0)
    return str(best), pd.DataFrame(rows).T.reindex(columns=tests)


def method_frame(
    ctx: ReportContext, scores: pd.DataFrame, protocol: str
) -> tuple[pd.DataFrame, str | None]:
    """Table 3 under ``protocol``: test × (in-sample oracle, cross-fitted oracle, methods)."""
    name = METHOD_TABLE
    tests = _tests(name)
    trials = trials_frame(ctx, scores, name, protocol)
    ceil = ceiling_scores(ctx, scores, name, protocol)
    grid_trials = trials[trials["group"] == "fixed"]
    grid_trials = _as_grid(ctx, scores, protocol, grid_trials)
    best, cf = oracle_rows(grid_trials, tests, ceil)
    out = pd.DataFrame(index=tests)
    if best is not None:
        out["oracle (in-sample)"] = grid_frame(grid_trials, get_experiment(name).grid).loc[
            best, tests
        ]
        out["oracle (cross-fitted)"] = cf.mean(axis=0)
    methods = [m for m in get_experiment(name).methods if m != "fixed"]
    from rgsc.experiments.profiles import columns, get_profile

    for m in [
        c
        for c in columns(get_experiment(name), get_profile(ctx.profile))
        if c in set(trials["group"]) or c in methods
    ]:
        sub = trials[trials["group"] == m]
        out[m] = sub.groupby("test")["score"].mean().reindex(tests) if len(sub) else np.nan
    out["ceiling"] = ceil.reindex(tests)
    out.loc[AVG] = out.mean(axis=0)
    out.index.name = "test"
    return out, best


def _as_grid(
    ctx: ReportContext, scores: pd.DataFrame, protocol: str, grid_trials: pd.DataFrame
) -> pd.DataFrame:
    """Table 3's grid runs (its oracle's candidates) with their train rows as groups."""
    specs = {s.hash: s for s in table_specs(ctx, METHOD_TABLE) if s.method == "fixed"}
    sub = scores[(scores["protocol"] == protocol) & scores["run"].isin(list(specs))]
    return pd.DataFrame(
        {
            "group": [specs[h].train_label for h in sub["run"]],
            "trial": sub["seed"].astype(int).to_numpy(),
            "test": [_label(m) for m in sub["test_mass"]],
            "score": sub["score"].astype(float).to_numpy(),
            "draws": sub["draws"].astype(str).to_numpy(),
        }
    )


def available(scores: pd.DataFrame, name: str, protocol: str, ctx: ReportContext) -> bool:
    hashes = {s.hash for s in table_specs(ctx, name)}
    sub = scores[(scores["protocol"] == protocol) & scores["run"].isin(list(hashes))]
    return bool(len(sub))


def protocol_table(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocol: str
) -> pd.DataFrame:
    """Table ``name`` under ``protocol``, with that protocol's ceiling (row for Tables 1 and
    6, column for Table 3)."""
    if name == METHOD_TABLE:
        return method_frame(ctx, scores, protocol)[0]
    t = grid_frame(trials_frame(ctx, scores, name, protocol), name)
    ceil = ceiling_scores(ctx, scores, name, protocol).reindex(_tests(name))
    t.loc["ceiling"] = [*ceil.to_numpy(), ceil.mean()]
    t.index.name, t.columns.name = "train", "test"
    return t


def side_by_side(
    ctx: ReportContext, scores: pd.DataFrame, name: str, protocols: Sequence[str] = SHOWN
) -> pd.DataFrame:
    """Each protocol's table ``name`` stacked beside the printed one: a ``protocol`` level
    first, printed first."""
    parts = {
        p: protocol_table(ctx, scores, name, p)
        for p in protocols
        if available(scores, name, p, ctx)
    }
    if not parts:
        return pd.DataFrame()
    return pd.concat(parts, names=["protocol"])


def draw_summary(ctx: ReportContext, scores: pd.DataFrame, name: str) -> pd.DataFrame:
    """Under ``independent_starts``: per row (or method) the mean over draws of the per-draw
    mean (over trials and test settings) and its spread across draws
    (:func:`rgsc.protocols.draw_spread`), beside the 95% interval over trials."""
    from rgsc.experiments.results import bootstrap_ci

    trials = trials_frame(ctx, scores, name, "independent_starts")
    out = []
    if not len(trials):
        return pd.DataFrame(
            columns=[
                "group",
                "draws",
                "trials",
                "mean",
                "spread_low",
                "spread_high",
                "ci_low",
                "ci_high",
            ]
        )
    if name == METHOD_TABLE:  # the grid's runs are the oracle's candidates, not a method
        trials = trials[trials["group"] != "fixed"]
    for g, sub in trials.groupby("group", sort=False):
        bits = np.array([[c == "1" for c in s] for s in sub["draws"]], dtype=float)
        per_draw = bits.mean(axis=0)  # over this group's trials and tests
        mean, lo, hi = pr.draw_spread(per_draw)
        by_trial = sub.groupby("trial")["score"].mean().to_numpy()
        ci = bootstrap_ci(by_trial)
        out.append([g, bits.shape[1], by_trial.size, mean, lo, hi, ci[1], ci[2]])
    frame = pd.DataFrame(
        out,
        columns=[
            "group",
            "draws",
            "trials",
            "mean",
            "spread_low",
            "spread_high",
            "ci_low",
            "ci_high",
        ],
    )
    order = {
        g: i
        for i, g in enumerate([*grid_frame(trials, name).index] if name != METHOD_TABLE else [])
    }
    return frame.sort_values("group", key=lambda s: s.map(lambda g: order.get(g, 99))).reset_index(
        drop=True
    )


# ------------------------------------------------------------------------- comparisons
#: Table 3's comparisons (the claims' pairs) and each method against the oracles.
PAIRS = (
    ("rgsc", "joint"),
    ("rgsc", "per"),
    ("rgsc", "td"),
    ("joint", "td"),
    ("rgsc_eta1", "joint"),
    ("rgsc_eta1", "per"),
    ("rgsc_eta1", "td"),
)
ORACLES = ("oracle (cross-fitted)", "oracle (in-sample)")


def method_trial_scores(
    ctx: ReportContext, scores: pd.DataFrame, protocol: str
) -> tuple[dict[str, np.ndarray], list[str]]:
    """Per method (and oracle) of Table 3, each trial's score averaged over the test settings
    where the protocol's ceiling is above 0 (:func:`rgsc.protocols.trial_scores`), and those
    settings."""
    tests = _tests(METHOD_TABLE)
    ceil = ceiling_scores(ctx, scores, METHOD_TABLE, protocol).reindex(tests).fillna(0.0)
    used = [t for t in tests if ceil[t] > 0]
    trials = trials_frame(ctx, scores, METHOD_TABLE, protocol)
    out: dict[str, np.ndarray] = {}
    if not used or not len(trials):
        return out, used
    for g, sub in trials.groupby("group", sort=True):
        if g == "fixed":
            continue
        per = sub.pivot_table(index="trial", columns="test", values="score").reindex(columns=tests)
        out[g] = pr.trial_scores(per.to_numpy(), ceil.to_numpy())
    grid = _as_grid(ctx, scores, protocol, trials[trials["group"] == "fixed"])
    best, cf = oracle_rows(grid, tests, ceil)
    if best is not None:
        out["oracle (cross-fitted)"] = cf[used].mean(axis=1).to_numpy()
        ins = grid[grid["group"] == best].pivot_table(index="trial", columns="test", values="score")
        out["oracle (in-sample)"] = ins.reindex(columns=used).mean(axis=1).to_numpy()
    return out, used


def method_comparisons(
    ctx: ReportContext, scores: pd.DataFrame, protocols: Sequence[str] = SHOWN
) -> pd.DataFrame:
    """Table 3's methods compared with :func:`rgsc.protocols.compare` under each protocol:
    the claims' pairs and each oracle against ``rgsc`` and ``rgsc_eta1``."""
    rows = []
    for p in protocols:
        if not available(scores, METHOD_TABLE, p, ctx):
            continue
        groups, used = method_trial_scores(ctx, scores, p)
        pairs = [*PAIRS, *((o, m) for o in ORACLES for m in ("rgsc", "rgsc_eta1"))]
        for a, b in pairs:
            if a not in groups or b not in groups:
                continue
            c = pr.compare(groups[a], groups[b])
            rows.append(
                {
                    "protocol": p,
                    "a": a,
                    "b": b,
                    "mean_a": float(np.mean(groups[a])),
                    "mean_b": float(np.mean(groups[b])),
                    "difference": c.difference,
                    "ci95_low": c.ci95[0],
                    "ci95_high": c.ci95[1],
                    "ci90_low": c.ci90[0],
                    "ci90_high": c.ci90[1],
                    "verdict": c.verdict,
                    "n_a": c.n_a,
                    "n_b": c.n_b,
                    "tests": " ".join(used),
                }
            )
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ figure
def T_curves(ctx: ReportContext, scores: pd.DataFrame) -> pd.DataFrame:
    """Mean success (over trials and test masses) against T, per row of Tables 1 and 6, per
    method of Table 3, and the ceiling: table, line, T, success."""
    rows = []
    for name in TABLES:
        if not available(scores, name, "T_grid", ctx):
            continue
        specs = {s.hash: s for s in table_specs(ctx, name)}
        sub = scores[(scores["protocol"] == "T_grid") & scores["run"].isin(list(specs))]
        kind = get_experiment(name).kind
        line = [specs[h].train_label if kind == "grid" else column_of(specs[h]) for h in sub["run"]]
        sub = sub.assign(line=line)
        if kind != "grid":
            sub = sub[sub["line"] != "fixed"]
        for (ln, T), g in sub.groupby(["line", "T"], sort=False):
            rows.append([name, ln, int(T), float(g["score"].mean())])
        env = next(iter(specs.values())).env_id
        ceil = scores[
            (scores["run"] == CEILING_RUN)
            & (scores["env_id"] == env)
            & (scores["protocol"] == "T_grid")
        ]
        for T, g in ceil.groupby("T"):
            rows.append([name, "ceiling", int(T), float(g["score"].mean())])
    frame = pd.DataFrame(rows, columns=["table", "line", "T", "success"])
    return frame.sort_values(["table", "line", "T"], kind="mergesort").reset_index(drop=True)


def _line_order(name: str, lines: pd.Series) -> list[str]:
    """The lines of one panel in the table's own order (training masses ascending, methods as
    declared), the ceiling last: the CSV's order is by name, which puts mass=10 before 2."""
    exp = get_experiment(name)
    declared = (
        [setting_label(t) for t in exp.train_settings] if exp.kind == "grid" else list(exp.methods)
    )
    present = list(dict.fromkeys(lines))
    known = [ln for ln in declared if ln in present]
    return (
        known
        + sorted(ln for ln in present if ln not in known and ln != "ceiling")
        + [ln for ln in present if ln == "ceiling"]
    )


def protocol_T_figure(ctx: ReportContext, curves: pd.DataFrame):
    """Success against the test-episode length T: Table 1's rows, Table 3's methods (gym) and
    Table 6's rows (pymunk), each with the ceiling; the feasible T marked."""
    import matplotlib.pyplot as plt

    panels = [
        ("table1", "Table 1 rows (gym)", pr.GYM),
        ("table3", "Table 3 methods (gym)", pr.GYM),
        ("table6", "Table 6 rows (pymunk)", pr.PYMUNK),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    for ax, (name, title, env) in zip(axes, panels, strict=True):
        sub = curves[curves["table"] == name]
        for ln in _line_order(name, sub["line"]):
            g = sub[sub["line"] == ln]
            style = (
                dict(color="black", lw=2.2, ls="--")
                if ln == "ceiling"
                else dict(lw=1.4, marker="o", ms=3)
            )
            ax.plot(g["T"], g["success"], label=ln, **style)
        ax.axvline(pr.FEASIBLE_T[env], color="grey", lw=0.8, ls=":")
        ax.axvline(pr.PROTOCOLS["printed"].steps(env), color="grey", lw=0.8, ls=":")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("test-episode length T (steps)")
        ax.set_xticks(list(pr.T_GRID))
        if not len(sub):
            ax.text(0.5, 0.5, "no saved actors", transform=ax.transAxes, ha="center")
        else:
            ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("success (mean over trials and test masses)")
    axes[0].set_ylim(-0.02, 1.02)
    fig.suptitle("Success against T (dotted: printed T = 300 and the feasible T)", fontsize=11)
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------------ build
#: What is run of ``independent_starts`` per engine (:func:`rescore`'s ``independent_draws``):
#: on the CPU-capped machine that re-scored the paper's actors, the first 10 draws of the 109
#: gym actors took 681 s of wall-clock time, so the declared 200 would take about 3.8 hours;
#: gym runs the first 10 of each trial's 200 draws, on the declared seeds, and pymunk's draws
#: are not run. Both are reported as such beside the results (docs/decisions.md).
RUN_DRAWS: dict[str, int | None] = {pr.GYM: 10, pr.PYMUNK: 0}


def draws_for(ctx: ReportContext) -> dict[str, int | None]:
    """The ``independent_draws`` the notebook runs (:data:`RUN_DRAWS`, every profile)."""
    return dict(RUN_DRAWS)


def build(
    ctx: ReportContext, *, independent_draws: dict[str, int | None] | None = None
) -> dict[str, Any]:
    """Re-score (or reuse the scores), then write every output: the side-by-side tables
    (``protocol_<table>.csv``), the draws' summaries, the comparisons, the T curves and
    figure, the printed check and the cost."""
    from rgsc.reporting.figures import save_figure

    scores, cost = rescore(ctx, independent_draws=independent_draws)
    check = printed_check(ctx, scores)
    ctx.save_table(
        check,
        CHECK_STEM,
        index=False,
        about="the printed protocol re-scored from the saved actors against each "
        "run's committed eval.csv, cell by cell",
    )
    out: dict[str, Any] = {"scores": scores, "cost": cost, "check": check}
    for name in TABLES:
        t = side_by_side(ctx, scores, name)
        out[name] = t
        ctx.save_table(
            t,
            f"protocol_{name}",
            about=f"{name} under each protocol (printed first), with that "
            "protocol's ceiling; Table 3's oracle in-sample and cross-fitted",
        )
        d = draw_summary(ctx, scores, name)
        out[f"{name}_draws"] = d
        ctx.save_table(
            d,
            f"protocol_{name}_draws",
            index=False,
            about="independent_starts: mean over draws of the per-draw mean, the "
            "spread across draws (2.5-97.5 percentiles) and the 95% interval over "
            "trials",
        )
    comp = method_comparisons(ctx, scores)
    out["comparisons"] = comp
    ctx.save_table(
        comp,
        "protocol_comparisons",
        index=False,
        about="Table 3's methods compared by rgsc.protocols.compare (margin "
        f"{pr.DELTA}) on the test settings where the protocol's ceiling is above 0",
    )
    wide = claims_wide(protocol_claims(ctx, scores))
    out["claims"] = wide
    ctx.save_table(
        wide,
        "protocol_claims",
        about="the pendulum claims under each protocol, on the re-scored tables",
    )
    curves = T_curves(ctx, scores)
    out["curves"] = curves
    ctx.save_table(
        curves,
        "protocol_T",
        index=False,
        about="mean success over trials and test masses against T (shared starts)",
    )
    save_figure(protocol_T_figure(ctx, curves), ctx, "protocol_T")
    return out


# ------------------------------------------------------------------------------ claims
#: The claims read off the re-scored pendulum tables (the others keep the printed verdict).
PENDULUM_CLAIMS = ("1a", "1b", "1c", "4a", "4b", "4c", "4d", "4a′", "4b′", "4c′", "5a", "5a′")
NOT_RESCORED = "not re-scored"


class ProtocolTrials:
    """A claims source (:class:`rgsc.reporting.claims.trials.Trials`) reading the re-scored
    pendulum tables under one protocol, with that protocol's ceiling."""

    def __init__(self, ctx: ReportContext, scores: pd.DataFrame, protocol: str):
        self.ctx, self.scores, self.protocol = ctx, scores, protocol

    def _groups(self, name: str, keep_fixed: bool) -> dict[str, pd.DataFrame]:
        if name not in TABLES:
            return {}
        if name == METHOD_TABLE:
            trials = trials_frame(self.ctx, self.scores, name, self.protocol)
            if keep_fixed:
                trials = _as_grid(self.ctx, self.scores, self.protocol, trials)
            else:
                trials = trials[trials["group"] != "fixed"]
        else:
            trials = trials_frame(self.ctx, self.scores, name, self.protocol)
        tests = _tests(name)
        return {
            g: sub.pivot_table(index="trial", columns="test", values="score").reindex(columns=tests)
            for g, sub in trials.groupby("group", sort=False)
        }

    def grid(self, name: str) -> dict[str, pd.DataFrame]:
        return self._groups(name, keep_fixed=True)

    def methods(self, name: str) -> dict[str, pd.DataFrame]:
        return self._groups(name, keep_fixed=False)

    def ceiling(self, name: str) -> pd.Series | None:
        if name not in TABLES:
            return None
        return ceiling_scores(self.ctx, self.scores, name, self.protocol).reindex(_tests(name))


def protocol_claims(ctx: ReportContext, scores: pd.DataFrame) -> pd.DataFrame:
    """The pendulum claims under each protocol of :data:`CLAIM_PROTOCOLS`, judged on the
    re-scored tables (1a–1c on the test settings where that protocol's ceiling is above 0;
    5a with the held-out oracle): one row per claim and protocol."""
    from rgsc.reporting.claims import _variants
    from rgsc.reporting.claims.tables import table_claims

    rows = []
    for p in CLAIM_PROTOCOLS:
        src = ProtocolTrials(ctx, scores, p)
        have = {n: available(scores, n, p, ctx) for n in TABLES}
        for c in table_claims(src, _variants(ctx)):
            if c.id not in PENDULUM_CLAIMS:
                continue
            ok = have.get(c.source, False) and (c.source != METHOD_TABLE or have["table1"])
            d = dict(c.__dict__)
            if not ok:
                why = "no re-scored runs under this protocol"
                d.update(ours=np.nan, ci_low=np.nan, ci_high=np.nan, n_trials=0,
                         verdict=NOT_RESCORED, note=why)  # fmt: skip
            rows.append({"protocol": p, **d})
    frame = pd.DataFrame(rows)
    return frame.drop(columns=["paper"], errors="ignore")


def claims_wide(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per claim, a verdict, point estimate, note and 95% interval column per
    protocol (the intervals last, so the older columns keep their places)."""
    if not len(frame):
        return pd.DataFrame()
    v = frame.pivot(index="id", columns="protocol", values="verdict")
    o = frame.pivot(index="id", columns="protocol", values="ours")
    n = frame.pivot(index="id", columns="protocol", values="note")
    lo = frame.pivot(index="id", columns="protocol", values="ci_low")
    hi = frame.pivot(index="id", columns="protocol", values="ci_high")
    claim = frame.drop_duplicates("id").set_index("id")["claim"]
    cols = [p for p in CLAIM_PROTOCOLS if p in v.columns]
    out = pd.concat(
        {
            "claim": claim,
            **{f"verdict {p}": v[p] for p in cols},
            **{f"ours {p}": o[p] for p in cols},
            **{f"note {p}": n[p] for p in cols},
            **{f"ci_low {p}": lo[p] for p in cols},
            **{f"ci_high {p}": hi[p] for p in cols},
        },
        axis=1,
    )
    order = [i for i in PENDULUM_CLAIMS if i in out.index]
    return out.reindex(order)
