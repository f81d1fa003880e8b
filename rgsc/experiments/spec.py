"""Run specs: one training run (env, method, settings, agent, budget, seed, evaluation) as data.

A spec's identity is the SHA-256 of its *canonical JSON*: keys sorted, no whitespace, floats
as Python writes them, and **every field whose value equals its default left out**. That last
rule is what keeps old hashes stable: adding a field with a default does not change the hash
of any spec that leaves it at the default, so existing run records stay valid. Changing a
default, on the other hand, changes the meaning of old records and must come with a new field
name (documented in ``docs/decisions.md``).

Agent settings are stored the same way: ``agent`` holds only overrides of
:class:`rgsc.agents.DDPGConfig`'s defaults.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from rgsc.checks import check_choice
from rgsc.envs import ENVS, physics_keys
from rgsc.names import METHODS, setting_label

#: The DDPG implementations a run can train with (:attr:`RunSpec.learner`).
LEARNERS = ("rgsc", "sb3")


def _check_values(name: str, values: Any) -> list[float]:
    if isinstance(values, int | float) and not isinstance(values, bool):
        values = [values]
    if not isinstance(values, list | tuple) or not values:
        raise ValueError(f"values of {name!r} must be a non-empty list of numbers, got {values!r}")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be a finite positive number, got {v!r}")
        out.append(float(v))
    return out


@dataclass(frozen=True)
class CurriculumSpec:
    """Parameters of the bandit curricula (``rgsc`` and ``td``); ignored by other methods."""

    K: int = 3
    """Initial states sampled per bandit step (Algorithm 1's K)."""
    episodes_per_step: int = 1
    """Training episodes on each of the K initial states per bandit step."""
    eps: float = 0.05
    """Exp3.S exploration ε (paper: 0.05 pendulum and ball-push, 0.2 cart-pole)."""
    beta: float = 0.05
    """Exp3.S β (paper: 0.05 pendulum and ball-push, 0.2 cart-pole)."""
    eta: float | None = None
    """Exp3.S step size η; None takes the curriculum module's documented default."""
    multi: bool = True
    """One bandit per variable (eqs. 5–6) when the env has several variables."""
    importance: str = "joint"
    """Multi-variable importance weight: ``joint`` (eq. 5, the paper) or ``marginal``."""


@dataclass(frozen=True)
class EvalSpec:
    """Which test settings the final policy is evaluated on, and the protocol's sizes."""

    test_settings: tuple[tuple[tuple[str, float], ...], ...]
    """Test physics settings, each a sorted tuple of (name, value) pairs."""
    n_episodes: int = 6
    """Test episodes per test setting (6 for the pendulums and cart-pole, 50 for ball-push)."""
    every_episodes: int = 0
    """Also evaluate every this many training episodes (0: only at the end), for curves."""
    every_steps: int = 0
    """Or every this many training env steps (0: not by steps); at most one of the two."""


@dataclass(frozen=True)
class RunSpec:
    """One training run. Two specs with equal canonical JSON are the same run."""

    env_id: str
    """Gymnasium id of the training env, e.g. ``rgsc/Pendulum-v0``."""
    method: str
    """``fixed``, ``joint``, ``per``, ``td`` or ``rgsc``."""
    variables: tuple[tuple[str, tuple[float, ...]], ...]
    """Training settings of interest: (physics name, values). ``fixed`` has one value each."""
    budget_episodes: int
    """Training episodes (pre/post curriculum evaluations are not training); 0 when the budget
    is counted in env steps (``budget_steps``)."""
    seed: int
    """Seeds the agent, noise, replay, curriculum and training initial states."""
    eval: EvalSpec
    """How the trained policy is evaluated."""
    agent: tuple[tuple[str, Any], ...] = ()
    """Overrides of :class:`rgsc.agents.DDPGConfig` defaults, as sorted (name, value) pairs."""
    curriculum: CurriculumSpec = field(default_factory=CurriculumSpec)
    """Bandit parameters, used by ``rgsc`` and ``td``."""
    budget_steps: int = 0
    """Training env steps, for envs where episodes are a poor unit (a falling cart-pole's last
    ~10 steps). When set, ``budget_episodes`` is 0, and training stops after the episode (or
    bandit step) in which the count reaches it."""
    learner: str = "rgsc"
    """Which DDPG trains: ``rgsc`` (:mod:`rgsc.agents`, every table's) or ``sb3``
    (Stable-Baselines3's DDPG with the same settings: the peer of the learner check,
    :mod:`rgsc.integrations.sb3_ddpg`). The SB3 peer trains ``fixed`` runs only."""

    def __post_init__(self) -> None:
        check_choice("env", self.env_id, ENVS)
        check_choice("method", self.method, METHODS)
        keys = physics_keys(self.env_id)
        for name, values in self.variables:
            if name not in keys:
                raise ValueError(
                    f"unknown physics key {name!r} for {self.env_id} (known: {', '.join(keys)})"
                )
            _check_values(name, list(values))
        if not self.variables:
            raise ValueError("a run needs at least one training variable")
        check_choice("learner", self.learner, LEARNERS)
        if self.learner != "rgsc" and self.method != "fixed":
            raise ValueError(
                f"learner {self.learner!r} trains method 'fixed' only, got {self.method!r}"
            )
        if self.method == "fixed" and any(len(v) != 1 for _, v in self.variables):
            raise ValueError(f"method 'fixed' takes one value per variable, got {self.variables}")
        for name in ("budget_episodes", "budget_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
        if self.budget_steps and self.budget_episodes:
            raise ValueError(
                f"a budget counts episodes or env steps, not both: got budget_episodes="
                f"{self.budget_episodes} and budget_steps={self.budget_steps}"
            )
        if not self.budget_steps and self.budget_episodes < 1:
            raise ValueError(f"budget_episodes must be >= 1, got {self.budget_episodes!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.eval.n_episodes < 1:
            raise ValueError(f"eval n_episodes must be >= 1, got {self.eval.n_episodes!r}")
        for name in ("every_episodes", "every_steps"):
            value = getattr(self.eval, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"eval {name} must be a non-negative integer, got {value!r}")
        if self.eval.every_episodes and self.eval.every_steps:
            raise ValueError("checkpoints are spaced in episodes or in env steps, not both")
        for s in self.eval.test_settings:
            for name, v in s:
                if name not in keys:
                    raise ValueError(f"unknown physics key {name!r} in test settings")
                _check_values(name, [v])

    # -- construction -------------------------------------------------------------------
    @classmethod
    def make(
        cls,
        env_id: str,
        method: str,
        variables: dict[str, Any],
        budget_episodes: int,
        seed: int,
        test_settings: list[dict[str, float]],
        *,
        n_episodes: int = 6,
        eval_every: int = 0,
        agent: dict[str, Any] | None = None,
        curriculum: dict[str, Any] | None = None,
        budget_steps: int = 0,
        eval_every_steps: int = 0,
        learner: str = "rgsc",
    ) -> RunSpec:
        """Friendly constructor from plain dicts and lists (the JSON shape)."""
        if not isinstance(variables, dict):
            raise ValueError(f"variables must be a mapping, got {variables!r}")
        var = tuple(sorted((k, tuple(_check_values(k, v))) for k, v in variables.items()))
        tests = tuple(
            tuple(sorted((k, float(v)) for k, v in dict(s).items())) for s in test_settings
        )
        from rgsc.agents import DDPGConfig  # late: keeps spec import light

        agent = dict(agent or {})
        defaults = dataclasses.asdict(DDPGConfig())
        for k in agent:
            if k not in defaults:
                raise ValueError(f"unknown agent setting {k!r}")
        DDPGConfig(**{k: _tuplify(v) for k, v in agent.items()})  # validates the values
        agent_t = tuple(
            sorted(
                (k, _tuplify(v)) for k, v in agent.items() if _tuplify(v) != _tuplify(defaults[k])
            )
        )
        try:
            cur = CurriculumSpec(**(curriculum or {}))
        except TypeError as e:
            raise ValueError(f"bad curriculum settings {curriculum!r}: {e}") from None
        return cls(
            env_id=env_id,
            method=method,
            variables=var,
            budget_episodes=budget_episodes,
            seed=seed,
            eval=EvalSpec(
                tests,
                n_episodes=n_episodes,
                every_episodes=eval_every,
                every_steps=eval_every_steps,
            ),
            agent=agent_t,
            curriculum=cur,
            budget_steps=budget_steps,
            learner=learner,
        )

    # -- views --------------------------------------------------------------------------
    @property
    def variables_dict(self) -> dict[str, list[float]]:
        return {k: list(v) for k, v in self.variables}

    @property
    def agent_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.agent}

    def agent_config(self):
        """The :class:`rgsc.agents.DDPGConfig` this run trains with."""
        from rgsc.agents import DDPGConfig

        return DDPGConfig(**dict(self.agent))

    @property
    def test_settings(self) -> list[dict[str, float]]:
        return [dict(s) for s in self.eval.test_settings]

    @property
    def train_label(self) -> str:
        """Short label of the training settings: ``mass=4``, ``cart_mass=1,pole_mass=0.1``."""
        if self.method == "fixed":
            return setting_label({k: v[0] for k, v in self.variables})
        return self.method

    def to_json_dict(self) -> dict[str, Any]:
        """The canonical dict: plain JSON types, default-valued fields omitted (hash rule)."""
        return _strip_defaults(self)

    def canonical_json(self) -> str:
        return json.dumps(self.to_json_dict(), sort_keys=True, separators=(",", ":"))

    @cached_property
    def hash(self) -> str:
        """The run's content hash (its store folder). Computed once per spec: a spec is frozen,
        and reports look hashes up for every row of a run's records."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()[:16]

    @classmethod
    def from_json_dict(cls, d: dict[str, Any]) -> RunSpec:
        """Inverse of :meth:`to_json_dict` (a stored ``spec.json``)."""
        try:
            ev = d["eval"]
            return cls.make(
                env_id=d["env_id"],
                method=d["method"],
                variables=d["variables"],
                budget_episodes=d["budget_episodes"],
                seed=d["seed"],
                test_settings=ev["test_settings"],
                n_episodes=ev.get("n_episodes", 6),
                eval_every=ev.get("every_episodes", 0),
                agent=d.get("agent"),
                curriculum=d.get("curriculum"),
                budget_steps=d.get("budget_steps", 0),
                eval_every_steps=ev.get("every_steps", 0),
                learner=d.get("learner", "rgsc"),
            )
        except (KeyError, TypeError) as e:
            raise ValueError(f"broken run spec: missing or bad field {e}") from None


def _tuplify(v: Any) -> Any:
    return tuple(_tuplify(x) for x in v) if isinstance(v, list | tuple) else v


def _strip_defaults(obj: Any) -> Any:
    """Plain JSON of a (nested) dataclass with default-valued fields left out."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.default is not dataclasses.MISSING and value == f.default:
                continue
            if f.default_factory is not dataclasses.MISSING and value == f.default_factory():
                continue
            out[f.name] = _strip_defaults(value)
        return out
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    if (
        isinstance(obj, tuple)
        and obj
        and all(isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str) for x in obj)
    ):
        return {k: _strip_defaults(v) for k, v in obj}  # sorted (name, value) pairs
    if isinstance(obj, tuple | list):
        return [_strip_defaults(x) for x in obj]
    raise TypeError(f"cannot serialise {obj!r}")


def _is_pair(x: Any) -> bool:
    return isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str)
