"""The paper's claims (Sections 2 and 5), each checked against the run store with a verdict and
a 95% bootstrap interval over trials.

=====  ==========================================================================================
id     claim (where the paper makes it)
=====  ==========================================================================================
1a/1b  pendulum policies trained on heavier masses generalise better (Table 1 gym, Table 6
       second engine): Spearman ρ between train mass and the row average
2a     cart-pole: heavier carts generalise better (Table 7): ρ(cart mass, row average)
2b     cart-pole: heavier poles too, more weakly (Table 7): ρ(pole mass, row average)
3      ball-push: lighter balls generalise better (Table 2): ρ(train mass, row average error) > 0
4a-c   RGSC ≥ joint, PER and TD-guided on the pendulum (Table 3): RGSC − other, average success
5a-c   RGSC within 1% of the oracle (pendulum, Table 3), within 4% (cart-pole, Table 4) — as the
       paper computes them, success-rate points; within 2× of the oracle's error (ball-push,
       Table 5)
6a/6b  RGSC ≥ joint on cart-pole (Table 4) and ball-push (Table 5)
7a-c   RGSC costs less compute than the oracle's ∏N policies: RGSC seconds (training + its
       curriculum evaluations) / the grid's training seconds, from ``timings.json``
8      the RGSC curricula are not uniform (Figure 1): mean total-variation distance from uniform
9      where the paper reports better than our measured ceiling (reference controllers)
=====  ==========================================================================================

Verdicts: ``supported`` (the interval is on the claim's side of its threshold),
``contradicted`` (the interval is entirely on the other side), ``inconclusive`` (it straddles
the threshold, or there is no variation), ``insufficient data`` (fewer than 2 trials, or no
finished runs). The bootstrap resamples trials: within each row of a grid, within each method;
the oracle is re-selected (best row) in every resample, so its selection is part of the
uncertainty. Every number comes from the store; the ``paper`` column is computed the same way
from the paper's printed tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import prod

import numpy as np
import pandas as pd
from scipy.stats import rankdata

from rgsc.curriculum.exp3s import DEFAULT_ETA
from rgsc.experiments.profiles import (
    VARIANTS,
    columns,
    experiment_specs,
    get_experiment,
    get_profile,
)
from rgsc.experiments.results import HIGHER_IS_BETTER, collect, trial_scores
from rgsc.reporting.context import ReportContext
from rgsc.reporting.paper import load_paper_table
from rgsc.reporting.tables import AVG, ceiling_values, parse_label

N_BOOT = 2000
LEVEL = 0.95
SUPPORTED, CONTRADICTED, INCONCLUSIVE, INSUFFICIENT = (
    "supported",
    "contradicted",
    "inconclusive",
    "insufficient data",
)
COLUMNS = [
    "id",
    "claim",
    "source",
    "statistic",
    "threshold",
    "paper",
    "ours",
    "ci_low",
    "ci_high",
    "n_trials",
    "verdict",
    "note",
    "eta",
]


@dataclass
class Claim:
    id: str
    claim: str
    source: str
    statistic: str
    threshold: str
    paper: float
    ours: float
    ci_low: float
    ci_high: float
    n_trials: int
    verdict: str
    note: str = ""
    eta: str = ""
    """The Exp3.S step size of the RGSC runs the verdict rests on (empty: no RGSC runs)."""


def _quantiles(samples: np.ndarray) -> tuple[float, float]:
    s = np.asarray(samples, dtype=float)
    s = s[np.isfinite(s)]
    if s.size == 0:
        return float("nan"), float("nan")
    lo, hi = np.quantile(s, [(1 - LEVEL) / 2, 1 - (1 - LEVEL) / 2])
    return float(lo), float(hi)


def _insufficient(cid: str, text: str, source: str, stat: str, threshold: str, paper: float,
                  note: str, n: int = 0) -> Claim:  # fmt: skip
    """A claim that cannot be checked yet (no runs, or too few)."""
    nan = float("nan")
    return Claim(cid, text, source, stat, threshold, paper, nan, nan, nan, n, INSUFFICIENT, note)


def verdict_greater(lo: float, hi: float, threshold: float, n_min: int) -> str:
    """Verdict for 'statistic > threshold' from its interval."""
    if n_min < 2:
        return INSUFFICIENT
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return INCONCLUSIVE
    if lo > threshold:
        return SUPPORTED
    if hi < threshold:
        return CONTRADICTED
    return INCONCLUSIVE


def verdict_at_most(lo: float, hi: float, threshold: float, n_min: int) -> str:
    """Verdict for 'statistic ≤ threshold' from its interval."""
    if n_min < 2:
        return INSUFFICIENT
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return INCONCLUSIVE
    if hi <= threshold:
        return SUPPORTED
    if lo > threshold:
        return CONTRADICTED
    return INCONCLUSIVE


def eta_of(column: str) -> str:
    """Which η a comparison column's RGSC runs used, for the claims table."""
    method, overrides = VARIANTS.get(column, (column, {}))
    if method != "rgsc":
        return ""
    if "eta" in overrides:
        return f"{overrides['eta']:g} (as printed)"
    return f"{DEFAULT_ETA:g} (default)"


