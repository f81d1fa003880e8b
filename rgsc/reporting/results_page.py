"""RESULTS.md: the paper's claims and tables beside ours, as one Markdown page.

Written by the summary notebook (``notebooks/09_summary.ipynb``) from the run store, never by
hand. For the ``paper`` profile with the default output folders it is ``RESULTS.md`` at the
repository root; otherwise ``<results>/RESULTS.md``. This module loads the page's data
(:func:`page_data`, with the parts :mod:`.results_claims`, :mod:`.results_tables` and
:mod:`.results_provenance` work out) and renders the Jinja2 template
``templates/RESULTS.md.j2``, where the prose is. :func:`write_results` also draws the page's
own figures (:mod:`.claims_figure`): the claims summary that heads it, and the physics check.

The order: the title with the run counts, the claims summary figure, what reproduces, the
claims, the tables beside the paper's (with the ceiling), the physics check, why claims do not
reproduce, the curricula, the K ablation, then compute, budgets and provenance.

Everything on the page is a function of the run store and the code: the dates are the runs'
own (``timings.json``), not the time of the rebuild, so rebuilding from the same records gives
the same bytes. A table whose runs are not all finished shows "n of N runs", never numbers.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pandas as pd

from rgsc.experiments.plan import budget_specs, experiment_specs
from rgsc.experiments.profiles import column_of
from rgsc.experiments.results import status_table
from rgsc.files import atomic_write_text
from rgsc.paths import relative_link, results_page_path
from rgsc.reporting.ablation import ablation_report
from rgsc.reporting.claims import paper_self_test, withhold_unfinished
from rgsc.reporting.context import ReportContext
from rgsc.reporting.curriculum_figures import MEAN_SOURCES
from rgsc.reporting.paper import PAPER_TABLE_NAMES
from rgsc.reporting.results_claims import (
    claims_table,
    contradicted,
    family_lines,
    protocol_columns,
    protocol_reasons,
    tally,
)
from rgsc.reporting.results_provenance import provenance, runs_sentence
from rgsc.reporting.results_tables import (
    budget_rule,
    budget_table,
    dead_run_parts,
    learner_check_table,
    learner_flips,
    learner_peer,
    learner_reading_parts,
    markdown_table,
    physics_counts,
    protocol_tables,
    table_block,
)
from rgsc.reporting.table_report import TableReport
from rgsc.reporting.tables import report

__all__ = ["markdown_table", "page_data", "results_markdown",
           "results_path", "write_results"]  # fmt: skip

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
#: The template, shipped with the package (``rgsc/reporting/templates/``).
TEMPLATE = "RESULTS.md.j2"


def results_path(ctx: ReportContext) -> Path:
    """Where the page goes: the root ``RESULTS.md`` for paper's default outputs."""
    return results_page_path(ctx.profile, ctx.results_dir)


@cache
def _template():
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("rgsc.reporting", "templates"),
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,  # Markdown, not HTML  # noqa: S701
    )
    return env.get_template(TEMPLATE)


def render(data: dict) -> str:
    """The template filled with ``data`` (:func:`page_data`): blank lines collapsed to one,
    one newline at the end."""
    text = _template().render(**data)
    return re.sub(r"\n{3,}", "\n\n", text).strip() + "\n"


# -- the page's data ------------------------------------------------------------------------------
def _always(path: Path, page: Path) -> dict[str, str]:
    """A link for the template: the file's name and its path from the page."""
    return {"name": path.name, "link": relative_link(path, page.parent)}


def _link(path: Path, page: Path) -> dict[str, str] | None:
    """:func:`_always`, or None where the file is missing."""
    return _always(path, page) if path.exists() else None


def _figure(ctx: ReportContext, stem: str, page: Path) -> str | None:
    fig = ctx.figures_dir / f"{stem}.png"
    return relative_link(fig, page.parent) if fig.exists() else None


def _selftest(ctx: ReportContext, page: Path) -> dict:
    st = paper_self_test()
    others = [
        f"*{c.removeprefix('verdict ')}* {(st[c] == 'supported').sum()} of {len(st)}"
        for c in st.columns
        if c.startswith("verdict ")
    ]
    link = _always(ctx.result_path("claims_selftest.csv"), page)
    return {"supported": int((st["verdict"] == "supported").sum()), "total": len(st),
            "others": ", ".join(others), **link}  # fmt: skip


