"""Layout of the saved figures: the footer never widens a figure, differences never read
``-0.00``, a budget-study row shares one colour scale."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import pandas as pd
from PIL import Image

from rgsc.reporting import budget_figures, figures, table_style

LONG = "profile paper · runs made on " + "; ".join(
    f"vm (AMD EPYC, family 25 model {i}, 2 cores)" for i in range(6)
)


def _width(fig) -> int:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    with Image.open(io.BytesIO(buf.getvalue())) as im:
        return im.size[0]


def test_the_footer_is_wrapped_to_the_figures_width():
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1])
    bare = _width(fig)
    footer = figures.add_footer(fig, LONG)
    assert footer.get_text().count("\n") >= 2  # one line would be far wider than the axes
    assert footer.get_text().replace("\n", " ") == LONG  # wrapped, not cut
    assert _width(fig) <= bare + 2  # the tight box does not grow sideways to hold it
    plt.close(fig)


def test_a_short_footer_stays_on_one_line():
    fig, ax = plt.subplots(figsize=(6, 3))
    assert "\n" not in figures.add_footer(fig, "profile smoke").get_text()
    plt.close(fig)


def test_two_places_never_prints_negative_zero():
    assert table_style.two_places(-0.001) == "0.00"
    assert table_style.two_places(-0.0) == "0.00"
    assert table_style.two_places(0.004) == "0.00"
    assert table_style.two_places(-0.25) == "-0.25"
    assert table_style.two_places(0.375) == f"{0.375:.2f}"


def test_a_budget_row_shares_one_scale():
    success, ticks = budget_figures._row_scale(pd.Series([0.0, 0.5, 1.0]), better=True)
    assert success == {"vmin": 0.0, "vmax": 1.0} and ticks is None
    error, ticks = budget_figures._row_scale(pd.Series([0.17, 0.3, 5.7]), better=False)
    assert (error["norm"].vmin, error["norm"].vmax) == (0.17, 5.7)
    assert ticks == [0.2, 0.5, 1, 2, 5]


def test_the_html_difference_tables_never_print_negative_zero():
    frame = pd.DataFrame({"a": [-0.001, float("nan")], "b": [-0.25, 0.5]})
    html = table_style.style_table(frame, "success", diff=True).to_html()
    assert "-0.00" not in html and ">0.00<" in html and "–" in html and "-0.25" in html
