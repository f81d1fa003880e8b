"""The C++ update (rgsc.agents.native): its switch, its fallback, and that it really runs.

Bit-identity with the autograd update over whole training runs is in tests/test_ddpg.py
(``test_cpp_update_equals_autograd_bitwise``).
"""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

import rgsc  # noqa: F401  (registers the envs)
from rgsc.agents import DDPG, DDPGConfig, native

ENV = "rgsc/Pendulum-v0"
SMALL = dict(hidden_sizes=(64, 64), batch_size=32, learning_starts=32)


def train(prioritized: bool = False, episodes: int = 2) -> DDPG:
    cfg = DDPGConfig(device="cpu", prioritized=prioritized, **SMALL)
    agent = DDPG.for_env(ENV, cfg, seed=4)
    agent.train_episodes(gym.make(ENV), episodes, seeds=list(range(episodes)))
    return agent


def weights(agent: DDPG) -> list[torch.Tensor]:
    return [*agent._online, *agent._target]


def test_default_training_uses_the_cpp_update(use_native, monkeypatch):
    use_native(True)
    monkeypatch.setenv("RGSC_NATIVE", "auto")  # the default, with the library buildable
    native.extension.cache_clear()
    agent = train()
    assert agent.num_updates > 0
    assert isinstance(agent._native, native.NativeLearner)


@pytest.mark.parametrize("prioritized", [False, True])
def test_resume_rebuilds_the_cpp_update_on_the_loaded_state(prioritized, use_native):
    """A loaded optimiser state replaces the tensors the C++ learner held: it must notice,
    or it would step the old state while the agent reports the new one."""
    use_native(True)
    ref = train(prioritized, episodes=3)
    a = train(prioritized, episodes=1)
    b = DDPG.for_env(ENV, a.config, seed=4)
    b.train_episodes(gym.make(ENV), 1, seeds=[0])  # builds its learner on its own state
    old = b._native
    b.load_state_dict(a.state_dict())
    b.train_episodes(gym.make(ENV), 2, seeds=[1, 2])
    assert b._native is not old
    assert all(torch.equal(x, y) for x, y in zip(weights(ref), weights(b), strict=True))


def test_bad_switch_value_is_one_line_naming_it(monkeypatch):
    monkeypatch.setenv("RGSC_NATIVE", "fast")
    native.extension.cache_clear()
    try:
        with pytest.raises(ValueError, match="RGSC_NATIVE.*'fast'") as e:
            native.extension()
        assert "\n" not in str(e.value)
    finally:
        native.extension.cache_clear()


def test_switched_off_runs_autograd_with_the_same_results(use_native):
    use_native(False)
    off = train()
    assert off._native is None and off.num_updates > 0
    use_native(True)
    on = train()
    assert on._native is not None
    assert all(torch.equal(x, y) for x, y in zip(weights(off), weights(on), strict=True))


def _run(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    import os

    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        timeout=300,
    )


def test_a_failed_build_falls_back_with_a_warning_or_fails_when_required(tmp_path):
    """No usable compiler (here: one that always fails), empty extension folder: ``auto``
    warns once and trains with autograd; ``1`` raises, naming the switch."""
    code = (
        "import warnings, gymnasium as gym, rgsc\n"
        "from rgsc.agents import DDPG, DDPGConfig\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    a = DDPG.for_env('rgsc/Pendulum-v0', DDPGConfig(device='cpu', hidden_sizes=(8, 8),"
        " batch_size=8, learning_starts=8), seed=0)\n"
        "    a.train_episodes(gym.make('rgsc/Pendulum-v0'), 1, seeds=[0])\n"
        "print('native', a._native is not None, 'updates', a.num_updates)\n"
        "print('warnings', [str(x.message) for x in w if 'C++ update' in str(x.message)])\n"
    )
    env = {"RGSC_EXT_DIR": str(tmp_path / "ext"), "CXX": "false"}
    auto = _run(code, {**env, "RGSC_NATIVE": "auto"})
    assert auto.returncode == 0, auto.stderr[-2000:]
    assert "native False updates" in auto.stdout
    assert "could not be built" in auto.stdout
    required = _run(code, {**env, "RGSC_NATIVE": "1"})
    assert required.returncode != 0
    last = required.stderr.strip().splitlines()[-1]  # the error's one line ends the traceback
    assert last.startswith("RuntimeError: RGSC_NATIVE=1 but the C++ update cannot be built")
    assert not list((tmp_path / "ext").glob("*.so"))  # nothing half-built left to load


def test_td_errors_match_the_autograd_path(use_native):
    """``_update``'s |TD| (what PER's priorities and the TD curriculum read) is the same."""
    use_native(False)
    a = train(prioritized=True)
    use_native(True)
    b = train(prioritized=True)
    for _ in range(20):
        np.testing.assert_array_equal(a._update(), b._update())
