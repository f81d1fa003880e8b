"""RESULTS.md: the paper's tables, claims and heatmaps beside ours, as one Markdown page.

Written by the summary notebook (``notebooks/09_summary.ipynb``) from the run store, never by
hand. For the ``paper`` profile with the default output folders it is ``RESULTS.md`` at the
repository root; otherwise ``<results>/RESULTS.md``. Everything on the page is a function of
the run store and the code: the dates are the runs' own (``timings.json``), not the time of
the rebuild, so rebuilding from the same records gives the same bytes.

A table whose runs are not all finished shows "n of N runs", never numbers.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pandas as pd

from rgsc.experiments.profiles import (
    EXPERIMENTS,
    all_specs,
    budget_specs,
    column_of,
    experiment_specs,
    get_profile,
)
from rgsc.experiments.results import HIGHER_IS_BETTER, status_table
from rgsc.files import atomic_write_text
from rgsc.machine import names_generation
from rgsc.paths import ROOT, output_dirs
from rgsc.reporting.ablation import ablation_report
from rgsc.reporting.claims import CONTRADICTED, SUPPORTED, paper_self_test, withhold_unfinished
from rgsc.reporting.context import ReportContext
from rgsc.reporting.curriculum_figures import MEAN_SOURCES
from rgsc.reporting.labels import METHOD_NAMES
from rgsc.reporting.paper import PAPER_TABLE_NAMES
from rgsc.reporting.tables import TableReport, report

#: Table groups in the order the paper sweep runs them.
GROUPS = (
    ("Gym pendulum", ("table1", "table3")),
    ("Second-engine pendulum (pymunk, for the paper's Unity pendulum)", ("table6",)),
    ("Ball-push", ("table2", "table5")),
    ("Cart-pole", ("table7", "table4")),
)
HEATMAPS = (
    ("fig1", "Figure 1: the first two RGSC curricula of Table 3"),
    ("fig6", "Figure 6: more RGSC curricula"),
    ("fig_eta1", "RGSC with η = 1, as eq. 2 is printed"),
)
#: Title of the mean-curriculum figure (:func:`rgsc.reporting.figures.curriculum_means`).
MEAN_CURRICULA = "Mean RGSC curricula over trials, Tables 3–5 (not in the paper)"


def results_path(ctx: ReportContext) -> Path:
    """Where the page goes: the root ``RESULTS.md`` for paper's default outputs."""
    return page_path(ctx.profile, ctx.results_dir)


def page_path(profile: str, results_dir: Path) -> Path:
    """:func:`results_path` from a profile and its results folder."""
    published = output_dirs("paper")["results"].resolve()
    if profile == "paper" and Path(results_dir).resolve() == published:
        return ROOT / "RESULTS.md"
    return Path(results_dir) / "RESULTS.md"


def as_html(page: Path, at: Path) -> str:
    """The page rendered as HTML for a file in the folder ``at``, its relative links and
    images re-pointed from the page's folder to that one (the reports' landing page)."""
    import mistune

    def move(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"[a-z]+:|#|/", target):
            return m.group(0)
        return f"{m.group(1)}({_rel(page.parent / target, at / 'x')})"

    text = re.sub(r"(!?\[[^\]]*\])\(([^)\s]+)\)", move, page.read_text(encoding="utf-8"))
    return mistune.html(text)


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


def _rel(path: Path, page: Path) -> str:
    return os.path.relpath(path, page.parent).replace(os.sep, "/")


# -- sections ------------------------------------------------------------------------------------
def _provenance(ctx: ReportContext) -> dict[str, object]:
    """The experiments' runs done, the budget study's, and the machines and dates of both
    (the records' own)."""
    done = ctx.store.done_hashes()
    specs = all_specs(ctx.profile)
    n_done = sum(s.hash in done for s in specs)
    return {
        "done": n_done,
        "total": len(specs),
        "budget_done": ctx.runs.get("done", n_done) - n_done,
        "budget_total": ctx.runs.get("total", len(specs)) - len(specs),
        "first": ctx.runs.get("first"),
        "last": ctx.runs.get("last"),
        "per_machine": ctx.runs.get("per_machine", {}),
        "unrecorded": ctx.runs.get("unrecorded", 0) - ctx.runs.get("unrecorded_budget", 0),
        "unrecorded_budget": ctx.runs.get("unrecorded_budget", 0),
    }


