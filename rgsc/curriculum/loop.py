"""The training loop shared by every method: ``fixed``, ``joint``, ``per``, ``td``, ``rgsc``.

``fixed`` / ``joint`` / ``per`` — one training episode per curriculum draw::

    idx, setting = curriculum.next_setting(); env.unwrapped.set_physics(**setting)
    agent.train_episodes(env, 1, seeds=[s])

(``per`` is DDPG with prioritized replay under joint sampling; the agent's config carries
``prioritized=True``, the loop treats it like ``joint``.)

``rgsc`` / ``td`` — Algorithm 1 (:mod:`rgsc.curriculum.algorithm1`), one bandit step at a
time: a setting and K initial-state seeds, then :func:`~rgsc.curriculum.algorithm1.payoff_step`
evaluates, trains ``episodes_per_step`` passes over the K initial states (``K ·
episodes_per_step`` ordinary training episodes: exploration noise, replay, updates as the
agent trains; the ``j``-th from ``reset(seed=seeds[j mod K])``), evaluates again, and the raw
payoff goes to ``curriculum.feedback``.

Budget: counted in *training* episodes only; the pre/post evaluations are not training and
are timed separately (``curriculum_eval_s``). The last bandit step is cut short when the
budget does not divide by ``K · episodes_per_step``: it trains only the remaining episodes
(the first ones of its schedule) and still evaluates on all K initial states.

Or, with ``budget_steps``, counted in *training env steps*: training stops after the episode
(or, for ``rgsc`` / ``td``, the whole bandit step) in which the count reaches the budget, so
a run overshoots it by less than one episode (bandit step). Cart-pole needs this: an untrained
pole falls in about ten steps, so a budget in episodes is spent before DDPG learns anything.

Training initial-state seeds (every method) come from the loop's own
:class:`~rgsc.curriculum.algorithm1.TrainSeeds`, seeded from ``seed``.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from rgsc.checks import check_choice, check_int
from rgsc.curriculum.algorithm1 import Algorithm1, Stopwatch, TrainSeeds, payoff_step
from rgsc.curriculum.exp3s import DEFAULT_BETA, DEFAULT_EPS, DEFAULT_ETA
from rgsc.curriculum.samplers import (
    BanditCurriculum,
    Curriculum,
    FixedCurriculum,
    HistoryRow,
    JointCurriculum,
    product_settings,
)
from rgsc.names import BANDIT_METHODS, METHODS, setting_label


@dataclass
class CurriculumResult:
    """What :func:`train_with_curriculum` returns."""

    method: str
    env_id: str
    budget_episodes: int
    K: int
    episodes_per_step: int
    seed: int | None
    budget_steps: int = 0
    """Training env steps, when the budget is counted in steps (then ``budget_episodes`` is 0)."""
    curve: list[dict[str, Any]] = field(default_factory=list)
    """One row per training episode: ``episode`` (1-based), ``env_step`` (training env steps
    at the episode's end, counted by this loop), ``setting_index``, ``setting`` (a label such
    as ``"cart_mass=1,pole_mass=0.1"``), the physics values as their own columns,
    ``return``, ``length``, ``bandit_step`` (0 for non-bandit methods) and ``wall_time``
    (seconds since the loop started, at the end of the ``train_episodes`` call that ran the
    episode)."""
    bandit_steps: list[dict[str, Any]] = field(default_factory=list)
    """``rgsc`` / ``td``: one row per bandit step (seeds, R_pre, R_post, TD pre/post, payoff,
    episodes trained, timings)."""
    history: list[HistoryRow] = field(default_factory=list)
    """The curriculum's history (see :mod:`rgsc.curriculum.samplers`)."""
    evals: list[tuple[int, Any]] = field(default_factory=list)
    """``(episodes_done, value)`` for every ``eval_hook`` call that returned something."""
    train_s: float = 0.0
    """Seconds inside ``agent.train_episodes``."""
    curriculum_eval_s: float = 0.0
    """Seconds in the curriculum's pre/post evaluations (rollouts, TD errors): its overhead."""
    hook_s: float = 0.0
    """Seconds inside ``eval_hook``."""
    total_s: float = 0.0
    env_steps: int = 0
    """Training env steps taken by this loop."""
    agent_global_step: int = 0
    """``agent.global_step`` at the end."""
    settings: list[dict[str, float]] = field(default_factory=list)
    """The settings the curriculum chose among, in index order (names the history's columns)."""

    @property
    def episodes(self) -> int:
        return len(self.curve)

    def add_episode(
        self,
        env_step: int,
        setting_index: int,
        setting: dict[str, float],
        episode_return: float,
        length: int,
        bandit_step: int,
        wall_time: float,
    ) -> None:
        """Append one training episode's row to :attr:`curve`."""
        self.curve.append(
            {
                "episode": len(self.curve) + 1,
                "env_step": env_step,
                "setting_index": int(setting_index),
                "setting": setting_label(setting),
                **{k: float(v) for k, v in setting.items()},
                "return": float(episode_return),
                "length": int(length),
                "bandit_step": bandit_step,
                "wall_time": wall_time,
            }
        )

    @property
    def overhead(self) -> float:
        """Curriculum evaluation time relative to training time."""
        return self.curriculum_eval_s / self.train_s if self.train_s > 0 else float("nan")

    def history_dict(self) -> dict[str, Any]:
        """The curriculum history and per-step records, JSON-serialisable."""
        # ``budget_steps`` appears only when set, so records of episode budgets keep their bytes.
        steps = {"budget_steps": self.budget_steps} if self.budget_steps else {}
        return {
            "method": self.method,
            "env_id": self.env_id,
            "budget_episodes": self.budget_episodes,
            **steps,
            "K": self.K,
            "episodes_per_step": self.episodes_per_step,
            "seed": self.seed,
            "history": [r.to_dict() for r in self.history],
            "bandit_steps": [_jsonable(r) for r in self.bandit_steps],
            "timings": {
                "train_s": self.train_s,
                "curriculum_eval_s": self.curriculum_eval_s,
                "hook_s": self.hook_s,
                "total_s": self.total_s,
            },
            "env_steps": self.env_steps,
        }

    def curve_frame(self):
        """The learning curve as a :class:`pandas.DataFrame`."""
        import pandas as pd

        return pd.DataFrame(self.curve)

    def history_frame(self):
        """The curriculum history as a DataFrame: ``step``, the drawn ``index``, the raw and
        scaled payoffs, then π over the settings, one column per setting named by its label
        (``mass=2``; ``p_<i>`` where :attr:`settings` is not known)."""
        import pandas as pd

        rows = []
        for r in self.history:
            row = {
                "step": r.step,
                "index": r.index,
                "raw_payoff": r.raw_payoff,
                "scaled_payoff": r.scaled_payoff,
            }
            names = [setting_label(s) for s in self.settings] or [
                f"p_{i}" for i in range(len(r.probabilities))
            ]
            row.update({n: float(p) for n, p in zip(names, r.probabilities, strict=True)})
            rows.append(row)
        return pd.DataFrame(rows)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def make_curriculum(
    method: str,
    variables: dict[str, Sequence[float]],
    *,
    seed: int | None = None,
    eps: float = DEFAULT_EPS,
    beta: float = DEFAULT_BETA,
    eta: float = DEFAULT_ETA,
    multi: bool = True,
    importance: str = "joint",
) -> Curriculum:
    """The curriculum ``method`` uses over the product of ``variables``' values.

    ``fixed`` needs exactly one value per variable.
    """
    check_choice("method", method, METHODS)
    settings = product_settings(variables)
    if method == "fixed":
        if len(settings) != 1:
            raise ValueError(f"method 'fixed' takes one value per variable, got {variables!r}")
        return FixedCurriculum(settings[0])
    if method in ("joint", "per"):
        return JointCurriculum(settings, seed=seed)
    return BanditCurriculum(
        variables, eps=eps, beta=beta, eta=eta, seed=seed, multi=multi, importance=importance
    )


