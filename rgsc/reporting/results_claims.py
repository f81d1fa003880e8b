"""The claims of RESULTS.md (``templates/RESULTS.md.j2``): the claims table, one line per
claim family, the protocols a verdict was re-scored under, and why each contradicted claim did
not reproduce. Each function returns plain values (strings, lists, dicts, Markdown tables); the
prose is the template's. :mod:`.results_page` calls them and renders the page.
"""

from __future__ import annotations

import textwrap

import pandas as pd

from rgsc.experiments.profiles import EXPERIMENTS
from rgsc.reporting.claims import CONTRADICTED, SUPPORTED
from rgsc.reporting.results_tables import budget_caveat, interval, markdown_table, no_ceiling

#: Envs that stand in for the paper's Unity tasks (``docs/decisions.md``).
STAND_INS = ("rgsc/PymunkPendulum-v0", "rgsc/BallPush-v0")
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
#: The re-scored protocols a verdict can differ under (docs/decisions.md).
REASONED = ("feasible_T", "independent_starts")
VERDICT_ORDER = (SUPPORTED, CONTRADICTED, "inconclusive", "insufficient data", "waiting")


# -- claims ----------------------------------------------------------------------------------------
def tally(values: pd.Series) -> str:
    kinds = values.astype(str).str.replace(r" \(.*", "", regex=True)
    counts = kinds.value_counts()
    parts = [f"{counts[k]} {k}" for k in VERDICT_ORDER if k in counts]
    parts += [f"{n} {k}" for k, n in counts.items() if k not in VERDICT_ORDER]
    return ", ".join(parts)


def protocol_reason(name: str, profile: str) -> str:
    """Why a pendulum verdict can differ under protocol ``name``, with what ``profile`` ran
    of it."""
    from rgsc import protocols as pr
    from rgsc.reporting.protocol_scoring import independent
    from rgsc.reporting.protocol_tables import draws_for

    engines = {pr.GYM: "gym", pr.PYMUNK: "pymunk"}
    if name == "feasible_T":
        return (
            f"longer test episodes ({pr.FEASIBLE_T[pr.GYM]} steps on gym, "
            f"{pr.FEASIBLE_T[pr.PYMUNK]} on pymunk) make every test mass reachable by the "
            "reference controller, so the heavy masses test the learner instead of scoring 0 "
            "for every policy"
        )
    runs = []
    for env, engine in engines.items():
        declared, run = independent(env).n_draws, draws_for(profile).get(env)
        n = 0 if run == 0 else independent(env, run).n_draws
        runs.append(
            f"{engine}: not run" if n == 0
            else f"{engine}: the first {n} of the {declared} declared draws" if n < declared
            else f"{engine}: {n} draws"
        )  # fmt: skip
    return f"each trial meets its own 6 starts instead of 6 shared ones ({'; '.join(runs)})"


def protocol_reasons(verdicts: pd.DataFrame, profile: str) -> list[str]:
    """Why a verdict can differ under each re-scored protocol of ``verdicts``."""
    return [f"*{p}*: {protocol_reason(p, profile)}" for p in protocol_columns(verdicts)]


def protocol_columns(verdicts: pd.DataFrame) -> list[str]:
    """The re-scored protocols of ``verdicts`` (``verdict <protocol>`` columns where some
    claim was re-scored)."""
    return [
        c.split(" ", 1)[1]
        for c in verdicts.columns
        if c.startswith("verdict ")
        and c.split(" ", 1)[1] in REASONED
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
    return textwrap.shorten(text.removeprefix("effect: "), 40, placeholder=" …")


def claims_table(verdicts: pd.DataFrame) -> str:
    """The claims as one Markdown table: verdicts per protocol, ours with its interval, the
    paper's value and a short evidence phrase (each threshold is in the summary figure and
    ``claims.csv``)."""
    rows = []
    protocols = protocol_columns(verdicts)
    for cid, c in verdicts.iterrows():
        row = {"id": cid, "claim": c["claim"], "verdict": c["verdict"]}
        for p in protocols:
            v = str(c[f"verdict {p}"])
            row[p] = "–" if v == "not re-scored" else v
        iv = interval(c["ci_low"], c["ci_high"], "")
        row["ours [95%]"] = "–" if pd.isna(c["ours"]) else f"{c['ours']:.3f} {iv}".strip()
        row["paper"] = c["paper"]
        row["evidence"] = evidence(c)
        rows.append(row)
    return markdown_table(pd.DataFrame(rows), digits=3, index=False)


# -- reasons ---------------------------------------------------------------------------------------
def reasons(
    claim: pd.Series, verdicts: pd.DataFrame, ceiling: pd.DataFrame, rule: pd.DataFrame
) -> list[str]:
    """What the records say about why one claim did not reproduce."""
    tables = str(claim["source"]).split("+")
    envs = list(dict.fromkeys(EXPERIMENTS[t].env_id for t in tables if t in EXPERIMENTS))
    out = []
    over = ceiling[~no_ceiling(ceiling) & ceiling["table"].isin(tables)]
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