def _runs_sentence(prov: dict[str, object], profile: str) -> str:
    """The page's first line: runs done, and which machines made how many of them, when.

    A machine's count spans the experiments and the budget study (a compute comparison needs
    to know whether two runs shared a machine, not which table they belong to)."""
    out = f"**{prov['done']} of {prov['total']} runs** of the `{profile}` profile are finished"
    if prov["budget_total"]:
        out += f", and {prov['budget_done']} of {prov['budget_total']} of the budget study"
    out += "."
    per = prov["per_machine"]
    if not per:
        return out + " Their records do not name their machine or date."
    when = f" between {prov['first']} and {prov['last']} (UTC)" if prov["first"] else ""
    if len(per) == 1:
        made = f" on {next(iter(per))}"
    else:
        made = ": " + ", ".join(f"{n} on {m}" for m, n in per.items())
    out = f"{out} They were made{when}{made}{_unrecorded(prov)}."
    generations = [names_generation(m) for m in per]
    if any(generations) and not all(generations):
        out += (
            " A label without the CPU's generation (`family F model M`) predates its "
            "recording, and its model name alone can cover more than one generation."
        )
    return out


def _unrecorded(prov: dict[str, object]) -> str:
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


def _table_section(rep: TableReport, page: Path, rule: pd.DataFrame) -> list[str]:
    exp = rep.exp
    out = [f"### {exp.title}", ""]
    if rep.runs_done < rep.runs_total:
        out += [f"**{rep.runs_done} of {rep.runs_total} runs** are finished: numbers appear "
                "when all are.", ""]  # fmt: skip
        return out
    better = "higher" if HIGHER_IS_BETTER[exp.metric] else "lower"
    out += [f"{exp.metric}, {better} is better. Ours ({rep.runs_total} runs):", ""]
    ours = rep.display_frame(rep.ours)
    ours.columns = [METHOD_NAMES.get(c, c) for c in ours.columns]
    out += [markdown_table(ours), ""]
    if rep.paper is not None:
        paper = rep.display_frame(rep.paper)
        paper.columns = [METHOD_NAMES.get(c, c) for c in paper.columns]
        out += ["The paper's:", "", markdown_table(paper), ""]
    if len(rep.intervals):
        iv = rep.intervals.copy()
        iv.index = [METHOD_NAMES.get(i, i) for i in iv.index]
        iv.index.name = "row" if exp.kind == "grid" else "method"
        iv = iv[["mean", "ci_low", "ci_high", "n_trials"]]
        out += ["Average over test settings, mean and 95% bootstrap interval over trials:", ""]
        out += [markdown_table(iv, digits=3), ""]
    out += [f"- {n}" for n in rep.notes]
    if caveat := _budget_caveat(exp.env_id, rule):
        out += [f"- Budget: {caveat}"]
    fig = rep.ctx.figures_dir / f"{rep.name}_checkpoints.png"
    if fig.exists():
        out += [f"- Test {exp.metric} at training checkpoints: [{fig.name}]({_rel(fig, page)})"]
    return [*out, ""]


def _claims_section(verdicts: pd.DataFrame) -> list[str]:
    v = verdicts.reset_index()
    cols = ["id", "claim", "eta", "verdict", "ours", "ci_low", "ci_high", "paper", "n_trials",
            "note"]  # fmt: skip
    v = v[[c for c in cols if c in v.columns]].rename(
        columns={"eta": "η", "ci_low": "95% low", "ci_high": "95% high", "n_trials": "n"}
    )
    kinds = verdicts["verdict"].str.replace(r" \(.*", "", regex=True)
    tally = ", ".join(f"{n} {k}" for k, n in kinds.value_counts().items())
    return [
        "## Claims",
        "",
        f"{len(verdicts)} claims: {tally}. The statistic and threshold of each are in "
        "`rgsc.reporting.claims` and `docs/decisions.md`; *paper* is the same statistic on "
        "the paper's own tables (next section); η is the Exp3.S step size of the RGSC runs a "
        "verdict rests on. A verdict needs at least 2 trials per group, and every run of the "
        "tables it reads: until then it is *waiting*, with their run counts.",
        "",
        markdown_table(v, digits=3, index=False),
        "",
    ]


