"""Curricula: which environment setting the next chunk of training uses.

Every curriculum follows one interface (:class:`Curriculum`), so the training loop
(:mod:`rgsc.curriculum.loop`) does not care which one runs:

* :class:`FixedCurriculum` — one setting, always (a grid-search / oracle cell);
* :class:`JointCurriculum` — uniform over the settings, redrawn each call (the paper's
  "joint" baseline, i.e. domain randomization; also used for PER);
* :class:`BanditCurriculum` — Exp3.S over the settings (reward- or TD-guided curriculum):
  one bandit over all settings, or one bandit per variable (eqs. 5-6, ``multi=True``).

Settings are dicts of physics keywords, e.g. ``{"mass": 2.0}`` or ``{"cart_mass": 1.0,
"pole_mass": 0.1}``. For several variables the settings are the product of their values in
the order of the ``variables`` dict, the *last* variable varying fastest (C order), so a
joint index and the tuple of per-variable indices convert with ``numpy.ravel_multi_index``.

History: one :class:`HistoryRow` per bandit step (bandit curricula, written by
:meth:`~Curriculum.feedback`) or per draw (the others, written by
:meth:`~Curriculum.next_setting`). Its ``probabilities`` are the distribution the setting
was *drawn from* (π_t, before that step's update).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rgsc.curriculum.exp3s import DEFAULT_BETA, DEFAULT_EPS, DEFAULT_ETA, Exp3S, MultiExp3S
from rgsc.curriculum.scaling import RewardScaler

Setting = dict[str, float]


@dataclass(frozen=True)
class HistoryRow:
    """One curriculum step. Payoffs are NaN for curricula that take no feedback."""

    step: int
    """Bandit step ``t`` (1-based) or, for non-bandit curricula, the draw count (1-based)."""
    index: int
    """Index into ``settings`` of the setting drawn."""
    raw_payoff: float
    scaled_payoff: float
    probabilities: np.ndarray
    """Distribution over ``settings`` the setting was drawn from."""
    marginals: tuple[np.ndarray, ...] = field(default=())
    """Per-variable marginals of ``probabilities``, in ``variables`` order."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "index": self.index,
            "raw_payoff": self.raw_payoff,
            "scaled_payoff": self.scaled_payoff,
            "probabilities": self.probabilities.tolist(),
            "marginals": [m.tolist() for m in self.marginals],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> HistoryRow:
        return cls(
            step=int(d["step"]),
            index=int(d["index"]),
            raw_payoff=float(d["raw_payoff"]),
            scaled_payoff=float(d["scaled_payoff"]),
            probabilities=np.asarray(d["probabilities"], dtype=np.float64),
            marginals=tuple(np.asarray(m, dtype=np.float64) for m in d["marginals"]),
        )


@runtime_checkable
class Curriculum(Protocol):
    """What the training loop needs from a curriculum."""

    settings: list[Setting]
    """The environment settings of interest."""
    variables: dict[str, list[float]]
    """Each physics keyword's distinct values, in order of first appearance in ``settings``."""
    history: list[HistoryRow]
    uses_feedback: bool
    """True when :meth:`feedback` changes the curriculum (bandit curricula)."""

    def next_setting(self) -> tuple[int, Setting]:
        """Index into ``settings`` and the setting for the next chunk of training."""
        ...

    def feedback(self, index: int, payoff: float) -> None:
        """Raw payoff (δR or δTD) of training on ``settings[index]``; no-op if unused."""
        ...

    def probabilities(self) -> np.ndarray:
        """Current sampling distribution over ``settings`` (sums to 1)."""
        ...

    def marginals(self) -> list[np.ndarray]:
        """Current per-variable marginals of :meth:`probabilities`."""
        ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: Mapping[str, Any]) -> None: ...


def _check_setting(setting: Mapping[str, Any], where: str) -> Setting:
    if not isinstance(setting, Mapping) or not setting:
        raise ValueError(f"{where} must be a non-empty dict of physics values, got {setting!r}")
    out = {}
    for k, v in setting.items():
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{where}[{k!r}] must be a finite number, got {v!r}") from None
        if isinstance(v, bool) or not math.isfinite(fv):
            raise ValueError(f"{where}[{k!r}] must be a finite number, got {v!r}")
        out[str(k)] = fv
    return out


def _check_settings(settings: Sequence[Mapping[str, Any]]) -> list[Setting]:
    if isinstance(settings, Mapping) or len(settings) == 0:
        raise ValueError(f"settings must be a non-empty list of dicts, got {settings!r}")
    out = [_check_setting(s, f"settings[{i}]") for i, s in enumerate(settings)]
    keys = set(out[0])
    for i, s in enumerate(out):
        if set(s) != keys:
            raise ValueError(
                f"settings[{i}] has keys {sorted(s)}, settings[0] has {sorted(keys)}: "
                "every setting must name the same physics keywords"
            )
    return out


