"""The compute claims: the training and curriculum-evaluation cost of each RGSC run, in
seconds and env steps (:func:`curriculum_costs`), RGSC against the oracle's grid of ∏N fixed
policies (:func:`compute_cost`), and the claims on that table (:func:`compute_claims`).

Env steps are the same on any machine; seconds are not. A store can hold runs made on more
than one machine (the paper sweep's runs span several VMs), whose CPUs and loads give like
work very different seconds, so RGSC's seconds are set against the grid's only on a machine
that ran the whole grid and RGSC runs (:func:`_shared_machine`); where none did, or the
records do not name their machine, the seconds are not compared and the verdict rests on env
steps."""

from __future__ import annotations

from dataclasses import replace
from math import prod

import numpy as np
import pandas as pd

from rgsc.envs import ENVS
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.reporting.claims.statistics import _boot_means, _quantiles
from rgsc.reporting.claims.trials import _done_runs
from rgsc.reporting.claims.verdicts import (
    CONTRADICTED,
    INCONCLUSIVE,
    OVERHEAD,
    Claim,
    _insufficient,
    eta_of,
    verdict_at_most,
)
from rgsc.reporting.context import ReportContext

TASKS = (("pendulum", "table3"), ("cart-pole", "table4"), ("ball-push", "table5"))


def eval_episode_lengths(env_id: str, returns: np.ndarray) -> np.ndarray:
    """Env steps of curriculum evaluation episodes, from their recorded returns: cart-pole
    pays exactly 1 per step it is alive (``rgsc.envs.cartpole``), so its return is its
    length; the other envs never terminate, so every episode has the registered length."""
    returns = np.asarray(returns, dtype=float)
    if env_id == "rgsc/CartPoleContinuous-v0":
        return np.rint(returns).astype(int)
    return np.full(returns.shape, ENVS[env_id][1], dtype=int)


def curriculum_eval_steps(history: dict) -> int:
    """Env steps of an RGSC run's pre- and post-training evaluations (Algorithm 1 lines 6
    and 12: K episodes each, every bandit step), from its ``curriculum.json``."""
    steps = 0
    for row in history.get("bandit_steps", []):
        for key in ("return_pre", "return_post"):
            if row.get(key) is not None:
                steps += int(eval_episode_lengths(history["env_id"], row[key]).sum())
    return steps


COST_COLUMNS = ["train_s", "eval_s", "train_steps", "eval_steps", "bandit_steps", "machine"]
#: The machine of a record made before ``timings.json`` named it (unknown: never "shared").
UNRECORDED = "unrecorded"


def machine_of(timings: dict) -> str:
    """The machine a run's seconds were measured on, as ``timings.json`` names it."""
    return timings.get("machine") or UNRECORDED


def curriculum_costs(name: str, ctx: ReportContext, column: str = "rgsc") -> pd.DataFrame:
    """Per finished run of comparison column ``column`` of ``name`` (RGSC or a variant of it):
    training and curriculum-evaluation seconds and env steps, and its bandit steps."""
    rows = []
    for spec in _done_runs(name, ctx, ("rgsc",)):
        if column_of(spec) != column:  # a variant (η = 1) would count RGSC twice
            continue
        t = ctx.store.load_json(spec, "timings.json")
        h = ctx.store.load_json(spec, "curriculum.json")
        rows.append(
            {
                "train_s": t["train_s"],
                "eval_s": t.get("curriculum_eval_s", 0.0),
                "train_steps": t["env_steps"],
                "eval_steps": curriculum_eval_steps(h),
                "bandit_steps": len(h.get("bandit_steps", [])),
                "machine": machine_of(t),
            }
        )
    return pd.DataFrame(rows, columns=COST_COLUMNS)


def compute_cost(ctx: ReportContext, *, seed: int = 0) -> pd.DataFrame:
    """Per task and trial: RGSC (training + curriculum evaluations) against the oracle's grid
    of ∏N fixed policies (training), in env steps (training from ``timings.json``, evaluations
    from ``curriculum.json``) and, on one machine (``seconds_on``), in seconds
    (``timings.json``); bootstrap intervals."""
    rows = []
    for task, name in TASKS:
        exp = get_experiment(name)
        n_policies = prod(len(v) for v in _variable_values(exp.train_settings).values())
        grid: dict[str, list[dict]] = {}
        for spec in _done_runs(exp.grid, ctx, ("fixed",)):
            grid.setdefault(spec.train_label, []).append(ctx.store.load_json(spec, "timings.json"))
        rg = curriculum_costs(name, ctx)
        row = {"task": task, "grid": exp.grid, "methods": name, "policies_in_grid": n_policies,
               "grid_settings_done": len(grid), "rgsc_trials": len(rg)}  # fmt: skip
        if len(rg):
            row.update(_overhead(rg, seed))
        if grid and len(rg) and len(grid) == n_policies:
            row.update(_against_grid(grid, rg, seed))
        rows.append(row)
    return pd.DataFrame(rows).set_index("task")


