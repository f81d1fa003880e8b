"""`make reproduce` keeps README's promise: with the committed stores it trains nothing, and
the reports it runs never train."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from rgsc.cli import main
from rgsc.paths import ROOT
from rgsc.reporting import pipeline


def _reproduce_commands(profile: str) -> list[list[str]]:
    """The `rgsc run` commands `make reproduce PROFILE=<profile>` runs (from `make -n`)."""
    out = subprocess.run(
        ["make", "-n", "-s", "reproduce", f"PROFILE={profile}"],
        capture_output=True, text=True, cwd=ROOT, check=True,
    ).stdout  # fmt: skip
    cmds = []
    for line in out.splitlines():
        m = re.search(r"-m rgsc (run .*)$", line.strip())
        if m:
            cmds.append(m.group(1).split())
    return cmds


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_reproduce_trains_nothing_with_the_committed_store(profile):
    """Every `rgsc run` that `make reproduce` calls finds all its runs committed."""
    cmds = _reproduce_commands(profile)
    assert [c[1] for c in cmds][:2] == ["budgets", "all"]
    for study in ("sb3", "learner_check"):  # at paper size, asked for by name
        assert (study in [c[1] for c in cmds]) == (profile != "paper")
    env = {"RGSC_RUNS": str(ROOT / "data" / "runs" / profile)}
    for cmd in cmds:
        r = subprocess.run(
            [sys.executable, "-m", "rgsc", *cmd, "--dry-run"],
            capture_output=True, text=True, cwd=ROOT, env={**_env(), **env}, timeout=600,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert re.search(r": 0 of \d+ runs would train", r.stdout), (cmd, r.stdout[-2000:])


def _env() -> dict[str, str]:
    import os

    return dict(os.environ)


def test_report_never_trains(tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(pipeline, "validate", lambda cfg, manifest: None)
    monkeypatch.setattr(pipeline, "run_pipeline", lambda cfg, **kw: seen.append(cfg))
    for argv in (["report", "--profile", "smoke"], ["report", "--profile", "smoke", "--no-train"]):
        assert main(argv) == 0
    assert [c.train for c in seen] == [False, False]
    assert pipeline.notebook_parameters(pipeline.Config("smoke"))["train"] is False


def test_dry_run_lists_what_would_train_and_trains_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    assert main(["run", "table1", "--profile", "smoke", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "table1 [smoke]: 5 of 5 runs would train" in out and "mass=2 seed 0" in out
    assert not (tmp_path / "store").exists() or not any((tmp_path / "store").iterdir())


def test_arm_is_for_the_learner_check_only(capsys):
    assert main(["run", "table1", "--profile", "smoke", "--arm", "sb3_ou"]) == 2
    assert "--arm 'sb3_ou' applies to learner_check only" in capsys.readouterr().err
    assert main(["run", "learner_check", "--profile", "smoke", "--arm", "nope", "--dry-run"]) == 2
    assert "unknown learner-check arm 'nope'" in capsys.readouterr().err