def variables_of(settings: Sequence[Mapping[str, float]]) -> dict[str, list[float]]:
    """Each keyword's distinct values, in order of first appearance."""
    out: dict[str, list[float]] = {k: [] for k in settings[0]}
    for s in settings:
        for k, v in s.items():
            if v not in out[k]:
                out[k].append(v)
    return out


def product_settings(variables: Mapping[str, Sequence[float]]) -> list[Setting]:
    """All combinations of ``variables``' values, last variable fastest (C order)."""
    if not isinstance(variables, Mapping) or not variables:
        raise ValueError(f"variables must be a non-empty dict name -> values, got {variables!r}")
    for name, values in variables.items():
        if isinstance(values, str | bytes) or len(values) == 0:
            raise ValueError(f"variables[{name!r}] must be a non-empty list, got {values!r}")
        if len(set(map(float, values))) != len(values):
            raise ValueError(f"variables[{name!r}] has repeated values: {list(values)!r}")
    names = list(variables)
    combos = itertools.product(*(variables[n] for n in names))
    return _check_settings([dict(zip(names, c, strict=True)) for c in combos])


def marginals_of(
    settings: Sequence[Mapping[str, float]],
    variables: Mapping[str, Sequence[float]],
    probabilities: np.ndarray,
) -> list[np.ndarray]:
    """Per-variable marginals of a distribution over ``settings``."""
    out = []
    for name, values in variables.items():
        pos = {v: j for j, v in enumerate(values)}
        m = np.zeros(len(values))
        for s, p in zip(settings, probabilities, strict=True):
            m[pos[s[name]]] += p
        out.append(m)
    return out


def _rows_to_list(rows: Sequence[HistoryRow]) -> list[dict[str, Any]]:
    return [r.to_dict() for r in rows]


def _rows_from_list(rows: Sequence[Mapping[str, Any]]) -> list[HistoryRow]:
    return [HistoryRow.from_dict(r) for r in rows]


def _check_state(state: Mapping[str, Any], kind: str, settings: list[Setting]) -> None:
    if state.get("kind") != kind:
        raise ValueError(f"state is for a {state.get('kind')!r} curriculum, not {kind!r}")
    if [dict(s) for s in state["settings"]] != settings:
        raise ValueError("state was saved for different settings")