def _self_test_section(selftest: pd.DataFrame) -> list[str]:
    """The claims on the paper's own tables: each should be supported by the paper's data."""
    cols = ["claim", "ours", "ci_low", "ci_high", "n_trials", "verdict",
            *(c for c in selftest.columns if c.startswith("verdict "))]  # fmt: skip
    v = selftest[cols].rename(
        columns={
            "ours": "paper's data",
            "ci_low": "95% low",
            "ci_high": "95% high",
            "n_trials": "n",
        }  # fmt: skip
    )
    ok = (selftest["verdict"] == "supported").sum()
    return [
        "## The claims on the paper's own tables",
        "",
        f"The same statistics on the paper's Tables 1–7, turned into trials at the paper's "
        f"trial counts (`rgsc.reporting.paper_trials`: failures dealt evenly over trials, "
        f"error trials with a 10% spread): {ok} of {len(selftest)} supported. The last "
        "columns read the trials otherwise: *nested* gives one trial all of a row's "
        "failures (trials as unlike as the printed cells allow), *error cv 0.25* a 25% "
        "spread of the error trials. The claims on timings and curricula need records the "
        "paper does not print.",
        "",
        markdown_table(v.reset_index(), digits=3, index=False),
        "",
    ]


def _physics_section(ceiling: pd.DataFrame) -> list[str]:
    """The paper's cells better than our reference controllers (not a claim of the paper)."""
    out = ["## Physics check: the paper against our reference controllers", ""]
    hits = ceiling[~ceiling["status"].str.startswith("ceiling not available")]
    missing = ceiling[ceiling["status"].str.startswith("ceiling not available")]
    per_table = hits.groupby("table").size()
    counts = ", ".join(f"{t}: {n}" for t, n in per_table.items()) or "none"
    out += [
        f"Cells where the paper reports better than the reference controller of "
        f"`rgsc.controllers` does on the same protocol (which knows the true physics): "
        f"{len(hits)} ({counts}). On the pendulum, mass only scales the motor, and heavy "
        "masses cannot swing up within the success window from start states near the "
        'bottom (`docs/decisions.md`, "Reference controllers and the pendulum bound"). '
        "That is on the protocol's own start states; for the pendulum cells, "
        "`random_met` and `random_not_excluded` say how often a random draw of as many "
        "starts lets the reference controller meet the criterion, and how often the bound "
        "does not rule it out (`random_start_ceiling.csv`).",
        "",
    ]
    if len(missing):
        out += [f"- {r.table}: {r.status}" for r in missing.itertuples()] + [""]
    if len(hits):
        out += [markdown_table(hits, digits=2, index=False), ""]
    return out


_COUNT_COLUMNS = {"oracle_env_steps", "rgsc_env_steps", "rgsc_eval_env_steps", "n_trials"}


def _compute_section(ctx: ReportContext, compute: pd.DataFrame) -> list[str]:
    status = status_table(ctx.profile, ctx.store)
    status = status[["experiment", "done", "total", "hours", "hours_left"]].rename(
        columns={"hours": "training hours (1 worker)", "hours_left": "hours left (estimated)"}
    )
    out = ["## Compute", "", "Hours each experiment's finished runs took (a run shared between "
           "experiments counts in each), and an estimate of the hours its missing runs need: "
           "each costs the median finished run like it (same env, method, budget and "
           "protocol; failing that, any method on the same env and budget), on whatever "
           "machines made those, so a curriculum method estimated from fixed runs is "
           "undercounted by its curriculum evaluations:", ""]  # fmt: skip
    out += [markdown_table(status, digits=2, index=False), ""]
    cols = ["oracle_env_steps", "rgsc_env_steps", "rgsc_eval_env_steps", "steps_ratio",
            "steps_ratio_ci_low", "steps_ratio_ci_high", "seconds_on", "oracle_train_s",
            "rgsc_s", "rgsc_curriculum_eval_s", "ratio", "ratio_ci_low", "ratio_ci_high",
            "overhead_s", "n_trials"]  # fmt: skip
    have = [c for c in cols if c in compute.columns]
    shown = compute[have].copy()
    for c in _COUNT_COLUMNS.intersection(have):  # counts, not measurements: no decimals
        shown[c] = [_int(v, "–") for v in shown[c]]
    if have:
        out += ["One RGSC run against the oracle's whole grid, per trial: env steps and seconds "
                "of training and, for RGSC, of its curriculum evaluations (pre- and "
                "post-training, K episodes each per bandit step). Seconds are compared only on "
                "a machine (`seconds_on`) that ran the whole grid and RGSC runs, since CPUs "
                "differ in speed; `overhead_s` is RGSC's evaluation seconds over its training "
                "seconds, within each run:", "",
                markdown_table(shown, digits=3), ""]  # fmt: skip
    cost = ctx.results_dir / "budget_cost.csv"
    if cost.exists():
        out += [f"The profile's estimated cost at its budgets, from the budget study's measured "
                f"rates: [{cost.name}]({_rel(cost, results_path(ctx))}).", ""]  # fmt: skip
    return out


