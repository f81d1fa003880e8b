"""``rgsc train``: one run on one fixed setting, in the sweep's loop, written to a folder."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from rgsc.agents import load_policy
from rgsc.cli import main


def test_rgsc_train_writes_a_record_shaped_run(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--env", "rgsc/Pendulum-v0", "--physics", "mass=2", "--steps", "600",
            "--seed", "3", "--out", str(out), "--eval-every", "300", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    assert "success criterion on" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == [
        "checkpoints.csv", "curve.csv", "policy", "summary.json",
    ]  # fmt: skip
    curve = pd.read_csv(out / "curve.csv")
    # The sweep records' curve format (data/runs/*/<hash>/curve.csv).
    assert list(curve.columns) == [
        "episode", "env_step", "setting_index", "setting", "mass", "return", "length",
        "bandit_step", "wall_time",
    ]  # fmt: skip
    assert curve["episode"].tolist() == [1, 2] and curve["env_step"].tolist() == [300, 600]
    assert set(curve["setting"]) == {"mass=2"}
    checks = pd.read_csv(out / "checkpoints.csv")
    assert set(checks["env_step"]) == {300, 600} and set(checks["episode"]) == {1, 2}
    assert {"method", "train", "test", "trial", "metric", "value", "test_mass"} <= set(checks)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == 600 and summary["setting"] == {"mass": 2.0}
    policy = load_policy(out)
    assert policy.metadata["physics"] == {"mass": 2.0}
    assert policy(np.zeros(3, np.float32)).shape == (1,)


def test_rgsc_train_until_success_stops_at_the_first_success(tmp_path, monkeypatch):
    from rgsc import training

    monkeypatch.setattr(training, "_success", lambda rows: 1.0)  # every check succeeds
    out = tmp_path / "run"
    argv = ["train", "--env", "rgsc/Pendulum-v0", "--steps", "3000", "--out", str(out),
            "--eval-every", "300", "--until-success", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == 300 and summary["first_success_step"] == 300
    assert summary["setting"] == {"mass": 1.0}  # the env's default physics
