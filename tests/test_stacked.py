"""Stacked DDPG (issue 7's optimised path): bit-identical to the plain path, and safe to run.

The claim being tested: an agent trained as a member of a :class:`StackGroup` ends with
exactly the weights it would have trained to alone, whoever shares its group and whenever
they leave; and a sweep run with ``stack > 1`` writes the same records as one without.
"""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
import threading

import gymnasium as gym
import pytest
import torch

import rgsc  # noqa: F401 - registers the envs
from rgsc.agents import DDPG, DDPGConfig
from rgsc.agents.stacked import StackedDDPG, StackGroup
from rgsc.experiments import RunSpec, RunStore, run_sweep
from rgsc.experiments.executors import stack_groups

SMALL = {"hidden_sizes": (48, 40), "buffer_size": 5000, "device": "cpu"}


def _physics(env_id: str, i: int) -> dict:
    if env_id == "rgsc/CartPoleContinuous-v0":
        return {"cart_mass": 1.0 + 2 * (i % 3), "pole_mass": 0.1}
    return {"mass": 1.0 + i}


def _plain(env_id: str, cfg: DDPGConfig, seed: int, episodes: int) -> list[torch.Tensor]:
    env = gym.make(env_id, **_physics(env_id, seed))
    agent = DDPG.for_env(env_id, cfg, seed)
    agent.train_episodes(env, episodes, seeds=list(range(10 * seed, 10 * seed + episodes)))
    return [p.detach().clone() for p in (*agent._online, *agent._target)]


def _stacked(env_id: str, cfg: DDPGConfig, episodes: list[int]) -> tuple[list, StackGroup]:
    """Train len(episodes) agents in one group, member i for episodes[i] episodes."""
    group = StackGroup(len(episodes))
    out: dict[int, list[torch.Tensor]] = {}
    errors: list[BaseException] = []

    def work(slot: int) -> None:
        try:
            env = gym.make(env_id, **_physics(env_id, slot))
            agent = StackedDDPG.for_env(env_id, cfg, slot, group=group, slot=slot)
            n = episodes[slot]
            try:
                agent.train_episodes(env, n, seeds=list(range(10 * slot, 10 * slot + n)))
            finally:
                agent.leave()
            out[slot] = [p.detach().clone() for p in (*agent._online, *agent._target)]
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(episodes))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert not errors, errors
    return [out[i] for i in range(len(episodes))], group


@pytest.mark.parametrize(
    ("env_id", "prioritized"),
    [
        ("rgsc/Pendulum-v0", False),
        ("rgsc/Pendulum-v0", True),
        ("rgsc/CartPoleContinuous-v0", False),
        ("rgsc/BallPush-v0", True),
    ],
)
def test_stacked_training_is_bit_identical_to_plain(env_id, prioritized):
    # Members train for different lengths, so the group re-stacks as they leave.
    cfg = DDPGConfig(**SMALL, prioritized=prioritized, critic_weight_decay=1e-2)
    episodes = [2, 1, 2]
    stacked, group = _stacked(env_id, cfg, episodes)
    assert group.updates > 0
    for seed, n in enumerate(episodes):
        for a, b in zip(stacked[seed], _plain(env_id, cfg, seed, n), strict=True):
            assert torch.equal(a, b), (env_id, seed)


def test_stacked_paper_network_is_bit_identical():
    """The paper's (400, 300) networks, where the big layers really run as one bmm."""
    cfg = DDPGConfig(buffer_size=5000, device="cpu")
    stacked, _ = _stacked("rgsc/Pendulum-v0", cfg, [1, 1])
    for seed in range(2):
        for a, b in zip(stacked[seed], _plain("rgsc/Pendulum-v0", cfg, seed, 1), strict=True):
            assert torch.equal(a, b)


def test_group_checks_members():
    cfg = DDPGConfig(**SMALL)
    group = StackGroup(2)
    StackedDDPG.for_env("rgsc/Pendulum-v0", cfg, 0, group=group, slot=0)
    other = DDPGConfig(**{**SMALL, "critic_lr": 5e-4})
    with pytest.raises(ValueError, match="critic_lr"):
        StackedDDPG.for_env("rgsc/Pendulum-v0", other, 1, group=group, slot=1)
    with pytest.raises(ValueError, match="slot 0"):
        StackedDDPG.for_env("rgsc/Pendulum-v0", cfg, 1, group=group, slot=0)
    with pytest.raises(ValueError, match="group size"):
        StackGroup(0)
    agent = StackedDDPG.for_env("rgsc/Pendulum-v0", cfg, 1, group=group, slot=1)
    with pytest.raises(NotImplementedError):
        agent.state_dict()


def test_a_member_cannot_train_after_leaving():
    cfg = DDPGConfig(**SMALL)
    group = StackGroup(1)
    agent = StackedDDPG.for_env("rgsc/Pendulum-v0", cfg, 0, group=group, slot=0)
    env = gym.make("rgsc/Pendulum-v0")
    agent.train_episodes(env, 1, seeds=[0])
    agent.leave()
    agent.act(env.reset(seed=1)[0][None], explore=False)  # acting still works
    with pytest.raises(RuntimeError, match="left its stack group"):
        agent.train_episodes(env, 1, seeds=[1])


