"""The paper's claims (Sections 1, 2 and 5), each checked against the run store with a verdict
and a 95% interval over trials; and the same checks on the paper's own tables
(:func:`paper_self_test`), which every claim must pass.

Each claim is defined by the function that makes it: the claims read off the tables by
:func:`~rgsc.reporting.claims.tables.table_claims`, the compute claims by
:func:`~rgsc.reporting.claims.compute.compute_claims`, the curriculum claims by
:func:`~rgsc.reporting.claims.curricula.uniformity_claim` and
:func:`~rgsc.reporting.claims.curricula.adapted_curricula_claim`. The list in
:func:`check_claims` is the one registry of them all; :func:`claims_for` takes one table's or
figure's claims from the same functions. The rule of each, and why, is in
``docs/decisions.md`` ("Claims: statistics and verdict rules").

Verdicts: ``supported``, ``contradicted``, ``inconclusive`` (including a statistic the data
leave undefined), ``insufficient data`` (fewer than 2 trials in a group, or no finished runs).
Intervals are 95% percentile bootstraps over trials, resampled within each group (grid row,
method); the oracle is re-selected in every resample. A resample in which a statistic is
undefined (a Spearman ρ of rows that are all equal) counts as showing no effect, never
dropped. Every bootstrap is seeded.

Claims on tables read their data through a *source*: :class:`StoreTrials` (the run store) or
:class:`rgsc.reporting.paper_trials.PaperTrials` (the paper's tables as trials), both giving,
per group, a trials × test-settings frame; the ``paper`` column of :func:`check_claims` is the
same statistic on the paper's trials. The paper's reported cells that beat our reference
controllers are a physics check (:func:`ceiling_check`), not a claim of the paper.

The modules, each importing only from those before it: :mod:`.verdicts` (the record, the
verdicts and the shared constants), :mod:`.trials` (the sources), :mod:`.statistics`,
:mod:`.tables`, :mod:`.compute` and :mod:`.curricula` (the claims), :mod:`.ceiling` (the
physics check); this one holds the whole table.
"""

from __future__ import annotations

import re
from functools import cache

import numpy as np
import pandas as pd

from rgsc.experiments.plan import columns, experiment_specs
from rgsc.experiments.profiles import EXPERIMENTS, VARIANTS, get_experiment, get_profile
from rgsc.reporting.claims.ceiling import RANDOM_START_ENGINES, ceiling_check
from rgsc.reporting.claims.compute import (
    COST_COLUMNS,
    TASKS,
    compute_claims,
    compute_cost,
    curriculum_costs,
    curriculum_eval_steps,
    eval_episode_lengths,
)
from rgsc.reporting.claims.curricula import (
    adapted_curricula_claim,
    null_curricula,
    uniformity_claim,
)
from rgsc.reporting.claims.tables import (
    compare_claim,
    heaviest_row_claim,
    oracle_claim,
    stronger_effect_claim,
    table_claims,
    trend_claim,
)
from rgsc.reporting.claims.trials import StoreTrials, Trials
from rgsc.reporting.claims.verdicts import (
    COLUMNS,
    CONTRADICTED,
    INCONCLUSIVE,
    INSUFFICIENT,
    LEVEL,
    MAJORITY,
    N_BOOT,
    NULL_RUNS,
    OVERHEAD,
    SUPPORTED,
    Claim,
    eta_of,
    verdict_at_most,
    verdict_greater,
    verdict_within,
)
from rgsc.reporting.context import ReportContext
from rgsc.reporting.paper_trials import PaperTrials