def _heatmap_section(ctx: ReportContext, page: Path) -> list[str]:
    out = ["## Curriculum heatmaps", ""]
    for name, title in HEATMAPS:
        fig = ctx.figures_dir / f"{name}_curricula.png"
        specs = [s.hash for s in _specs(name, ctx)]
        done = len(set(specs) & ctx.store.done_hashes())
        if not specs:
            continue
        if done < len(specs) or not fig.exists():
            out += [f"- {title}: {done} of {len(specs)} runs", ""]
            continue
        out += [f"### {title}", "", f"![{title}]({_rel(fig, page)})", ""]
    fig = ctx.figures_dir / "curricula_mean.png"
    specs = {s.hash for name in MEAN_SOURCES for s in _specs(name, ctx) if column_of(s) == "rgsc"}
    done = len(specs & ctx.store.done_hashes())
    if not specs:  # a profile without these comparisons, as the figures above
        return out
    if done < len(specs) or not fig.exists():
        return [*out, f"- {MEAN_CURRICULA}: {done} of {len(specs)} runs", ""]
    table = ctx.result_path("curricula.csv.gz")
    return [*out, f"### {MEAN_CURRICULA}", "",
            "Each comparison's RGSC runs (the default η) averaged per percentile of training, "
            "by env steps, since cart-pole's runs take from hundreds to thousands of bandit "
            "steps (`docs/decisions.md`, \"Curriculum figures and their table\"); cart-pole "
            "has one panel per variable's bandit, its marginal. Every run's π_t per bandit "
            f"step: [{table.name}]({_rel(table, page)}).", "",
            f"![{MEAN_CURRICULA}]({_rel(fig, page)})", ""]  # fmt: skip


def _ablation_section(ctx: ReportContext, page: Path) -> list[str]:
    """The K ablation (not a paper table): its averages per K and their difference, the figure."""
    rep = ablation_report(ctx)
    out = ["## K ablation (not in the paper)", "",
           f"{rep.title}. The paper does not give Algorithm 1's K; why rgsc uses 3 is in "
           "`docs/decisions.md`. Notebook `12_ablation_k` has the tables per test mass and the "
           f"compute. {rep.status}.", ""]  # fmt: skip
    if not rep.finished:
        return out
    summary = rep.summary.astype(object)
    summary["n_trials"] = rep.summary["n_trials"].astype(int)
    out += [markdown_table(summary, digits=3), ""]
    fig = ctx.figures_dir / f"{rep.name}.png"
    if fig.exists():
        out += [f"![K ablation]({_rel(fig, page)})", ""]
    return out


def _specs(name: str, ctx: ReportContext):
    return experiment_specs(name, ctx.profile)


def _budget_section(ctx: ReportContext, page: Path, rule: pd.DataFrame) -> list[str]:
    study = budget_specs(ctx.profile)
    if not study:
        return []
    done = len({s.hash for s in study} & ctx.store.done_hashes())
    out = ["## Budgets", "", f"Chosen from the budget study ({done} of {len(study)} runs; "
           "reasoning in `docs/decisions.md`):", ""]  # fmt: skip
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
    out += [markdown_table(pd.DataFrame(rows), index=False), ""]
    fig = ctx.figures_dir / "budgets.png"
    if fig.exists():
        out += [f"![budget study]({_rel(fig, page)})", ""]
    return out


