"""A fabricated run store, for the reporting tests' plumbing only (never for results).

Every run of a profile gets the files training writes (``eval.csv``, ``curve.csv``,
``curriculum.json``, ``timings.json``) with made-up values that have known structure: heavier
pendulums and carts generalise better, lighter balls do, RGSC beats joint, PER and TD, and
RGSC costs one grid row. The store's own ``begin``/``finish`` mark each run done.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.experiments.plan import all_specs
from rgsc.experiments.runner import settings_of
from rgsc.experiments.spec import RunSpec
from rgsc.experiments.store import RunStore
from rgsc.files import atomic_write_json, atomic_write_text
from rgsc.names import setting_label

QUALITY = {"fixed": None, "rgsc": 0.95, "joint": 0.7, "td": 0.6, "per": 0.5}


def _success(spec: RunSpec, test: dict[str, float], rng: np.random.Generator) -> float:
    """0/1 success with a planted structure."""
    if spec.method != "fixed":
        return float(rng.random() < QUALITY[spec.method])
    train = settings_of(spec)[0]
    if "mass" in train:  # pendulums: a policy handles test masses up to its train mass + 1
        return float(test["mass"] <= train["mass"] + 1 or rng.random() < 0.1)
    # cart-pole: heavier carts generalise better
    return float(rng.random() < 0.15 + 0.15 * train["cart_mass"])


def _error(spec: RunSpec, test: dict[str, float], rng: np.random.Generator) -> float:
    base = {"rgsc": 0.4, "joint": 0.65, "per": 4.7}.get(spec.method)
    if base is None:
        base = 0.2 + 0.05 * settings_of(spec)[0]["mass"]
    return float(base + 0.02 * rng.random())


def _eval_rows(spec: RunSpec, rng: np.random.Generator) -> list[dict]:
    rows = []
    for t in spec.test_settings:
        base = {
            "method": spec.method,
            "train": spec.train_label,
            "test": setting_label(t),
            "trial": spec.seed,
        }
        extra = {f"test_{k}": v for k, v in t.items()}
        if spec.env_id == "rgsc/BallPush-v0":
            rows.append({**base, "metric": "error", "value": _error(spec, t, rng), **extra})
        else:
            rows.append({**base, "metric": "success", "value": _success(spec, t, rng), **extra})
        rows.append({**base, "metric": "mean_return", "value": float(-rng.random()), **extra})
    return rows


def _curve(spec: RunSpec, rng: np.random.Generator, bandit_steps: int) -> pd.DataFrame:
    """Training episodes; a bandit run's (``bandit_steps`` > 0) cover its history's steps,
    at least one episode each, as real records do."""
    settings = settings_of(spec)
    n = max(spec.budget_episodes, bandit_steps)
    rows = []
    for ep in range(1, n + 1):
        i = int(rng.integers(len(settings)))
        rows.append(
            {
                "episode": ep,
                "env_step": 300 * ep,
                "setting_index": i,
                "setting": str(settings[i]),
                **settings[i],
                "return": -1000.0 + 10 * ep + rng.normal(),
                "length": 300,
                "bandit_step": 1 + (ep - 1) * bandit_steps // n if bandit_steps else 0,
                "wall_time": 0.1 * ep,
            }
        )
    return pd.DataFrame(rows)


def _history(spec: RunSpec, rng: np.random.Generator, steps: int) -> list[dict]:
    settings = settings_of(spec)
    n = len(settings)
    out = []
    for t in range(1, steps + 1):
        w = np.linspace(0, 1, n) * t / steps * 3  # drifts towards the last setting
        p = np.exp(w) / np.exp(w).sum()
        p = 0.95 * p + 0.05 / n
        idx = int(rng.choice(n, p=p))
        shape = [len(v) for _, v in spec.variables]
        marg = [
            p.reshape(shape).sum(axis=tuple(j for j in range(len(shape)) if j != k)).tolist()
            for k in range(len(shape))
        ]
        out.append(
            {
                "step": t,
                "index": idx,
                "raw_payoff": 0.0,
                "scaled_payoff": 0.0,
                "probabilities": p.tolist(),
                "marginals": marg,
            }
        )
    return out


def _bandit_steps(spec: RunSpec) -> list[dict]:
    """One row per bandit step of the budget (K training episodes each), with K pre- and K
    post-training returns (cart-pole's: its episode lengths, 20 steps)."""
    k = spec.curriculum.K
    ret = 20.0 if spec.env_id == "rgsc/CartPoleContinuous-v0" else -500.0
    n = -(-spec.budget_episodes // k)
    return [{"step": t, "return_pre": [ret] * k, "return_post": [ret] * k} for t in range(n)]


def fabricate_store(root, profile: str, *, steps: int = 12) -> RunStore:
    """Fill ``root`` with a done, synthetic record of every run of ``profile``."""
    store = RunStore(root)
    for spec in all_specs(profile):
        rng = np.random.default_rng(int(spec.hash, 16) % 2**32)
        d = store.begin(spec)
        atomic_write_text(d / "eval.csv", pd.DataFrame(_eval_rows(spec, rng)).to_csv(index=False))
        bandit = spec.method in ("rgsc", "td")
        curve = _curve(spec, rng, steps if bandit else 0)
        atomic_write_text(d / "curve.csv", curve.to_csv(index=False))
        hist = _history(spec, rng, steps) if bandit else []
        atomic_write_json(
            d / "curriculum.json",
            {"method": spec.method, "env_id": spec.env_id, "history": hist,
             "bandit_steps": _bandit_steps(spec) if bandit else []},
        )  # fmt: skip
        train_s = 10.0 + rng.random()
        atomic_write_json(
            d / "timings.json",
            {
                "train_s": train_s,
                "curriculum_eval_s": 1.0 if spec.method in ("rgsc", "td") else 0.0,
                "checkpoint_eval_s": 0.0,
                "final_eval_s": 0.5,
                "total_s": train_s + 1.5,
                "env_steps": 300 * spec.budget_episodes,
                "episodes": spec.budget_episodes,
            },
        )
        store.finish(spec)
    return store


def fabricate_start_scores(params_json: str) -> pd.DataFrame:
    """Stand-in for ``rgsc.reporting.random_ceiling._compute``: per-start scores in its format
    for the parameters it is given, made up (one start in three fails, and is excluded)."""
    import json

    from rgsc.controllers.random_starts import START_COLUMNS

    params = json.loads(params_json)
    rows = []
    for engine, masses in params["masses"].items():
        for m in masses:
            for j in range(params["n_starts"]):
                fail = j % 3 == 1
                bound = (170.0 if fail else 0.0) if engine == "gym" else np.nan
                rows.append([engine, m, j, 0.0, 0.0, 180.0 if fail else 0.0, bound])
    return pd.DataFrame(rows, columns=["engine", *START_COLUMNS])


def fabricate_fixed_ceiling(env_id: str, masses: tuple[float, ...], n: int) -> tuple[list, list]:
    """Stand-in for ``rgsc.reporting.random_ceiling._fixed``: (controller, bound) success."""
    return [1.0] * len(masses), [1.0] * len(masses)
