"""The dead-run rule for cart-pole: a run whose training curve shows no balancing and whose actor
has collapsed to a saturated output (:func:`dead_run`), judged from the training curve and the
actor, never from test success; and how cart-pole test episodes end
(:func:`cartpole_episode_ends`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rgsc.envs.cartpole import X_THRESHOLD
from rgsc.evaluation import CARTPOLE_STEPS, eval_seeds
from rgsc.rollout import Policy

#: A cart-pole run is *dead* when its training curve shows no balancing
#: (:data:`DEAD_MAX_LENGTH`) and its actor has collapsed to a saturated output
#: (:data:`DEAD_SATURATED_FRACTION`), both together (:func:`dead_run`). It is judged from the
#: training curve and the actor, never from test success. Either alone is not enough: a
#: bang-bang actor that balances is saturated, and a weak but responsive actor has short
#: episodes.
DEAD_TAIL = 0.10
"""The training curve is read over its last tenth of episodes (at least one)."""
DEAD_MAX_LENGTH = 30
"""Dead when the median training-episode length over the tail is below 30 steps. A constant
full push (±1) lasts 9-19 steps (median) and at most 25 from the env's starts at any of the
12 (cart, pole) settings (5,000 starts per setting and sign); no force at all lasts 31-39
steps (median). 30 is above every constant-push episode seen: a run below it does no better
than pushing one way."""
DEAD_SATURATION = 0.99
"""An action is saturated when ``|a| > 0.99`` (the action bound is 1)."""
DEAD_SATURATED_FRACTION = 0.90
"""Dead when the actor is saturated on at least 90 % of the fixed states
(:func:`dead_run_states`). The reference LQR is saturated on at most 6 % of them, at any of
the 12 settings."""
DEAD_N_STATES = 256
"""Number of fixed states the actor is judged on."""
DEAD_STATES_OFFSET = 3_000_000
"""The fixed states are the env's starts at seeds ``EVAL_SEED + DEAD_STATES_OFFSET + j``,
``j < DEAD_N_STATES``: used by no protocol and no training run."""
CARTPOLE = "rgsc/CartPoleContinuous-v0"


def dead_run_states(n: int = DEAD_N_STATES) -> np.ndarray:
    """``(n, 4)`` float32 observations: cart-pole's start states at the declared seeds (the
    start distribution does not depend on the masses)."""
    from rgsc.envs.batch import make_batch

    batch = make_batch(CARTPOLE, [{}] * int(n))
    return batch.reset(eval_seeds(int(n), offset=DEAD_STATES_OFFSET))


def saturated_fraction(policy: Policy, states: np.ndarray | None = None) -> float:
    """Fraction of the fixed states on which ``|policy(state)| > DEAD_SATURATION``."""
    s = dead_run_states() if states is None else np.asarray(states, dtype=np.float32)
    a = np.asarray(policy(s), dtype=float).reshape(len(s), -1)
    return float((np.abs(a) > DEAD_SATURATION).any(axis=1).mean())


def tail_median_length(lengths: Sequence[float], tail: float = DEAD_TAIL) -> float:
    """Median of the last ``ceil(tail · n)`` training-episode lengths (at least one)."""
    v = np.asarray(lengths, dtype=float)
    if v.size == 0:
        raise ValueError("no training episodes")
    k = max(1, math.ceil(tail * v.size))
    return float(np.median(v[-k:]))


def cartpole_episode_ends(lengths: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """How cart-pole test episodes ended, from a rollout's ``lengths`` and ``obs``: ``survived``
    (all :data:`~rgsc.evaluation.CARTPOLE_STEPS` steps), ``track`` (the cart left the track)
    or ``pole`` (the pole fell)."""
    lengths = np.asarray(lengths)
    last = np.asarray(obs)[np.arange(len(lengths)), lengths]
    survived = lengths >= CARTPOLE_STEPS
    track = ~survived & (np.abs(last[:, 0]) > X_THRESHOLD)
    return np.where(survived, "survived", np.where(track, "track", "pole"))


def dead_run(lengths: Sequence[float], saturated: float) -> bool:
    """The dead-run rule from the training-episode lengths (in training order) and the actor's
    :func:`saturated_fraction`."""
    return bool(
        tail_median_length(lengths) < DEAD_MAX_LENGTH and saturated >= DEAD_SATURATED_FRACTION
    )