def _paper_column(column: str) -> str:
    """The paper's column a variant is compared with: its method's (the paper has one RGSC)."""
    return VARIANTS.get(column, (column, {}))[0]


# -- data --------------------------------------------------------------------------------------
def _collect(name: str, ctx: ReportContext) -> pd.DataFrame:
    """:func:`collect`, memoised on ``ctx`` for one :func:`check_claims` call."""
    memo = ctx.__dict__.get("_claims_memo")
    if memo is None:
        return collect(name, ctx.profile, ctx.store)
    if name not in memo:
        memo[name] = collect(name, ctx.profile, ctx.store)
    return memo[name]


def grid_trials(name: str, ctx: ReportContext) -> dict[str, np.ndarray]:
    """Per train setting: each trial's metric averaged over the test settings."""
    exp = get_experiment(name)
    df = _collect(name, ctx)
    if df.empty:
        return {}
    sc = trial_scores(df[df["method"] == "fixed"], exp.metric)
    return {t: g["value"].to_numpy(dtype=float) for t, g in sc.groupby("train", sort=False)}


def method_trials(name: str, ctx: ReportContext) -> dict[str, np.ndarray]:
    """Per method of a comparison: each trial's metric averaged over the test settings."""
    exp = get_experiment(name)
    df = _collect(name, ctx)
    if df.empty:
        return {}
    df = df[df["method"].isin(exp.methods)]
    sc = trial_scores(df, exp.metric)
    return {m: g["value"].to_numpy(dtype=float) for m, g in sc.groupby("method", sort=False)}


def _spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray | float:
    """Spearman ρ of ``x`` (n,) with ``y`` (n,) or with each row of ``y`` (B, n); NaN where
    either has no variation (or n < 3)."""
    y2 = np.atleast_2d(np.asarray(y, dtype=float))
    out = np.full(y2.shape[0], np.nan)
    x = np.asarray(x, dtype=float)
    if x.size >= 3 and np.ptp(x) > 0:
        rx = rankdata(x)
        rx = rx - rx.mean()
        ry = rankdata(y2, axis=1)
        ry = ry - ry.mean(axis=1, keepdims=True)
        den = np.sqrt((rx**2).sum() * (ry**2).sum(axis=1))
        ok = den > 0
        out[ok] = (ry[ok] @ rx) / den[ok]
    return float(out[0]) if np.ndim(y) == 1 else out


def _boot_means(rng: np.random.Generator, v: np.ndarray, n_boot: int = N_BOOT) -> np.ndarray:
    """``n_boot`` bootstrap means of ``v`` (resampling its trials)."""
    v = np.asarray(v, dtype=float)
    return v[rng.integers(0, v.size, size=(n_boot, v.size))].mean(axis=1)


