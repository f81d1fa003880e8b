"""An executed report notebook as HTML (nbconvert), the way ``reports/<profile>/`` shows it:
the parameters it ran with in place of the defaults, alternative text on every figure, and a
link back to the landing page (``index.html``) beside it.
"""

from __future__ import annotations

import html
import json
import os
import re
from pathlib import Path
from typing import Any

from rgsc.paths import ROOT


def _shown_value(name: str, value: Any) -> str:
    """A parameter as the report shows it: paths inside the repository relative to it."""
    if isinstance(value, str) and value.startswith(str(ROOT)):
        value = os.path.relpath(value, ROOT)
    return f"{name} = {value!r}"


def for_reading(nb: Any, title: str) -> Any:
    """The executed notebook as a report shows it: papermill's injected cell folded into the
    parameters cell (which then says what this report ran with, not the defaults), and
    every image given alternative text."""
    injected = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    params = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    if injected and params:
        ran = {}
        for line in injected[0].source.splitlines():
            name, sep, value = line.partition(" = ")
            if sep and name.isidentifier():
                try:
                    ran[name] = json.loads(value.replace("True", "true").replace("False", "false"))
                except ValueError:
                    ran[name] = value
        lines = [_shown_value(k, v) for k, v in ran.items()]
        params[0].source = "# the parameters this report ran with\n" + "\n".join(lines)
        nb.cells = [c for c in nb.cells if c is not injected[0]]
    n = 0
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "image/png" in data and "text/html" not in data:
                # nbconvert's lab template writes no alt text for a PNG output; as HTML
                # (which it prefers to the PNG) the image carries one.
                n += 1
                png = "".join(data["image/png"]).replace("\n", "")
                alt = html.escape(f"{title}: figure {n}", quote=True)
                data["text/html"] = (
                    f'<img src="data:image/png;base64,{png}" alt="{alt}" style="max-width:100%">'
                )
    return nb


def to_html(executed: Path, target: Path, title: str = "") -> Path:
    """Write the executed notebook ``executed`` to ``target`` as its report page, ``title``
    (else the notebook's name) naming its figures; returns ``target``."""
    import nbformat
    from nbconvert import HTMLExporter

    nb = for_reading(nbformat.read(executed, as_version=4), title or executed.stem)
    body, _ = HTMLExporter().from_notebook_node(nb)
    # Every report links back to the landing page beside it.
    back = '<p style="margin:1em 2em"><a href="index.html">← all reports and RESULTS</a></p>'
    body = re.sub(r"(<body[^>]*>)", lambda m: m.group(1) + back, body, count=1)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(body, encoding="utf-8")
    return target
