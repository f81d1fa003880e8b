"""Train one DDPG policy on one fixed setting: the sweep's ``fixed`` method, for one run.

:func:`train` is :func:`rgsc.curriculum.train_with_curriculum` with a
:class:`~rgsc.curriculum.FixedCurriculum` and a budget in env steps, the loop every sweep
run trains in, so its learning curve has the records' columns (``episode`` from 1,
``env_step``, the setting, ``return``, ``length``, ``bandit_step``, ``wall_time``).
:func:`train_single` is ``rgsc train``: it adds a tqdm bar, a check of the paper's success
criterion on the training setting every ``eval_every`` env steps, and writes the run to a
folder: the policy (``policy/``, :func:`rgsc.agents.load_policy` reads the folder), the
curve, the checks and a summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import pandas as pd
from tqdm.auto import tqdm

from rgsc.agents import DDPG, DDPGConfig
from rgsc.checks import check_int
from rgsc.curriculum import CurriculumResult, FixedCurriculum, train_with_curriculum
from rgsc.curriculum.loop import setting_label
from rgsc.evaluation import evaluate, tidy_eval_rows
from rgsc.files import atomic_write_json, atomic_write_text


def train(
    env_id: str,
    physics: dict[str, float],
    total_steps: int,
    seed: int,
    config: DDPGConfig | None = None,
    *,
    eval_every: int | None = None,
    eval_hook: Callable[[DDPG, int], Any] | None = None,
    stop_when: Callable[[], bool] | None = None,
    progress: Any = None,
) -> tuple[DDPG, CurriculumResult]:
    """Train DDPG on ``env_id`` with fixed ``physics`` for ``total_steps`` env steps.

    Runs whole episodes until at least ``total_steps`` steps are done, each reset seeded
    from ``seed`` as a sweep's ``fixed`` run is. ``eval_hook(agent, episodes_done)`` runs
    each time the env steps pass a multiple of ``eval_every`` (non-None returns are kept in
    ``result.evals``);
    ``stop_when()`` may end training early; ``progress`` is a tqdm-like bar in env steps.
    Returns the agent and the loop's result (``result.curve``: one row per episode).
    """
    check_int("total_steps", total_steps, at_least=1)
    if eval_every is not None:
        check_int("eval_every", eval_every, at_least=0)
    agent = DDPG.for_env(env_id, config or DDPGConfig(), seed=seed)
    result = train_with_curriculum(
        agent,
        env_id,
        FixedCurriculum(physics),
        method="fixed",
        budget_episodes=0,
        seed=seed,
        progress=progress,
        eval_hook=None if eval_hook is None else lambda episode: eval_hook(agent, episode),
        budget_steps=total_steps,
        eval_every_steps=eval_every or None,
        stop_when=stop_when,
    )
    return agent, result


def _success(rows: list[dict[str, Any]]) -> float | None:
    """The ``success`` (or, for ball-push, the ``error``) value of a one-setting evaluation."""
    for metric in ("success", "error"):
        for r in rows:
            if r["metric"] == metric:
                return float(r["value"])
    return None


def train_single(
    env_id: str,
    physics: dict[str, float],
    *,
    steps: int,
    seed: int,
    out: str | Path,
    config: DDPGConfig | None = None,
    eval_every: int = 2000,
    until_success: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Train for ``steps`` env steps (whole episodes) and write the run to ``out``.

    Returns the summary written to ``out/summary.json``: the first env step (and wall time)
    at which the paper's criterion held on the training setting, or None.
    """
    out = Path(out)
    config = config or DDPGConfig()
    env = gym.make(env_id, **physics)  # validates physics before anything is written
    setting = {k: float(v) for k, v in (physics or env.unwrapped.physics).items()}
    env.close()
    label = setting_label(setting)
    checks: list[dict[str, Any]] = []
    first: tuple[int, float] | None = None
    bar = tqdm(total=steps, unit="step", desc=f"{env_id} {label}", disable=not progress)
    t0 = time.perf_counter()

    def check(agent: DDPG, episode: int) -> None:
        nonlocal first
        rows = evaluate(env_id, agent.policy(), [setting])
        checks.extend(
            tidy_eval_rows("fixed", label, seed, rows, episode=episode, env_step=agent.global_step)
        )
        value = _success(rows)
        bar.set_postfix(success=value, refresh=False)
        if value == 1.0 and first is None:
            first = (agent.global_step, time.perf_counter() - t0)
            bar.write(f"success criterion met at env step {agent.global_step}")

    try:
        agent, result = train(
            env_id,
            setting,
            steps,
            seed,
            config,
            eval_every=eval_every,
            eval_hook=check if eval_every else None,
            stop_when=(lambda: first is not None) if until_success else None,
            progress=bar,
        )
    finally:
        bar.close()
    agent.save_policy(out / "policy", env_id=env_id, physics=setting)
    atomic_write_text(out / "curve.csv", result.curve_frame().to_csv(index=False))
    if checks:
        atomic_write_text(out / "checkpoints.csv", pd.DataFrame(checks).to_csv(index=False))
    summary = {
        "env_id": env_id,
        "setting": setting,
        "seed": seed,
        "env_steps": agent.global_step,
        "wall_s": time.perf_counter() - t0,
        "first_success_step": first[0] if first else None,
        "first_success_wall_s": first[1] if first else None,
        "config": config.to_dict(),
    }
    atomic_write_json(out / "summary.json", summary)
    return summary
