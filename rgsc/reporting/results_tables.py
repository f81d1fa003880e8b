"""The tables of RESULTS.md (``templates/RESULTS.md.j2``): each paper table's averages beside
the paper's, Tables 1 and 3 under each protocol, the physics check, the learner check and dead
runs, and the budgets; with the Markdown table every section of the page is written in.
:mod:`.results_page` calls them and renders the page.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.experiments.plan import budget_specs
from rgsc.experiments.profiles import EXPERIMENTS, LEARNER_CHECK_ENV, get_profile
from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import (
    AVG,
    CEILING_ROWS,
    METHOD_NAMES,
    key_heading,
    parse_label,
    pretty_label,
)
from rgsc.reporting.table_report import TableReport

#: Where the physics check's rows are not a check (no reference controller for that table).
NO_CEILING = "ceiling not available"


# -- Markdown helpers ----------------------------------------------------------------------------
def _int(v: object, missing: str) -> str:
    return missing if pd.isna(v) else f"{int(v):,}"


def _cell(v: object, digits: int) -> str:
    if isinstance(v, float | np.floating):
        return "–" if not np.isfinite(v) else f"{v:.{digits}f}"
    return str(v).replace("|", "\\|").replace("\n", " ")


def markdown_table(frame: pd.DataFrame, *, digits: int = 2, index: bool = True) -> str:
    """A pipe table of ``frame`` (floats to ``digits`` places, NaN as –)."""
    df = frame.reset_index() if index else frame
    head = "| " + " | ".join(_cell(c, digits) for c in df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    rows = ["| " + " | ".join(_cell(v, digits) for v in r) + " |" for r in df.itertuples(False)]
    return "\n".join([head, rule, *rows])


def interval(lo: float, hi: float, missing: str = "–") -> str:
    """``[lo, hi]`` to 2 places, or ``missing`` where either end is not finite."""
    return missing if not (np.isfinite(lo) and np.isfinite(hi)) else f"[{lo:.2f}, {hi:.2f}]"


# -- tables ----------------------------------------------------------------------------------------
def table_block(rep: TableReport, rule: pd.DataFrame) -> dict:
    """One paper table for the template: its averages beside the paper's (``table``, a
    Markdown table; None until every run is finished), its notes and its figures' stems."""
    exp = rep.exp
    better = "higher" if HIGHER_IS_BETTER[exp.metric] else "lower"
    block = {"name": rep.name, "title": exp.title, "metric": exp.metric, "better": better,
             "done": rep.runs_done, "total": rep.runs_total, "table": None,
             "notes": []}  # fmt: skip
    if rep.runs_done < rep.runs_total:
        return block
    block["table"] = markdown_table(averages(rep), index=False)
    if rep.oracle and exp.kind == "methods":
        block["notes"].append(f"oracle: our grid's best row by average, {rep.oracle}")
    if caveat := budget_caveat(exp.env_id, rule):
        block["notes"].append(f"budget: {caveat}")
    return block


def averages(rep: TableReport) -> pd.DataFrame:
    """Each row's (grid) or method's average over the test settings: ours, its 95% interval
    over trials, the paper's; then the ceiling rows (the reference controllers)."""
    env = rep.exp.env_id
    grid = rep.exp.kind == "grid"
    ours = rep.ours[AVG] if grid else rep.ours.loc[AVG]
    paper = None if rep.paper is None else (rep.paper[AVG] if grid else rep.paper.loc[AVG])
    iv = rep.intervals.copy()
    iv.index = [str(i).split(" (")[0] for i in iv.index]
    label = "train" if grid else "method"
    rows = []
    for key in [k for k in ours.index if k not in CEILING_ROWS]:
        has = key in iv.index
        name = pretty_label(key, env) if grid else METHOD_NAMES.get(key, key)
        ci = interval(iv.loc[key, "ci_low"], iv.loc[key, "ci_high"]) if has else "–"
        rows.append({
            label: name,
            "ours": ours[key],
            "95% interval": ci,
            "n": int(iv.loc[key, "n_trials"]) if has else "–",
            "paper": paper.get(key, np.nan) if paper is not None else np.nan,
        })  # fmt: skip
    names = {CEILING_ROWS[0]: "ceiling", CEILING_ROWS[1]: "ceiling, random starts: met",
             CEILING_ROWS[2]: "ceiling, random starts: not excluded"}  # fmt: skip
    for key in [k for k in CEILING_ROWS if k in ours.index]:
        rows.append({label: names[key], "ours": ours[key], "95% interval": "", "n": "",
                     "paper": np.nan})  # fmt: skip
    return pd.DataFrame(rows)