def test_member_that_never_joins_does_not_block_the_others():
    """A run that fails before building its agent leaves; the rest train as if alone."""
    cfg = DDPGConfig(**SMALL)
    group = StackGroup(2)
    group.leave(1)
    env = gym.make("rgsc/Pendulum-v0", **_physics("rgsc/Pendulum-v0", 0))
    agent = StackedDDPG.for_env("rgsc/Pendulum-v0", cfg, 0, group=group, slot=0)
    agent.train_episodes(env, 1, seeds=[0])
    agent.leave()
    got = [p.detach() for p in (*agent._online, *agent._target)]
    for a, b in zip(got, _plain("rgsc/Pendulum-v0", cfg, 0, 1), strict=True):
        assert torch.equal(a, b)


TINY = {"hidden_sizes": [32, 32], "batch_size": 16}


def _specs() -> list[RunSpec]:
    tests = [{"mass": 1.0}, {"mass": 3.0}]
    pend = "rgsc/Pendulum-v0"
    return [
        RunSpec.make(pend, "fixed", {"mass": [2.0]}, 2, 0, tests, n_episodes=2, agent=TINY),
        RunSpec.make(pend, "rgsc", {"mass": [1.0, 2.0, 3.0]}, 4, 1, tests, n_episodes=2,
                     agent=TINY, curriculum={"K": 2}, eval_every=2),
        RunSpec.make(pend, "td", {"mass": [1.0, 3.0]}, 3, 2, tests, n_episodes=2, agent=TINY),
        RunSpec.make(pend, "joint", {"mass": [1.0, 3.0]}, 1, 3, tests, n_episodes=2, agent=TINY),
        RunSpec.make(pend, "per", {"mass": [1.0, 3.0]}, 2, 0, tests, n_episodes=2,
                     agent={**TINY, "prioritized": True}),
    ]  # fmt: skip


RECORD_FILES = ["eval.csv", "curriculum.json", "spec.json"]


def test_stacked_sweep_writes_the_same_records(tmp_path):
    specs = _specs()
    plain, stacked = RunStore(tmp_path / "plain"), RunStore(tmp_path / "stacked")
    assert run_sweep(specs, plain, workers=2, progress=False).ok
    # four compatible runs share one group (the PER run has its own config)
    assert sorted(len(g) for g in stack_groups(specs, 4)) == [1, 4]
    res = run_sweep(specs, stacked, workers=2, stack=4, progress=False)
    assert res.ok and len(res.completed) == 5, res.failures
    for s in specs:
        for name in RECORD_FILES:
            assert filecmp.cmp(plain.run_dir(s) / name, stacked.run_dir(s) / name, shallow=False)
        a, b = plain.load_curve(s), stacked.load_curve(s)
        assert a.drop(columns="wall_time").equals(b.drop(columns="wall_time"))
    ck = specs[1]
    assert filecmp.cmp(
        plain.run_dir(ck) / "checkpoints.csv", stacked.run_dir(ck) / "checkpoints.csv", False
    )


def test_failing_member_leaves_the_rest_of_its_group_intact(tmp_path, monkeypatch):
    specs = _specs()[:4]
    ref = RunStore(tmp_path / "ref")
    assert run_sweep(specs, ref, workers=1, progress=False).ok
    store = RunStore(tmp_path / "faults")
    # one member raises before training, another's parameters turn NaN mid-run
    monkeypatch.setenv("RGSC_FAULT_INJECT", f"raise:{specs[0].hash},nan:{specs[2].hash}")
    res = run_sweep(specs, store, workers=1, stack=4, progress=False)
    assert sorted(f.spec.hash for f in res.failures) == sorted([specs[0].hash, specs[2].hash])
    for s in (specs[1], specs[3]):
        assert store.is_done(s)
        for name in RECORD_FILES:
            assert filecmp.cmp(ref.run_dir(s) / name, store.run_dir(s) / name, shallow=False)


def test_stack_groups_keeps_incompatible_runs_apart():
    specs = _specs()
    groups = stack_groups(specs, 2)
    assert sorted(len(g) for g in groups) == [1, 2, 2]
    for g in groups:
        assert len({(s.env_id, str(s.agent_config())) for s in g}) == 1
    assert [len(g) for g in stack_groups(specs, 1)] == [1] * 5


@pytest.mark.parametrize("bad", [0, -1, "x", True, 1.5])
def test_bad_stack_is_one_line_error(tmp_path, bad):
    with pytest.raises(ValueError, match="stack must be an integer"):
        run_sweep(_specs()[:1], RunStore(tmp_path), stack=bad, progress=False)
    assert not any(tmp_path.iterdir())


def test_cli_rejects_bad_stack(tmp_path):
    cmd = [sys.executable, "-m", "rgsc", "run", "table1", "--profile", "smoke", "--stack", "0"]
    env = {**os.environ, "RGSC_RUNS": str(tmp_path)}
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "0" in p.stderr
