"""Repository hygiene: dependency lists agree, the layout exists, the torch pin holds, the
import layers (``[tool.importlinter]`` in ``pyproject.toml``) are kept."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tomllib

import pytest

from rgsc.paths import ROOT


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
    from rgsc.reporting.env_figures import ENV_FIGURES  # late: it loads matplotlib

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


def _lint_imports(root) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package and ``pyproject.toml`` under ``root``."""
    return subprocess.run(
        [sys.executable, "-c", "from importlinter.cli import lint_imports_command as c; c()",
         "--no-cache", "--config", str(root / "pyproject.toml")],
        cwd=root, capture_output=True, text=True,
    )  # fmt: skip


def test_the_import_layers_are_kept():
    r = _lint_imports(ROOT)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr


def test_the_import_layers_catch_a_lazy_back_arrow(tmp_path):
    """The contract can fail: a copy of the package whose envs import the CLI inside a
    function (an import-linter edge like any other) breaks it."""
    shutil.copytree(ROOT / "rgsc", tmp_path / "rgsc", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    with open(tmp_path / "rgsc" / "envs" / "base.py", "a") as f:
        f.write("\n\ndef _back_arrow():\n    from rgsc.cli import main\n\n    return main\n")
    r = _lint_imports(tmp_path)
    assert r.returncode == 1 and "rgsc.envs.base -> rgsc.cli" in r.stdout, r.stdout + r.stderr


def test_run_specs_and_the_table_reports_import_no_torch():
    """torch costs about 1.5 s per process: a run spec (which validates its DDPG config) and
    the table notebooks' modules do without it; the agents' names still import on use."""
    code = (
        "import sys; from rgsc.experiments.plan import all_specs; all_specs('paper'); "
        "from rgsc.reporting import ReportContext, claims, figures, tables; "
        "print('torch' in sys.modules); from rgsc.agents import DDPG, load_policy; "
        "print('torch' in sys.modules, DDPG.__module__, load_policy.__module__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "rgsc.agents.ddpg", "rgsc.agents.policy"]
    import rgsc.agents

    assert "DDPG" in dir(rgsc.agents)
    with pytest.raises(AttributeError, match="no attribute 'DPG'"):
        rgsc.agents.DPG  # noqa: B018
