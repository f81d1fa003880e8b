"""The parts of RESULTS.md that need reading and deciding: the numbers and short phrases the
template (``templates/RESULTS.md.j2``) fills in. Each function returns plain values (strings,
lists, dicts, Markdown tables); the prose is the template's. :mod:`.results_page` calls them
and renders the page.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd

from rgsc.experiments.profiles import EXPERIMENTS, budget_specs, get_profile
from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.machine import names_generation
from rgsc.reporting.claims import CONTRADICTED, SUPPORTED
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import AVG, CEILING_ROWS, METHOD_NAMES, pretty_label
from rgsc.reporting.tables import TableReport

#: Envs that stand in for the paper's Unity tasks (``docs/decisions.md``).
STAND_INS = ("rgsc/PymunkPendulum-v0", "rgsc/BallPush-v0")
#: Where the physics check's rows are not a check (no reference controller for that table).
NO_CEILING = "ceiling not available"
#: The claim families of "What reproduces", in the paper's order.
FAMILIES = (
    ("1", "pendulum: heavier train masses generalise better (1a–1c)"),
    ("2", "cart-pole: heavier carts / poles generalise better (2a–2c)"),
    ("3", "ball-push: lighter balls generalise better (3, 3b)"),
    ("4", "pendulum: RGSC against joint, PER and TD-guided (4a–4d, η = 1 variants)"),
    ("5", "RGSC (or joint) close to the oracle (5a–5d)"),
    ("6", "cart-pole and ball-push: RGSC against joint and PER (6a–6c)"),
    ("7", "compute: RGSC against the oracle's grid, curriculum overhead (7a–7f)"),
    ("8", "curricula (8, 8b)"),
)
#: Why a pendulum verdict can differ under a variant (docs/decisions.md).
PROTOCOL_REASONS = {
    "feasible_T": "longer test episodes (600 steps on gym, 800 on pymunk) make every test "
    "mass reachable by the reference controller, so the heavy masses test the learner "
    "instead of scoring 0 for every policy",
    "independent_starts": "each trial meets its own 6 starts instead of 6 shared ones (gym "
    "only: the first 10 of the 200 declared draws were run)",
}
VERDICT_ORDER = (SUPPORTED, CONTRADICTED, "inconclusive", "insufficient data", "waiting")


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


def _interval(lo: float, hi: float, missing: str = "–") -> str:
    return missing if not (np.isfinite(lo) and np.isfinite(hi)) else f"[{lo:.2f}, {hi:.2f}]"


# -- provenance ------------------------------------------------------------------------------------
def runs_sentence(prov: dict, profile: str) -> str:
    """The provenance paragraph: runs done, and which machines made how many of them, when.

    A machine's count spans the experiments and the budget study (a compute comparison needs
    to know whether two runs shared a machine, not which table they belong to)."""
    out = f"**{prov['done']} of {prov['total']} runs** of the `{profile}` profile are finished"
    if prov["budget_total"]:
        out += f", and {prov['budget_done']} of {prov['budget_total']} of the budget study"
    return f"{out}. {machines_sentence(prov)}"


def machines_sentence(prov: dict) -> str:
    """Which machines made how many runs, when (the records' own dates)."""
    per = prov["per_machine"]
    if not per:
        return "Their records do not name their machine or date."
    when = f" between {prov['first']} and {prov['last']} (UTC)" if prov["first"] else ""
    made = (
        f" on {next(iter(per))}"
        if len(per) == 1
        else ": " + ", ".join(f"{n} on {m}" for m, n in per.items())
    )
    out = f"They were made{when}{made}{unrecorded(prov)}."
    generations = [names_generation(m) for m in per]
    if any(generations) and not all(generations):
        out += (
            " A label without the CPU's generation (`family F model M`) predates its "
            "recording, and its model name alone can cover more than one generation."
        )
    return out


def unrecorded(prov: dict) -> str:
    """The "; N runs … predate …" clause: the runs whose records name no machine or date, the
    experiments' and the budget study's apart (only where some other run names its machine)."""
    if not prov["per_machine"]:
        return ""
    n, b = int(prov["unrecorded"]), int(prov["unrecorded_budget"])
    parts = [f"{n} experiment run{'s' * (n != 1)}"] if n else []
    parts += [f"{b} run{'s' * (b != 1)} of the budget study"] if b else []
    if not parts:
        return ""
    verb = "predates" if n + b == 1 else "predate"
    return f"; {' and '.join(parts)} {verb} recording their machine and date"


# -- claims ----------------------------------------------------------------------------------------
def tally(values: pd.Series) -> str:
    kinds = values.astype(str).str.replace(r" \(.*", "", regex=True)
    counts = kinds.value_counts()
    parts = [f"{counts[k]} {k}" for k in VERDICT_ORDER if k in counts]
    parts += [f"{n} {k}" for k, n in counts.items() if k not in VERDICT_ORDER]
    return ", ".join(parts)


def protocol_reasons(verdicts: pd.DataFrame) -> list[str]:
    """Why a verdict can differ under each re-scored protocol of ``verdicts``."""
    return [f"*{p}*: {PROTOCOL_REASONS[p]}" for p in protocol_columns(verdicts)]


def protocol_columns(verdicts: pd.DataFrame) -> list[str]:
    """The re-scored protocols of ``verdicts`` (``verdict <protocol>`` columns where some
    claim was re-scored)."""
    return [
        c.split(" ", 1)[1]
        for c in verdicts.columns
        if c.startswith("verdict ")
        and c.split(" ", 1)[1] in PROTOCOL_REASONS
        and (verdicts[c] != "not re-scored").any()
    ]


def family_lines(verdicts: pd.DataFrame) -> list[str]:
    """Per claim family one line: its verdicts under the printed protocol and the re-scored
    ones, with the claims whose verdict differs (:func:`protocol_reasons` says why)."""
    ids = verdicts.index.astype(str)
    out = []
    for fam, text in FAMILIES:
        rows = verdicts[ids.str.match(rf"^{fam}(?![0-9])")]
        if not len(rows):
            continue
        line = f"**{text}**: printed — {tally(rows['verdict'])}"
        for p in protocol_columns(verdicts):
            v = rows[f"verdict {p}"]
            v = v[v != "not re-scored"]
            if not len(v):
                continue
            line += f"; {p} — {tally(v)}"
            changed = [
                f"{cid} {rows.loc[cid, 'verdict']} → {v[cid]}"
                for cid in v.index
                if str(v[cid]).split(" (")[0] != str(rows.loc[cid, "verdict"]).split(" (")[0]
            ]
            if changed:
                line += f" ({', '.join(changed)})"
        out.append(line + ".")
    return out


#: Note clauses that qualify a claim's evidence rather than state it.
_QUALIFIERS = ("ρ undefined", "on the ", "judged on", "the ceiling is above", "paper column",
               "seconds not compared", "in-sample", "train ", "the paper shows")  # fmt: skip


def clauses(note: object) -> list[str]:
    """``note`` split at its top-level ``;`` (not inside parentheses)."""
    if not isinstance(note, str):
        return []
    out, depth, cur = [], 0, ""
    for ch in note:
        depth += (ch == "(") - (ch == ")")
        if ch == ";" and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [c for c in [*out, cur.strip()] if c]


def evidence(claim: pd.Series) -> str:
    """A short phrase of a claim's evidence, from its note (the full note is in
    ``claims.csv``): its first two clauses that state numbers, else the statistic."""
    kept = [
        c.split(", each")[0] for c in clauses(claim.get("note")) if not c.startswith(_QUALIFIERS)
    ]
    stat = claim.get("statistic")
    text = "; ".join(kept[:2]) if kept else (stat if isinstance(stat, str) else "")
    return textwrap.shorten(text.removeprefix("effect: "), 56, placeholder=" …")


def claims_table(verdicts: pd.DataFrame) -> str:
    """The claims as one Markdown table: verdicts per protocol, ours with its interval, the
    paper's value, the threshold and a short evidence phrase."""
    rows = []
    protocols = protocol_columns(verdicts)
    for cid, c in verdicts.iterrows():
        row = {"id": cid, "claim": c["claim"], "verdict": c["verdict"]}
        for p in protocols:
            v = str(c[f"verdict {p}"])
            row[p] = "–" if v == "not re-scored" else v
        iv = _interval(c["ci_low"], c["ci_high"], "")
        row["ours [95%]"] = "–" if pd.isna(c["ours"]) else f"{c['ours']:.3f} {iv}".strip()
        row["paper"] = c["paper"]
        row["threshold"] = str(c.get("threshold", "")).split(" (")[0]
        row["evidence"] = evidence(c)
        rows.append(row)
    return markdown_table(pd.DataFrame(rows), digits=3, index=False)


# -- tables ----------------------------------------------------------------------------------------
def table_block(rep: TableReport, ceiling: pd.DataFrame, rule: pd.DataFrame) -> dict:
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
    hits = ceiling[(ceiling["table"] == rep.name) & ~_no_ceiling(ceiling)]
    if len(hits):
        block["notes"].append(
            f"the paper reports {len(hits)} cells better than our reference controller can do "
            "(physics check)"
        )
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
        ci = _interval(iv.loc[key, "ci_low"], iv.loc[key, "ci_high"]) if has else "–"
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


def _no_ceiling(ceiling: pd.DataFrame) -> pd.Series:
    return ceiling["status"].astype(str).str.startswith(NO_CEILING)


def physics_counts(ceiling: pd.DataFrame) -> dict:
    """The physics check in numbers: cells above the ceiling per table, and the tables
    without a reference controller."""
    hits = ceiling[~_no_ceiling(ceiling)]
    per = hits.groupby("table").size()
    return {
        "n": len(hits),
        "per_table": ", ".join(f"{t}: {n}" for t, n in per.items()) or "none",
        "missing": [f"{r.table}: {r.status}" for r in ceiling[_no_ceiling(ceiling)].itertuples()],
    }


def learner_check_parts(frame: pd.DataFrame) -> list[str]:
    """Per arm and training setting of ``learner_check.csv``: runs, dead runs, success."""
    parts = []
    for r in frame.itertuples(index=False):
        done, _, total = str(r.runs).partition(" of ")
        count = f"{done} of {total} runs" if total and done != total else f"{done} runs"
        dead = "–" if pd.isna(r.dead) else f"{int(r.dead)} dead"
        succ = (
            "success –"
            if pd.isna(r.success)
            else f"success {r.success:.2f} [{r.ci_low:.2f}, {r.ci_high:.2f}]"
        )
        parts.append(f"{r.arm} on {r.train}: {count}, {dead}, {succ}")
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


# -- reasons ---------------------------------------------------------------------------------------
def budget_caveat(env: str, rule: pd.DataFrame) -> str | None:
    """Why ``env``'s budget is not a confirmed plateau, from the budget rule's row (None
    where it is, or where the profile has no budget study)."""
    if env not in rule.index:
        return None
    r = rule.loc[env]
    if not r["settles_within_cap"] or pd.isna(r["plateau_step"]):
        return f"{env}'s curves do not settle within the budget this profile affords (Budgets)"
    if not r["twice_checked"]:
        return (
            f"the budget study did not reach twice {env}'s budget, so its plateau is not "
            "confirmed (Budgets)"
        )
    return None


def reasons(
    claim: pd.Series, verdicts: pd.DataFrame, ceiling: pd.DataFrame, rule: pd.DataFrame
) -> list[str]:
    """What the records say about why one claim did not reproduce."""
    tables = str(claim["source"]).split("+")
    envs = list(dict.fromkeys(EXPERIMENTS[t].env_id for t in tables if t in EXPERIMENTS))
    out = []
    over = ceiling[~_no_ceiling(ceiling) & ceiling["table"].isin(tables)]
    if len(over):
        sizes = over.groupby("table").size()
        where = (
            f"of {sizes.index[0]}"
            if len(sizes) == 1
            else "(" + ", ".join(f"{n} in {t}" for t, n in sizes.items()) + ")"
        )
        out.append(
            f"*physics ceiling*: the paper reports {len(over)} cells {where} better than "
            "the reference controller does on the same protocol (physics check)"
        )
    for env in envs:
        if caveat := budget_caveat(env, rule):
            out.append(f"*budget*: {caveat}")
        if env in STAND_INS:
            out.append(f"*stand-in engine*: {env} is a pymunk stand-in for the paper's Unity task")
    cid = str(claim["id"])
    if claim.get("eta") and "8" in verdicts.index and cid != "8":
        uniform = verdicts.loc["8"]
        if uniform["verdict"] != SUPPORTED and str(uniform["source"]).split()[0] in tables:
            out.append(
                "*curriculum*: RGSC's curricula are no further from uniform than a "
                f"no-preference bandit's (claim 8: {uniform['verdict']}), so RGSC draws "
                "the settings much as the joint sampler does"
            )
    if claim.get("eta"):
        base = cid.rstrip("′")
        for other in (base, f"{base}′"):
            if other != cid and other in verdicts.index:
                o = verdicts.loc[other]
                same = o["verdict"] == claim["verdict"]
                out.append(
                    f"*η*: with η = {str(o['eta']).split()[0]} (claim {other}) the verdict "
                    f"is {o['verdict']}{', so η is not the reason' if same else ''}"
                )
    return out


def contradicted(verdicts: pd.DataFrame, ceiling: pd.DataFrame, rule: pd.DataFrame) -> list[dict]:
    """The contradicted claims, each with its numbers and the reasons its records show."""
    out = []
    for cid, c in verdicts[verdicts["verdict"] == CONTRADICTED].iterrows():
        row = pd.Series({**c.to_dict(), "id": cid})
        paper = f"the paper's {c['paper']:.3f}" if pd.notna(c["paper"]) else "no paper number"
        out.append({
            "id": cid, "claim": c["claim"], "paper": paper,
            "ours": f"ours {c['ours']:.3f} [{c['ci_low']:.3f}, {c['ci_high']:.3f}]",
            "reasons": reasons(row, verdicts, ceiling, rule)
            or ["nothing in the records accounts for it"],
        })  # fmt: skip
    return out


# -- budgets ---------------------------------------------------------------------------------------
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
            row["latest plateau (env steps)"] = _int(r["plateau_step"], none)
            probed = next(len(pr.settings) for pr in prof.budget_study if pr.env_id == env_id)
            row["probed settings that learn"] = f"{int(r['learning_settings'])} of {probed}"
            row["study reaches twice the budget"] = "yes" if r["twice_checked"] else "no"
            row["the rule's budget"] = _int(
                r["suggested"], "more than the study" if learns else "–"
            )
            row["settles within the affordable cap"] = (
                "no cap" if pd.isna(r["cap"])
                else f"yes (cap {int(r['cap']):,})" if r["settles_within_cap"]
                else f"**no**: the budget stays at the cap, {int(r['cap']):,}"
            )  # fmt: skip
        rows.append(row)
    return markdown_table(pd.DataFrame(rows), index=False)


def rel(path: Path, page: Path) -> str:
    """``path`` relative to the page's folder, with forward slashes."""
    return os.path.relpath(path, page.parent).replace(os.sep, "/")