#: Envs that stand in for the paper's Unity tasks (``docs/decisions.md``).
STAND_INS = ("rgsc/PymunkPendulum-v0", "rgsc/BallPush-v0")


def _budget_rule(ctx: ReportContext) -> pd.DataFrame:
    """The budget study's rule per env (``budgets.suggested_budgets``), indexed by env id;
    empty without a finished study."""
    from rgsc.reporting import budgets

    frame = budgets.budget_frame(ctx) if budget_specs(ctx.profile) else pd.DataFrame()
    if not len(frame):
        return pd.DataFrame()
    return budgets.suggested_budgets(budgets.plateau_table(frame), ctx).set_index("env_id")


def _budget_caveat(env: str, rule: pd.DataFrame) -> str | None:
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


def _reasons(
    claim: pd.Series, verdicts: pd.DataFrame, ceiling: pd.DataFrame, rule: pd.DataFrame
) -> list[str]:
    """What the records say about why one claim did not reproduce."""
    tables = str(claim["source"]).split("+")
    envs = list(dict.fromkeys(EXPERIMENTS[t].env_id for t in tables if t in EXPERIMENTS))
    out = []
    hits = ~ceiling["status"].str.startswith("ceiling not available")
    over = ceiling[hits & ceiling["table"].isin(tables)]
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
        if caveat := _budget_caveat(env, rule):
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


def _differences_section(
    verdicts: pd.DataFrame, ceiling: pd.DataFrame, rule: pd.DataFrame
) -> list[str]:
    """The claims that did not reproduce, each with what the records say about why; then the
    reasons that hold for every table."""
    out = ["## Where the paper does not reproduce, and why", ""]
    missed = verdicts[verdicts["verdict"] == CONTRADICTED]
    if len(missed):
        out += [
            f"{len(missed)} claims are contradicted by our runs. For each, what the "
            "records say about why:",
            "",
        ]
    else:
        out += ["No claim is contradicted by the finished tables.", ""]
    for cid, c in missed.iterrows():
        row = pd.Series({**c.to_dict(), "id": cid})
        ours = f"ours {c['ours']:.3f} [{c['ci_low']:.3f}, {c['ci_high']:.3f}]"
        paper = f"the paper's {c['paper']:.3f}" if pd.notna(c["paper"]) else "no paper number"
        reasons = _reasons(row, verdicts, ceiling, rule) or [
            "nothing in the records accounts for it"
        ]
        out.append(f"- **{cid}** ({c['claim']}): {ours} against {paper}.")
        out += [f"  - {r}" for r in reasons]
    out += [
        "",
        "Reasons that hold for every table:",
        "",
        "- **Physics ceiling.** Some of the paper's cells are better than any controller we "
        "know can do under the same protocol: see the physics check above.",
        "- **Budget.** The paper does not say how long it trains. Ours come from the budget "
        "study below, not from the paper; where the study does not reach twice a budget, "
        "a probed setting never learns, or an env's curves do not settle within the "
        "longest budget the profile affords, its table and the Budgets table say so.",
        "- **Stand-in engines.** The paper's Unity pendulum and ball-push are replaced by "
        "pymunk versions (`docs/decisions.md`); their absolute numbers are not the paper's "
        "engine's.",
        "- **η.** Eq. 2 as printed has no step size (η = 1); rgsc's default is η = 0.03. "
        "Table 3 runs both, and each claim names the η it used.",
        "",
    ]
    return out


