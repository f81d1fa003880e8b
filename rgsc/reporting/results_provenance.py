"""The provenance of RESULTS.md (``templates/RESULTS.md.j2``): how many runs are finished,
and which machines made how many of them, when (the records' own dates).
"""

from __future__ import annotations

from rgsc.experiments.plan import all_specs
from rgsc.machine import names_generation
from rgsc.reporting.context import ReportContext


def provenance(ctx: ReportContext) -> dict[str, object]:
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
            " A label without `family F model M` predates its recording and may cover more"
            " than one CPU generation."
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