class FixedCurriculum:
    """Always the same setting (one grid-search cell / the oracle's training setting)."""

    uses_feedback = False

    def __init__(self, setting: Mapping[str, float]):
        self.settings = [_check_setting(setting, "setting")]
        self.variables = variables_of(self.settings)
        self.history: list[HistoryRow] = []

    def next_setting(self) -> tuple[int, Setting]:
        p = self.probabilities()
        self.history.append(
            HistoryRow(len(self.history) + 1, 0, math.nan, math.nan, p, tuple(self.marginals()))
        )
        return 0, dict(self.settings[0])

    def feedback(self, index: int, payoff: float) -> None:
        """No-op (a fixed curriculum ignores payoffs)."""

    def probabilities(self) -> np.ndarray:
        return np.ones(1)

    def marginals(self) -> list[np.ndarray]:
        return [np.ones(1) for _ in self.variables]

    def state_dict(self) -> dict[str, Any]:
        return {
            "kind": "fixed",
            "settings": [dict(s) for s in self.settings],
            "history": _rows_to_list(self.history),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        _check_state(state, "fixed", self.settings)
        self.history = _rows_from_list(state["history"])


class JointCurriculum:
    """Uniform over ``settings``, redrawn at every call (joint training, domain randomization)."""

    uses_feedback = False

    def __init__(self, settings: Sequence[Mapping[str, float]], seed: int | None = None):
        self.settings = _check_settings(settings)
        self.variables = variables_of(self.settings)
        self.history: list[HistoryRow] = []
        self._rng = np.random.default_rng(seed)

    def next_setting(self) -> tuple[int, Setting]:
        index = int(self._rng.integers(len(self.settings)))
        p = self.probabilities()
        self.history.append(
            HistoryRow(len(self.history) + 1, index, math.nan, math.nan, p, tuple(self.marginals()))
        )
        return index, dict(self.settings[index])

    def feedback(self, index: int, payoff: float) -> None:
        """No-op (joint sampling ignores payoffs)."""

    def probabilities(self) -> np.ndarray:
        n = len(self.settings)
        return np.full(n, 1.0 / n)

    def marginals(self) -> list[np.ndarray]:
        return marginals_of(self.settings, self.variables, self.probabilities())

    def state_dict(self) -> dict[str, Any]:
        return {
            "kind": "joint",
            "settings": [dict(s) for s in self.settings],
            "history": _rows_to_list(self.history),
            "rng": self._rng.bit_generator.state,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        _check_state(state, "joint", self.settings)
        self.history = _rows_from_list(state["history"])
        self._rng.bit_generator.state = state["rng"]


class BanditCurriculum:
    """Exp3.S curriculum over the product of ``variables``' values.

    * one variable: one :class:`~rgsc.curriculum.exp3s.Exp3S` over its values (``multi`` is
      irrelevant: MultiExp3S with one variable is the same bandit);
    * several variables, ``multi=True`` (the paper, §4.2): one bandit per variable
      (:class:`~rgsc.curriculum.exp3s.MultiExp3S`), the joint distribution their product;
    * several variables, ``multi=False``: one bandit over all ``∏ N_m`` combinations.

    ``importance`` (``"joint"``, the paper's eq. 5, or ``"marginal"``) is passed to
    :class:`~rgsc.curriculum.exp3s.MultiExp3S`; it matters only with ``multi`` and several
    variables.

    :meth:`feedback` takes the *raw* payoff, scales it with a :class:`RewardScaler` (eq. 4)
    and updates the bandit(s). Draw and feedback alternate strictly: the importance weights
    of eq. 3/5 assume the arm was drawn from the current π.
    """

    uses_feedback = True

    def __init__(
        self,
        variables: Mapping[str, Sequence[float]],
        eps: float = DEFAULT_EPS,
        beta: float = DEFAULT_BETA,
        eta: float = DEFAULT_ETA,
        seed: int | None = None,
        multi: bool = True,
        scaler: RewardScaler | None = None,
        importance: str = "joint",
    ):
        self.settings = product_settings(variables)
        self.variables = {name: [float(v) for v in vals] for name, vals in variables.items()}
        self.shape = tuple(len(v) for v in self.variables.values())
        self.multi = bool(multi) and len(self.shape) > 1
        if self.multi:
            self.bandit: Exp3S | MultiExp3S = MultiExp3S(
                self.shape, eps, beta, eta, seed, importance=importance
            )
        else:
            self.bandit = Exp3S(len(self.settings), eps, beta, eta, seed)
        self.scaler = scaler if scaler is not None else RewardScaler()
        self.history: list[HistoryRow] = []
        # (index, arms, π, marginals) of the draw awaiting feedback
        self._pending: tuple[int, Any, np.ndarray, tuple[np.ndarray, ...]] | None = None

    @property
    def t(self) -> int:
        """The current bandit step (1-based)."""
        return self.bandit.t

    def next_setting(self) -> tuple[int, Setting]:
        if self._pending is not None:
            raise RuntimeError(
                f"setting {self._pending[0]} was drawn but got no feedback yet: a bandit "
                "curriculum must alternate next_setting() and feedback()"
            )
        p = self.probabilities()
        marg = tuple(self.marginals())
        arms = self.bandit.sample()
        index = int(np.ravel_multi_index(arms, self.shape)) if self.multi else int(arms)
        self._pending = (index, arms, p, marg)
        return index, dict(self.settings[index])

    def feedback(self, index: int, payoff: float) -> None:
        """Scale the raw ``payoff`` of the last drawn setting (eq. 4) and update (eq. 2 / 6)."""
        if self._pending is None:
            raise RuntimeError("feedback() without a pending next_setting() draw")
        pending_index, arms, p, marg = self._pending
        if int(index) != pending_index:
            raise ValueError(
                f"feedback for setting {index!r}, but the pending draw is {pending_index}"
            )
        step = self.bandit.t
        scaled = self.scaler.scale(payoff)  # validates payoff (finite)
        self.bandit.update(arms, scaled)
        self._pending = None
        self.history.append(HistoryRow(step, pending_index, float(payoff), scaled, p, marg))

    def probabilities(self) -> np.ndarray:
        if self.multi:
            return self.bandit.joint_probabilities().ravel()
        return self.bandit.probabilities()

    def marginals(self) -> list[np.ndarray]:
        if self.multi:
            return self.bandit.probabilities()
        return marginals_of(self.settings, self.variables, self.bandit.probabilities())

    def state_dict(self) -> dict[str, Any]:
        pending = None
        if self._pending is not None:
            index, arms, p, marg = self._pending
            pending = {
                "index": index,
                "arms": list(arms) if self.multi else int(arms),
                "probabilities": p.tolist(),
                "marginals": [m.tolist() for m in marg],
            }
        return {
            "kind": "bandit",
            "settings": [dict(s) for s in self.settings],
            "multi": self.multi,
            "bandit": self.bandit.state_dict(),
            "scaler": self.scaler.state_dict(),
            "history": _rows_to_list(self.history),
            "pending": pending,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        _check_state(state, "bandit", self.settings)
        if bool(state["multi"]) != self.multi:
            raise ValueError(f"state has multi={state['multi']!r}, this curriculum {self.multi}")
        self.bandit.load_state_dict(state["bandit"])
        self.scaler.load_state_dict(state["scaler"])
        self.history = _rows_from_list(state["history"])
        pending = state.get("pending")
        if pending is None:
            self._pending = None
        else:
            arms = tuple(int(a) for a in pending["arms"]) if self.multi else int(pending["arms"])
            self._pending = (
                int(pending["index"]),
                arms,
                np.asarray(pending["probabilities"], dtype=np.float64),
                tuple(np.asarray(m, dtype=np.float64) for m in pending["marginals"]),
            )
