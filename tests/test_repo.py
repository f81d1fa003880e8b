"""Repository hygiene: dependency lists agree, the layout exists, the torch pin holds."""

from __future__ import annotations

import re
import tomllib

from rgsc.paths import ROOT
from rgsc.reporting.env_figures import ENV_FIGURES


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_torch_is_pinned():
    assert "torch==2.13.0" in _pyproject()["dependencies"]


def test_environment_yml_mirrors_pyproject():
    project = _pyproject()
    wanted = set(project["dependencies"]) | set(project["optional-dependencies"]["dev"])
    wanted |= set(project["optional-dependencies"]["ray"])
    wanted |= set(project["optional-dependencies"]["sb3"])
    text = (ROOT / "environment.yml").read_text()
    listed = {
        line.strip()[2:].strip().strip('"')
        for line in text.splitlines()
        if line.strip().startswith("- ") and line.startswith("      ")
    }
    assert listed == wanted


def test_layout():
    for p in ["notebooks", "rgsc", "data", "figures", "tests", "Makefile", ".ci/run"]:
        assert (ROOT / p).exists(), p
    assert "make test" in (ROOT / ".ci/run").read_text()
    readme = (ROOT / "README.md").read_text()
    assert "make reproduce" in readme and "make test" in readme
    for stem, _, _ in ENV_FIGURES.values():  # Figures 2-5, as the quick pipeline makes them
        assert f"figures/quick/{stem}.png" in readme, stem
        assert (ROOT / "figures" / "quick" / f"{stem}.png").stat().st_size > 1000


def _readme_block(after: str) -> str:
    """The first ```python block of README.md after the heading ``after``."""
    text = (ROOT / "README.md").read_text()
    return re.search(r"```python\n(.*?)```", text[text.index(after) :], re.S).group(1)


def test_the_readme_snippet_runs_as_written():
    """README's "Using the pieces" snippet, at a budget of 2 episodes instead of its own."""
    code = _readme_block("## Using the pieces")
    small, n = re.subn(r"budget_episodes=\d+", "budget_episodes=2", code)
    assert n == 1
    scope: dict = {}
    exec(compile(small, "README.md", "exec"), scope)
    result = scope["result"]
    assert result.episodes == 2 and result.method == "rgsc"
    assert list(result.history_frame().columns[-5:]) == [f"mass={m}" for m in (2, 4, 6, 8, 10)]
