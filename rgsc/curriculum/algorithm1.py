"""Algorithm 1's bandit step, one definition for every learner.

Bandit step ``t`` on a bandit curriculum (:class:`~rgsc.curriculum.BanditCurriculum`):

1. draw a setting from π_t (eq. 1 / eqs. 5-6) and K initial-state seeds from the run's own
   generator (Algorithm 1, line 5): :meth:`Algorithm1.open`;
2. ``R_pre[k]``: the return of the learner's deterministic policy from initial state ``k``;
3. train on the setting, episode ``j`` starting from ``reset(seed=seeds[j mod K])``;
4. ``R_post[k]``: the same evaluation after training, on the same initial states;
5. the raw payoff, the learning progress ``δR = mean_k(R_post[k] − R_pre[k])``
   (:func:`return_progress`), to the curriculum, which scales it (eq. 4) and updates the
   bandit (eq. 2 / 6): :meth:`Algorithm1.close`.

``td`` (rgsc's own agents only) measures the progress with the critic instead: the
transitions of step 2's rollout (every step with ``alive``: obs, action, reward, next obs,
terminated) are scored by ``agent.td_errors`` before and after step 3, and ``payoff =
mean|TD|_pre − mean|TD|_post`` (:func:`td_progress`; a *decrease* of the TD error on the
setting's transitions counts as progress). It runs no post-training rollout.

Steps 2-4 belong to whoever owns the training. :func:`payoff_step` runs them in one call for
rgsc's agents (batched :func:`rgsc.rollout.rollout` on rgsc's envs), as
:func:`~rgsc.curriculum.train_with_curriculum` does;
:class:`~rgsc.integrations.schedule.CurriculumSchedule` spreads them over another learner's
resets and evaluates on any Gymnasium env. Both open and close their steps here.

Training initial-state seeds (every method) come from :class:`TrainSeeds`, seeded from the
run's ``seed`` on a stream distinct from a curriculum seeded with the same number, and lie
below :data:`rgsc.evaluation.EVAL_SEED`, so they never coincide with evaluation seeds.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from rgsc.curriculum.samplers import Curriculum, Setting
from rgsc.evaluation import EVAL_SEED
from rgsc.names import BANDIT_METHODS
from rgsc.rollout import rollout

#: Training seeds are drawn from [0, TRAIN_SEED_HIGH); evaluation seeds start there.
TRAIN_SEED_HIGH = EVAL_SEED
#: Spawn key that separates the training seeds from a curriculum seeded with the same seed.
_LOOP_STREAM = 0x100F


class TrainSeeds:
    """The run's generator of training initial-state seeds (module docstring)."""

    def __init__(self, seed: int | None):
        self._rng = np.random.default_rng(
            np.random.SeedSequence(seed, spawn_key=(_LOOP_STREAM,)) if seed is not None else None
        )

    def draw(self, n: int) -> list[int]:
        """``n`` seeds in ``[0, TRAIN_SEED_HIGH)``."""
        return [int(s) for s in self._rng.integers(0, TRAIN_SEED_HIGH, size=n)]

    def state_dict(self) -> dict[str, Any]:
        return self._rng.bit_generator.state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self._rng.bit_generator.state = dict(state)


# -- the payoff: learning progress on the drawn setting -------------------------------------
Measured = dict[str, Any]
"""A bandit step's measurements and raw payoff: ``return_pre``, ``return_post``, ``td_pre``,
``td_post`` (None where the method does not measure it) and ``payoff``."""


def return_progress(return_pre: np.ndarray, return_post: np.ndarray) -> Measured:
    """``rgsc``: ``δR = mean_k(R_post[k] − R_pre[k])`` over the K initial states."""
    return {
        "return_pre": return_pre.tolist(),
        "return_post": return_post.tolist(),
        "td_pre": None,
        "td_post": None,
        "payoff": float(np.mean(return_post - return_pre)),
    }


def td_progress(return_pre: np.ndarray, td_pre: float, td_post: float) -> Measured:
    """``td``: ``mean|TD|_pre − mean|TD|_post`` on the pre-training rollout's transitions."""
    return {
        "return_pre": return_pre.tolist(),
        "return_post": None,
        "td_pre": td_pre,
        "td_post": td_post,
        "payoff": td_pre - td_post,
    }


# -- the bandit step -----------------------------------------------------------------------
@dataclass(frozen=True)
class BanditStep:
    """Bandit step ``t``: the setting drawn from π_t and its K initial-state seeds."""

    t: int
    index: int
    setting: Setting
    seeds: list[int]

    def record(
        self,
        measured: Measured,
        *,
        train_episodes: int,
        eval_s: float,
        train_s: float,
        episodes_done: int,
    ) -> dict[str, Any]:
        """The step's row of :attr:`~rgsc.curriculum.CurriculumResult.bandit_steps`."""
        return {
            "step": self.t,
            "index": self.index,
            "setting": dict(self.setting),
            "seeds": self.seeds,
            **measured,
            "train_episodes": train_episodes,
            "eval_s": eval_s,
            "train_s": train_s,
            "episodes_done": episodes_done,
        }


