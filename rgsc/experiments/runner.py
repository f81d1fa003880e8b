"""Execute one run spec end to end: build the agent and curriculum, train, evaluate, record.

This is what every executor calls, in whatever process it runs. It writes only through the
store's atomic helpers, and marks the run done last, so an interrupted run is never mistaken
for a finished one.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import signal
import time
from typing import Any

import numpy as np
import pandas as pd

from rgsc.curriculum import make_curriculum, product_settings, train_with_curriculum
from rgsc.evaluation import evaluate, tidy_eval_rows
from rgsc.experiments.spec import RunSpec
from rgsc.experiments.store import RunStore, StoreError
from rgsc.files import atomic_write_json
from rgsc.machine import machine_label


class NonFiniteError(RuntimeError):
    """Training produced NaN or inf in a parameter, a return or a metric."""

    def __init__(self, message: str, env_step: int):
        super().__init__(message)
        self.env_step = env_step


def settings_of(spec: RunSpec) -> list[dict[str, float]]:
    """Every training setting a run's variables span (their product)."""
    return product_settings(spec.variables_dict)


def curriculum_for(spec: RunSpec):
    """The curriculum a spec's method names (see ``rgsc.curriculum``)."""
    c = spec.curriculum
    kw: dict[str, Any] = {"eps": c.eps, "beta": c.beta, "multi": c.multi}
    kw["importance"] = c.importance
    if c.eta is not None:
        kw["eta"] = c.eta
    return make_curriculum(spec.method, spec.variables_dict, seed=spec.seed, **kw)


def _tidy(spec: RunSpec, rows: list[dict[str, Any]], **extra: Any) -> list[dict[str, Any]]:
    return tidy_eval_rows(spec.method, spec.train_label, spec.seed, rows, **extra)


def _all_finite(agent: Any) -> bool:
    import torch

    with torch.no_grad():
        return all(
            bool(torch.isfinite(p).all())
            for net in (agent.actor, agent.critic)
            for p in net.parameters()
        )


def _fault(spec: RunSpec) -> str | None:
    """Test-only fault injection: ``RGSC_FAULT_INJECT=<kind>:<hash>[,...]``.

    Kinds: ``raise`` (an exception in the run), ``kill`` (the worker process dies with
    SIGKILL, as under the OOM killer), ``nan`` (a parameter becomes NaN after the first
    chunk of training). Unset in normal use.
    """
    for item in os.environ.get("RGSC_FAULT_INJECT", "").split(","):
        kind, _, target = item.partition(":")
        if target == spec.hash:
            return kind
    return None


def execute(
    spec: RunSpec, store: RunStore, *, save_weights: bool = False, wait: bool = True
) -> dict[str, Any] | None:
    """Train and evaluate ``spec`` into ``store``; return its timings. Skips a done run.

    The run is claimed (an exclusive lock) for its whole duration. A second process that
    wants the same run waits for the claim, then finds it done and skips it, so two sweeps
    on one store never train or write the same run twice. With ``wait=False`` it does not
    wait but returns None at once (the sweep tries its other runs first).
    """
    with store.claim(spec, blocking=wait) as claimed:
        if not claimed:
            return None
        if store.is_done(spec, warn=False):
            return {**store.load_json(spec, "timings.json"), "skipped": True}
        d = store.begin(spec)
        try:
            return _train_and_record(spec, store, d, save_weights)
        except NonFiniteError as e:
            atomic_write_json(d / "FAILED.json", {"error": str(e), "env_step": e.env_step})
            raise
        except OSError as e:
            raise StoreError(f"cannot write run {spec.hash} to {store.root}: {e.strerror}") from e


def _utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


class _Guard:
    """Called after every chunk of training: stops a run whose parameters stop being finite."""

    def __init__(self, agent: Any, fault: str | None):
        self.agent, self.fault = agent, fault

    def __call__(self, done: int, total: int) -> None:
        if self.fault == "nan":
            import torch

            with torch.no_grad():
                next(self.agent.actor.parameters()).fill_(float("nan"))
            self.fault = None
        if not _all_finite(self.agent):
            raise NonFiniteError(
                f"non-finite parameter after {done} of {total} (env step {self.agent.global_step})",
                env_step=int(self.agent.global_step),
            )