def train_with_curriculum(
    agent: Any,
    env_id: str,
    curriculum: Curriculum,
    method: str,
    budget_episodes: int,
    K: int = 3,
    episodes_per_step: int = 1,
    seed: int | None = 0,
    progress: Callable[[int, int], None] | Any | None = None,
    eval_hook: Callable[[int], Any] | None = None,
    eval_every: int | None = None,
    env: gym.Env | None = None,
    *,
    budget_steps: int | None = None,
    eval_every_steps: int | None = None,
    stop_when: Callable[[], bool] | None = None,
) -> CurriculumResult:
    """Train ``agent`` for ``budget_episodes`` training episodes under ``curriculum``, or,
    where ``budget_steps`` is given (and ``budget_episodes`` is 0 or None), until that many
    training env steps (see the module docstring).

    ``method`` is one of :data:`METHODS` (see the module docstring). ``rgsc`` and ``td``
    need a curriculum that takes feedback (:class:`BanditCurriculum`); the others one that
    does not. ``K`` and ``episodes_per_step`` are used by ``rgsc`` / ``td`` only.

    ``progress`` is called after every chunk of training (an episode, or a bandit step's
    episodes): ``progress(episodes_done, budget_episodes)`` for a plain callable, or
    ``progress.update(n_new_episodes)`` for a tqdm-like bar (in env steps, against
    ``budget_steps``, for a budget in steps). ``eval_hook(episodes_done)`` is called after
    the chunk in which ``episodes_done`` reaches or passes a multiple of ``eval_every`` (or
    the training env steps a multiple of ``eval_every_steps``; after every chunk when both
    are None or 0); its time is kept out of the training and curriculum timings, and a
    non-None return is kept in ``result.evals``.

    ``env`` defaults to ``gymnasium.make(env_id, **curriculum.settings[0])``; the physics of
    each episode are set with ``env.unwrapped.set_physics(**setting)`` before its reset.
    ``stop_when()``, if given, is asked after every chunk; True ends training there, before
    the budget is spent.
    """
    check_choice("method", method, METHODS)
    if budget_steps is not None and budget_steps != 0:
        steps_budget = check_int("budget_steps", budget_steps, at_least=1)
        if budget_episodes:
            raise ValueError(
                f"a budget counts episodes or env steps, not both: got budget_episodes="
                f"{budget_episodes!r} and budget_steps={budget_steps!r}"
            )
        budget = 0
    else:
        steps_budget = 0
        budget = check_int("budget_episodes", budget_episodes, at_least=1)
    K = check_int("K", K, at_least=1)
    per_step = check_int("episodes_per_step", episodes_per_step, at_least=1)
    wants_feedback = method in BANDIT_METHODS
    if bool(getattr(curriculum, "uses_feedback", False)) != wants_feedback:
        kind = "a bandit curriculum" if wants_feedback else "a curriculum that takes no feedback"
        raise ValueError(f"method {method!r} needs {kind}, got {type(curriculum).__name__}")
    if eval_every is not None:
        check_int("eval_every", eval_every, at_least=0)
    if eval_every_steps is not None:
        check_int("eval_every_steps", eval_every_steps, at_least=0)
    if eval_every and eval_every_steps:
        raise ValueError("checkpoints are spaced by eval_every or eval_every_steps, not both")

    seeds = TrainSeeds(seed)
    if env is None:
        env = gym.make(env_id, **curriculum.settings[0])
    result = CurriculumResult(method, env_id, budget, K, per_step, seed, steps_budget)
    result.settings = [dict(s) for s in curriculum.settings]
    t_start = time.perf_counter()
    done = 0
    last_eval_mark = 0
    progress_done = 0

    def exhausted() -> bool:
        if stop_when is not None and done and stop_when():
            return True
        return result.env_steps >= steps_budget if steps_budget else done >= budget

    def train(setting_index: int, setting: dict, seeds: list[int], bandit_step: int) -> None:
        nonlocal done
        env.unwrapped.set_physics(**setting)
        t0 = time.perf_counter()
        tr = agent.train_episodes(env, len(seeds), seeds=seeds)
        result.train_s += time.perf_counter() - t0
        wall = time.perf_counter() - t_start
        returns = np.asarray(tr.episode_returns, dtype=np.float64).reshape(-1)
        lengths = np.asarray(tr.episode_lengths).reshape(-1)
        if returns.size != len(seeds) or lengths.size != len(seeds):
            raise RuntimeError(
                f"agent.train_episodes ran {returns.size} episodes ({lengths.size} lengths), "
                f"{len(seeds)} were asked for"
            )
        for ret, length in zip(returns, lengths, strict=True):
            done += 1
            result.env_steps += int(length)
            result.add_episode(
                result.env_steps, setting_index, setting, ret, length, bandit_step, wall
            )

    def after_chunk() -> None:
        nonlocal last_eval_mark, progress_done
        if progress is not None:
            count = min(result.env_steps, steps_budget) if steps_budget else done
            if hasattr(progress, "update"):  # a tqdm-like bar
                progress.update(count - progress_done)
            else:
                progress(count, steps_budget or budget)
            progress_done = count
        if eval_hook is None:
            return
        if eval_every or eval_every_steps:
            if eval_every_steps:
                mark = result.env_steps // int(eval_every_steps)
            else:
                mark = done // int(eval_every)
            if mark <= last_eval_mark:
                return
            last_eval_mark = mark
        t0 = time.perf_counter()
        value = eval_hook(done)
        result.hook_s += time.perf_counter() - t0
        if value is not None:
            result.evals.append((done, value))

    if not wants_feedback:
        while not exhausted():
            index, setting = curriculum.next_setting()
            train(index, setting, seeds.draw(1), 0)
            after_chunk()
    else:
        algorithm = Algorithm1(curriculum, K, seeds, method=method)
        while not exhausted():
            step = algorithm.open()
            n_train = K * per_step if steps_budget else min(K * per_step, budget - done)
            schedule = (step.seeds * per_step)[:n_train]
            train_step = functools.partial(train, step.index, step.setting, schedule, step.t)
            clock = Stopwatch()
            measured = payoff_step(
                agent, env_id, method, step.setting, step.seeds, train_step, clock
            )
            algorithm.close(step, measured)
            result.curriculum_eval_s += clock.seconds["eval"]
            result.bandit_steps.append(
                step.record(
                    measured,
                    train_episodes=n_train,
                    eval_s=clock.seconds["eval"],
                    train_s=clock.seconds["train"],
                    episodes_done=done,
                )
            )
            after_chunk()

    result.history = list(curriculum.history)
    result.total_s = time.perf_counter() - t_start
    result.agent_global_step = int(getattr(agent, "global_step", 0))
    return result
