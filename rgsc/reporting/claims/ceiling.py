"""The physics check, not a claim of the paper: the cells of the paper's tables that beat our
reference controllers' ceiling, with the pendulum's ceiling under random start states beside
them."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.experiments.profiles import get_experiment
from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.reporting.ceilings import ceiling_values
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import AVG
from rgsc.reporting.paper import load_paper_table


def ceiling_check(ctx: ReportContext) -> pd.DataFrame:
    """Every cell of the paper's Tables 1–7 better than our reference controller's ceiling,
    one row each (``table``, ``row``, ``column``, ``paper``, ``ceiling``, ``status``); a table
    whose ceiling cannot be computed gets one row saying why."""
    rows = []
    for name in ("table1", "table2", "table3", "table4", "table5", "table6", "table7"):
        exp = get_experiment(name)
        ceiling, status = ceiling_values(exp, ctx.profile)
        paper = load_paper_table(name).frame
        if ceiling is None:
            rows.append({"table": name, "row": "", "column": "", "paper": np.nan,
                         "ceiling": np.nan, "status": status})  # fmt: skip
            continue
        higher = HIGHER_IS_BETTER[exp.metric]
        what = "success above ceiling" if higher else "error below ceiling"
        for r in paper.index:
            for c in paper.columns:
                test = c if exp.kind == "grid" else r
                if test == AVG or test not in ceiling.index:
                    continue
                pv, cv = float(paper.loc[r, c]), float(ceiling[test])
                if not (np.isfinite(pv) and np.isfinite(cv)):
                    continue
                if (pv > cv + 1e-9) if higher else (pv < cv - 1e-9):
                    rows.append({"table": name, "row": r, "column": c, "paper": pv,
                                 "ceiling": cv, "status": what})  # fmt: skip
    frame = pd.DataFrame(rows, columns=["table", "row", "column", "paper", "ceiling", "status"])
    return _with_random_starts(frame, ctx)


#: The pendulum tables and the engine of their random-start ceiling.
RANDOM_START_ENGINES = {"table1": "gym", "table3": "gym", "table6": "pymunk"}


def _with_random_starts(frame: pd.DataFrame, ctx: ReportContext) -> pd.DataFrame:
    """Beside each pendulum cell, the ceiling under random draws of the protocol's starts
    (:mod:`rgsc.reporting.random_ceiling`): ``random_met``, the fraction of draws the
    reference controller meets, and ``random_not_excluded``, the fraction the bound does not
    rule out (the pymunk pendulum has no bound: 1). The paper's cell is reachable on a
    draw of starts at most that often."""
    frame["random_met"] = np.nan
    frame["random_not_excluded"] = np.nan
    cells = frame["table"].isin(RANDOM_START_ENGINES) & frame["status"].str.contains("above")
    if not cells.any():
        return frame
    from rgsc.reporting.random_ceiling import random_start_ceiling

    rc = random_start_ceiling(ctx).set_index(["engine", "mass"])
    for i, r in frame[cells].iterrows():
        test = r["column"] if get_experiment(r["table"]).kind == "grid" else r["row"]
        key = (RANDOM_START_ENGINES[r["table"]], float(str(test).split("=")[1]))
        if key in rc.index:
            frame.loc[i, "random_met"] = rc.loc[key, "p_met"]
            frame.loc[i, "random_not_excluded"] = rc.loc[key, "p_not_excluded"]
    return frame
