"""Stable-Baselines3 learners under RGSC against joint sampling (notebook ``10_sb3_integration``).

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
the notebook shows them without training and retrains only what a changed size invalidates.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import importlib.util
import json
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
import torch

import rgsc  # noqa: F401  (registers the envs)
from rgsc.curriculum.loop import CurriculumResult, make_curriculum
from rgsc.curriculum.samplers import HistoryRow
from rgsc.evaluation import eval_seeds, evaluate
from rgsc.experiments.profiles import PENDULUM_TEST, PENDULUM_TRAIN, POLE_MASSES, get_profile
from rgsc.experiments.results import bootstrap_ci
from rgsc.experiments.store import atomic_write_text
from rgsc.integrations.gymnasium import (
    CurriculumWrapper,
    episode_length_limit,
    evaluate_returns,
    set_cartpole_pole_mass,
    set_physics,
)
from rgsc.machine import machine_label
from rgsc.reporting.context import ReportContext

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


def sizes_frame(profile: str) -> pd.DataFrame:
    """The profile's sizes, one row per task."""
    rows = []
    for name, s in sizes(profile).items():
        t = TASKS[name]
        rows.append(
            {
                "task": name,
                "env": t.env_id,
                "learner": t.algo,
                "variable": t.variable,
                "train values": ", ".join(f"{v:g}" for v in t.train_values),
                **{k: v for k, v in dataclasses.asdict(s).items() if k != "algo_kwargs"},
                "algo_kwargs": dict(s.algo_kwargs),
            }
        )
    return pd.DataFrame(rows).set_index("task")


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


class Study:
    """The finished runs of one profile, and the tables and figure made from them."""

    def __init__(
        self,
        ctx: ReportContext,
        records: list[dict[str, Any]],
        wanted: list[Run],
        shown_from: str | None = None,
    ):
        self.records = records
        self.wanted = wanted
        self.shown_from = shown_from
        """The profile these runs are from, where it is not ``ctx``'s (nothing is saved)."""
        total = len(wanted)
        stamps = [r["finished_utc"] for r in records]
        runs = {
            "done": len(records),
            "total": total,
            "first": min(stamps, default=None),
            "last": max(stamps, default=None),
            "per_machine": dict(sorted(Counter(r["machine"] for r in records).items())),
        }
        # Outputs describe these runs, not the run store's (the label on every figure).
        self.ctx = dataclasses.replace(ctx, runs=runs)
        if shown_from:  # labelled as the profile they are from; drawn away from its outputs
            from rgsc.paths import ROOT

            scratch = ROOT / "build" / "shown" / f"{ctx.profile}_from_{shown_from}"
            scratch.mkdir(parents=True, exist_ok=True)
            self.ctx = dataclasses.replace(
                self.ctx, profile=shown_from, results_dir=scratch, figures_dir=scratch
            )

    def __bool__(self) -> bool:
        return bool(self.records)

    def status(self) -> pd.DataFrame:
        """One row per finished run: what it trained, and its cost."""
        rows = []
        for r in self.records:
            c, h = r["config"], r["result"]
            rows.append(
                {
                    "task": c["task"]["name"],
                    "learner": c["task"]["algo"],
                    "method": c["method"],
                    "seed": c["seed"],
                    "env_steps": h["env_steps"],
                    "episodes": len(r["curve"]),
                    "bandit_steps": len(h["bandit_steps"]),
                    "train_s": round(h["timings"]["train_s"], 2),
                    "curriculum_eval_s": round(h["timings"]["curriculum_eval_s"], 2),
                }
            )
        cols = [
            "task",
            "learner",
            "method",
            "seed",
            "env_steps",
            "episodes",
            "bandit_steps",
            "train_s",
            "curriculum_eval_s",
        ]
        return pd.DataFrame(rows, columns=cols)

    def progress(self, task: str) -> tuple[int, int]:
        """(finished, wanted) runs of one task."""
        wanted = [r for r in self.wanted if r.task == task]
        return len(self._of(task)), len(wanted)

    def complete(self, task: str) -> bool:
        done, total = self.progress(task)
        return total > 0 and done == total

    def _of(self, task: str) -> list[dict[str, Any]]:
        return [r for r in self.records if r["config"]["task"]["name"] == task]

    def _not_finished(self, task: str) -> pd.DataFrame:
        """What a table shows until all of its task's runs are in: a count, not numbers."""
        done, total = self.progress(task)
        return pd.DataFrame({"runs": [f"{done} of {total} runs finished"]}, index=[task])

    def table(self, task: str, metric: str = "success") -> pd.DataFrame:
        """Test setting × method: ``metric`` averaged over trials (success: a rate), and Avg;
        until all of the task's runs are finished, how many are."""
        if not self.complete(task):
            return self._not_finished(task)
        t = TASKS[task]
        rows = []
        for r in self._of(task):
            for e in r["eval"]:
                if e["metric"] == metric:
                    rows.append(
                        {
                            "test": f"{t.variable}={e['test'][t.variable]:g}",
                            "method": r["config"]["method"],
                            "value": e["value"],
                        }
                    )
        if not rows:
            return pd.DataFrame()
        df = pd.DataFrame(rows).pivot_table(
            index="test", columns="method", values="value", aggfunc="mean", sort=False
        )
        df = df[[m for m in METHODS if m in df.columns]]
        df.loc["Avg"] = df.mean()
        df.columns.name = f"{t.algo} {metric}"
        return df

    def intervals(self, task: str, metric: str = "success") -> pd.DataFrame:
        """Per method: the mean over trials of each trial's average over test settings, with
        a percentile-bootstrap 95% interval (as the tables of rgsc's own runs give)."""
        if not self.complete(task):
            return self._not_finished(task)
        per_trial: dict[str, list[float]] = {}
        for r in self._of(task):
            vals = [e["value"] for e in r["eval"] if e["metric"] == metric]
            per_trial.setdefault(r["config"]["method"], []).append(float(np.mean(vals)))
        rows = []
        for m in [m for m in METHODS if m in per_trial]:
            mean, lo, hi = bootstrap_ci(np.asarray(per_trial[m]))
            rows.append({"method": m, "mean": mean, "ci_low": lo, "ci_high": hi,
                         "n_trials": len(per_trial[m])})  # fmt: skip
        return pd.DataFrame(rows).set_index("method")

    def save(self) -> list[Path]:
        """``sb3_runs.csv``, and per task whose runs are all finished its table and intervals
        (nothing for runs shown from another profile)."""
        if self.shown_from:
            return []
        paths = [self.ctx.save_table(self.status(), "sb3_runs", index=False)]
        for task in TASKS:
            if self.complete(task):
                paths.append(self.ctx.save_table(self.table(task), f"sb3_{task}"))
                paths.append(self.ctx.save_table(self.intervals(task), f"sb3_{task}_intervals"))
        return paths

    def results(self, task: str, method: str = "rgsc") -> list[CurriculumResult]:
        return [
            result_of(r)
            for r in self.records
            if r["config"]["task"]["name"] == task and r["config"]["method"] == method
        ]

    def heatmaps(self):
        """The RGSC curricula (π per setting × bandit step), one panel per run."""
        from rgsc.reporting.curriculum_figures import result_heatmaps

        panels = []
        for name, task in TASKS.items():
            panels += [
                (f"{name} ({task.algo}), seed {r.seed}", r, task.settings, task.env_id)
                for r in self.results(name)
            ]
        return result_heatmaps(
            panels, self.ctx, "sb3_curricula", "SB3 learners under RGSC: curriculum probability"
        )


