"""The pendulum ceiling under random start states, beside the fixed-start one, for the reports.

:func:`random_start_ceiling` gives one row per (engine, test mass): the ceiling on the
protocol's fixed starts (the reference controller's success; on gym also the bound's) and the
ceiling over random draws of as many starts (:mod:`rgsc.controllers.random_starts`: the
fraction of draws a controller meets, the fraction no controller can be excluded from, the
undecided draws between them and a 95% interval). Tables 1, 3 and 6 show it beside their
ceiling; the summary's physics check reads the same frame.

The per-start scores cost minutes (a rollout per start, the bound where the controller
fails), so they are cached in the results folder as ``random_starts.csv``, with the
parameters in its ``.meta.json``; a cache with other parameters is recomputed. The summary,
``random_start_ceiling.csv``, is cached the same way (each table notebook is a fresh kernel,
and the fixed-start bound alone costs half a minute). Everything is seeded: the same code gives
the same bytes; delete the files to recompute them after changing the physics code.
"""

from __future__ import annotations

import json
from functools import lru_cache

import pandas as pd

from rgsc.checks import check_choice
from rgsc.controllers.bound import THRESHOLD_DEG, WINDOW
from rgsc.controllers.ceiling import ceiling_rows, pendulum_bound_rows
from rgsc.controllers.random_starts import (
    N_BOOT,
    N_DRAWS,
    N_STARTS,
    RANDOM_START_OFFSET,
    START_COLUMNS,
)
from rgsc.controllers.random_starts import random_start_ceiling as _ceiling
from rgsc.experiments.profiles import get_experiment, get_profile
from rgsc.reporting.context import ReportContext

#: engine -> (env id, the grid whose test masses it is evaluated on)
ENGINES = {"gym": ("rgsc/Pendulum-v0", "table1"), "pymunk": ("rgsc/PymunkPendulum-v0", "table6")}
#: Starts per test mass for the published profiles; any other (smoke, a test's) gets
#: ``PLUMBING_STARTS``: enough to check the plumbing, far too few to measure anything.
PROFILE_STARTS = {"quick": N_STARTS, "paper": N_STARTS}
PLUMBING_STARTS = 12
STARTS_STEM = "random_starts"
CEILING_STEM = "random_start_ceiling"
COLUMNS = [
    "engine",
    "mass",
    "fixed_ceiling",
    "fixed_bound",
    "p_met",
    "p_not_excluded",
    "ci_low",
    "ci_high",
    "n_draws",
    "n_met",
    "n_excluded",
    "n_undecided",
    "n_episodes",
    "n_starts",
    "p_start",
    "p_start_low",
    "p_start_high",
]


def n_starts(profile: str) -> int:
    """Random starts per test mass for ``profile``."""
    get_profile(profile)
    return PROFILE_STARTS.get(profile, PLUMBING_STARTS)


def _parameters(profile: str) -> dict:
    masses = {
        e: [float(s["mass"]) for s in get_experiment(grid).test_settings]
        for e, (_, grid) in ENGINES.items()
    }
    return {
        "n_starts": n_starts(profile),
        "seed_offset": RANDOM_START_OFFSET,
        "threshold_deg": THRESHOLD_DEG,
        "window": WINDOW,
        "masses": masses,
    }


def _cached(ctx: ReportContext, stem: str, params: dict) -> pd.DataFrame | None:
    """``<stem>.csv`` when its ``.meta.json`` records these parameters, else None."""
    path, meta = ctx.result_path(f"{stem}.csv"), ctx.result_path(f"{stem}.meta.json")
    if path.exists() and meta.exists() and json.loads(meta.read_text()).get("parameters") == params:
        return pd.read_csv(path)
    return None


def start_scores(ctx: ReportContext) -> pd.DataFrame:
    """Per (engine, mass, start): the scores of :func:`rgsc.controllers.random_starts.start_scores`,
    read from the cache when its parameters match, else computed and cached."""
    params = _parameters(ctx.profile)
    cached = _cached(ctx, STARTS_STEM, params)
    if cached is not None:
        return cached
    path = ctx.result_path(f"{STARTS_STEM}.csv")
    ctx.save_table(_compute(json.dumps(params)), STARTS_STEM, index=False, parameters=params)
    return pd.read_csv(path)  # what a later call reads back, to the last bit


@lru_cache(maxsize=4)
def _compute(params_json: str) -> pd.DataFrame:
    """The start scores for these parameters, once per process (several results folders)."""
    params = json.loads(params_json)
    frames = []
    for engine, (env_id, _) in ENGINES.items():
        _, scores = _ceiling(env_id, params["masses"][engine], n_starts=params["n_starts"])
        frames.append(scores.assign(engine=engine))
    return pd.concat(frames, ignore_index=True)[["engine", *START_COLUMNS]]


@lru_cache(maxsize=8)
def _fixed(env_id: str, masses: tuple[float, ...], n: int) -> tuple[list, list]:
    rows = ceiling_rows(env_id, [{"mass": m} for m in masses], n_episodes=n)
    ceiling = [r["value"] for r in rows if r["metric"] == "success"]
    if env_id != ENGINES["gym"][0]:
        return ceiling, [float("nan")] * len(masses)
    bound = pendulum_bound_rows(masses, n_episodes=n)
    return ceiling, [r["value"] for r in bound if r["metric"] == "bound_success"]


def random_start_ceiling(ctx: ReportContext, engine: str | None = None) -> pd.DataFrame:
    """One row per (engine, test mass) with the columns :data:`COLUMNS`; saved as
    ``random_start_ceiling.csv``. ``engine`` (``gym``, ``pymunk``) keeps that one's rows.

    ``fixed_*``: on the protocol's own starts. ``p_met`` ≤ expected best success rate over
    random draws ≤ ``p_not_excluded`` (pymunk: no bound, so 1); ``ci_*``: its 95% interval.
    """
    if engine is not None:
        check_choice("pendulum engine", engine, ENGINES)
    episodes = {e: get_profile(ctx.profile).eval_episodes[env] for e, (env, _) in ENGINES.items()}
    params = _parameters(ctx.profile) | {"episodes": episodes, "n_draws": N_DRAWS, "n_boot": N_BOOT}
    out = _cached(ctx, CEILING_STEM, params)
    if out is None:
        out = _summary(ctx, start_scores(ctx))
        ctx.save_table(out, CEILING_STEM, index=False, parameters=params)
        out = pd.read_csv(ctx.result_path(f"{CEILING_STEM}.csv"))  # as a later call reads it
    return out if engine is None else out[out["engine"] == engine].reset_index(drop=True)


def _summary(ctx: ReportContext, scores: pd.DataFrame) -> pd.DataFrame:
    frames = []
    for name, (env_id, _) in ENGINES.items():
        n = get_profile(ctx.profile).eval_episodes[env_id]
        sub = scores[scores["engine"] == name].drop(columns="engine")
        masses = [float(m) for m in dict.fromkeys(sub["mass"])]
        df, _ = _ceiling(env_id, masses, n, scores=sub, n_draws=N_DRAWS, n_boot=N_BOOT)
        df["fixed_ceiling"], df["fixed_bound"] = _fixed(env_id, tuple(masses), n)
        frames.append(df.assign(engine=name))
    return pd.concat(frames, ignore_index=True)[COLUMNS]
