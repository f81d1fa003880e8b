"""RGSC around any Stable-Baselines3 learner: Algorithm 1 as a callback of ``model.learn``.

    env = CurriculumWrapper(gym.make("rgsc/Pendulum-v0"), BanditCurriculum({"mass": [2, 10]}))
    model = SAC("MlpPolicy", env, seed=0)
    callback = RGSCCallback(env, K=3, seed=0)
    model.learn(30_000, callback=callback)
    callback.result.history_frame()   # π at every bandit step

The callback is made with the wrapper the model trains on and attaches a
:class:`~rgsc.integrations.schedule.CurriculumSchedule` to it at once, so the schedule sees
the reset ``learn`` makes before any callback hook runs. SB3's vectorised env resets an env
inside ``step`` as soon as an episode ends, before the callback's ``_on_step``; the bandit
step therefore closes in the wrapper's reset that follows the K-th episode (the learner has
not acted in the new episode yet), not in ``_on_step``. ``_on_training_start`` checks the
inputs and evaluates the first draw; ``_on_training_end`` closes a step the budget cut short
and builds :attr:`RGSCCallback.result`. Evaluations use ``model.predict(obs,
deterministic=True)`` on a separate evaluation env, so they neither touch the training
episodes nor draw from the learner's random streams.

Needs one in-process training env: the model's env must be the wrapper itself (SB3 wraps it
in a ``Monitor`` and a one-env ``DummyVecEnv``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

try:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
except ImportError:  # pragma: no cover - exercised in a subprocess by the tests
    raise ImportError(
        "rgsc.integrations.sb3 needs Stable-Baselines3: pip install 'rgsc[sb3]'"
    ) from None

from rgsc.curriculum.loop import CurriculumResult
from rgsc.integrations.gymnasium import CurriculumWrapper, Policy
from rgsc.integrations.schedule import CurriculumSchedule, EnvSource


def sb3_policy(model: BaseAlgorithm) -> Policy:
    """The model's deterministic policy, ``obs -> action`` (one observation or a batch)."""

    def act(obs: Any) -> Any:
        return model.predict(obs, deterministic=True)[0]

    return act


def _wrapper_in(venv: VecEnv) -> gym.Env | None:
    """The env of a one-env ``DummyVecEnv`` (outermost wrapper), or None for other VecEnvs."""
    if not isinstance(venv, DummyVecEnv):
        return None
    return venv.envs[0]


def _contains(env: gym.Env, target: gym.Env) -> bool:
    while True:
        if env is target:
            return True
        if not isinstance(env, gym.Wrapper):
            return False
        env = env.env


class RGSCCallback(BaseCallback):
    """Algorithm 1 (or, for ``fixed`` / ``joint``, a record of training) around ``model.learn``.

    ``env`` is the :class:`CurriculumWrapper` the model trains on; ``K`` the initial states
    (and training episodes) per bandit step; ``seed`` seeds the initial states; ``eval_env``
    the env (or a function making it) the payoff's evaluations run on, by default
    ``gym.make`` of the training env's id. One callback per ``learn`` call.
    """

    def __init__(
        self,
        env: CurriculumWrapper,
        K: int = 3,
        *,
        seed: int | None = 0,
        eval_env: EnvSource = None,
        max_eval_steps: int | None = None,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        self.schedule = CurriculumSchedule(
            env, K, seed=seed, eval_env=eval_env, max_eval_steps=max_eval_steps
        )
        self.result: CurriculumResult | None = None

    def _on_training_start(self) -> None:
        model = self.model
        wrapper = self.schedule.wrapper
        budget = int(self.locals["total_timesteps"]) - int(model.num_timesteps)
        try:
            self.schedule.check_spaces(model.observation_space, model.action_space)
            venv = self.training_env
            if venv.num_envs != 1:
                raise ValueError(f"RGSCCallback trains on one env, the model has {venv.num_envs}")
            inner = _wrapper_in(venv)
            if inner is None:
                raise ValueError(
                    f"RGSCCallback needs the model's env in-process (a DummyVecEnv, SB3's "
                    f"default for a gymnasium.Env), got {type(venv).__name__}"
                )
            if not _contains(inner, wrapper):
                raise ValueError(
                    "the model does not train on the CurriculumWrapper given to RGSCCallback"
                )
        except ValueError:
            self.schedule.rewind()
            raise
        self.schedule.start(
            sb3_policy(model),
            budget,
            observation_space=model.observation_space,
            action_space=model.action_space,
        )

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self.result = self.schedule.finish()
        self.result.agent_global_step = int(self.model.num_timesteps)