def results_markdown(
    ctx: ReportContext,
    verdicts: pd.DataFrame,
    compute: pd.DataFrame,
    ceiling: pd.DataFrame,
    page: Path | None = None,
) -> str:
    """The whole page as text (see the module docstring), from ``verdicts`` as
    :func:`~rgsc.reporting.claims.check_claims` gives them. A claim on an experiment with
    unfinished runs shows as waiting even where ``verdicts`` were read with ``partial=True``:
    the page reports results, never a look at a sweep under way."""
    verdicts = withhold_unfinished(verdicts, ctx)
    page = page or results_path(ctx)
    prov = _provenance(ctx)
    lines = [
        f"# Results: the `{ctx.profile}` profile",
        "",
        "<!-- Generated by notebooks/09_summary.ipynb (rgsc.reporting.results_page) from the "
        "run store. Do not edit: rebuild with `make figures PROFILE="
        f"{ctx.profile}`. -->",
        "",
        _runs_sentence(prov, ctx.profile),
        "",
        "Commands: `make reproduce PROFILE="
        f"{ctx.profile}` trains what is missing and rebuilds everything; `make figures "
        f"PROFILE={ctx.profile}` rebuilds the tables, figures, HTML reports and this page from "
        "the committed records without training. Per-table notebooks: `notebooks/`; HTML: "
        f"`reports/{ctx.profile}/index.html`.",
        "",
    ]
    rule = _budget_rule(ctx)
    lines += _reproduces_section(ctx, verdicts)
    lines += _claims_section(verdicts)
    lines += _self_test_section(paper_self_test())
    lines += _physics_section(ceiling)
    for title, names in GROUPS:
        lines += [f"## Tables: {title}", ""]
        for name in names:
            if name in PAPER_TABLE_NAMES:
                lines += _table_section(report(name, ctx), page, rule)
        if "table7" in names:
            lines += _learner_check_section(ctx)
    lines += _protocols_section(ctx, page)
    lines += _differences_section(verdicts, ceiling, rule)
    lines += _heatmap_section(ctx, page)
    lines += _ablation_section(ctx, page)
    lines += _compute_section(ctx, compute)
    lines += _budget_section(ctx, page, rule)
    return "\n".join(lines).rstrip() + "\n"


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


def _tally(values: pd.Series) -> str:
    kinds = values.astype(str).str.replace(r" \(.*", "", regex=True)
    counts = kinds.value_counts()
    order = [SUPPORTED, CONTRADICTED, "inconclusive", "insufficient data", "waiting"]
    parts = [f"{counts[k]} {k}" for k in order if k in counts]
    parts += [f"{n} {k}" for k, n in counts.items() if k not in order]
    return ", ".join(parts)


def _reproduces_section(ctx: ReportContext, verdicts: pd.DataFrame) -> list[str]:
    """Per claim family one line: its verdicts under the printed protocol and, for the
    pendulum claims, under the feasible variants, with the reason where they differ."""
    protocols = [
        c for c in verdicts.columns
        if c.startswith("verdict ") and c.split(" ", 1)[1] in PROTOCOL_REASONS
    ]  # fmt: skip
    out = ["## What reproduces", ""]
    out += [
        "Per family of the paper's claims, the verdicts under the printed protocol (the "
        "default), and for the pendulum claims under the declared variants that make the "
        "test feasible (re-scored from the saved actors, notebook 14: `rgsc.protocols`, "
        '`docs/decisions.md`, "Protocol variants (declared before scoring)"). Under '
        "every protocol claims 1a–1c are judged on the test settings where that protocol's "
        "ceiling is above 0, and 5a–5d against the held-out (cross-fitted) oracle.",
        "",
    ]
    ids = verdicts.index.astype(str)
    for fam, text in FAMILIES:
        rows = verdicts[ids.str.match(rf"^{fam}(?![0-9])")]
        if not len(rows):
            continue
        line = f"- **{text}**: printed — {_tally(rows['verdict'])}"
        for col in protocols:
            p = col.split(" ", 1)[1]
            v = rows[col]
            v = v[v != "not re-scored"]
            if not len(v):
                continue
            line += f"; {p} — {_tally(v)}"
            changed = [
                f"{cid} {rows.loc[cid, 'verdict']} → {v[cid]}"
                for cid in v.index
                if str(v[cid]).split(" (")[0] != str(rows.loc[cid, "verdict"]).split(" (")[0]
            ]
            if changed:
                line += f" ({', '.join(changed)}: {PROTOCOL_REASONS[p]})"
        out.append(line + ".")
    if not protocols:
        out.append("- The re-scored protocols are not built for this profile yet (notebook 14).")
    return [*out, ""]


