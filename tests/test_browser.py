"""The HTML reports in a real browser (headless Chromium): the checker itself on made-up
pages, then a report the pipeline writes. The whole smoke pipeline's reports are checked
in ``test_notebooks.py`` (slow)."""

from __future__ import annotations

import base64
import io

import pytest

from rgsc.reporting import pipeline
from tests.browser import browser, check_page, save_screenshots
from tests.synthetic_store import fabricate_store


def _png(tmp_path, name="dot.png"):
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (40, 20), (200, 30, 30)).save(buf, format="PNG")
    (tmp_path / name).write_bytes(buf.getvalue())
    return name


def test_the_checker_finds_broken_images_links_and_blank_pages(tmp_path):
    good = _png(tmp_path)
    (tmp_path / "ok.html").write_text(
        f'<html><body><h1>Table 1</h1><img src="{good}"><a href="ok.html#top">self</a>'
        '<a href="https://example.org">web</a><a href="#x">anchor</a></body></html>'
    )
    (tmp_path / "bad.html").write_text(
        '<html><body><h1>Table 1</h1><img src="missing.png"><a href="nowhere.html">x</a>'
        '<img src="data:image/png;base64,' + base64.b64encode(b"not a png").decode() + '">'
        '<table style="width:4000px"><tr><td>wide</td></tr></table></body></html>'
    )
    (tmp_path / "blank.html").write_text("<html><body></body></html>")
    with browser() as drv:
        ok, bad, blank = (
            check_page(drv, tmp_path / f) for f in ("ok.html", "bad.html", "blank.html")
        )
    assert ok.problems == [] and ok.images == 1 and ok.colours > 1
    assert (
        bad.broken_images == ["missing.png", bad.broken_images[1]] and len(bad.broken_images) == 2
    )
    assert bad.broken_links == ["nowhere.html"] and len(bad.overflowing) == 1
    assert blank.problems == ["blank.html: blank page (one colour)"]


@pytest.mark.slow
def test_a_notebook_report_reads_in_a_browser(tmp_path):
    """One notebook's report and the index, from a fabricated store: images load, local
    links lead somewhere, wide tables scroll in their own box, and the page is not blank."""
    fabricate_store(tmp_path / "store", "smoke")
    cfg = pipeline.Config(
        "smoke", train=False, runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"), figures_dir=str(tmp_path / "fig"),
        reports_dir=str(tmp_path / "rep"), executed_dir=str(tmp_path / "exe"), only=["01"],
    )  # fmt: skip
    with browser() as drv:  # skips before the notebook runs where no browser exists
        _, dirs = pipeline.run_pipeline(cfg, log=lambda m: None)
        checks = [
            check_page(drv, dirs.reports / p) for p in ("index.html", "01_table1_gym_pendulum.html")
        ]
    save_screenshots(checks)
    assert [p for c in checks for p in c.problems] == []  # blank figure margins included
    assert checks[1].images >= 2  # the table figure and the learning curves


@pytest.mark.slow
def test_reports_read_the_same_when_their_folder_is_moved(tmp_path):
    """``reports/<profile>/`` copied elsewhere, alone, still shows its images and links
    (the index links copies of the outputs inside the folder)."""
    import shutil

    fabricate_store(tmp_path / "store", "smoke")
    cfg = pipeline.Config(
        "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"), reports_dir=str(tmp_path / "rep"),
        executed_dir=str(tmp_path / "exe"), only=["01", "09"],
    )  # fmt: skip
    with browser() as drv:
        pipeline.run_pipeline(cfg, log=lambda m: None)
        pages = ("index.html", "01_table1_gym_pendulum.html")
        before = [check_page(drv, tmp_path / "rep" / p).images for p in pages]
        moved = tmp_path / "elsewhere" / "reports"
        shutil.copytree(tmp_path / "rep", moved)
        for d in ("res", "fig", "rep"):
            shutil.rmtree(tmp_path / d)
        checks = [check_page(drv, moved / p) for p in pages]
    assert [p for c in checks for p in c.problems] == []
    assert [c.images for c in checks] == before and before[1] >= 2


def test_blank_margins_are_measured():
    from PIL import Image

    from tests.browser import blank_margins

    im = Image.new("RGB", (100, 10), (255, 255, 255))
    im.paste((0, 0, 0), (60, 2, 90, 8))
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    left, right = blank_margins(buf.getvalue())
    assert (left, right) == (0.6, 0.1)


@pytest.mark.parametrize("href", ["https://x.org/a.html", "#top", "mailto:a@b.c"])
def test_web_links_and_anchors_are_not_local(tmp_path, href):
    from tests.browser import _local_target

    assert _local_target(href, tmp_path / "p.html") is None


def _gif_frames(src: str) -> int:
    from PIL import Image

    assert src.startswith("data:image/gif;base64,"), src[:40]
    with Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as im:
        return im.n_frames


@pytest.mark.slow
def test_the_explorers_animation_plays_in_a_browser(tmp_path):
    """The explorer's animation (notebook 15) as the HTML report holds it: an <img> whose GIF
    loads (naturalWidth > 0) and has a frame per kept state, from a committed paper run."""
    from rgsc.reporting import ReportContext, explore

    ctx = ReportContext.create(
        "paper", results_dir=str(tmp_path / "res"), figures_dir=str(tmp_path / "fig")
    )
    ex = explore.explore(ctx, "table1", "mass=10", "fixed", 0, "mass=10", steps=12)
    page = tmp_path / "explore.html"
    page.write_text(f"<html><body><h1>explorer</h1>{ex.animation().data}</body></html>")
    with browser() as drv:
        check = check_page(drv, page)
        ((src, width),) = drv.execute_script(
            "return Array.from(document.querySelectorAll('img.rgsc-animation'))"
            ".map(i => [i.getAttribute('src'), i.naturalWidth]);"
        )
    assert check.problems == [] and width > 0
    assert _gif_frames(src) == 13 and (tmp_path / "fig" / "explore_policy.gif").is_file()


@pytest.mark.slow
def test_the_explorer_notebook_page_reads_in_a_browser(tmp_path):
    """Notebook 15 run by the pipeline on the paper records: its page shows the animation
    (more than one frame) and the deviation figure, and nothing is broken."""
    cfg = pipeline.Config(
        "paper", results_dir=str(tmp_path / "res"), figures_dir=str(tmp_path / "fig"),
        reports_dir=str(tmp_path / "rep"), executed_dir=str(tmp_path / "exe"), only=["15"],
    )  # fmt: skip
    with browser() as drv:
        _, dirs = pipeline.run_pipeline(cfg, log=lambda m: None)
        check = check_page(drv, dirs.reports / "15_explore_policies.html")
        found = drv.execute_script(
            "return Array.from(document.querySelectorAll('img.rgsc-animation'))"
            ".map(i => [i.getAttribute('src'), i.naturalWidth]);"
        )
    save_screenshots([check])
    assert check.problems == [] and check.images >= 2  # the animation and the figure
    assert len(found) == 1 and found[0][1] > 0 and _gif_frames(found[0][0]) > 1
    assert (dirs.figures / "explore_policy.gif").stat().st_size > 0