# -- claim families ----------------------------------------------------------------------------
def trend_claim(
    cid: str, text: str, name: str, key: str, ctx: ReportContext, *, seed: int = 0
) -> Claim:
    """Spearman ρ between a physics variable of the train setting and the row average."""
    exp = get_experiment(name)
    groups = grid_trials(name, ctx)
    paper = load_paper_table(name).frame
    px = np.array([parse_label(r)[key] for r in paper.index])
    p_rho = _spearman(px, paper[AVG].to_numpy(dtype=float))
    better = "error" if not HIGHER_IS_BETTER[exp.metric] else "success"
    stat = f"Spearman ρ({key.replace('_', ' ')}, row-average {better})"
    threshold = "ρ > 0"
    if len(groups) < 3:
        return _insufficient(
            cid,
            text,
            name,
            stat,
            threshold,
            p_rho,
            "fewer than 3 train settings finished",
            n=min((v.size for v in groups.values()), default=0),
        )
    labels = list(groups)
    x = np.array([parse_label(t)[key] for t in labels])
    means = np.array([groups[t].mean() for t in labels])
    rho = _spearman(x, means)
    slope = float(np.polyfit(x, means, 1)[0]) if np.ptp(x) > 0 else float("nan")
    rng = np.random.default_rng(seed)
    boots = _spearman(x, np.stack([_boot_means(rng, groups[t]) for t in labels], axis=1))
    lo, hi = _quantiles(boots)
    n_min = min(v.size for v in groups.values())
    verdict = verdict_greater(lo, hi, 0.0, n_min)
    note = f"slope {slope:+.3g} per unit {key}"
    if not np.isfinite(rho):
        verdict = INSUFFICIENT if n_min < 2 else INCONCLUSIVE
        note += "; no variation in the row averages"
    return Claim(cid, text, name, stat, threshold, p_rho, rho, lo, hi, n_min, verdict, note)


def compare_claim(
    cid: str, text: str, name: str, a: str, b: str, ctx: ReportContext, *, seed: int = 0
) -> Claim:
    """Method ``a`` better than ``b``: difference of their averages, positive = ``a`` better."""
    exp = get_experiment(name)
    higher = HIGHER_IS_BETTER[exp.metric]
    sign = 1.0 if higher else -1.0
    paper = load_paper_table(name).frame
    pa, pb = _paper_column(a), _paper_column(b)
    p = sign * (paper.loc[AVG, pa] - paper.loc[AVG, pb]) if pb in paper else np.nan
    word = "success" if higher else "error"
    stat = f"{a} − {b}, average {word}" if higher else f"{b} − {a}, average error"
    groups = method_trials(name, ctx)
    eta = eta_of(a) or eta_of(b)
    if a not in groups or b not in groups:
        c = _insufficient(cid, text, name, stat, "> 0", p, f"no finished {a} or {b} runs", n=0)
        c.eta = eta
        return c
    va, vb = groups[a], groups[b]
    d = sign * (va.mean() - vb.mean())
    rng = np.random.default_rng(seed)
    boots = sign * (_boot_means(rng, va) - _boot_means(rng, vb))
    lo, hi = _quantiles(boots)
    n_min = min(va.size, vb.size)
    note = f"{a} {va.mean():.3f} (n={va.size}) vs {b} {vb.mean():.3f} (n={vb.size})"
    verdict = verdict_greater(lo, hi, 0.0, n_min)
    return Claim(cid, text, name, stat, "> 0", p, d, lo, hi, n_min, verdict, note, eta)