def no_ceiling(ceiling: pd.DataFrame) -> pd.Series:
    """The physics check's rows that check nothing (:data:`NO_CEILING`)."""
    return ceiling["status"].astype(str).str.startswith(NO_CEILING)


def physics_counts(ceiling: pd.DataFrame) -> dict:
    """The physics check in numbers: cells above the ceiling per table, and the tables
    without a reference controller."""
    hits = ceiling[~no_ceiling(ceiling)]
    per = hits.groupby("table").size()
    return {
        "n": len(hits),
        "per_table": ", ".join(f"{t}: {n}" for t, n in per.items()) or "none",
        "missing": [f"{r.table}: {r.status}" for r in ceiling[no_ceiling(ceiling)].itertuples()],
    }


def learner_check_table(frame: pd.DataFrame) -> str:
    """``learner_check.csv`` as a Markdown table: per arm and training setting, runs finished,
    dead runs, success with its interval, how the test episodes end and the late pass rate;
    empty for a profile without the check (its page then shows no learner-check block)."""
    if frame.empty:
        return ""
    rows, env = [], LEARNER_CHECK_ENV
    for r in frame.itertuples(index=False):
        done, _, total = str(r.runs).partition(" of ")
        ok = not pd.isna(r.success)
        ends = (r.survived, r.ends_track, r.ends_pole)
        rows.append({
            "arm": r.arm,
            key_heading(env, list(parse_label(r.train))): pretty_label(r.train, env),
            "runs": f"{done} of {total}" if total and done != total else done,
            "dead": "–" if pd.isna(r.dead) else int(r.dead),
            "success": f"{r.success:.2f}" if ok else "–",
            "95% interval": interval(r.ci_low, r.ci_high, missing=""),
            "test episodes: survive / track / pole": (
                " / ".join(f"{v:.2f}" for v in ends) if ok else "–"
            ),
            "late pass": f"{r.late_pass:.2f}" if ok else "–",
        })  # fmt: skip
    return markdown_table(pd.DataFrame(rows), index=False)


def learner_peer(read: pd.DataFrame) -> dict | None:
    """The peer comparison's declared verdict with what its prose needs (``verdict``; ``dead``,
    the peer's dead runs; ``fewer``, whether it died less often, not significantly, on some
    setting), or None while the peer has no reading."""
    from rgsc.reporting.learner_check import verdicts  # here: see learner_reading_parts

    g = read[read["other"] == "sb3_ou"]
    if g.empty:
        return None
    return {
        "verdict": verdicts(g)["sb3_ou"],
        "dead": int(g["other_dead"].sum()),
        "fewer": bool((g["outcome"] == "fewer, not significant").any()),
    }


def learner_flips(runs: pd.DataFrame) -> dict | None:
    """``learner_check_runs.csv``'s live runs whose final actor fails its own training setting:
    how many (per arm) and how often they had passed it at the second half's checkpoints.
    None when there is no such run."""
    from rgsc.reporting.learner_check import final_fails  # here: see learner_reading_parts

    alive, fails = final_fails(runs)
    if fails.empty:
        return None
    per = fails.groupby("arm", sort=False).size()
    return {
        "n": len(fails),
        "alive": len(alive),
        "per_arm": ", ".join(f"{arm} {n}" for arm, n in per.items()),
        "late_pass": f"{fails['late_pass'].mean():.2f}",
        "late_min": f"{fails['late_pass'].min():.2f}",
    }


def learner_reading_parts(read: pd.DataFrame) -> list[str]:
    """``learner_check_reading.csv`` as one phrase per comparison: the declared verdict (and,
    while runs are missing, the one they can no longer change), then the dead counts and
    one-sided p-value per training setting."""
    # here: learner_check loads actors, so it imports torch, which the summary never needs
    from rgsc.reporting.learner_check import verdicts

    said = verdicts(read)
    parts = []
    for other, g in read.groupby("other", sort=False):
        cells = []
        for r in g.itertuples(index=False):
            p = "" if pd.isna(r.p_base_more) else f", p = {r.p_base_more:.3f}"
            train = pretty_label(r.train, LEARNER_CHECK_ENV)
            theirs = f"{r.other_dead} of {r.other_runs}" if r.other_runs else "no run yet"
            cells.append(f"{train}: {r.base} {r.base_dead} of {r.base_runs} dead, "
                         f"{other} {theirs}{p}")  # fmt: skip
        settled = g["settled"].iloc[0] if "settled" in g else ""
        verdict = f"**{said[other]}**"
        if said[other] == "not yet" and isinstance(settled, str) and settled:
            verdict += f"; **{settled}** whatever the runs still to come give"
        parts.append(f"{other}: {verdict}. {'; '.join(cells)}")
    return parts


