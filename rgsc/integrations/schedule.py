"""Algorithm 1 around any learner that trains on a :class:`CurriculumWrapper`.

The learner owns the training loop; the schedule hooks into the wrapper's resets and episode
ends, so it works with any learner that steps a Gymnasium env (Stable-Baselines3 through
:class:`~rgsc.integrations.sb3.RGSCCallback`, or a loop of your own)::

    schedule = CurriculumSchedule(env, K=3, seed=0)   # attach before the first reset
    schedule.start(policy, budget_steps=30_000)       # before the first training step
    ...the learner trains on env...
    result = schedule.finish()                        # a CurriculumResult

Bandit curricula, one bandit step ``t`` of :mod:`rgsc.curriculum.algorithm1` (the one
:func:`rgsc.curriculum.train_with_curriculum` runs), placed on the learner's resets:

1. at the reset that opens the step: draw a setting (eq. 1 / eqs. 5-6) and K initial-state
   seeds from the schedule's own generator (Algorithm 1, line 5);
2. ``R_pre[k]``: return of the learner's deterministic ``policy`` from ``reset(seed=seeds[k])``
   on the *evaluation* env (a separate copy, so training episodes are not disturbed);
3. the learner trains K episodes on the setting through the wrapper, episode ``j`` starting
   from ``reset(seed=seeds[j])``;
4. at the next reset (the K-th episode has ended, the learner has not yet acted in the next
   one): ``R_post[k]`` from the same K starts, ``δR = mean_k(R_post[k] − R_pre[k])`` to the
   curriculum, which scales it (eq. 4) and updates the bandit (eq. 2 / 6); then step 1 again.

The budget ends where the learner stops. A bandit step cut short by it is closed by
:meth:`~CurriculumSchedule.finish` (post-evaluation and feedback on what it trained), unless
it trained no step at all. Curricula that take no feedback (``fixed``, ``joint``) draw at
every reset and are only recorded. Training seeds (every method) come from the schedule's
:class:`~rgsc.curriculum.algorithm1.TrainSeeds`: for the same seed, the seeds
:func:`~rgsc.curriculum.train_with_curriculum` draws.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from rgsc.checks import check_int
from rgsc.curriculum.algorithm1 import Algorithm1, BanditStep, TrainSeeds, return_progress
from rgsc.curriculum.loop import CurriculumResult
from rgsc.curriculum.samplers import BanditCurriculum, FixedCurriculum, JointCurriculum
from rgsc.integrations.gymnasium import (
    CurriculumWrapper,
    Policy,
    check_settings,
    episode_length_limit,
    evaluate_returns,
    one_line,
)

EnvSource = gym.Env | Callable[[], gym.Env] | None
"""An evaluation env, a function making one, or None for ``gym.make`` of the training env's id."""


def method_of(curriculum: Any) -> str:
    """The method name a curriculum stands for in :data:`rgsc.curriculum.METHODS`."""
    if isinstance(curriculum, BanditCurriculum):
        return "rgsc"
    if isinstance(curriculum, JointCurriculum):
        return "joint"
    if isinstance(curriculum, FixedCurriculum):
        return "fixed"
    return "rgsc" if curriculum.uses_feedback else "joint"


def _space_mismatch(what: str, expected: gym.Space, got: gym.Space, whose: str) -> str:
    return f"the model's {what} space {expected} does not match {whose} {what} space {got}"