def oracle_claim(
    cid: str,
    text: str,
    name: str,
    tolerance: float,
    ctx: ReportContext,
    *,
    seed: int = 0,
    column: str = "rgsc",
) -> Claim:
    """RGSC (``column``: ``rgsc`` or a variant) close to the oracle: success gap (oracle −
    RGSC) ≤ tol, or error ratio ≤ tol."""
    exp = get_experiment(name)
    higher = HIGHER_IS_BETTER[exp.metric]
    paper = load_paper_table(name).frame
    if higher:
        stat, threshold = "oracle − RGSC, average success", f"≤ {tolerance:g}"
        p = paper.loc[AVG, "oracle"] - paper.loc[AVG, "rgsc"]
    else:
        stat, threshold = "RGSC / oracle, average error", f"≤ {tolerance:g}×"
        p = paper.loc[AVG, "rgsc"] / paper.loc[AVG, "oracle"]

    def gap(grid_means: np.ndarray, rgsc: np.ndarray) -> np.ndarray:
        """Per resample: grid_means (B, rows), rgsc (B,)."""
        best = grid_means.max(axis=-1) if higher else grid_means.min(axis=-1)
        if higher:
            return best - rgsc
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(best > 0, rgsc / best, np.inf)

    grid = grid_trials(exp.grid, ctx)
    rg = method_trials(name, ctx).get(column)
    if not grid or rg is None:
        c = _insufficient(cid, text, name, stat, threshold, p, "no finished grid or RGSC runs")
        c.eta = eta_of(column)
        return c
    ours = float(gap(np.array([[v.mean() for v in grid.values()]]), np.array([rg.mean()]))[0])
    rng = np.random.default_rng(seed)
    boots = gap(
        np.stack([_boot_means(rng, v) for v in grid.values()], axis=1), _boot_means(rng, rg)
    )
    lo, hi = _quantiles(boots)
    n_min = min(rg.size, *(v.size for v in grid.values()))
    best = (
        max(grid, key=lambda t: grid[t].mean())
        if higher
        else min(grid, key=lambda t: grid[t].mean())
    )
    note = (
        f"oracle = {best} ({grid[best].mean():.3f}, re-selected in every resample); "
        f"RGSC {rg.mean():.3f} (n={rg.size})"
    )
    if not higher and np.isfinite(p) and p > tolerance:
        note += f"; the paper's own Table 5 gives {p:.2f}×, which it calls within {tolerance:g}×"
    return Claim(
        cid,
        text,
        name,
        stat,
        threshold,
        p,
        ours,
        lo,
        hi,
        n_min,
        verdict_at_most(lo, hi, tolerance, n_min),
        note,
        eta_of(column),
    )


def _timing_groups(name: str, ctx: ReportContext, methods: tuple[str, ...]) -> dict[str, list]:
    done = ctx.store.done_hashes()
    out: dict[str, list] = {}
    for spec in experiment_specs(name, ctx.profile):
        if spec.hash not in done or spec.method not in methods:
            continue
        t = ctx.store.load_json(spec, "timings.json")
        key = spec.train_label
        out.setdefault(key, []).append(t)
    return out


def compute_cost(ctx: ReportContext, *, seed: int = 0) -> pd.DataFrame:
    """Seconds per trial: RGSC (training + curriculum evaluations) vs the oracle's grid of ∏N
    fixed policies (training), from each run's ``timings.json``; with bootstrap intervals."""
    rows = []
    for task, name in (("pendulum", "table3"), ("cart-pole", "table4"), ("ball-push", "table5")):
        exp = get_experiment(name)
        n_policies = prod(len(v) for v in _variable_values(exp.train_settings).values())
        grid = _timing_groups(exp.grid, ctx, ("fixed",))
        rg = _timing_groups(name, ctx, ("rgsc",)).get("rgsc", [])
        row = {
            "task": task,
            "grid": exp.grid,
            "methods": name,
            "policies_in_grid": n_policies,
            "grid_settings_done": len(grid),
            "rgsc_trials": len(rg),
        }
        if grid and rg and len(grid) == n_policies:
            g_train = {k: np.array([t["train_s"] for t in v]) for k, v in grid.items()}
            g_steps = sum(np.mean([t["env_steps"] for t in v]) for v in grid.values())
            r_train = np.array([t["train_s"] for t in rg])
            r_cur = np.array([t.get("curriculum_eval_s", 0.0) for t in rg])
            r_total = r_train + r_cur
            oracle_s = sum(v.mean() for v in g_train.values())
            rng = np.random.default_rng(seed)
            grid_b = np.sum([_boot_means(rng, v) for v in g_train.values()], axis=0)
            boots = _boot_means(rng, r_total) / grid_b
            lo, hi = _quantiles(boots)
            row.update(
                oracle_train_s=oracle_s,
                rgsc_train_s=float(r_total.mean()),
                rgsc_curriculum_eval_s=float(r_cur.mean()),
                ratio=float(r_total.mean() / oracle_s) if oracle_s > 0 else np.nan,
                ratio_ci_low=lo,
                ratio_ci_high=hi,
                oracle_env_steps=float(g_steps),
                rgsc_env_steps=float(np.mean([t["env_steps"] for t in rg])),
                n_trials=int(min(r_total.size, *(v.size for v in g_train.values()))),
            )
        rows.append(row)
    return pd.DataFrame(rows).set_index("task")