__all__ = [
    # the whole table
    "CURRICULUM_FIGURES",
    "SELF_TEST_VARIANTS",
    "VERDICT_COLOURS",
    "check_claims",
    "claims_for",
    "paper_self_test",
    "style_claims",
    "withhold_unfinished",
    # verdicts
    "COLUMNS",
    "CONTRADICTED",
    "INCONCLUSIVE",
    "INSUFFICIENT",
    "LEVEL",
    "MAJORITY",
    "N_BOOT",
    "NULL_RUNS",
    "OVERHEAD",
    "SUPPORTED",
    "Claim",
    "eta_of",
    "verdict_at_most",
    "verdict_greater",
    "verdict_within",
    # trials
    "StoreTrials",
    "Trials",
    # the claims on the tables
    "compare_claim",
    "heaviest_row_claim",
    "oracle_claim",
    "stronger_effect_claim",
    "table_claims",
    "trend_claim",
    # compute
    "COST_COLUMNS",
    "TASKS",
    "compute_claims",
    "compute_cost",
    "curriculum_costs",
    "curriculum_eval_steps",
    "eval_episode_lengths",
    # curricula
    "adapted_curricula_claim",
    "null_curricula",
    "uniformity_claim",
    # the physics check
    "RANDOM_START_ENGINES",
    "ceiling_check",
]


def _frame(claims: list[Claim]) -> pd.DataFrame:
    return pd.DataFrame([c.__dict__ for c in claims], columns=COLUMNS).set_index("id")


def _variants(ctx: ReportContext) -> tuple[str, ...]:
    """Table 3's comparison columns beside ``rgsc`` in ``ctx``'s profile (RGSC with η = 1)."""
    cols = columns(get_experiment("table3"), get_profile(ctx.profile))
    return tuple(v for v in VARIANTS if v in cols)


def _with_paper(frame: pd.DataFrame) -> pd.DataFrame:
    """Fill ``paper`` with the same statistic on the paper's own tables (4a′ reads 4a)."""
    paper = paper_self_test()["ours"]
    base = frame.index.str.rstrip("′")
    has = base.isin(paper.index)
    frame.loc[has, "paper"] = paper.reindex(base[has]).to_numpy()
    return frame


def withhold_unfinished(verdicts: pd.DataFrame, ctx: ReportContext) -> pd.DataFrame:
    """``verdicts`` with every claim whose experiments (named in its ``source``) have
    unfinished runs in ``ctx``'s store emptied: no numbers, no note, and the verdict
    ``waiting (<name>: n of N runs; ...)``. A verdict on part of a table would change as its
    runs land, so none is given; ``paper`` (the paper's own statistic) stays."""
    done = ctx.store.done_hashes()
    counts: dict[str, str] = {}
    out = verdicts.copy()
    for cid, source in verdicts["source"].items():
        names = sorted(set(re.findall(r"\w+", str(source))) & set(EXPERIMENTS))
        for name in names:
            if name not in counts:
                hashes = {s.hash for s in experiment_specs(name, ctx.profile)}
                n = len(hashes & done)
                counts[name] = "" if n == len(hashes) else f"{name}: {n} of {len(hashes)} runs"
        waiting = [counts[name] for name in names if counts[name]]
        if waiting:
            out.loc[cid, ["ours", "ci_low", "ci_high"]] = np.nan
            out.loc[cid, "n_trials"] = 0
            out.loc[cid, "verdict"] = "waiting (" + "; ".join(waiting) + ")"
            out.loc[cid, "note"] = ""
    return out


def check_claims(
    ctx: ReportContext, *, compute: pd.DataFrame | None = None, partial: bool = False
) -> pd.DataFrame:
    """Every claim on ``ctx``'s store, one row each, in the order of the list below: the one
    registry of the claims (the functions in it define them); ``paper`` is the same statistic
    on the paper's own tables (:func:`paper_self_test`). Claims on experiments with unfinished
    runs are *waiting* (:func:`withhold_unfinished`), unless ``partial``: then they read the
    runs finished so far (a look at a sweep under way, never a result)."""
    source = StoreTrials(ctx)
    compute = compute_cost(ctx) if compute is None else compute
    claims = [
        *table_claims(source, _variants(ctx)),
        *compute_claims(compute),
        uniformity_claim(ctx),
        adapted_curricula_claim(ctx, source),
    ]
    frame = _with_paper(_frame(claims))
    frame = frame if partial else withhold_unfinished(frame, ctx)
    return with_protocol_verdicts(frame, ctx)


