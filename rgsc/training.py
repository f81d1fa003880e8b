"""Train one DDPG policy on one fixed setting, checking the paper's success criterion as it goes.

This is ``rgsc train``. The sweep machinery (``rgsc.experiments``) is for many runs; this is
for one run a person watches: a tqdm bar with the episode return, a protocol evaluation every
``eval_every`` env steps on the training setting, and a folder with the policy, the learning
curve, the checkpoints and a summary.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import pandas as pd
from tqdm.auto import tqdm

from rgsc.agents import DDPG, DDPGConfig
from rgsc.evaluation import evaluate
from rgsc.experiments.store import atomic_write_json, atomic_write_text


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
    agent = DDPG.for_env(env_id, config, seed=seed)
    setting = dict(physics) or dict(env.unwrapped.physics)
    curve: list[dict[str, Any]] = []
    checks: list[dict[str, Any]] = []
    first: tuple[int, float] | None = None
    t0 = time.perf_counter()
    next_eval = eval_every
    bar = tqdm(total=steps, unit="step", desc=f"{env_id} {setting}", disable=not progress)
    while agent.global_step < steps:
        before = agent.global_step
        res = agent.train_episodes(env, 1, seeds=[seed] if not curve else None)
        ret = float(res.episode_returns[0])
        curve.append({"episode": len(curve) + 1, "env_step": agent.global_step, "return": ret,
                      "wall_s": time.perf_counter() - t0})  # fmt: skip
        bar.update(min(agent.global_step, steps) - min(before, steps))
        bar.set_postfix(ret=f"{ret:.0f}")
        if eval_every and agent.global_step >= next_eval:
            next_eval += eval_every
            rows = evaluate(env_id, agent.policy(), [setting])
            value = _success(rows)
            checks += [{**r, "test": str(r["test"]), "env_step": agent.global_step} for r in rows]
            if value == 1.0 and first is None:
                first = (agent.global_step, time.perf_counter() - t0)
                bar.write(f"success criterion met at env step {agent.global_step}")
                if until_success:
                    break
    bar.close()
    agent.save_policy(out / "policy", env_id=env_id, physics=setting)
    atomic_write_text(out / "curve.csv", pd.DataFrame(curve).to_csv(index=False))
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