def _variable_values(settings: list[dict[str, float]]) -> dict[str, list[float]]:
    keys = sorted(settings[0])
    return {k: sorted({s[k] for s in settings}) for k in keys}


def compute_claims(ctx: ReportContext, compute: pd.DataFrame | None = None) -> list[Claim]:
    compute = compute_cost(ctx) if compute is None else compute
    out = []
    for i, (task, row) in enumerate(compute.iterrows()):
        cid = f"7{'abc'[i]}"
        n_pol = row["policies_in_grid"]
        text = f"RGSC needs less compute than the oracle's ∏N = {n_pol} policies ({task})"
        stat = "RGSC seconds / oracle grid seconds (training)"
        paper = 1.0 / row["policies_in_grid"]
        if "ratio" not in row or pd.isna(row.get("ratio")):
            out.append(
                _insufficient(
                    cid,
                    text,
                    f"{row['grid']}+{row['methods']}",
                    stat,
                    "< 1",
                    paper,
                    "needs every grid setting and at least one RGSC run finished",
                    n=0,
                )
            )
            continue
        lo, hi = row["ratio_ci_low"], row["ratio_ci_high"]
        n = int(row["n_trials"])
        v = (
            INSUFFICIENT
            if n < 2
            else (SUPPORTED if hi < 1 else CONTRADICTED if lo > 1 else INCONCLUSIVE)
        )
        note = (
            f"oracle grid {row['oracle_train_s']:.1f} s vs RGSC {row['rgsc_train_s']:.1f} s "
            f"(of which curriculum evaluations {row['rgsc_curriculum_eval_s']:.1f} s); "
            f"env steps {row['oracle_env_steps']:.0f} vs {row['rgsc_env_steps']:.0f}; "
            "paper column: 1/∏N, the paper's argument (one policy instead of ∏N)"
        )
        out.append(
            Claim(
                cid,
                text,
                f"{row['grid']}+{row['methods']}",
                stat,
                "< 1",
                paper,
                row["ratio"],
                lo,
                hi,
                n,
                v,
                note,
            )
        )
    for c in out:
        c.eta = eta_of("rgsc")
    return out


def uniformity_claim(ctx: ReportContext, *, seed: int = 0) -> Claim:
    """Figure 1: 'neither curriculum is uniform' — per RGSC pendulum run, the mean over bandit
    steps of the total-variation distance between π_t and uniform; > 0.05 counts as not
    uniform."""
    from rgsc.reporting.figures import curriculum_frame

    text = "RGSC curricula are not uniform (pendulum, Figure 1)"
    stat, threshold = "mean TV distance of π_t from uniform", "> 0.05"
    df = curriculum_frame("table3", ctx)
    df = df[(df["method"] == "rgsc") & (df["variable"] == "joint")]
    if df.empty:
        return _insufficient(
            "8", text, "table3 (fig1, fig6)", stat, threshold, np.nan, "no finished RGSC runs", n=0
        )
    per_run = []
    for _, g in df.groupby("run"):
        n_arms = g["setting"].nunique()
        uniform = 1.0 / n_arms
        tv = g.groupby("step")["probability"].apply(lambda p, u=uniform: 0.5 * (p - u).abs().sum())
        per_run.append(tv.mean())
    v = np.array(per_run)
    rng = np.random.default_rng(seed)
    lo, hi = _quantiles(_boot_means(rng, v))
    return Claim(
        "8",
        text,
        "table3 (fig1, fig6)",
        stat,
        threshold,
        np.nan,
        float(v.mean()),
        lo,
        hi,
        v.size,
        verdict_greater(lo, hi, 0.05, v.size),
        f"{v.size} run(s); the paper shows the curricula as heatmaps only",
        eta_of("rgsc"),
    )


