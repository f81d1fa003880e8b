"""What every figure shares: saving as PNG and SVG under ``figures/<profile>/`` with the
context's label (profile and machine) as a footer, and the placeholder figure drawn when the
store has nothing to show.

The figures themselves live in the modules named for what they draw:
:mod:`rgsc.reporting.curriculum_figures` (Figures 1 and 6, the mean curriculum),
:mod:`rgsc.reporting.curve_figures` (learning and checkpoint curves),
:mod:`rgsc.reporting.table_figures` (a table as heatmaps),
:mod:`rgsc.reporting.compute_figures` (the compute cost) and
:mod:`rgsc.reporting.ablation_figures` (the K ablation).
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import matplotlib.pyplot as plt

from rgsc.reporting.context import ReportContext

FORMATS = ("png", "svg")


def save_figure(fig: plt.Figure, ctx: ReportContext, stem: str) -> list[Path]:
    """Add the context's label as a footer and write ``<figures>/<stem>.{png,svg}``."""
    add_footer(fig, ctx.label)
    paths = []
    # A fixed salt for the SVG's element ids and no date: the same records give the same bytes.
    with plt.rc_context({"svg.hashsalt": "rgsc"}):
        for fmt in FORMATS:
            p = ctx.figures_dir / f"{stem}.{fmt}"
            fig.savefig(p, dpi=130, bbox_inches="tight", metadata=_metadata(fmt, ctx, stem))
            paths.append(p)
    plt.close(fig)
    return paths


#: The footer's font size (points) and its gap (inches) below the figure's other artists.
FOOTER_SIZE, FOOTER_GAP = 7, 0.04


def add_footer(fig: plt.Figure, text: str) -> plt.Text:
    """``text`` under the figure's own artists (axis labels included), right-aligned to their
    right edge and wrapped to their width. Drawn below them, it never sits on an axis label;
    wrapped, the tight bounding box that :func:`save_figure` crops to never grows sideways to
    hold it (one long line wider than the axes would leave the panels in one part of the
    picture and the rest blank)."""
    fig.draw_without_rendering()  # tick labels and layouts in place, as savefig draws them
    renderer = fig.canvas.get_renderer()
    box = fig.get_tightbbox(renderer)  # inches
    w, h = fig.get_size_inches()
    footer = fig.text(
        box.x1 / w, (box.y0 - FOOTER_GAP) / h, "", ha="right", va="top",
        fontsize=FOOTER_SIZE, color="#666",
    )  # fmt: skip

    def fits(line: str) -> bool:
        footer.set_text(line)
        return footer.get_window_extent(renderer).width <= box.width * fig.dpi

    footer.set_text(_wrap(text, fits))
    return footer


def _wrap(text: str, fits) -> str:
    """``text`` in lines that ``fits``: broken where it lists (after ``;``, before ``·``),
    else between words, a word longer than a line left whole."""
    lines: list[str] = []
    for chunk in re.split(r"(?<=;) | (?=· )", text):
        for word in chunk.split(" ") if not fits(chunk) else [chunk]:
            if lines and fits(f"{lines[-1]} {word}"):
                lines[-1] = f"{lines[-1]} {word}"
            else:
                lines.append(word)
    return "\n".join(lines)


def _metadata(fmt: str, ctx: ReportContext, stem: str) -> dict[str, str]:
    desc = f"rgsc {stem}; {ctx.label}"
    if fmt == "png":
        return {"Title": stem, "Description": desc, "Software": "rgsc"}
    return {"Title": stem, "Description": desc, "Creator": "rgsc", "Date": None}


def _empty(ctx: ReportContext, stem: str, title: str, message: str) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(6, 2.2))
    ax.axis("off")
    ax.set_title(title)
    ax.text(0.5, 0.5, message, ha="center", va="center", transform=ax.transAxes, color="#a00")
    save_figure(fig, ctx, stem)
    return fig


# The notebooks call these figures as ``figures.<name>`` (``from rgsc.reporting import
# figures``), so they stay reachable here. Looked up on first use, not imported: their modules
# import this one's helpers, and an import here would be a cycle.
_NOTEBOOK_FIGURES = {
    "curriculum_frame": "curriculum_figures",
    "curriculum_heatmaps": "curriculum_figures",
    "curriculum_means": "curriculum_figures",
    "learning_curves": "curve_figures",
    "checkpoint_curves": "curve_figures",
    "table_figure": "table_figures",
    "compute_figure": "compute_figures",
    "ablation_figure": "ablation_figures",
}


def __getattr__(name: str):
    if name in _NOTEBOOK_FIGURES:
        return getattr(importlib.import_module(f"rgsc.reporting.{_NOTEBOOK_FIGURES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