class CurriculumSchedule:
    """Runs Algorithm 1 (bandit curricula) or records training (others) on ``wrapper``.

    ``eval_env`` is the env the payoff's evaluations run on; it must not be the training env.
    ``K`` is the number of initial states (and training episodes) per bandit step.
    """

    def __init__(
        self,
        wrapper: CurriculumWrapper,
        K: int = 3,
        *,
        seed: int | None = 0,
        eval_env: EnvSource = None,
        max_eval_steps: int | None = None,
    ):
        if not isinstance(wrapper, CurriculumWrapper):
            raise TypeError(
                f"the env must be a CurriculumWrapper, got {type(wrapper).__name__}: wrap it "
                "with rgsc.integrations.gymnasium.CurriculumWrapper(env, curriculum)"
            )
        self.K = check_int("K", K, at_least=1)
        self.wrapper = wrapper
        self.curriculum = wrapper.curriculum
        self.method = method_of(self.curriculum)
        self.bandit = bool(self.curriculum.uses_feedback)
        self.seed = seed
        self._eval_source = eval_env
        self._max_eval_steps = max_eval_steps
        self.eval_env: gym.Env | None = None
        self._seeds = TrainSeeds(seed)
        self._algorithm = self._new_algorithm()
        # What start() restores when it refuses: the curriculum as it was before any draw.
        self._initial_state = self.curriculum.state_dict()
        self._initial_seeds = self._seeds.state_dict()
        self._initial_draw = wrapper.draw_state()
        self._policy: Policy | None = None
        self._finished = False
        self._budget_steps = 0
        self._step: BanditStep | None = None  # the open bandit step
        self._return_pre: np.ndarray | None = None  # its R_pre (None: not evaluated yet)
        self._episode_seeds: list[int] = []  # per started episode of the open step
        self._ended = 0  # episodes of the open step that ended
        self._episodes = 0
        self._env_steps = 0
        self._eval_s = 0.0
        self._t0 = time.perf_counter()
        self._step_t0 = self._t0
        self._step_eval_s = 0.0
        self.result = CurriculumResult(self.method, self._env_id(), 0, self.K, 1, seed)
        self.result.settings = [dict(s) for s in self.curriculum.settings]
        wrapper.attach(self)

    def _new_algorithm(self) -> Algorithm1:
        # The wrapper holds the draw (it applies it at every reset until its feedback), so the
        # bandit step draws and feeds back through it rather than the curriculum directly.
        w = self.wrapper
        return Algorithm1(
            self.curriculum, self.K, self._seeds, draw=w.draw, feedback=lambda _, p: w.feedback(p)
        )

    def _env_id(self) -> str:
        spec = self.wrapper.spec
        return spec.id if spec is not None else type(self.wrapper.unwrapped).__name__

    # -- start: everything checked before the first training step --------------------------------
    def start(
        self,
        policy: Policy,
        budget_steps: int | None = None,
        *,
        observation_space: gym.Space | None = None,
        action_space: gym.Space | None = None,
    ) -> None:
        """Check the inputs, build the evaluation env, and evaluate a draw made before now.

        ``budget_steps`` (the learner's training env steps) must hold a whole bandit step: K
        episodes of the env's longest. The learner's spaces, when given, must be the
        training env's and the evaluation env's. On a refusal (one-line ``ValueError``) the
        curriculum is restored to its state when the schedule was made.
        """
        if self._policy is not None:
            raise RuntimeError("this schedule was started already (one schedule per training run)")
        try:
            self._check(policy, budget_steps, observation_space, action_space)
        except Exception:
            self.rewind()
            raise
        self._policy = policy
        self._t0 = self._step_t0 = time.perf_counter()
        if self._step is not None:  # drawn at a reset the learner made before starting us
            self._return_pre = self._evaluate()

    def _check(
        self,
        policy: Policy,
        budget_steps: int | None,
        observation_space: gym.Space | None,
        action_space: gym.Space | None,
    ) -> None:
        if not callable(policy):
            raise TypeError(f"policy must be a function obs -> action, got {policy!r}")
        w = self.wrapper
        self.check_spaces(observation_space, action_space)
        longest = episode_length_limit(w)
        if budget_steps is not None:
            budget = check_int("budget_steps", budget_steps, at_least=1)
            need = self.K * (longest or 1)
            if self.bandit and need > budget:
                per = f"{longest}-step " if longest else ""
                raise ValueError(
                    f"K={self.K} {per}episodes per bandit step do not fit in a budget of "
                    f"{budget} env steps: lower K or raise the budget to at least {need}"
                )
            self._budget_steps = budget
        if not self.bandit:
            return
        env = self._make_eval_env()
        if env is w or env is w.unwrapped or getattr(env, "unwrapped", None) is w.unwrapped:
            raise ValueError("eval_env must be a separate env, not the training env")
        if action_space is not None and env.action_space != action_space:
            raise ValueError(
                _space_mismatch("action", action_space, env.action_space, "the eval env's")
            )
        if observation_space is not None and env.observation_space != observation_space:
            raise ValueError(
                _space_mismatch(
                    "observation", observation_space, env.observation_space, "the eval env's"
                )
            )
        if self._max_eval_steps is None and episode_length_limit(env) is None:
            raise ValueError(
                f"eval env {type(env.unwrapped).__name__} has no episode step limit: pass "
                "max_eval_steps"
            )
        check_settings(env, self.curriculum.settings, w.setter)
        self.eval_env = env

    def check_spaces(
        self, observation_space: gym.Space | None, action_space: gym.Space | None
    ) -> None:
        """A one-line ``ValueError`` unless the learner's spaces are the training env's."""
        w = self.wrapper
        if action_space is not None and action_space != w.action_space:
            raise ValueError(_space_mismatch("action", action_space, w.action_space, "the env's"))
        if observation_space is not None and observation_space != w.observation_space:
            raise ValueError(
                _space_mismatch("observation", observation_space, w.observation_space, "the env's")
            )

    def _make_eval_env(self) -> gym.Env:
        src = self._eval_source
        if isinstance(src, gym.Env):
            return src
        if src is not None:
            try:
                env = src()
            except Exception as e:
                raise ValueError(one_line(f"eval_env() failed: {type(e).__name__}: {e}")) from e
            if not isinstance(env, gym.Env):
                raise TypeError(f"eval_env() must return a gymnasium.Env, got {type(env).__name__}")
            return env
        spec = self.wrapper.spec
        if spec is None:
            raise ValueError("the training env has no registered id: pass eval_env")
        return gym.make(spec.id)

    def rewind(self) -> None:
        """Undo everything since the schedule was made (a refused start): the curriculum's
        state, the seeds' generator, the wrapper's draw; the wrapper is detached."""
        self.curriculum.load_state_dict(self._initial_state)
        self._seeds.load_state_dict(self._initial_seeds)
        self.wrapper.restore_draw_state(self._initial_draw)
        self.wrapper.detach()
        self._step, self._return_pre, self._episode_seeds, self._ended = None, None, [], 0
        self._algorithm = self._new_algorithm()

    # -- the wrapper's hooks -------------------------------------------------------------------
    def before_reset(self, wrapper: CurriculumWrapper) -> int | None:
        if self._finished:
            return None
        if not self.bandit:
            return self._seeds.draw(1)[0]
        if self._step is not None and self._ended >= self.K:
            self._close_step()
        if self._step is None:
            self._open_step()
        j = len(self._episode_seeds)
        seed = self._step.seeds[j % self.K]
        self._episode_seeds.append(seed)
        return seed

    def episode_end(self, wrapper: CurriculumWrapper, episode_return: float, length: int) -> None:
        if self._finished:
            return
        self._episodes += 1
        self._env_steps += int(length)
        index, setting = wrapper.current
        if self.bandit:
            self._ended += 1
        self.result.add_episode(
            self._env_steps,
            index,
            setting,
            episode_return,
            length,
            self._algorithm.t if self.bandit else 0,
            time.perf_counter() - self._t0,
        )

    # -- bandit steps --------------------------------------------------------------------------
    def _open_step(self) -> None:
        # A draw an earlier schedule opened and the budget ended before it trained was drawn
        # from the current π and has had no training, so this step takes it over.
        taken_over = self.wrapper.current if self.wrapper.awaiting_feedback else None
        self._step = self._algorithm.open(taken_over)
        self._episode_seeds, self._ended = [], 0
        self._step_t0, self._step_eval_s = time.perf_counter(), 0.0
        if self._policy is not None:
            self._return_pre = self._evaluate()

    def _evaluate(self) -> np.ndarray:
        t0 = time.perf_counter()
        returns, _ = evaluate_returns(
            self._policy,
            self.eval_env,
            self._step.setting,
            self._step.seeds,
            self.wrapper.setter,
            max_steps=self._max_eval_steps,
        )
        dt = time.perf_counter() - t0
        self._eval_s += dt
        self._step_eval_s += dt
        return returns

    def _close_step(self) -> None:
        step = self._step
        measured = return_progress(self._return_pre, self._evaluate())
        self._algorithm.close(step, measured)
        row = step.record(
            measured,
            train_episodes=self._ended,
            eval_s=self._step_eval_s,
            train_s=time.perf_counter() - self._step_t0 - self._step_eval_s,
            episodes_done=self._episodes,
        )
        self.result.bandit_steps.append(row)
        self._step, self._return_pre = None, None

    # -- the end -------------------------------------------------------------------------------
    def finish(self) -> CurriculumResult:
        """Close a bandit step the budget cut short (if it trained anything); the result."""
        if self._finished:
            return self.result
        if self._step is not None and self._return_pre is not None:
            if self._ended > 0 or self.wrapper.episode_length > 0:
                self._close_step()
        self._finished = True
        self.wrapper.detach()
        total = time.perf_counter() - self._t0
        r = self.result
        r.budget_steps = self._budget_steps
        r.history = list(self.curriculum.history)
        r.curriculum_eval_s = self._eval_s
        r.train_s = total - self._eval_s
        r.total_s = total
        r.env_steps = self._env_steps + self.wrapper.episode_length
        return r