def ceiling_check(ctx: ReportContext) -> pd.DataFrame:
    """Every cell of the paper's Tables 1–7 better than our reference controller's ceiling."""
    rows = []
    for name in ("table1", "table2", "table3", "table4", "table5", "table6", "table7"):
        exp = get_experiment(name)
        ceiling, status = ceiling_values(exp, ctx.profile)
        paper = load_paper_table(name).frame
        if ceiling is None:
            rows.append(
                {
                    "table": name,
                    "row": "",
                    "column": "",
                    "paper": np.nan,
                    "ceiling": np.nan,
                    "status": status,
                }
            )
            continue
        higher = HIGHER_IS_BETTER[exp.metric]
        for r in paper.index:
            for c in paper.columns:
                test = c if exp.kind == "grid" else r
                if test == AVG or test not in ceiling.index:
                    continue
                pv, cv = float(paper.loc[r, c]), float(ceiling[test])
                if not (np.isfinite(pv) and np.isfinite(cv)):
                    continue
                if (pv > cv + 1e-9) if higher else (pv < cv - 1e-9):
                    what = "success above ceiling" if higher else "error below ceiling"
                    rows.append(
                        {
                            "table": name,
                            "row": r,
                            "column": c,
                            "paper": pv,
                            "ceiling": cv,
                            "status": what,
                        }
                    )
    return pd.DataFrame(rows, columns=["table", "row", "column", "paper", "ceiling", "status"])


def ceiling_claim(check: pd.DataFrame) -> Claim:
    text = "the paper reports nothing better than our measured ceiling (reference controllers)"
    unavailable = check["status"].str.startswith("ceiling not available").any()
    hits = check[
        check["status"].str.contains("ceiling")
        & ~check["status"].str.startswith("ceiling not available")
    ]
    if unavailable and hits.empty:
        status = check["status"].iloc[0] if len(check) else "ceiling not available"
        return _insufficient(
            "9", text, "tables 1–7", "cells above ceiling", "= 0", np.nan, status, n=0
        )
    by_table = hits.groupby("table").size().to_dict()
    note = ", ".join(f"{t}: {n}" for t, n in by_table.items()) or "none"
    verdict = SUPPORTED if hits.empty else CONTRADICTED
    if not hits.empty:
        note = (
            "the paper reports better than our ceiling in "
            + note
            + " cell(s) — see ceiling_check.csv"
        )
    return Claim(
        "9",
        text,
        "tables 1–7",
        "cells better than the ceiling",
        "= 0",
        np.nan,
        float(len(hits)),
        np.nan,
        np.nan,
        0,
        verdict,
        note,
    )


def check_claims(
    ctx: ReportContext, *, compute: pd.DataFrame | None = None, ceiling: pd.DataFrame | None = None
) -> pd.DataFrame:
    """Every claim, one row each (see the module docstring)."""
    ctx.__dict__["_claims_memo"] = {}
    try:
        return _check_claims(ctx, compute, ceiling)
    finally:
        ctx.__dict__.pop("_claims_memo", None)