def _table_links(rep: TableReport, page: Path) -> list[dict]:
    ctx = rep.ctx
    paths = [ctx.figures_dir / f"{rep.name}_table.png", ctx.result_path(f"{rep.name}.csv"),
             ctx.figures_dir / f"{rep.name}_checkpoints.png"]  # fmt: skip
    names = ("every cell", "csv", "checkpoints")
    pairs = zip(names, paths, strict=True)
    return [{"name": n, "link": relative_link(p, page.parent)} for n, p in pairs if p.exists()]


def _groups(ctx, reports, rule, page) -> list[dict]:
    out = []
    for title, names in GROUPS:
        tables = []
        for name in names:
            if name in reports:
                block = table_block(reports[name], rule)
                tables.append({**block, "links": _table_links(reports[name], page)})
        learner, dead = {"table": "", "reading": [], "peer": None, "flips": None}, {}
        path, read, runs = (
            ctx.result_path("learner_check.csv"),
            ctx.result_path("learner_check_reading.csv"),
            ctx.result_path("learner_check_runs.csv"),
        )
        if "table7" in names and path.is_file():
            learner["table"] = learner_check_table(pd.read_csv(path))
        if "table7" in names and read.is_file():
            reading = pd.read_csv(read)
            learner["reading"] = learner_reading_parts(reading)
            learner["peer"] = learner_peer(reading)
        if "table7" in names and runs.is_file():
            learner["flips"] = learner_flips(pd.read_csv(runs))
        counts, t4 = ctx.result_path("dead_runs.csv"), ctx.result_path("dead_runs_table4.csv")
        if "table7" in names and counts.is_file() and t4.is_file():
            dead = dead_run_parts(pd.read_csv(counts), pd.read_csv(t4))
        out.append({"title": title, "tables": tables, "learner": learner, "dead": dead})
    return out


def _heatmaps(ctx: ReportContext, page: Path) -> tuple[list[dict], dict | None]:
    done = ctx.store.done_hashes()
    out = []
    for name, title in HEATMAPS:
        specs = {s.hash for s in experiment_specs(name, ctx.profile)}
        if not specs:
            continue
        n = len(specs & done)
        fig = _figure(ctx, f"{name}_curricula", page) if n == len(specs) else None
        out.append({"title": title, "figure": fig, "done": n, "total": len(specs)})
    specs = {
        s.hash
        for name in MEAN_SOURCES
        for s in experiment_specs(name, ctx.profile)
        if column_of(s) == "rgsc"
    }
    if not specs:  # a profile without these comparisons, as the figures above
        return out, None
    n = len(specs & done)
    means = {"title": MEAN_CURRICULA, "done": n, "total": len(specs),
             "figure": _figure(ctx, "curricula_mean", page) if n == len(specs) else None,
             "table": _always(ctx.result_path("curricula.csv.gz"), page)}  # fmt: skip
    return out, means


def _ablation(ctx: ReportContext, page: Path) -> dict:
    rep = ablation_report(ctx)
    out = {"title": rep.title, "status": rep.status, "table": None, "figure": None}
    if rep.finished:
        summary = rep.summary.astype(object)
        summary["n_trials"] = rep.summary["n_trials"].astype(int)
        out["table"] = markdown_table(summary, digits=3)
        out["figure"] = _figure(ctx, rep.name, page)
    return out


def _budgets(ctx: ReportContext, page: Path, rule: pd.DataFrame) -> dict | None:
    study = budget_specs(ctx.profile)
    if not study:
        return None
    done = len({s.hash for s in study} & ctx.store.done_hashes())
    return {"done": done, "total": len(study), "table": budget_table(ctx, rule),
            "figure": _figure(ctx, "budgets", page)}  # fmt: skip


