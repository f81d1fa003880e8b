"""The Stable-Baselines3 study's runs: SB3 learners under RGSC against joint sampling.

Two tasks, each trained with ``rgsc`` (Exp3.S, Algorithm 1 through
:class:`~rgsc.integrations.sb3.RGSCCallback`) and ``joint`` (uniform redraw every episode):

* ``pendulum`` — SB3's SAC on ``rgsc/Pendulum-v0`` over the paper's five training masses,
  evaluated with Table 1's protocol (:func:`rgsc.evaluation.evaluate`: 10 test masses,
  success when the mean of the per-episode maximum deviation over the last 100 steps is
  under 15°);
* ``cartpole`` — SB3's PPO on Gymnasium's own ``CartPole-v1`` (discrete actions, an env rgsc
  did not write), its pole mass set by
  :func:`~rgsc.integrations.gymnasium.set_cartpole_pole_mass`; a trial succeeds on a test
  mass when every test episode lasts the full 500 steps (rgsc's cart-pole rule).

Sizes per profile are the one table :data:`SIZES`. Each finished run is one JSON record
under ``<results>/sb3_runs/`` (written atomically, named by its configuration's hash), so
the notebook ``10_sb3_integration`` shows them without training
(:mod:`rgsc.reporting.sb3_study`) and ``rgsc run sb3`` retrains only what a changed size
invalidates.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import importlib.util
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import rgsc  # noqa: F401  (registers the envs)
from rgsc.curriculum.loop import CurriculumResult, make_curriculum
from rgsc.curriculum.samplers import HistoryRow
from rgsc.evaluation import eval_seeds, evaluate
from rgsc.experiments.profiles import PENDULUM_TEST, PENDULUM_TRAIN, POLE_MASSES, get_profile
from rgsc.files import atomic_write_text
from rgsc.integrations.gymnasium import (
    CurriculumWrapper,
    episode_length_limit,
    evaluate_returns,
    set_cartpole_pole_mass,
    set_physics,
)
from rgsc.machine import machine_label
from rgsc.paths import output_dirs

METHODS = ("rgsc", "joint")


@dataclass(frozen=True)
class Task:
    name: str
    env_id: str
    algo: str
    """``SAC`` or ``PPO`` (Stable-Baselines3)."""
    variable: str
    train_values: tuple[float, ...]
    test_values: tuple[float, ...]
    eps_beta: float
    """Exp3.S ε and β (the paper's Appendix B: 0.05 for the pendulum, 0.2 for cart-pole)."""

    @property
    def settings(self) -> list[dict[str, float]]:
        """The training settings, in the curriculum's index order."""
        return [{self.variable: v} for v in self.train_values]

    @property
    def setter(self):
        return set_physics if self.env_id.startswith("rgsc/") else set_cartpole_pole_mass


TASKS: dict[str, Task] = {
    "pendulum": Task("pendulum", "rgsc/Pendulum-v0", "SAC", "mass", tuple(PENDULUM_TRAIN),
                     tuple(PENDULUM_TEST), 0.05),
    "cartpole": Task("cartpole", "CartPole-v1", "PPO", "pole_mass", tuple(POLE_MASSES),
                     tuple(POLE_MASSES), 0.2),
}  # fmt: skip


@dataclass(frozen=True)
class Size:
    """One task's size in one profile."""

    steps: int
    """``total_timesteps`` of every run."""
    K: int
    """Initial states (and training episodes) per bandit step."""
    trials: int
    """Seeds per method."""
    net: tuple[int, ...]
    """Hidden layers of the policy and value networks."""
    eval_episodes: int
    """Test episodes per test setting."""
    algo_kwargs: tuple[tuple[str, Any], ...] = ()
    """Further keyword arguments of the SB3 algorithm (its defaults otherwise)."""


#: profile -> task -> size. ``smoke`` checks the plumbing in seconds; ``quick`` and ``paper``
#: are sized to learn (SAC's Pendulum needs some 10^4 steps for light masses).
SIZES: dict[str, dict[str, Size]] = {
    "smoke": {
        "pendulum": Size(600, 1, 1, (16, 16), 2,
                         (("learning_starts", 100), ("batch_size", 64), ("buffer_size", 10_000))),
        "cartpole": Size(1024, 1, 1, (16, 16), 2,
                         (("n_steps", 128), ("batch_size", 64), ("n_epochs", 2))),
    },
    "quick": {
        "pendulum": Size(15_000, 3, 2, (64, 64), 6, (("learning_starts", 1_000),)),
        "cartpole": Size(30_000, 3, 2, (64, 64), 6, (("n_steps", 512),)),
    },
    "paper": {
        "pendulum": Size(60_000, 3, 5, (256, 256), 6),
        "cartpole": Size(100_000, 3, 5, (64, 64), 6),
    },
}  # fmt: skip


def sizes(profile: str) -> dict[str, Size]:
    get_profile(profile)  # names the known profiles when it is unknown
    return SIZES[profile]


@dataclass(frozen=True)
class Run:
    task: str
    method: str
    seed: int
    size: Size

    def config(self) -> dict[str, Any]:
        return {
            "task": dataclasses.asdict(TASKS[self.task]),
            "method": self.method,
            "seed": self.seed,
            "size": dataclasses.asdict(self.size),
        }

    @property
    def key(self) -> str:
        digest = hashlib.sha256(json.dumps(self.config(), sort_keys=True).encode()).hexdigest()
        return f"{self.task}_{self.method}_{self.seed}_{digest[:10]}"


def runs_of(profile: str) -> list[Run]:
    return [
        Run(task, method, seed, size)
        for task, size in sizes(profile).items()
        for method in METHODS
        for seed in range(size.trials)
    ]


def _model(run: Run, env: gym.Env):
    import stable_baselines3 as sb3

    from rgsc.integrations import sb3 as _needs_sb3  # noqa: F401  (one-line error without it)

    task = TASKS[run.task]
    cls = {"SAC": sb3.SAC, "PPO": sb3.PPO}[task.algo]
    return cls(
        "MlpPolicy",
        env,
        seed=run.seed,
        policy_kwargs={"net_arch": list(run.size.net)},
        **dict(run.size.algo_kwargs),
    )


def _evaluate(task: Task, policy, n: int) -> list[dict[str, Any]]:
    tests = [{task.variable: v} for v in task.test_values]
    if task.env_id.startswith("rgsc/"):
        return evaluate(task.env_id, policy, tests, n)
    env = gym.make(task.env_id)
    limit = episode_length_limit(env)
    rows = []
    for s in tests:
        returns, lengths = evaluate_returns(policy, env, s, eval_seeds(n), task.setter)
        rows += [
            {"test": s, "metric": "success", "value": float(np.all(lengths >= limit))},
            {"test": s, "metric": "mean_return", "value": float(returns.mean())},
        ]
    return rows


def train_run(run: Run) -> dict[str, Any]:
    """Train one run and evaluate its final deterministic policy: its record."""
    from rgsc.integrations.sb3 import RGSCCallback, sb3_policy

    task = TASKS[run.task]
    variables = {task.variable: list(task.train_values)}
    curriculum = make_curriculum(
        run.method, variables, seed=run.seed, eps=task.eps_beta, beta=task.eps_beta
    )
    env = CurriculumWrapper(gym.make(task.env_id), curriculum, setter=task.setter)
    model = _model(run, env)
    callback = RGSCCallback(env, K=run.size.K, seed=run.seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one thread is fastest for these small nets (as for rgsc's DDPG)
    try:
        model.learn(run.size.steps, callback=callback)
    finally:
        torch.set_num_threads(threads)
    result = callback.result
    policy = sb3_policy(model)
    rows = _evaluate(task, policy, run.size.eval_episodes)
    return {
        "key": run.key,
        "config": run.config(),
        "result": result.history_dict(),
        "curve": result.curve,
        "eval": rows,
        "machine": machine_label(),
        "finished_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def result_of(record: dict[str, Any]) -> CurriculumResult:
    """The :class:`CurriculumResult` a record was written from (history, steps, curve)."""
    h = record["result"]
    return CurriculumResult(
        h["method"],
        h["env_id"],
        h["budget_episodes"],
        h["K"],
        h["episodes_per_step"],
        h["seed"],
        h.get("budget_steps", 0),
        curve=list(record["curve"]),
        bandit_steps=list(h["bandit_steps"]),
        history=[HistoryRow.from_dict(r) for r in h["history"]],
        train_s=h["timings"]["train_s"],
        curriculum_eval_s=h["timings"]["curriculum_eval_s"],
        total_s=h["timings"]["total_s"],
        env_steps=h["env_steps"],
        settings=TASKS[record["config"]["task"]["name"]].settings,
    )


def load_record(path: Path) -> dict[str, Any] | None:
    """The record at ``path``, or None where there is none (or only part of one)."""
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def runs_folder(profile: str, results_dir: str | Path | None = None) -> Path:
    """Where a profile's SB3 records live: ``<results>/sb3_runs/``."""
    return Path(results_dir or output_dirs(profile)["results"]) / "sb3_runs"


def missing_runs(profile: str, results_dir: str | Path | None = None) -> list[Run]:
    """The profile's SB3 runs that have no record yet."""
    folder = runs_folder(profile, results_dir)
    return [r for r in runs_of(profile) if load_record(folder / f"{r.key}.json") is None]


def train_missing(
    profile: str, results_dir: str | Path | None = None, *, progress: bool = True
) -> tuple[int, int]:
    """Train the profile's SB3 runs that have no record (``rgsc run sb3``), one after the
    other, each written atomically when it finishes; return (trained, total). Prints a line
    when each run starts and ends, with runs done of total and an estimate of the time
    left (the mean finished run so far, times the runs left)."""
    folder = runs_folder(profile, results_dir)
    wanted, missing = runs_of(profile), missing_runs(profile, results_dir)
    if missing and importlib.util.find_spec("stable_baselines3") is None:
        raise ValueError("the SB3 study needs Stable-Baselines3: pip install 'rgsc[sb3]'")
    done, took = len(wanted) - len(missing), []
    say = (lambda msg: print(msg, flush=True)) if progress else (lambda msg: None)
    say(f"sb3 [{profile}]: {done}/{len(wanted)} runs done, {len(missing)} to train")
    for run in missing:
        label = f"{run.task} ({TASKS[run.task].algo}) {run.method} seed {run.seed} [{run.key}]"
        say(f"  started  {label}, {run.size.steps} env steps")
        t0 = time.perf_counter()
        rec = train_run(run)
        atomic_write_text(folder / f"{run.key}.json", json.dumps(rec, indent=1) + "\n")
        took.append(time.perf_counter() - t0)
        done += 1
        left = len(wanted) - done
        eta = f"about {sum(took) / len(took) * left / 60:.0f} min left" if left else "all done"
        say(f"  finished {label} in {took[-1] / 60:.1f} min; {done}/{len(wanted)} done, {eta}")
    return len(missing), len(wanted)
