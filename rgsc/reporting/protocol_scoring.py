"""The saved actors of the pendulum tables (1, 6 and 3) scored under the declared protocols
(:mod:`rgsc.protocols`), without training: the batching, the cache and the measured cost.

* :func:`rescore`: every saved actor of the tables' runs, scored under every protocol and at
  every T of :data:`rgsc.protocols.T_GRID` (shared starts), plus the reference controllers
  (the ceilings) under the same protocols. Batched: the shared-start episodes of many actors
  step as one batch of one long rollout (T = max of the grid; its first T steps are the
  T-step episode), and each actor's independent-start draws as one batch. The result is kept
  as ``<results>/protocol_scores.csv.gz`` (one row per run, protocol, T and test mass); a
  rebuild that finds it with the same declaration (:func:`fingerprint`) and runs reuses it,
  so the same records give the same bytes, and its measured cost (``protocol_cost.csv``) is
  that of the scoring that made it.

The tables, comparisons and claims read from these scores are built by
:mod:`rgsc.reporting.protocol_tables`.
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
from rgsc.evaluation import max_deviation_deg, pendulum_angle
from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.spec import RunSpec
from rgsc.reporting.context import ReportContext
from rgsc.rollout import StackedPolicy, rollout

#: The tables re-scored: Table 1 (gym grid), Table 6 (pymunk grid), Table 3 (gym methods).
TABLES = ("table1", "table6", "table3")
METHOD_TABLE = "table3"
SCORES_STEM, COST_STEM = "protocol_scores", "protocol_cost"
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
    # here, not at the top: torch only where policies are read (the summary reads this
    # module for the protocols' declarations)
    from rgsc.agents.policy import has_policy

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

    from rgsc.agents.policy import torch_threads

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