def dead_run_parts(counts: pd.DataFrame, table4: pd.DataFrame) -> dict[str, list[str]]:
    """``dead_runs.csv`` (dead runs per table and method) and ``dead_runs_table4.csv`` (Table
    4's averages with every run and without the dead ones), as phrases."""
    name = {"table7": "the grid (Table 7)"}
    dead = [
        f"{name.get(r.table, r.method)} {int(r.dead)} of {int(r.runs)}"
        for r in counts.itertuples(index=False)
    ]
    avg = table4[table4["test"] == "Avg"].set_index("runs")
    methods = [c for c in avg.columns if c not in ("test", "runs")]
    moved = []
    if {"all", "without dead"} <= set(avg.index):
        moved = [f"{m} {avg.at['all', m]:.2f} → {avg.at['without dead', m]:.2f}" for m in methods]
    return {"dead": dead, "table4": moved}


def protocol_tables(ctx: ReportContext) -> list[str]:
    """Table 1's row averages and Table 3's method averages under each protocol
    (``protocol_table1.csv``, ``protocol_table3.csv``, notebook 14) as Markdown tables."""
    out = []
    for stem, head in (("protocol_table1", "train"), ("protocol_table3", "method")):
        path = ctx.result_path(f"{stem}.csv")
        if not path.is_file():
            continue
        frame = pd.read_csv(path)
        if "protocol" not in frame.columns or not len(frame):
            continue
        frame = frame.set_index(list(frame.columns[:2]))
        if stem == "protocol_table1":
            wide = frame["Avg"].unstack("protocol")
            wide = wide.reindex(list(dict.fromkeys(frame.index.get_level_values(1))))
            order = ("printed", "feasible_T", "independent_starts", "per_episode")
            wide = wide[[c for c in order if c in wide]]
        else:
            wide = frame.xs("Avg", level="test").T
        wide.index.name = head
        out.append(markdown_table(wide))
    return out


# -- budgets ---------------------------------------------------------------------------------------
def budget_caveat(env: str, rule: pd.DataFrame) -> str | None:
    """Why ``env``'s budget is not a confirmed plateau, from the budget rule's row (None
    where it is, or where the profile has no budget study)."""
    if env not in rule.index:
        return None
    r = rule.loc[env]
    if not r["settles_within_cap"] or pd.isna(r["plateau_step"]):
        return f"{env}'s curves do not settle within this profile's budget (Budgets)"
    if not r["twice_checked"]:
        return f"the budget study did not reach twice {env}'s budget: its plateau is unconfirmed"
    return None


def budget_rule(ctx: ReportContext) -> pd.DataFrame:
    """The budget study's rule per env (``budgets.suggested_budgets``), indexed by env id;
    empty without a finished study."""
    from rgsc.reporting import budgets

    frame = budgets.budget_frame(ctx) if budget_specs(ctx.profile) else pd.DataFrame()
    if not len(frame):
        return pd.DataFrame()
    return budgets.suggested_budgets(budgets.plateau_table(frame), ctx).set_index("env_id")


def budget_table(ctx: ReportContext, rule: pd.DataFrame) -> str:
    """Each env's budget and what the budget study says of it, as a Markdown table."""
    prof = get_profile(ctx.profile)
    rows = []
    for env_id in dict.fromkeys(e.env_id for e in EXPERIMENTS.values()):
        if env_id in prof.budget_steps:
            budget = f"{prof.budget_steps[env_id]:,} env steps"
        else:
            budget = f"{prof.budget_episodes[env_id]} episodes"
        row = {"env": env_id, "budget": budget}
        if env_id in rule.index:
            r = rule.loc[env_id]
            learns = r["learning_settings"] > 0
            none = "none within the study" if learns else "–"
            row["plateau (env steps)"] = _int(r["plateau_step"], none)
            probed = next(len(pr.settings) for pr in prof.budget_study if pr.env_id == env_id)
            row["settings that learn"] = f"{int(r['learning_settings'])} of {probed}"
            row["study reaches 2× budget"] = "yes" if r["twice_checked"] else "no"
            row["rule's budget"] = _int(r["suggested"], "more than the study" if learns else "–")
            row["settles within the cap"] = (
                "no cap" if pd.isna(r["cap"])
                else f"yes (cap {int(r['cap']):,})" if r["settles_within_cap"]
                else f"**no**: budget stays at the cap, {int(r['cap']):,}"
            )  # fmt: skip
        rows.append(row)
    return markdown_table(pd.DataFrame(rows), index=False)
