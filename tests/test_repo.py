"""Repository hygiene: dependency lists agree, the layout exists, the torch pin holds."""

from __future__ import annotations

import tomllib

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
    for png in ["pendulum", "cartpole", "pymunk_pendulum", "ball_push"]:
        assert (ROOT / "figures" / "envs" / f"{png}.png").stat().st_size > 1000
