"""RGSC around real Stable-Baselines3 learners, at tiny sizes (SAC and PPO)."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc.curriculum import BanditCurriculum, JointCurriculum
from rgsc.integrations.gymnasium import CurriculumWrapper, set_cartpole_pole_mass
from rgsc.names import setting_label
from rgsc.paths import ROOT

sb3 = pytest.importorskip("stable_baselines3")
from rgsc.integrations.sb3 import RGSCCallback  # noqa: E402

MASSES = [2.0, 4.0, 6.0, 8.0, 10.0]
POLES = [0.1, 0.5, 1.0]
EP = 50  # pendulum episodes shortened for speed


def pendulum():
    return gym.make("rgsc/Pendulum-v0", max_episode_steps=EP)


def sac(env, seed=0):
    return sb3.SAC(
        "MlpPolicy",
        env,
        seed=seed,
        learning_starts=20,
        batch_size=32,
        buffer_size=2_000,
        policy_kwargs={"net_arch": [8, 8]},
    )


def ppo(env, seed=0):
    return sb3.PPO(
        "MlpPolicy",
        env,
        seed=seed,
        n_steps=64,
        batch_size=32,
        n_epochs=1,
        policy_kwargs={"net_arch": [8, 8]},
    )


def sac_run(seed=0, K=2, steps=6 * EP):
    cur = BanditCurriculum({"mass": MASSES}, seed=seed)
    env = CurriculumWrapper(pendulum(), cur)
    model = sac(env, seed)
    callback = RGSCCallback(env, K=K, seed=seed, eval_env=pendulum)
    model.learn(steps, callback=callback)
    return callback.result, model


def test_sac_runs_algorithm_1_and_gives_a_curriculum_result():
    result, model = sac_run()
    assert result.method == "rgsc" and result.K == 2 and result.budget_steps == 6 * EP
    assert len(result.bandit_steps) == 3 == len(result.history)
    assert result.env_steps == model.num_timesteps == 6 * EP
    frame = result.history_frame()
    labels = [setting_label(s) for s in result.settings]
    assert labels == [c for c in frame.columns if c.startswith("mass=")] and len(labels) == 5
    np.testing.assert_allclose(frame[labels].sum(axis=1), 1.0)
    for row in result.bandit_steps:
        assert len(row["return_pre"]) == len(row["return_post"]) == 2
        assert row["payoff"] == pytest.approx(
            np.mean(np.subtract(row["return_post"], row["return_pre"]))
        )
    # every training episode ran on its step's draw
    assert [c["setting_index"] for c in result.curve] == [
        r["index"] for r in result.bandit_steps for _ in range(2)
    ]
    assert result.curriculum_eval_s > 0 and result.train_s > 0


def test_same_seed_same_history():
    a, _ = sac_run(seed=5, K=1, steps=4 * EP)
    b, _ = sac_run(seed=5, K=1, steps=4 * EP)
    assert a.history_frame().equals(b.history_frame())
    assert [r["return_post"] for r in a.bandit_steps] == [r["return_post"] for r in b.bandit_steps]


def test_ppo_on_gymnasiums_cartpole_with_a_custom_setter():
    cur = BanditCurriculum({"pole_mass": POLES}, eps=0.2, beta=0.2, seed=0)
    env = CurriculumWrapper(gym.make("CartPole-v1"), cur, setter=set_cartpole_pole_mass)
    model = ppo(env)
    callback = RGSCCallback(env, K=1, seed=0)  # eval env: gym.make("CartPole-v1")
    model.learn(600, callback=callback)
    result = callback.result
    assert result.env_id == "CartPole-v1" and len(result.history) >= 2
    assert {c["pole_mass"] for c in result.curve} <= set(POLES)
    assert env.unwrapped.masspole == env.current[1]["pole_mass"]
    # K = 1: one bandit step per episode, plus the one the budget cut short, if it trained
    assert len(result.bandit_steps) - len(result.curve) in (0, 1)


def test_joint_sampling_is_recorded_without_evaluations():
    cur = JointCurriculum([{"mass": m} for m in MASSES], seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    callback = RGSCCallback(env, seed=0)
    sac(env).learn(4 * EP, callback=callback)
    result = callback.result
    assert result.method == "joint" and result.bandit_steps == []
    assert len(result.curve) == 4 and result.curriculum_eval_s == 0


# -- bad input: one line, before any training, nothing left drawn --------------------------
def _refused(model, callback, steps, cur):
    before = cur.state_dict()
    with pytest.raises(ValueError) as e:
        model.learn(steps, callback=callback)
    msg = str(e.value)
    assert "\n" not in msg
    assert model.num_timesteps == 0 and cur.state_dict() == before
    return msg


def test_a_model_whose_action_space_does_not_match_is_refused():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    model = ppo(
        CurriculumWrapper(
            gym.make("CartPole-v1"),
            JointCurriculum([{"pole_mass": p} for p in POLES], seed=0),
            setter=set_cartpole_pole_mass,
        )
    )
    msg = _refused(model, RGSCCallback(env, K=1), 200, cur)
    assert "the model's action space Discrete(2) does not match the env's action space Box" in msg


def test_k_larger_than_the_budget_is_refused():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    msg = _refused(sac(env), RGSCCallback(env, K=5), 4 * EP, cur)
    assert "K=5" in msg and str(4 * EP) in msg


def test_an_eval_env_for_another_task_is_refused():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    callback = RGSCCallback(env, K=1, eval_env=lambda: gym.make("rgsc/CartPoleContinuous-v0"))
    msg = _refused(sac(env), callback, 2 * EP, cur)
    assert "eval env's" in msg


def test_several_training_envs_are_refused():
    from stable_baselines3.common.vec_env import DummyVecEnv

    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    venv = DummyVecEnv([lambda: env, pendulum])
    msg = _refused(sac(venv), RGSCCallback(env, K=1), 2 * EP, cur)
    assert "one env" in msg


def test_without_sb3_the_import_names_the_extra():
    code = (
        "import sys; sys.modules['stable_baselines3'] = None\n"
        "try:\n    import rgsc.integrations.sb3\n"
        "except ImportError as e:\n    print(e)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.stdout.strip() == (
        "rgsc.integrations.sb3 needs Stable-Baselines3: pip install 'rgsc[sb3]'"
    ), r.stdout + r.stderr
    # the wrapper and the schedule do not need it
    code = "import sys; sys.modules['stable_baselines3'] = None\nimport rgsc.integrations.schedule"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0


# -- the notebook's study, and the README's snippet ----------------------------------------
def test_the_study_trains_once_then_reads_its_records(tmp_path, monkeypatch, capsys):
    from rgsc.experiments import sb3_study as runs
    from rgsc.reporting import ReportContext
    from rgsc.reporting import sb3_study as study

    tiny = runs.Size(300, 1, 1, (8, 8), 1, (("learning_starts", 50), ("batch_size", 32)))
    monkeypatch.setitem(runs.SIZES, "smoke", {"pendulum": tiny})
    ctx = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )
    empty = study.sb3_study(ctx, train=False)
    assert not empty and "`rgsc run sb3 --profile smoke` trains them" in capsys.readouterr().out
    assert empty.table("pendulum").loc["pendulum", "runs"] == "0 of 2 runs finished"
    assert empty.intervals("pendulum").loc["pendulum", "runs"] == "0 of 2 runs finished"
    trained = study.sb3_study(ctx, train=True)
    assert len(trained.records) == 2 and trained.ctx.runs["done"] == 2
    # the study's outputs are labelled with its own runs' machine, as the tables' are
    assert trained.ctx.runs["per_machine"] == {trained.records[0]["machine"]: 2}
    assert f"runs made on {trained.records[0]['machine']} · newest " in trained.ctx.label
    again = study.sb3_study(ctx, train=False)  # read back, nothing trained
    assert again.records == json_roundtrip(trained.records)
    table = again.table("pendulum")
    assert list(table.columns) == ["rgsc", "joint"]
    assert list(table.index) == [f"mass={m}" for m in range(1, 11)] + ["Avg"]
    assert table.isin([0.0, 1.0]).all().all()  # one trial: success is 0 or 1
    (rgsc_result,) = again.results("pendulum")
    assert len(rgsc_result.history) == 1 and rgsc_result.history_frame().shape == (1, 9)
    ci = again.intervals("pendulum")
    assert list(ci.index) == ["rgsc", "joint"] and (ci["n_trials"] == 1).all()
    assert (ci["mean"] == table.loc["Avg", ci.index].to_numpy()).all()  # one trial: no spread
    assert (ci["ci_low"] == ci["mean"]).all() and (ci["ci_high"] == ci["mean"]).all()
    half = study.Study(again.ctx, again.records[:1], runs.runs_of("smoke"))
    assert half.table("pendulum").loc["pendulum", "runs"] == "1 of 2 runs finished"
    assert {p.name for p in half.save()} == {"sb3_runs.csv"}  # no numbers until all are in
    paths = again.save()
    assert {p.name for p in paths} == {"sb3_runs.csv", "sb3_pendulum.csv",
                                       "sb3_pendulum_intervals.csv"}  # fmt: skip
    again.heatmaps()
    assert (tmp_path / "fig" / "sb3_curricula.png").stat().st_size > 0


def json_roundtrip(records):
    import json

    return json.loads(json.dumps(records))


@pytest.mark.slow
def test_the_readme_snippet_runs(monkeypatch):
    """README's "Use RGSC with your own agent" code, at a tiny budget (its one parameter)."""
    import re

    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Use RGSC with your own agent") :]
    section = section[: section.index("\n## ", 5)]
    (code,) = re.findall(r"```python\n(.*?)```", section, re.S)
    assert "steps = 20_000\n" in code
    code = code.replace("steps = 20_000\n", "steps = 1_500\n")  # K=3 × 500-step CartPole episodes
    monkeypatch.setattr("builtins.print", lambda *a, **k: None)
    import torch

    threads = torch.get_num_threads()  # the snippet sets one thread; later tests keep theirs
    scope: dict = {}
    try:
        exec(compile(code, "README.md", "exec"), scope)
    finally:
        torch.set_num_threads(threads)
    assert len(scope["callback"].result.history) == len(scope["callback"].result.bandit_steps) > 0
    assert scope["env"].unwrapped.masspole in (0.1, 0.25, 0.5, 1.0)