#: The protocol verdict columns of the claims table (``verdict <protocol>``), the printed one
#: first; from ``protocol_claims.csv`` (notebook 14, :mod:`rgsc.reporting.protocol_claims`).
PROTOCOL_COLUMNS = ("printed", "feasible_T", "independent_starts")


def with_protocol_verdicts(frame: pd.DataFrame, ctx: ReportContext) -> pd.DataFrame:
    """``frame`` with a ``verdict <protocol>`` column per declared protocol where
    ``<results>/protocol_claims.csv`` exists: the pendulum claims re-judged on the re-scored
    saved actors (1a–1c on the test settings where that protocol's ceiling is above 0, 5a
    with the held-out oracle); the other claims read ``not re-scored``. ``verdict`` stays the
    printed protocol's, read from the runs' own evaluations."""
    path = ctx.result_path("protocol_claims.csv")
    if not path.is_file():
        return frame
    wide = pd.read_csv(path)
    if "id" not in wide.columns:  # nothing re-scored
        return frame
    wide = wide.set_index("id")
    out = frame.copy()
    for p in PROTOCOL_COLUMNS:
        col = f"verdict {p}"
        if col in wide.columns:
            out[col] = wide[col].reindex(out.index).fillna("not re-scored")
    return out


#: The experiments whose notebook shows the curricula's claims (8, 8b).
CURRICULUM_FIGURES = ("fig1", "fig6", "fig_eta1")


def claims_for(name: str, ctx: ReportContext, *, partial: bool = False) -> pd.DataFrame:
    """The claims read off experiment ``name`` (a table, or a curriculum figure), as
    :func:`check_claims` gives them (``partial`` likewise): the verdicts a table's own
    notebook shows."""
    source = StoreTrials(ctx)
    if name in CURRICULUM_FIGURES:
        claims = [uniformity_claim(ctx), adapted_curricula_claim(ctx, source)]
    else:
        claims = [c for c in table_claims(source, _variants(ctx)) if c.source == name]
    frame = _with_paper(_frame(claims))
    return frame if partial else withhold_unfinished(frame, ctx)


SELF_TEST_VARIANTS = {
    "nested": PaperTrials(allocation="nested"),
    "error cv 0.25": PaperTrials(error_cv=0.25),
}
"""Other readings of the paper's trials, reported beside the default (:class:`PaperTrials`)."""


def paper_self_test(reading: PaperTrials | None = None) -> pd.DataFrame:
    """The table claims on the paper's own tables as trials (``reading``), with the verdicts
    under the other readings of :data:`SELF_TEST_VARIANTS` beside them (``verdict
    <reading>``). Every claim the paper makes should be supported under the default reading."""
    return _self_test(reading or PaperTrials()).copy()


@cache
def _self_test(reading: PaperTrials) -> pd.DataFrame:
    frame = _frame(table_claims(reading)).drop(columns=["paper", "eta"])
    for name, other in SELF_TEST_VARIANTS.items():
        frame[f"verdict {name}"] = _frame(table_claims(other))["verdict"]
    return frame


VERDICT_COLOURS = {
    SUPPORTED: "background-color: #d8f0d8",
    CONTRADICTED: "background-color: #f6d5d5",
    INCONCLUSIVE: "background-color: #f6efd0",
    INSUFFICIENT: "background-color: #eeeeee",
}


def style_claims(frame: pd.DataFrame):
    """The claims table with verdicts coloured."""
    num = {c: "{:.3f}" for c in ("paper", "ours", "ci_low", "ci_high") if c in frame}
    verdicts = [c for c in frame.columns if str(c).startswith("verdict")]
    return (
        frame.style.format(num, na_rep="–")
        .map(lambda v: VERDICT_COLOURS.get(v, ""), subset=verdicts)
        .set_properties(subset=["note", "claim"], **{"text-align": "left"})
    )
