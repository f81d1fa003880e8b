"""Where a report rebuild's files go, and what it records of each notebook.

:class:`Dirs` holds the output folders (results, figures, the HTML reports, the executed
notebooks); :func:`expected_outputs` lists, in them, the files each notebook of
``notebooks/manifest.json`` declares; a :class:`Step` is one notebook's line of a rebuild
(its status, time, report and outputs). :mod:`.pipeline` fills them in; :mod:`.index_page`
lists them on ``reports/<profile>/index.html``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rgsc.paths import output_dirs


@dataclass
class Dirs:
    results: Path
    figures: Path
    reports: Path
    executed: Path

    def fmt(self, template: str) -> Path:
        return Path(
            template.format(
                results=self.results,
                figures=self.figures,
                reports=self.reports,
                executed=self.executed,
            )
        )


def resolve_dirs(
    profile: str,
    *,
    results: str | Path | None = None,
    figures: str | Path | None = None,
    reports: str | Path | None = None,
    executed: str | Path | None = None,
) -> Dirs:
    """The output folders: the given ones, else the profile's (:func:`rgsc.paths.output_dirs`)."""
    d = output_dirs(profile)

    def pick(given, key):
        return (Path(given).expanduser() if given else d[key]).resolve()

    return Dirs(
        pick(results, "results"),
        pick(figures, "figures"),
        pick(reports, "reports"),
        pick(executed, "executed"),
    )


def expected_outputs(
    manifest: dict[str, Any], dirs: Dirs, *, optional: bool = False
) -> dict[str, list[Path]]:
    """Per notebook, the files it declares (its optional ones too when ``optional``)."""
    out = {}
    for nb in manifest["notebooks"]:
        items = list(nb["outputs"]) + (list(nb.get("optional_outputs", [])) if optional else [])
        out[nb["name"]] = [dirs.fmt(t) for t in items]
    return out


@dataclass
class Step:
    name: str
    title: str
    makes: list[str]
    status: str = "not run"
    seconds: float = float("nan")
    error: str = ""
    html: Path | None = None
    executed: Path | None = None
    outputs: list[Path] = field(default_factory=list)
