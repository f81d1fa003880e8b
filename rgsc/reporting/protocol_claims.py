"""The pendulum claims judged on the re-scored tables under each protocol of
:data:`CLAIM_PROTOCOLS` (``protocol_claims.csv``, notebook 14): :class:`ProtocolTrials` is
the claims source that reads them, with each protocol's ceiling.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.reporting.context import ReportContext
from rgsc.reporting.protocol_scoring import METHOD_TABLE, TABLES
from rgsc.reporting.protocol_trials import (
    _as_grid,
    _tests,
    available,
    ceiling_scores,
    trials_frame,
)

#: The protocols the claims are judged under (``per_episode`` changes the criterion).
CLAIM_PROTOCOLS = ("printed", "feasible_T", "independent_starts")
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