def page_data(
    ctx: ReportContext,
    verdicts: pd.DataFrame,
    compute: pd.DataFrame,
    ceiling: pd.DataFrame,
    page: Path,
    reports: dict[str, TableReport] | None = None,
) -> dict:
    """Everything the template fills in, from the store, the saved tables and the frames the
    summary notebook has (``verdicts`` as :func:`~rgsc.reporting.claims.check_claims` gives
    them, ``compute``, ``ceiling``). A claim on an experiment with unfinished runs shows as
    waiting even where ``verdicts`` were read with ``partial=True``."""
    verdicts = withhold_unfinished(verdicts, ctx)
    reports = reports if reports is not None else table_reports(ctx)
    prov = provenance(ctx)
    rule = budget_rule(ctx)
    status = status_table(ctx.profile, ctx.store)
    status = status[["experiment", "done", "total", "hours", "hours_left"]]
    # the total, the experiments with runs missing, and the studies outside the total (listed
    # after it: their hours are in no other row); every experiment is in status.csv
    is_total = status["experiment"] == "total"
    outside = (is_total.cumsum() > 0) & ~is_total & (status["total"] > 0)
    status = status[(status["done"] < status["total"]) | is_total | outside]
    status = status.rename(
        columns={"hours": "training hours (1 worker)", "hours_left": "hours left (estimated)"}
    )
    heatmaps, means = _heatmaps(ctx, page)
    return {
        "profile": ctx.profile,
        "prov": prov,
        "runs_sentence": runs_sentence(prov, ctx.profile),
        "summary_figure": _figure(ctx, "claims_summary", page),
        "families": family_lines(verdicts),
        "protocol_reasons": protocol_reasons(verdicts, ctx.profile),
        "protocols": protocol_columns(verdicts),
        "n_claims": len(verdicts),
        "tally": tally(verdicts["verdict"]),
        "claims_table": claims_table(verdicts),
        "claims_csv": _always(ctx.result_path("claims.csv"), page),
        "selftest": _selftest(ctx, page),
        "groups": _groups(ctx, reports, rule, page),
        "protocol_tables": protocol_tables(ctx),
        "protocol_T": _figure(ctx, "protocol_T", page),
        "physics_figure": _figure(ctx, "physics_check", page),
        "physics": physics_counts(ceiling),
        "physics_csv": _always(ctx.result_path("ceiling_check.csv"), page),
        "random_csv": _link(ctx.result_path("random_start_ceiling.csv"), page),
        "contradicted": contradicted(verdicts, ceiling, rule),
        "heatmaps": heatmaps,
        "means": means,
        "ablation": _ablation(ctx, page),
        "status_table": markdown_table(status, digits=2, index=False),
        "status_csv": _always(ctx.result_path("status.csv"), page),
        "compute_figure": _figure(ctx, "compute", page),
        "compute_csv": _always(ctx.result_path("compute.csv"), page),
        "budget_cost": _link(ctx.results_dir / "budget_cost.csv", page),
        "budgets": _budgets(ctx, page, rule),
    }


def table_reports(ctx: ReportContext) -> dict[str, TableReport]:
    """Every paper table's report, in the page's order."""
    return {n: report(n, ctx) for _, names in GROUPS for n in names if n in PAPER_TABLE_NAMES}


def results_markdown(
    ctx: ReportContext,
    verdicts: pd.DataFrame,
    compute: pd.DataFrame,
    ceiling: pd.DataFrame,
    page: Path | None = None,
    reports: dict[str, TableReport] | None = None,
) -> str:
    """The whole page as text (see the module docstring). It shows the figures that exist:
    :func:`write_results` draws its own before it."""
    page = page or results_path(ctx)
    return render(page_data(ctx, verdicts, compute, ceiling, page, reports))


def write_results(
    ctx: ReportContext, verdicts: pd.DataFrame, compute: pd.DataFrame, ceiling: pd.DataFrame
) -> Path:
    """Draw the page's figures (the claims summary, the physics check), then write the page
    (atomically) where :func:`results_path` says; return the path."""
    from rgsc.reporting import claims_figure

    page = results_path(ctx)
    shown = withhold_unfinished(verdicts, ctx)
    reports = table_reports(ctx)
    path = ctx.result_path("protocol_claims.csv")
    wide = pd.read_csv(path, dtype={"id": str}) if path.is_file() else None
    claims_figure.claims_summary(shown, ctx, wide if wide is not None and len(wide) else None)
    claims_figure.physics_check(ceiling, ctx, reports)
    atomic_write_text(page, results_markdown(ctx, verdicts, compute, ceiling, page, reports))
    return page
