"""The protocol figure: success against the test-episode length T (:func:`T_curves`, the
shared starts at every T of :data:`rgsc.protocols.T_GRID`; :func:`protocol_T_figure`).
"""

from __future__ import annotations

import pandas as pd

from rgsc import protocols as pr
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.reporting.protocol_scoring import CEILING_RUN, TABLES, table_specs
from rgsc.reporting.protocol_trials import available


def T_curves(ctx: ReportContext, scores: pd.DataFrame) -> pd.DataFrame:
    """Mean success (over trials and test masses) against T, per row of Tables 1 and 6, per
    method of Table 3, and the ceiling: table, line, T, success."""
    rows = []
    for name in TABLES:
        if not available(scores, name, "T_grid", ctx):
            continue
        specs = {s.hash: s for s in table_specs(ctx, name)}
        sub = scores[(scores["protocol"] == "T_grid") & scores["run"].isin(list(specs))]
        kind = get_experiment(name).kind
        line = [specs[h].train_label if kind == "grid" else column_of(specs[h]) for h in sub["run"]]
        sub = sub.assign(line=line)
        if kind != "grid":
            sub = sub[sub["line"] != "fixed"]
        for (ln, T), g in sub.groupby(["line", "T"], sort=False):
            rows.append([name, ln, int(T), float(g["score"].mean())])
        env = next(iter(specs.values())).env_id
        ceil = scores[
            (scores["run"] == CEILING_RUN)
            & (scores["env_id"] == env)
            & (scores["protocol"] == "T_grid")
        ]
        for T, g in ceil.groupby("T"):
            rows.append([name, "ceiling", int(T), float(g["score"].mean())])
    frame = pd.DataFrame(rows, columns=["table", "line", "T", "success"])
    return frame.sort_values(["table", "line", "T"], kind="mergesort").reset_index(drop=True)


def _line_order(name: str, lines: pd.Series) -> list[str]:
    """The lines of one panel in the table's own order (training masses ascending, methods as
    declared), the ceiling last: the CSV's order is by name, which puts mass=10 before 2."""
    exp = get_experiment(name)
    declared = (
        [setting_label(t) for t in exp.train_settings] if exp.kind == "grid" else list(exp.methods)
    )
    present = list(dict.fromkeys(lines))
    known = [ln for ln in declared if ln in present]
    return (
        known
        + sorted(ln for ln in present if ln not in known and ln != "ceiling")
        + [ln for ln in present if ln == "ceiling"]
    )


def protocol_T_figure(ctx: ReportContext, curves: pd.DataFrame):
    """Success against the test-episode length T: Table 1's rows, Table 3's methods (gym) and
    Table 6's rows (pymunk), each with the ceiling; the feasible T marked."""
    import matplotlib.pyplot as plt

    panels = [
        ("table1", "Table 1 rows (gym)", pr.GYM),
        ("table3", "Table 3 methods (gym)", pr.GYM),
        ("table6", "Table 6 rows (pymunk)", pr.PYMUNK),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    for ax, (name, title, env) in zip(axes, panels, strict=True):
        sub = curves[curves["table"] == name]
        for ln in _line_order(name, sub["line"]):
            g = sub[sub["line"] == ln]
            style = (
                dict(color="black", lw=2.2, ls="--")
                if ln == "ceiling"
                else dict(lw=1.4, marker="o", ms=3)
            )
            ax.plot(g["T"], g["success"], label=ln, **style)
        ax.axvline(pr.FEASIBLE_T[env], color="grey", lw=0.8, ls=":")
        ax.axvline(pr.PROTOCOLS["printed"].steps(env), color="grey", lw=0.8, ls=":")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("test-episode length T (steps)")
        ax.set_xticks(list(pr.T_GRID))
        if not len(sub):
            ax.text(0.5, 0.5, "no saved actors", transform=ax.transAxes, ha="center")
        else:
            ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("success (mean over trials and test masses)")
    axes[0].set_ylim(-0.02, 1.02)
    fig.suptitle("Success against T (dotted: printed T = 300 and the feasible T)", fontsize=11)
    fig.tight_layout()
    return fig