def _overhead(rg: pd.DataFrame, seed: int) -> dict[str, float]:
    ratio = (rg["eval_s"] / rg["train_s"]).to_numpy()
    lo, hi = _quantiles(_boot_means(np.random.default_rng(seed), ratio))
    return {
        "rgsc_curriculum_eval_s": float(rg["eval_s"].mean()),
        "overhead_s": float(ratio.mean()),
        "overhead_ci_low": lo,
        "overhead_ci_high": hi,
        "rgsc_env_steps": float(rg["train_steps"].mean()),
        "rgsc_eval_env_steps": float(rg["eval_steps"].mean()),
        "overhead_steps": float((rg["eval_steps"] / rg["train_steps"]).mean()),
    }


def _shared_machine(grid: dict[str, list[dict]], rg: pd.DataFrame) -> str | None:
    """The machine whose seconds can be set against each other: one that ran every grid
    setting and at least one RGSC run (the one with the most RGSC runs), or None. Records
    that do not name their machine are not known to share one, so they never do."""
    shared = [
        m
        for m in sorted(set(rg["machine"]) - {UNRECORDED})
        if all(any(machine_of(t) == m for t in runs) for runs in grid.values())
    ]
    return max(shared, key=lambda m: int((rg["machine"] == m).sum())) if shared else None


def _ratio(rgsc: np.ndarray, cells: list[np.ndarray], seed: int) -> tuple[float, float, float]:
    """RGSC's mean over the grid's summed cell means, with a bootstrap interval."""
    rng = np.random.default_rng(seed)
    grid_b = np.sum([_boot_means(rng, v) for v in cells], axis=0)
    lo, hi = _quantiles(_boot_means(rng, rgsc) / grid_b)
    return float(rgsc.mean() / sum(v.mean() for v in cells)), lo, hi


def _against_grid(grid: dict[str, list[dict]], rg: pd.DataFrame, seed: int) -> dict:
    g_steps = [np.array([t["env_steps"] for t in v], dtype=float) for v in grid.values()]
    r_steps = (rg["train_steps"] + rg["eval_steps"]).to_numpy(dtype=float)
    st, st_lo, st_hi = _ratio(r_steps, g_steps, seed + 1)
    out = {
        "oracle_env_steps": float(sum(v.mean() for v in g_steps)),
        "steps_ratio": st,
        "steps_ratio_ci_low": st_lo,
        "steps_ratio_ci_high": st_hi,
        "n_trials": int(min(r_steps.size, *(v.size for v in g_steps))),
        "grid_machines": "; ".join(sorted({machine_of(t) for v in grid.values() for t in v})),
        "rgsc_machines": "; ".join(sorted(set(rg["machine"]))),
    }
    machine = _shared_machine(grid, rg)
    if machine is None:
        return out
    g_s = [np.array([t["train_s"] for t in v if machine_of(t) == machine]) for v in grid.values()]
    on = rg[rg["machine"] == machine]
    r_s = (on["train_s"] + on["eval_s"]).to_numpy()
    sec, sec_lo, sec_hi = _ratio(r_s, g_s, seed)
    out.update(
        {
            "seconds_on": machine,
            "oracle_train_s": float(sum(v.mean() for v in g_s)),
            "rgsc_s": float(r_s.mean()),
            "ratio": sec,
            "ratio_ci_low": sec_lo,
            "ratio_ci_high": sec_hi,
            "n_trials_s": int(min(r_s.size, *(v.size for v in g_s))),
        }
    )
    return out


def _variable_values(settings: list[dict[str, float]]) -> dict[str, list[float]]:
    keys = sorted(settings[0])
    return {k: sorted({s[k] for s in settings}) for k in keys}


