"""How the reports show a table: numbers to two places, shading like the paper's (darker is
worse), and tables side by side in HTML."""

from __future__ import annotations

import html
from typing import Any

import numpy as np
import pandas as pd

from rgsc.experiments.results import HIGHER_IS_BETTER


def two_places(v: float) -> str:
    """``v`` to two decimals, a value that rounds to zero as ``0.00`` (never ``-0.00``)."""
    text = f"{v:.2f}"
    return text.removeprefix("-") if text == "-0.00" else text


def style_table(frame: pd.DataFrame, metric: str, *, diff: bool = False, vmax: float | None = None):
    """Shade like the paper: darker is worse. A difference table is red where ours is worse."""
    higher = HIGHER_IS_BETTER[metric]
    sty = frame.style.format(two_places, na_rep="–")
    if diff:
        vals = frame.to_numpy(dtype=float)
        m = float(np.nanmax(np.abs(vals))) if np.isfinite(vals).any() else 1.0
        m = max(m, 0.1)
        cmap = "RdBu" if higher else "RdBu_r"
        sty = sty.background_gradient(cmap=cmap, vmin=-m, vmax=m, axis=None)
    else:
        cmap = "Greys_r" if higher else "Greys"
        lo, hi = (0.0, vmax if vmax is not None else 1.0)
        sty = sty.background_gradient(
            cmap=cmap,
            vmin=lo,
            vmax=hi,
            axis=None,
            low=0.0 if not higher else 0.35,
            high=0.35 if not higher else 0.0,
        )
    sty = sty.map(lambda v: "background-color: #fafafa; color: #999" if pd.isna(v) else "")
    return sty


def style_intervals(frame: pd.DataFrame):
    return frame.style.format(
        {"mean": "{:.3f}", "ci_low": "{:.3f}", "ci_high": "{:.3f}"}, na_rep="–"
    )


def side_by_side(parts: list[tuple[str, Any]]) -> str:
    """HTML: titled Stylers (or HTML strings) next to each other, wrapping when narrow."""
    cells = []
    for title, obj in parts:
        if obj is None:
            continue
        body = obj if isinstance(obj, str) else obj.to_html()
        cells.append(f"<div><h4>{html.escape(title)}</h4>{body}</div>")
    return (
        "<div style='display:flex;flex-wrap:wrap;gap:2em;align-items:flex-start'>"
        + "".join(cells)
        + "</div>"
    )