def _check_claims(
    ctx: ReportContext, compute: pd.DataFrame | None, ceiling: pd.DataFrame | None
) -> pd.DataFrame:
    claims = [
        trend_claim(
            "1a", "pendulum (gym): heavier train masses generalise better", "table1", "mass", ctx
        ),
        trend_claim(
            "1b",
            "pendulum (second engine, pymunk for Unity): heavier train masses generalise better",
            "table6",
            "mass",
            ctx,
        ),
        trend_claim("2a", "cart-pole: heavier carts generalise better", "table7", "cart_mass", ctx),
        trend_claim(
            "2b",
            "cart-pole: heavier poles generalise better (weaker than carts)",
            "table7",
            "pole_mass",
            ctx,
        ),
        trend_claim(
            "3",
            "ball-push: lighter balls generalise better (error grows with train mass)",
            "table2",
            "mass",
            ctx,
        ),
        compare_claim("4a", "pendulum: RGSC ≥ joint", "table3", "rgsc", "joint", ctx),
        compare_claim("4b", "pendulum: RGSC ≥ PER", "table3", "rgsc", "per", ctx),
        compare_claim(
            "4c", "pendulum: RGSC ≥ TD-error-guided curriculum", "table3", "rgsc", "td", ctx
        ),
        *_eta1_claims(ctx, "4"),
        oracle_claim("5a", "pendulum: RGSC within 1% of the oracle's success", "table3", 0.01, ctx),
        *_eta1_claims(ctx, "5"),
        oracle_claim(
            "5b", "cart-pole: RGSC within 4% of the oracle's success", "table4", 0.04, ctx
        ),
        oracle_claim("5c", "ball-push: RGSC within 2× of the oracle's error", "table5", 2.0, ctx),
        compare_claim("6a", "cart-pole: RGSC ≥ joint", "table4", "rgsc", "joint", ctx),
        compare_claim("6b", "ball-push: RGSC ≥ joint", "table5", "rgsc", "joint", ctx),
        *compute_claims(ctx, compute),
        uniformity_claim(ctx),
        ceiling_claim(ceiling_check(ctx) if ceiling is None else ceiling),
    ]
    return pd.DataFrame([c.__dict__ for c in claims], columns=COLUMNS).set_index("id")


def _eta1_claims(ctx: ReportContext, family: str) -> list[Claim]:
    """Claims 4a–c (``family="4"``) or 5a (``"5"``) for RGSC as eq. 2 is printed (η = 1),
    where the profile runs it."""
    if "rgsc_eta1" not in columns(get_experiment("table3"), get_profile(ctx.profile)):
        return []
    if family == "4":
        return [
            compare_claim(
                "4a′", "pendulum: RGSC with η = 1 ≥ joint", "table3", "rgsc_eta1", "joint", ctx
            ),
            compare_claim(
                "4b′", "pendulum: RGSC with η = 1 ≥ PER", "table3", "rgsc_eta1", "per", ctx
            ),
            compare_claim(
                "4c′",
                "pendulum: RGSC with η = 1 ≥ TD-error-guided",
                "table3",
                "rgsc_eta1",
                "td",
                ctx,
            ),
        ]
    return [
        oracle_claim(
            "5a′",
            "pendulum: RGSC with η = 1 within 1% of the oracle's success",
            "table3",
            0.01,
            ctx,
            column="rgsc_eta1",
        ),
    ]


VERDICT_COLOURS = {
    SUPPORTED: "background-color: #d8f0d8",
    CONTRADICTED: "background-color: #f6d5d5",
    INCONCLUSIVE: "background-color: #f6efd0",
    INSUFFICIENT: "background-color: #eeeeee",
}


def style_claims(frame: pd.DataFrame):
    """The claims table with verdicts coloured."""
    num = {c: "{:.3f}" for c in ("paper", "ours", "ci_low", "ci_high")}
    return (
        frame.style.format(num, na_rep="–")
        .map(lambda v: VERDICT_COLOURS.get(v, ""), subset=["verdict"])
        .set_properties(subset=["note", "claim"], **{"text-align": "left"})
    )
