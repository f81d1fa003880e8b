"""Ceilings: the reference controllers scored by the paper's protocols, one test setting at a
time, as tidy rows to show beside learned policies; plus the pendulum bound as rows.

A reference controller knows a single physics setting, so :func:`ceiling_rows` builds one
controller per test setting and runs :func:`rgsc.evaluation.evaluate` on that setting alone.
The rows are exactly ``evaluate``'s (keys ``test``, ``metric``, ``value``), in the order of
``test_settings``, so they can be concatenated with a learned policy's rows and tagged as the
"ceiling" (for instance with a ``policy`` column added by the caller).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from rgsc.controllers import check_physics, make_controller
from rgsc.controllers.bound import bound_for_states, eval_start_states
from rgsc.evaluation import N_EPISODES, evaluate


def ceiling_rows(
    env_id: str,
    test_settings: Sequence[Mapping[str, float]],
    n_episodes: int | None = None,
) -> list[dict[str, Any]]:
    """``evaluate``'s rows for the reference controller, each test setting with its own."""
    settings = [dict(s) for s in test_settings]
    for s in settings:
        check_physics(env_id, s)  # fail before running anything
    rows: list[dict[str, Any]] = []
    for s in settings:
        rows += evaluate(env_id, make_controller(env_id, s), [s], n_episodes)
    return rows


def pendulum_bound_rows(
    test_masses: Iterable[float], n_episodes: int = N_EPISODES, **kwargs: Any
) -> list[dict[str, Any]]:
    """The gym pendulum's physical bound as tidy rows, one group per test mass.

    Metrics: ``bound_success`` (the best success rate any controller can reach: 0 or 1),
    ``bound_mean_min_dev_deg`` (lower bound on the protocol's mean max deviation) and
    ``bound_max_steps_to_upright`` (the slowest start state's fewest steps to upright energy).
    """
    states = eval_start_states(n_episodes)
    rows: list[dict[str, Any]] = []
    for m in test_masses:
        b = bound_for_states(states, float(m), **kwargs)
        test = {"mass": float(m)}
        rows += [
            {"test": test, "metric": "bound_success", "value": b.best_success_rate},
            {"test": test, "metric": "bound_mean_min_dev_deg", "value": b.mean_min_deviation_deg},
            {
                "test": test,
                "metric": "bound_max_steps_to_upright",
                "value": float(b.steps_to_upright.max()),
            },
        ]
    return rows
