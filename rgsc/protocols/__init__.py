"""Declared variants of the pendulum test protocol, and the rules that judge runs with them.

The printed protocol (:mod:`rgsc.evaluation`: 300-step episodes from 6 shared starts; per
episode the max |deviation| over the last 100 steps; a trial succeeds when the mean of the 6
maxima is below 15°) cannot be met by any controller at heavy test masses from bottom starts
within 300 steps (:mod:`rgsc.controllers.bound`), so at those masses every method scores 0.
This package declares, before any saved policy is scored with them, the variants that
re-score the saved actors, and the rules that read the results. Everything here is fixed in
code and in ``docs/decisions.md`` ("Protocol variants (declared before scoring)"); the printed
protocol stays the default everywhere. Its names are read from the package
(``from rgsc import protocols as pr; pr.PROTOCOLS``); they live in:

* :mod:`~rgsc.protocols.variants`: :class:`Protocol` and :data:`PROTOCOLS` (``printed``,
  ``feasible_T``, ``independent_starts``, ``per_episode``; each changes one thing of the
  printed protocol), the seeds of independent starts, :func:`score` (one protocol on a
  policy, batched through :func:`rgsc.rollout.rollout`) and :func:`ceiling` (on the
  reference controllers).
* :mod:`~rgsc.protocols.feasible`: the feasibility rule: :data:`T_GRID`,
  :func:`feasibility_table`, :func:`shortest_feasible` and :func:`feasible_T`, whose
  declared result is :data:`FEASIBLE_T` (in :mod:`~rgsc.protocols.variants`, which builds
  ``feasible_T`` from it; the evidence is committed in :data:`FEASIBILITY_CSV`, and
  ``python -m rgsc.protocols`` rewrites it).
* :mod:`~rgsc.protocols.dead_runs`: the dead-run rule for cart-pole (:func:`dead_run`, from
  the training curve and the actor, never from test success).
* :mod:`~rgsc.protocols.comparisons`: the equivalence margin :data:`DELTA` and
  :func:`compare` (different / equivalent / inconclusive), the cross-fitted oracle
  (:func:`cross_fitted_oracle`) and the spread across draws (:func:`draw_spread`).
"""

from rgsc.evaluation import N_EPISODES, WINDOW  # the printed protocol's, read as pr.X too
from rgsc.protocols.comparisons import (
    DELTA,
    DIFFERENT,
    DRAW_SPREAD_LEVEL,
    EQUIVALENT,
    INCONCLUSIVE,
    INSUFFICIENT,
    LEVEL_DIFFERENT,
    LEVEL_EQUIVALENT,
    N_BOOT,
    Comparison,
    CrossFitted,
    compare,
    cross_fitted_oracle,
    draw_spread,
    equivalence_verdict,
    trial_scores,
)
from rgsc.protocols.dead_runs import (
    CARTPOLE,
    DEAD_MAX_LENGTH,
    DEAD_N_STATES,
    DEAD_SATURATED_FRACTION,
    DEAD_SATURATION,
    DEAD_STATES_OFFSET,
    DEAD_TAIL,
    cartpole_episode_ends,
    dead_run,
    dead_run_states,
    saturated_fraction,
    tail_median_length,
)
from rgsc.protocols.feasible import (
    FEASIBILITY_COLUMNS,
    FEASIBILITY_CSV,
    T_GRID,
    bound_allows,
    feasibility_table,
    feasible_T,
    load_feasibility,
    shortest_feasible,
    write_feasibility,
)
from rgsc.protocols.variants import (
    DEFAULT_PROTOCOL,
    ENGINE_DRAWS,
    ENGINE_OF,
    FEASIBLE_T,
    GYM,
    INDEPENDENT_OFFSET,
    MAX_TRIAL_SEED,
    N_DRAWS,
    PROTOCOLS,
    PYMUNK,
    TEST_MASSES,
    Metric,
    Protocol,
    ProtocolEval,
    Starts,
    ceiling,
    protocol,
    read_scores,
    score,
    window_deviations,
)

__all__ = [
    "CARTPOLE",
    "DEAD_MAX_LENGTH",
    "DEAD_N_STATES",
    "DEAD_SATURATED_FRACTION",
    "DEAD_SATURATION",
    "DEAD_STATES_OFFSET",
    "DEAD_TAIL",
    "DEFAULT_PROTOCOL",
    "DELTA",
    "DIFFERENT",
    "DRAW_SPREAD_LEVEL",
    "ENGINE_DRAWS",
    "ENGINE_OF",
    "EQUIVALENT",
    "FEASIBILITY_COLUMNS",
    "FEASIBILITY_CSV",
    "FEASIBLE_T",
    "GYM",
    "INCONCLUSIVE",
    "INDEPENDENT_OFFSET",
    "INSUFFICIENT",
    "LEVEL_DIFFERENT",
    "LEVEL_EQUIVALENT",
    "MAX_TRIAL_SEED",
    "N_BOOT",
    "N_DRAWS",
    "N_EPISODES",
    "PROTOCOLS",
    "PYMUNK",
    "TEST_MASSES",
    "T_GRID",
    "WINDOW",
    "Comparison",
    "CrossFitted",
    "Metric",
    "Protocol",
    "ProtocolEval",
    "Starts",
    "bound_allows",
    "cartpole_episode_ends",
    "ceiling",
    "compare",
    "cross_fitted_oracle",
    "dead_run",
    "dead_run_states",
    "draw_spread",
    "equivalence_verdict",
    "feasibility_table",
    "feasible_T",
    "load_feasibility",
    "protocol",
    "read_scores",
    "saturated_fraction",
    "score",
    "shortest_feasible",
    "tail_median_length",
    "trial_scores",
    "window_deviations",
    "write_feasibility",
]
