"""``reports/<profile>/index.html``, the reports' landing page: the profile's RESULTS.md
rendered as HTML, then every notebook's report with its status, time and outputs.

The page is meant to be moved or served on its own: every output it links to or shows from
the results or figures folders is copied into ``files/`` beside it (:func:`write_index`).
"""

from __future__ import annotations

import datetime as _dt
import html
import re
import shutil
from pathlib import Path

from rgsc.paths import ROOT, relative_link, results_page_path
from rgsc.reporting.report_files import Dirs, Step


def _shown(path: Path) -> str:
    """A folder as the index names it: relative to the repository where it is inside it."""
    path = Path(path)
    return relative_link(path, ROOT) if path.is_relative_to(ROOT) else str(path)


def _publish(path: Path, dirs: Dirs) -> Path:
    """A copy of an output inside the reports folder (``files/<its folder>/<name>``), so that
    ``reports/<profile>/`` can be moved or served on its own; returns the copy."""
    path = Path(path).resolve()
    if path.is_relative_to(dirs.reports):  # a report beside the index: linked as it is
        return path
    for kind, root in (("results", dirs.results), ("figures", dirs.figures)):
        if path.is_relative_to(root):
            copy = dirs.reports / "files" / kind / path.relative_to(root)
            break
    else:
        copy = dirs.reports / "files" / "other" / path.name
    if path.is_file():
        copy.parent.mkdir(parents=True, exist_ok=True)
        if not copy.exists() or copy.stat().st_mtime < path.stat().st_mtime:
            shutil.copy2(path, copy)
    return copy


def _published_page(html_text: str, dirs: Dirs) -> str:
    """The landing page's links and images re-pointed to copies inside the reports folder."""

    def repoint(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"[a-z]+:|#|/", target) or not target.startswith(".."):
            return m.group(0)
        source = (dirs.reports / html.unescape(target)).resolve()
        if not source.is_file():
            return m.group(0)
        return f'{m.group(1)}"{html.escape(relative_link(_publish(source, dirs), dirs.reports))}"'

    return re.sub(r'((?:src|href)=)"([^"]+)"', repoint, html_text)


def as_html(page: Path, at: Path) -> str:
    """The page rendered as HTML for a file in the folder ``at``, its relative links and
    images re-pointed from the page's folder to that one (the landing page)."""
    import mistune

    def move(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"[a-z]+:|#|/", target):
            return m.group(0)
        return f"{m.group(1)}({relative_link(page.parent / target, at)})"

    text = re.sub(r"(!?\[[^\]]*\])\(([^)\s]+)\)", move, page.read_text(encoding="utf-8"))
    return mistune.html(text)


def write_index(steps: list[Step], dirs: Dirs, profile: str, seconds: float) -> Path:
    """``reports/<profile>/index.html``: a landing page. First the profile's RESULTS.md, in
    its order (the claims summary figure, what reproduces, the claims, the tables beside the
    paper's, the physics check, …, provenance), where the summary notebook wrote one; then
    every notebook's report, status, time and outputs (``seconds``: the rebuild's so far).
    Returns the page's path."""
    from rgsc.machine import machine_label

    now = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    rows = []
    for i, s in enumerate(steps, 1):
        href = html.escape(relative_link(s.html, dirs.reports)) if s.html else ""
        link = (
            f"<a href='{href}'>{html.escape(s.name)}</a>"
            if s.html and s.html.exists()
            else html.escape(s.name)
        )
        colour = {"ok": "#d8f0d8", "failed": "#f6d5d5"}.get(s.status, "#eee")
        outs = " ".join(
            f"<a href='{html.escape(relative_link(_publish(p, dirs), dirs.reports))}'>"
            f"{html.escape(p.name)}</a>"
            for p in s.outputs
        )
        secs = f"{s.seconds:.1f}" if s.seconds == s.seconds else ""
        rows.append(
            f"<tr><td>{i}</td><td>{link}</td><td>{html.escape(s.title)}</td>"
            f"<td>{html.escape(', '.join(s.makes))}</td>"
            f"<td style='background:{colour}'>{html.escape(s.status)}</td><td>{secs}</td>"
            f"<td style='font-size:80%'>{outs}</td></tr>"
            + (
                f"<tr><td></td><td colspan='6' style='color:#a00'>{html.escape(s.error)}</td></tr>"
                if s.error
                else ""
            )
        )
    results = results_page_path(profile, dirs.results)
    landing = (
        _published_page(as_html(results, dirs.reports), dirs)
        if results.is_file()
        else ("<p>No RESULTS.md yet: the summary notebook (09) writes it.</p>")
    )
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>rgsc reports — profile {html.escape(profile)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:80em}} table{{border-collapse:collapse;
display:block;overflow-x:auto;max-width:100%}}
td,th{{padding:.3em .6em;border-bottom:1px solid #ddd;vertical-align:top;text-align:left}}
img{{max-width:100%}} .results h1{{font-size:1.6em}}
</style></head><body>
<p><a href="#notebooks">the notebooks' reports</a> · profile <b>{html.escape(profile)}</b></p>
<div class="results">{landing}</div>
<h1 id="notebooks">The notebooks' reports</h1>
<p>profile <b>{html.escape(profile)}</b> · rebuilt on {html.escape(machine_label())} · {now} ·
{seconds:.1f} s</p>
<p>results: {html.escape(_shown(dirs.results))}<br>figures: {html.escape(_shown(dirs.figures))}<br>
executed notebooks: {html.escape(_shown(dirs.executed))} (copies of the outputs shown here are
in <code>files/</code> beside this page)</p>
<table><tr><th>#</th><th>report</th><th>what</th><th>makes</th><th>status</th><th>seconds</th>
<th>outputs</th></tr>
{"".join(rows)}
</table></body></html>
"""
    path = dirs.reports / "index.html"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path