def _train_and_record(spec: RunSpec, store: RunStore, d, save_weights: bool) -> dict[str, Any]:
    from rgsc.agents import DDPG

    fault = _fault(spec)
    if fault == "raise":
        raise RuntimeError(f"injected fault in run {spec.hash}")
    if fault == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    if spec.learner == "sb3":
        return _train_and_record_sb3(spec, store, d, save_weights)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    started = _utc_now()
    config = spec.agent_config()
    agent = DDPG.for_env(spec.env_id, config, seed=spec.seed)
    curriculum = curriculum_for(spec)
    checkpoints: list[dict[str, Any]] = []
    eval_s = 0.0

    def eval_hook(episode: int) -> None:
        nonlocal eval_s
        t0 = time.perf_counter()
        rows = evaluate(spec.env_id, agent.policy(), spec.test_settings, spec.eval.n_episodes)
        checkpoints.extend(_tidy(spec, rows, episode=episode, env_step=agent.global_step))
        eval_s += time.perf_counter() - t0

    every, every_steps = spec.eval.every_episodes, spec.eval.every_steps
    result = train_with_curriculum(
        agent,
        spec.env_id,
        curriculum,
        method=spec.method,
        budget_episodes=spec.budget_episodes,
        K=spec.curriculum.K,
        episodes_per_step=spec.curriculum.episodes_per_step,
        seed=spec.seed,
        progress=_Guard(agent, fault),
        eval_hook=eval_hook if every > 0 or every_steps > 0 else None,
        eval_every=every,
        budget_steps=spec.budget_steps or None,
        eval_every_steps=every_steps or None,
    )
    train_s = time.perf_counter() - t_start - eval_s
    curve = pd.DataFrame(result.curve)
    if not np.all(np.isfinite(curve["return"].to_numpy(dtype=float))):
        raise NonFiniteError("non-finite episode return", env_step=int(agent.global_step))

    t0 = time.perf_counter()
    rows = evaluate(spec.env_id, agent.policy(), spec.test_settings, spec.eval.n_episodes)
    final_eval_s = time.perf_counter() - t0
    if any(not math.isfinite(r["value"]) for r in rows):
        raise NonFiniteError("non-finite evaluation metric", env_step=int(agent.global_step))

    store.write_text(spec, "curve.csv", curve.to_csv(index=False))
    store.write_text(spec, "eval.csv", pd.DataFrame(_tidy(spec, rows)).to_csv(index=False))
    if checkpoints:
        store.write_text(spec, "checkpoints.csv", pd.DataFrame(checkpoints).to_csv(index=False))
    history = result.history_dict()
    # Wall-clock numbers live in timings.json only, so the history is deterministic.
    history.pop("timings", None)
    for step in history.get("bandit_steps", []):
        for key in [k for k in step if k.endswith("_s")]:
            del step[key]
    store.write_json(spec, "curriculum.json", history)
    timings = {
        "train_s": train_s,
        "curriculum_eval_s": float(result.curriculum_eval_s),
        "checkpoint_eval_s": eval_s,
        "final_eval_s": final_eval_s,
        "total_s": time.perf_counter() - t_start,
        # This process's CPU seconds: what the run cost, where total_s also counts the time
        # other work on the machine held the core.
        "cpu_s": time.process_time() - cpu_start,
        "env_steps": int(agent.global_step),
        "episodes": int(len(curve)),
        "pid": os.getpid(),
        # When the run was made (reports give the date range of a profile's runs).
        "started_utc": started,
        "finished_utc": _utc_now(),
        "machine": machine_label(),
        # Which implementation made the updates (the same numbers either way).
        "native_update": getattr(agent, "_native", None) is not None,
    }
    atomic_write_json(d / "timings.json", timings)
    if save_weights:
        agent.save_policy(d / "policy", env_id=spec.env_id, physics=settings_of(spec)[0])
    store.finish(spec)
    return timings


def _train_and_record_sb3(spec: RunSpec, store: RunStore, d, save_weights: bool) -> dict[str, Any]:
    """The learner check's peer: Stable-Baselines3's DDPG on one fixed setting, recorded in
    the same files as an rgsc run (no ``curriculum.json``: it has no curriculum)."""
    from rgsc.integrations.sb3_ddpg import train_sb3_ddpg

    t_start, cpu_start = time.perf_counter(), time.process_time()
    started = _utc_now()
    physics = settings_of(spec)[0]
    checkpoints: list[dict[str, Any]] = []
    eval_s = 0.0

    def eval_hook(policy, episode: int, env_step: int) -> None:
        nonlocal eval_s
        t0 = time.perf_counter()
        rows = evaluate(spec.env_id, policy, spec.test_settings, spec.eval.n_episodes)
        checkpoints.extend(_tidy(spec, rows, episode=episode, env_step=env_step))
        eval_s += time.perf_counter() - t0

    result = train_sb3_ddpg(
        spec.env_id, physics, spec.agent_config(), seed=spec.seed,
        budget_steps=spec.budget_steps, budget_episodes=spec.budget_episodes,
        eval_every_steps=spec.eval.every_steps, eval_every_episodes=spec.eval.every_episodes,
        eval_hook=eval_hook,
    )  # fmt: skip
    train_s = time.perf_counter() - t_start - eval_s
    curve = pd.DataFrame(result.curve)
    if not np.all(np.isfinite(curve["return"].to_numpy(dtype=float))):
        raise NonFiniteError("non-finite episode return", env_step=result.env_steps)
    import torch

    if not all(bool(torch.isfinite(p).all()) for p in result.policy.actor.parameters()):
        raise NonFiniteError("non-finite actor parameter", env_step=result.env_steps)
    t0 = time.perf_counter()
    rows = evaluate(spec.env_id, result.policy, spec.test_settings, spec.eval.n_episodes)
    final_eval_s = time.perf_counter() - t0
    store.write_text(spec, "curve.csv", curve.to_csv(index=False))
    store.write_text(spec, "eval.csv", pd.DataFrame(_tidy(spec, rows)).to_csv(index=False))
    if checkpoints:
        store.write_text(spec, "checkpoints.csv", pd.DataFrame(checkpoints).to_csv(index=False))
    timings = {
        "train_s": train_s, "curriculum_eval_s": 0.0, "checkpoint_eval_s": eval_s,
        "final_eval_s": final_eval_s, "total_s": time.perf_counter() - t_start,
        "cpu_s": time.process_time() - cpu_start, "env_steps": result.env_steps,
        "episodes": int(len(curve)), "pid": os.getpid(), "started_utc": started,
        "finished_utc": _utc_now(), "machine": machine_label(), "native_update": False,
        "learner": "sb3",
    }  # fmt: skip
    atomic_write_json(d / "timings.json", timings)
    if save_weights:
        result.policy.save(d / "policy", env_id=spec.env_id, physics=physics, learner="sb3")
    store.finish(spec)
    return timings
