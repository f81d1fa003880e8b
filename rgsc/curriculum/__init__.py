"""Curricula over environment settings: Exp3.S bandits, payoff scaling and the training loop.

* :mod:`~rgsc.curriculum.exp3s` — Exp3.S (eqs. 1-3) and one-bandit-per-variable (eqs. 5-6);
* :mod:`~rgsc.curriculum.scaling` — payoff scaling to [-1, 1] (eq. 4);
* :mod:`~rgsc.curriculum.samplers` — fixed, joint (uniform) and bandit curricula, one interface;
* :mod:`~rgsc.curriculum.algorithm1` — Algorithm 1's bandit step, for rgsc's loop and for
  other learners (:mod:`rgsc.integrations.schedule`);
* :mod:`~rgsc.curriculum.loop` — :func:`train_with_curriculum` for every method
  (``fixed``, ``joint``, ``per``, ``td``, ``rgsc``).
"""

from rgsc.curriculum.exp3s import (
    DEFAULT_BETA,
    DEFAULT_EPS,
    DEFAULT_ETA,
    Exp3S,
    MultiExp3S,
)
from rgsc.curriculum.loop import (
    BANDIT_METHODS,
    METHODS,
    CurriculumResult,
    make_curriculum,
    train_with_curriculum,
)
from rgsc.curriculum.samplers import (
    BanditCurriculum,
    Curriculum,
    FixedCurriculum,
    HistoryRow,
    JointCurriculum,
    marginals_of,
    product_settings,
    variables_of,
)
from rgsc.curriculum.scaling import RewardScaler

__all__ = [
    "BANDIT_METHODS",
    "DEFAULT_BETA",
    "DEFAULT_EPS",
    "DEFAULT_ETA",
    "METHODS",
    "BanditCurriculum",
    "Curriculum",
    "CurriculumResult",
    "Exp3S",
    "FixedCurriculum",
    "HistoryRow",
    "JointCurriculum",
    "MultiExp3S",
    "RewardScaler",
    "make_curriculum",
    "marginals_of",
    "product_settings",
    "train_with_curriculum",
    "variables_of",
]