def compute_claims(compute: pd.DataFrame) -> list[Claim]:
    """7a–c: RGSC against the grid (both ratios < 1); 7d–f: its curriculum overhead."""
    out = []
    for i, (task, row) in enumerate(compute.iterrows()):
        out.append(_grid_cost_claim(f"7{'abc'[i]}", task, row))
    for i, (task, row) in enumerate(compute.iterrows()):
        out.append(_overhead_claim(f"7{'def'[i]}", task, row))
    for c in out:
        c.eta = eta_of("rgsc")
    return out


def _grid_cost_claim(cid: str, task: str, row: pd.Series) -> Claim:
    text = f"RGSC needs less compute than the oracle's ∏N = {row['policies_in_grid']} " \
           f"policies ({task})"  # fmt: skip
    stat = "RGSC (training + curriculum evaluations) / oracle grid (training)"
    threshold = "< 1 in env steps, and in seconds on one machine"
    source = f"{row['grid']}+{row['methods']}"
    paper = 1.0 / row["policies_in_grid"]  # the paper's claim: one policy instead of ∏N
    if pd.isna(row.get("steps_ratio", np.nan)):
        needs = "needs every grid setting and at least one RGSC run finished"
        return replace(_insufficient(cid, text, source, stat, threshold, needs), paper=paper)
    n = int(row["n_trials"])
    steps = verdict_at_most(row["steps_ratio_ci_low"], row["steps_ratio_ci_high"], 1.0, n)
    note = (
        f"env steps: oracle grid {row['oracle_env_steps']:.0f} vs RGSC "
        f"{row['rgsc_env_steps'] + row['rgsc_eval_env_steps']:.0f} (of which evaluations "
        f"{row['rgsc_eval_env_steps']:.0f}); "
    )
    if pd.isna(row.get("ratio", np.nan)):
        verdict, value, lo, hi = steps, row["steps_ratio"], row["steps_ratio_ci_low"], \
            row["steps_ratio_ci_high"]  # fmt: skip
        stat += ", env steps"
        note += (
            f"seconds not compared: no machine is known to have run both (grid: "
            f"{row['grid_machines']}; RGSC: {row['rgsc_machines']}); "
        )
    else:
        secs = verdict_at_most(row["ratio_ci_low"], row["ratio_ci_high"], 1.0,
                               int(row["n_trials_s"]))  # fmt: skip
        verdict = secs if secs == steps else (CONTRADICTED if CONTRADICTED in (secs, steps)
                                              else INCONCLUSIVE)  # fmt: skip
        value, lo, hi = row["ratio"], row["ratio_ci_low"], row["ratio_ci_high"]
        stat += f", seconds on {row['seconds_on']}"
        note += (
            f"env steps ratio {row['steps_ratio']:.3f} [{row['steps_ratio_ci_low']:.3f}, "
            f"{row['steps_ratio_ci_high']:.3f}]; seconds on {row['seconds_on']}: oracle grid "
            f"{row['oracle_train_s']:.1f} vs RGSC {row['rgsc_s']:.1f} (of which curriculum "
            f"evaluations {row['rgsc_curriculum_eval_s']:.1f}); "
        )
    note += "paper column: 1/∏N (one policy instead of ∏N)"
    return Claim(cid, text, source, stat, threshold, paper, value, lo, hi, n, verdict, note)


def _overhead_claim(cid: str, task: str, row: pd.Series) -> Claim:
    text = f"RGSC's curriculum adds minimal overhead to training one policy ({task})"
    stat = "curriculum evaluation seconds / training seconds, per RGSC run"
    threshold = f"≤ {OVERHEAD:g}"
    source = str(row["methods"])
    if pd.isna(row.get("overhead_s", np.nan)):
        return _insufficient(cid, text, source, stat, threshold, "no finished RGSC runs")
    n = int(row["rgsc_trials"])
    verdict = verdict_at_most(row["overhead_ci_low"], row["overhead_ci_high"], OVERHEAD, n)
    note = (
        f"{row['rgsc_curriculum_eval_s']:.1f} s of evaluations per run; in env steps the "
        f"evaluations are {row['overhead_steps']:.2f}× the training's "
        f"({row['rgsc_eval_env_steps']:.0f} vs {row['rgsc_env_steps']:.0f})"
    )
    return Claim(cid, text, source, stat, threshold, np.nan, row["overhead_s"],
                 row["overhead_ci_low"], row["overhead_ci_high"], n, verdict, note)  # fmt: skip