class Algorithm1:
    """Opens and closes the bandit steps of Algorithm 1 on a bandit ``curriculum``.

    ``draw`` and ``feedback`` default to the curriculum's ``next_setting`` and ``feedback``;
    a caller that holds the draw elsewhere (the Gymnasium wrapper, which applies it at every
    reset until its feedback) passes its own. ``method`` (``rgsc`` or ``td``) names the
    payoff in errors.
    """

    def __init__(
        self,
        curriculum: Curriculum,
        K: int,
        seeds: TrainSeeds,
        *,
        method: str = "rgsc",
        draw: Callable[[], tuple[int, Setting]] | None = None,
        feedback: Callable[[int, float], None] | None = None,
    ):
        self.curriculum, self.K, self.seeds, self.method = curriculum, K, seeds, method
        self._draw = draw or curriculum.next_setting
        self._feedback = feedback or curriculum.feedback
        self.t = 0
        """Bandit steps opened so far (the last one's ``t``)."""

    def open(self, drawn: tuple[int, Setting] | None = None) -> BanditStep:
        """Step 1: a setting from π_t and K seeds. ``drawn``: a draw from the current π_t
        that nothing has trained on yet, taken over instead of drawing again."""
        index, setting = drawn if drawn is not None else self._draw()
        self.t += 1
        return BanditStep(self.t, int(index), dict(setting), self.seeds.draw(self.K))

    def close(self, step: BanditStep, measured: Measured) -> None:
        """Step 5: the raw payoff to the curriculum (scaled by eq. 4, bandit update eq. 2 / 6)."""
        payoff = measured["payoff"]
        if not np.isfinite(payoff):
            raise FloatingPointError(
                f"non-finite {self.method} payoff {payoff!r} at bandit step {step.t}"
            )
        self._feedback(step.index, payoff)


# -- steps 2-4 for rgsc's own agents -------------------------------------------------------
class Stopwatch:
    """Seconds spent per kind of work (``with clock("eval"): ...``), so that the algorithm's
    code does not time itself."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    @contextmanager
    def __call__(self, kind: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[kind] += time.perf_counter() - t0


def _transitions(ro) -> tuple[np.ndarray, ...]:
    """The real steps of a Rollout as flat transition arrays (obs, act, rew, next, term)."""
    alive = ro.alive
    return (
        np.ascontiguousarray(ro.obs[:, :-1][alive], dtype=np.float32),
        np.ascontiguousarray(ro.actions[alive], dtype=np.float32),
        np.ascontiguousarray(ro.rewards[alive], dtype=np.float32),
        np.ascontiguousarray(ro.obs[:, 1:][alive], dtype=np.float32),
        np.ascontiguousarray(ro.terminated[alive], dtype=bool),
    )


def _mean_abs_td(agent: Any, transitions: tuple[np.ndarray, ...]) -> float:
    return float(np.mean(np.abs(agent.td_errors(*transitions))))


def payoff_step(
    agent: Any,
    env_id: str,
    method: str,
    setting: Setting,
    seeds: list[int],
    train: Callable[[], None],
    clock: Stopwatch | None = None,
) -> Measured:
    """Steps 2-4 and the raw payoff on ``setting`` from its K initial-state ``seeds``:
    evaluate, ``train()`` (the step's training episodes), evaluate again.

    ``rgsc``: the noise-free actor's returns, :func:`return_progress`; ``td``: the mean |TD
    error| of the pre-training rollout's transitions, :func:`td_progress`. ``clock`` gets the
    evaluations' seconds as ``eval`` and the training's as ``train``.
    """
    if method not in BANDIT_METHODS:
        raise ValueError(f"payoff_step needs a bandit method ({', '.join(BANDIT_METHODS)}), "
                         f"got {method!r}")  # fmt: skip
    clock = clock or Stopwatch()
    K = len(seeds)
    with clock("eval"):
        pre = rollout(agent.policy(), env_id, [setting] * K, seeds)
        if method == "td":
            transitions = _transitions(pre)
            td_pre = _mean_abs_td(agent, transitions)
    with clock("train"):
        train()
    with clock("eval"):
        if method == "rgsc":
            post = rollout(agent.policy(), env_id, [setting] * K, seeds)
            return return_progress(pre.returns, post.returns)
        return td_progress(pre.returns, td_pre, _mean_abs_td(agent, transitions))
