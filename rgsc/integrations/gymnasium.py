"""A Gymnasium wrapper that trains any env under an rgsc curriculum.

    env = CurriculumWrapper(gym.make("rgsc/Pendulum-v0"), BanditCurriculum({"mass": [2, 10]}))

At every ``reset`` the wrapper

1. asks its listener (a :class:`~rgsc.integrations.schedule.CurriculumSchedule`, when one is
   attached) what happens before the episode: the listener may close a bandit step and draw
   the next setting, and may choose the reset's seed;
2. draws a setting from the curriculum when one is due: at every reset for curricula that
   take no feedback (``fixed``, ``joint``: one draw per episode, as
   :func:`~rgsc.curriculum.train_with_curriculum`), and for a bandit only when the last draw
   has had its :meth:`~CurriculumWrapper.feedback` (or there is none yet);
3. applies the current setting with the setter, then resets the env;
4. puts the setting in ``info["rgsc_setting"]`` and its index in ``info["rgsc_setting_index"]``.

The setter is any ``setter(env, setting) -> None``; the default, :func:`set_physics`, calls
``env.unwrapped.set_physics(**setting)`` (every rgsc env has it). For an env without it,
write one, e.g. for Gymnasium's ``CartPole-v1`` :func:`set_cartpole_pole_mass`. The wrapper
applies every setting of the curriculum once when it is built, so a bad key or value, or a
setter that raises, is a one-line ``ValueError`` naming the setting before anything trains.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np

from rgsc.curriculum.samplers import Curriculum, Setting

Setter = Callable[[gym.Env, Mapping[str, float]], None]
"""Applies a setting to an env before its next reset."""
Policy = Callable[[Any], Any]
"""``policy(obs) -> action`` for one observation of the env (not a batch)."""


def one_line(text: str) -> str:
    """``text`` with its line breaks collapsed: errors here are one line."""
    return " ".join(str(text).split())


def set_physics(env: gym.Env, setting: Mapping[str, float]) -> None:
    """The default setter: ``env.unwrapped.set_physics(**setting)`` (rgsc's envs)."""
    apply = getattr(env.unwrapped, "set_physics", None)
    if apply is None:
        raise TypeError(
            f"{type(env.unwrapped).__name__} has no set_physics(); pass setter=<a function "
            "(env, setting) -> None>"
        )
    apply(**setting)


def set_cartpole_pole_mass(env: gym.Env, setting: Mapping[str, float]) -> None:
    """A setter for Gymnasium's ``CartPole-v1``: its pole mass from ``setting["pole_mass"]``.

    CartPole caches ``total_mass`` and ``polemass_length`` at construction, so both are
    recomputed here, or the new mass would not reach the dynamics.
    """
    cp = env.unwrapped
    cp.masspole = float(setting["pole_mass"])
    cp.total_mass = cp.masspole + cp.masscart
    cp.polemass_length = cp.masspole * cp.length


def setter_name(setter: Setter) -> str:
    return getattr(setter, "__qualname__", None) or type(setter).__name__


def check_settings(env: gym.Env, settings: Sequence[Mapping[str, float]], setter: Setter) -> None:
    """Apply every setting once with ``setter``; a one-line ``ValueError`` names the first that
    fails. The env keeps the last setting applied: callers set the one they want before the
    next reset."""
    for i, s in enumerate(settings):
        try:
            setter(env, dict(s))
        except Exception as e:  # a user's setter may raise anything
            raise ValueError(
                one_line(
                    f"setting {i} {dict(s)!r} is refused by {setter_name(setter)} on "
                    f"{type(env.unwrapped).__name__}: {type(e).__name__}: {e}"
                )
            ) from e


class EpisodeListener(Protocol):
    """What a wrapper tells a listener (:class:`~rgsc.integrations.schedule.CurriculumSchedule`)."""

    def before_reset(self, wrapper: CurriculumWrapper) -> int | None:
        """Called first in every reset; returns the reset's seed, or None to keep the caller's."""
        ...

    def episode_end(self, wrapper: CurriculumWrapper, episode_return: float, length: int) -> None:
        """Called when an episode terminates or is truncated."""
        ...


class CurriculumWrapper(gym.Wrapper):
    """Apply ``curriculum``'s current setting to ``env`` at every reset (module docstring)."""

    def __init__(self, env: gym.Env, curriculum: Curriculum, setter: Setter = set_physics):
        super().__init__(env)
        if not isinstance(curriculum, Curriculum):
            raise TypeError(
                f"curriculum must be an rgsc curriculum (fixed, joint or bandit), got "
                f"{type(curriculum).__name__}"
            )
        if not callable(setter):
            raise TypeError(f"setter must be a function (env, setting) -> None, got {setter!r}")
        check_settings(env, curriculum.settings, setter)
        self.curriculum = curriculum
        self.setter = setter
        self._current: tuple[int, Setting] | None = None
        self._awaiting_feedback = False
        self._listener: EpisodeListener | None = None
        self._return = 0.0
        self._length = 0

    # -- the curriculum ------------------------------------------------------------------------
    @property
    def current(self) -> tuple[int, Setting] | None:
        """``(index, setting)`` of the current draw, or None before the first."""
        if self._current is None:
            return None
        return self._current[0], dict(self._current[1])

    @property
    def awaiting_feedback(self) -> bool:
        """True when the current draw is a bandit's and has had no :meth:`feedback` yet."""
        return self._awaiting_feedback

    def draw(self) -> tuple[int, Setting]:
        """Draw the next setting now; it applies from the next reset on."""
        if self._awaiting_feedback:
            raise RuntimeError(
                f"setting {self._current[0]} was drawn but got no feedback(): a bandit "
                "curriculum alternates draws and feedback"
            )
        index, setting = self.curriculum.next_setting()
        self._current = (int(index), dict(setting))
        self._awaiting_feedback = bool(self.curriculum.uses_feedback)
        return self.current

    def feedback(self, payoff: float) -> None:
        """The raw payoff (δR) of training on the current draw, for a bandit curriculum."""
        if not self._awaiting_feedback:
            raise RuntimeError("feedback() without a draw awaiting it")
        self.curriculum.feedback(self._current[0], payoff)
        self._awaiting_feedback = False

    def draw_state(self) -> tuple[tuple[int, Setting] | None, bool]:
        """The current draw and whether it awaits feedback, for :meth:`restore_draw_state`."""
        return self.current, self._awaiting_feedback

    def restore_draw_state(self, state: tuple[tuple[int, Setting] | None, bool]) -> None:
        """Go back to a :meth:`draw_state` (with the curriculum restored to that time)."""
        self._current, self._awaiting_feedback = state[0], bool(state[1])

    # -- listener ------------------------------------------------------------------------------
    def attach(self, listener: EpisodeListener) -> None:
        if self._listener is not None and self._listener is not listener:
            raise RuntimeError("this CurriculumWrapper already has a schedule attached")
        self._listener = listener

    def detach(self) -> None:
        self._listener = None

    @property
    def episode_length(self) -> int:
        """Steps of the episode in progress (0 right after a reset)."""
        return self._length

    # -- gymnasium -----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if self._listener is not None:
            own = self._listener.before_reset(self)
            if own is not None:
                seed = int(own)
        if self._current is None or not self._awaiting_feedback:
            self.draw()
        index, setting = self._current
        self.setter(self.env, dict(setting))
        obs, info = self.env.reset(seed=seed, options=options)
        self._return, self._length = 0.0, 0
        return obs, {**info, "rgsc_setting": dict(setting), "rgsc_setting_index": index}

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._return += float(reward)
        self._length += 1
        if (terminated or truncated) and self._listener is not None:
            self._listener.episode_end(self, self._return, self._length)
        return obs, reward, terminated, truncated, info


def episode_length_limit(env: gym.Env) -> int | None:
    """The env's episode step limit (its spec's ``max_episode_steps``), or None if unlimited."""
    spec = env.spec
    steps = getattr(spec, "max_episode_steps", None) if spec is not None else None
    return int(steps) if steps else None


def evaluate_returns(
    policy: Policy,
    env: gym.Env,
    setting: Mapping[str, float],
    seeds: Sequence[int],
    setter: Setter = set_physics,
    *,
    max_steps: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Returns and lengths of one episode per seed of ``policy`` on ``env`` under ``setting``.

    Episode ``k`` starts from ``env.reset(seed=seeds[k])`` after ``setter(env, setting)`` and
    runs until it terminates, is truncated, or reaches ``max_steps`` (default: the env's
    limit; an env without one needs ``max_steps``). Works with any env and action space; for
    rgsc's envs :func:`rgsc.rollout.rollout` runs the same episodes batched.
    """
    limit = max_steps if max_steps is not None else episode_length_limit(env)
    if limit is None:
        raise ValueError(
            f"{type(env.unwrapped).__name__} has no episode step limit: pass max_steps "
            "(or gym.make it with max_episode_steps)"
        )
    returns = np.zeros(len(seeds))
    lengths = np.zeros(len(seeds), dtype=np.int64)
    for k, s in enumerate(seeds):
        setter(env, dict(setting))
        obs, _ = env.reset(seed=int(s))
        for _ in range(int(limit)):
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            returns[k] += float(reward)
            lengths[k] += 1
            if terminated or truncated:
                break
    return returns, lengths