def _load(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def runs_folder(profile: str, results_dir: str | Path | None = None) -> Path:
    """Where a profile's SB3 records live: ``<results>/sb3_runs/``."""
    from rgsc.paths import output_dirs

    return Path(results_dir or output_dirs(profile)["results"]) / "sb3_runs"


def missing_runs(profile: str, results_dir: str | Path | None = None) -> list[Run]:
    """The profile's SB3 runs that have no record yet."""
    folder = runs_folder(profile, results_dir)
    return [r for r in runs_of(profile) if _load(folder / f"{r.key}.json") is None]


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


def sb3_study(ctx: ReportContext, train: bool = False) -> Study:
    """The profile's runs from ``<results>/sb3_runs/``; with ``train``, first train the
    missing ones (:func:`train_missing`). Reports never train: where ``paper`` has no run at
    all (its study is trained only on request), the ``quick`` profile's committed runs are
    shown instead, and it says so
    (as the table notebooks fall back to ``quick``); nothing is saved for the profile then."""
    if train:
        train_missing(ctx.profile, ctx.results_dir)
    wanted = runs_of(ctx.profile)
    folder = runs_folder(ctx.profile, ctx.results_dir)
    records = [r for r in (_load(folder / f"{run.key}.json") for run in wanted) if r]
    missing = len(wanted) - len(records)
    if missing:
        print(
            f"{missing} of {len(wanted)} SB3 runs of profile {ctx.profile} are not in "
            f"{folder}: `rgsc run sb3 --profile {ctx.profile}` trains them"
        )
    if not records and ctx.profile == "paper":
        quick = runs_of("quick")
        qfolder = runs_folder("quick")
        shown = [r for r in (_load(qfolder / f"{run.key}.json") for run in quick) if r]
        if shown:
            print(f"showing the quick profile's {len(shown)} committed SB3 runs instead")
            order = {r.key: i for i, r in enumerate(quick)}
            shown.sort(key=lambda r: order[r["key"]])
            return Study(ctx, shown, quick, shown_from="quick")
    order = {r.key: i for i, r in enumerate(wanted)}
    records.sort(key=lambda r: order[r["key"]])
    return Study(ctx, records, wanted)