def _protocols_section(ctx: ReportContext, page: Path) -> list[str]:
    """The pendulum tables' averages under each protocol (notebook 14) and the T figure."""
    t1, t3 = ctx.result_path("protocol_table1.csv"), ctx.result_path("protocol_table3.csv")
    if not t1.is_file():
        return []
    out = ["## The pendulum tables under the declared protocols (not in the paper)", ""]
    out += [
        "Row averages of Table 1 (train mass) and method averages of Table 3 (gym), from "
        "the saved actors re-scored under each protocol, with the ceiling (the reference "
        "controller under the same protocol). Full tables: `protocol_table1.csv`, "
        "`protocol_table6.csv`, `protocol_table3.csv`; method comparisons (different / "
        "equivalent within ±0.10 / inconclusive): `protocol_comparisons.csv`; under "
        "independent_starts the spread across draws: `protocol_*_draws.csv`.",
        "",
    ]
    a = _read_protocol_table(t1)
    if a is None:
        return []
    if len(a):
        wide = a["Avg"].unstack("protocol")
        rows = list(dict.fromkeys(a.index.get_level_values(1)))
        wide = wide.reindex(rows)
        order = ("printed", "feasible_T", "independent_starts", "per_episode")
        cols = [c for c in order if c in wide]
        out += _md_table(wide[cols], "train")
    b = _read_protocol_table(t3) if t3.is_file() else None
    if b is not None:
        if len(b):
            avg = b.xs("Avg", level="test")
            out += _md_table(avg.T, "method")
    if ctx.figures_dir.joinpath("protocol_T.png").is_file():
        rel = os.path.relpath(ctx.figures_dir / "protocol_T.png", page.parent)
        out += [f"![Success against the test-episode length T]({rel})", ""]
    return out


def _read_protocol_table(path: Path) -> pd.DataFrame | None:
    """A ``protocol_<table>.csv`` (protocol, row index); None where nothing was re-scored."""
    frame = pd.read_csv(path)
    if "protocol" not in frame.columns or not len(frame):
        return None
    return frame.set_index(list(frame.columns[:2]))


def _md_table(frame: pd.DataFrame, head: str) -> list[str]:
    cols = list(frame.columns)
    lines = ["| " + " | ".join([head, *map(str, cols)]) + " |", "|" + "---|" * (len(cols) + 1)]
    for idx, row in frame.iterrows():
        cells = ["–" if pd.isna(v) else f"{v:.2f}" for v in row]
        lines.append("| " + " | ".join([str(idx), *cells]) + " |")
    return [*lines, ""]


def _learner_check_section(ctx: ReportContext) -> list[str]:
    """A paragraph on the learner check from ``learner_check.csv`` (notebook 13)."""
    path = ctx.result_path("learner_check.csv")
    if not path.is_file():
        return []
    f = pd.read_csv(path)
    if not len(f):
        return []
    out = ["### Learner check (not in the paper)", ""]
    parts = []
    for r in f.itertuples(index=False):
        done, _, total = str(r.runs).partition(" of ")
        count = f"{done} of {total} runs" if total and done != total else f"{done} runs"
        dead = "–" if pd.isna(r.dead) else f"{int(r.dead)} dead"
        succ = (
            "success –"
            if pd.isna(r.success)
            else f"success {r.success:.2f} [{r.ci_low:.2f}, {r.ci_high:.2f}]"
        )
        parts.append(f"{r.arm} on {r.train}: {count}, {dead}, {succ}")
    out += [
        "Are the dead cart-pole runs DDPG on this task, or rgsc's DDPG? Per arm and training "
        "setting (notebook 13; dead by the rule declared in `rgsc.protocols`, success with "
        "a 95% interval over seeds): " + "; ".join(parts) + ".",
        "",
    ]
    return out


def write_results(
    ctx: ReportContext, verdicts: pd.DataFrame, compute: pd.DataFrame, ceiling: pd.DataFrame
) -> Path:
    """Write the page (atomically) where :func:`results_path` says; return the path."""
    page = results_path(ctx)
    atomic_write_text(page, results_markdown(ctx, verdicts, compute, ceiling, page))
    return page
