"""Declared variants of the pendulum test protocol, and the rules that judge runs with them.

The printed protocol (:mod:`rgsc.evaluation`: 300-step episodes from 6 shared starts; per
episode the max |deviation| over the last 100 steps; a trial succeeds when the mean of the 6
maxima is below 15°) cannot be met by any controller at heavy test masses from bottom starts
within 300 steps (:mod:`rgsc.controllers.bound`), so at those masses every method scores 0.
This module declares, before any saved policy is scored with them, the variants that
re-score the saved actors, and the rules that read the results. Everything here is fixed in
code and in ``docs/decisions.md`` ("Protocol variants (declared before scoring)"); the printed
protocol stays the default everywhere.

* :class:`Protocol` and :data:`PROTOCOLS`: ``printed`` (today's evaluation, identical numbers),
  ``feasible_T`` (the printed rule with longer episodes, T from :func:`feasible_T`),
  ``independent_starts`` (each trial's own draws of 6 starts, :data:`N_DRAWS` of them, seeded
  by trial seed and draw) and
  ``per_episode`` (the fraction of a trial's episodes that succeed). Each variant changes one
  thing of the printed protocol. :func:`score` runs one on a policy, batched through
  :func:`rgsc.rollout.rollout`; :func:`ceiling` runs it on the reference controllers.
* The feasibility rule: :data:`T_GRID`, :func:`feasibility_table`, :func:`shortest_feasible`,
  :func:`feasible_T`, and :data:`FEASIBLE_T`, the declared result (its evidence is committed
  in :data:`FEASIBILITY_CSV`).
* The dead-run rule for cart-pole (:func:`dead_run`, from the training curve and the actor,
  never from test success).
* The equivalence margin :data:`DELTA` and :func:`compare` (different / equivalent /
  inconclusive), and the cross-fitted oracle (:func:`cross_fitted_oracle`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np

from rgsc.envs.cartpole import X_THRESHOLD
from rgsc.evaluation import (
    CARTPOLE_STEPS,
    N_EPISODES,
    PENDULUM_ENVS,
    PENDULUM_EPISODE_STEPS,
    THRESHOLD_DEG,
    WINDOW,
    eval_seeds,
    max_deviation_deg,
    pendulum_angle,
)
from rgsc.paths import DATA
from rgsc.rollout import Policy, rollout

GYM, PYMUNK = PENDULUM_ENVS["gym"], PENDULUM_ENVS["pymunk"]
ENGINE_OF = {env_id: engine for engine, env_id in PENDULUM_ENVS.items()}
#: The pendulum test masses every table uses.
TEST_MASSES = tuple(float(m) for m in range(1, 11))

# ------------------------------------------------------------------------ the feasibility rule
#: Candidate episode lengths for ``feasible_T``, shortest first; 300 is the printed length.
T_GRID = (300, 400, 500, 600, 800, 1000)
#: The declared feasible T per engine: :func:`feasible_T` computes it (the rule, from the
#: reference controllers and the swing-up bound, never from learned policies), and a test
#: checks that the rule on the committed table :data:`FEASIBILITY_CSV` gives these values.
FEASIBLE_T = {GYM: 600, PYMUNK: 800}
#: The committed feasibility table (computing it takes about 1.5 CPU-minutes).
FEASIBILITY_CSV = DATA / "protocols" / "feasibility.csv"
FEASIBILITY_COLUMNS = ["env_id", "T", "mass", "controller_mean_max_dev_deg", "controller_met"]

# ------------------------------------------------------------------------ independent starts
#: Draws of :data:`N_EPISODES` starts per trial and test mass for ``independent_starts``.
N_DRAWS = 200
#: ``independent_starts``: the starts of draw ``d`` for the trial with seed ``k`` are seeded
#: by ``(k, d)``: its episode ``j`` starts from ``reset(seed=EVAL_SEED + INDEPENDENT_OFFSET +
#: (k * N_DRAWS + d) * N_EPISODES + j)`` (:meth:`Protocol.seeds`). So each trial meets its own
#: 6 starts on every draw, and the seeds of one trial seed are disjoint from every other
#: trial seed's, from the printed protocol's (``EVAL_SEED + j``, j < 50), from the
#: random-start ceiling's (``EVAL_SEED + 1_000_000 + j``, j < 600), from the dead-run states
#: (``EVAL_SEED + 3_000_000 + j``) and from training seeds (< ``EVAL_SEED``), for trial seeds
#: below :data:`MAX_TRIAL_SEED`.
INDEPENDENT_OFFSET = 2_000_000
#: Trial seeds ``k`` must be ``0 <= k < MAX_TRIAL_SEED`` under ``independent_starts``: the
#: seeds then stay below ``EVAL_SEED + 3_000_000`` (800 · 200 · 6 = 960,000).
MAX_TRIAL_SEED = 800
#: Draws per engine where fewer than :data:`N_DRAWS` are run: the pymunk pendulum steps about
#: 150 times slower than gym's (measured on the machine that re-scores: 600 episodes of 300 steps
#: take 28 s on pymunk, 0.19 s on gym), so its 30 saved actors under 200 draws would take
#: about 4.6 CPU-hours. Pymunk runs the first 10 of each trial's 200 declared draws (the
#: same seeds, :meth:`Protocol.seeds`); its per-trial score then moves in steps of 0.1.
ENGINE_DRAWS = {PYMUNK: 10}

#: How a table is read under independent starts: draw ``d`` is one replicate of the whole
#: table, in which every trial met its own 6 starts (its draw ``d``). The per-row (train
#: setting) and per-method means are computed on each draw; the report gives their mean over
#: draws and the spread across draws, the central :data:`DRAW_SPREAD_LEVEL` range (2.5th and
#: 97.5th percentiles), beside the interval over trials.
DRAW_SPREAD_LEVEL = 0.95


def draw_spread(values: np.ndarray, level: float = DRAW_SPREAD_LEVEL) -> tuple[float, float, float]:
    """``(mean, low, high)`` of per-draw values ``(n_draws,)``: their mean and the central
    ``level`` range (percentiles) across draws."""
    v = np.asarray(values, dtype=float)
    lo, hi = np.quantile(v, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(v.mean()), float(lo), float(hi)


Starts = Literal["shared", "independent"]
Metric = Literal["trial", "episode"]


@dataclass(frozen=True)
class Protocol:
    """One pendulum test protocol: what is rolled out and how a trial's score is read.

    A trial's *score* on a test mass is in [0, 1]. ``metric="trial"``: per draw of
    ``n_episodes`` starts, 1 when the mean over its episodes of the window maximum is below
    ``threshold_deg``, else 0; averaged over the ``n_draws`` draws (one draw: 0 or 1, the
    printed success). ``metric="episode"``: the fraction of the episodes whose own window
    maximum is below the threshold. A train setting's success rate is the mean of its trials'
    scores, as for the printed protocol.
    """

    name: str
    reason: str
    episode_steps: int | tuple[tuple[str, int], ...] = PENDULUM_EPISODE_STEPS
    """Steps of a test episode T: one for both engines, or ``((env_id, T), ...)``."""
    window: int = WINDOW
    threshold_deg: float = THRESHOLD_DEG
    starts: Starts = "shared"
    """``shared``: the printed protocol's ``eval_seeds(n_episodes)``, the same for every
    trial; ``independent``: per trial seed ``k``, ``n_draws`` draws of its own, seeded by
    ``(k, d)`` (:meth:`seeds`)."""
    n_episodes: int = N_EPISODES
    """Episodes per draw."""
    n_draws: int = 1
    seed_offset: int = 0
    metric: Metric = "trial"
    engine_draws: tuple[tuple[str, int], ...] = ()
    """``((env_id, n), ...)``: engines that run only the first ``n`` of the ``n_draws``
    draws (:meth:`on`; ``n >= n_draws`` runs them all)."""
    draw_block: int = 0
    """Draws a trial seed's seeds are spaced by (0: ``n_draws``); set by :meth:`on`."""

    def __post_init__(self):
        if self.starts not in ("shared", "independent"):
            raise ValueError(f"starts must be 'shared' or 'independent', got {self.starts!r}")
        if self.metric not in ("trial", "episode"):
            raise ValueError(f"metric must be 'trial' or 'episode', got {self.metric!r}")
        if self.starts == "shared" and (self.n_draws != 1 or self.seed_offset != 0):
            raise ValueError("shared starts are the printed ones: one draw, seed offset 0")
        if self.n_draws < 1 or self.n_episodes < 1:
            raise ValueError("n_draws and n_episodes must be >= 1")
        if self.draw_block and self.draw_block < self.n_draws:
            raise ValueError("draw_block must be at least n_draws")
        if any(n < 1 for _, n in self.engine_draws):
            raise ValueError("engine_draws must be >= 1")
        steps = self.episode_steps
        values = [steps] if isinstance(steps, int) else [t for _, t in steps]
        if any(not self.window <= t for t in values):
            raise ValueError(f"every episode length must be >= the window ({self.window})")

    def steps(self, env_id: str) -> int:
        """T for ``env_id``."""
        if env_id not in ENGINE_OF:
            raise ValueError(f"not a pendulum env: {env_id!r} (known: {', '.join(ENGINE_OF)})")
        if isinstance(self.episode_steps, int):
            return self.episode_steps
        return dict(self.episode_steps)[env_id]

    def on(self, env_id: str) -> Protocol:
        """The protocol as run on ``env_id``: its :attr:`engine_draws` applied (the first
        ``n`` draws, on the same seeds as the full protocol's)."""
        n = dict(self.engine_draws).get(env_id)
        if n is None or n >= self.n_draws:
            return self
        return replace(
            self, n_draws=int(n), engine_draws=(), draw_block=self.draw_block or self.n_draws
        )

    @property
    def block(self) -> int:
        """Seeds one trial seed owns: ``draw_block or n_draws`` draws of ``n_episodes``."""
        return (self.draw_block or self.n_draws) * self.n_episodes

    def seeds(self, trial_seed: int | None = None) -> list[int]:
        """Reset seeds, draw-major: draw ``d`` is ``seeds[d * n : (d + 1) * n]``, n = n_episodes.

        Shared starts: the printed ones, whatever ``trial_seed``. Independent starts: the
        trial with seed ``trial_seed`` (required, ``0 <= trial_seed < MAX_TRIAL_SEED``) draws
        from ``EVAL_SEED + seed_offset + (trial_seed * n_draws + d) * n_episodes + j``.
        """
        if self.starts == "shared":
            return eval_seeds(self.n_episodes)
        if trial_seed is None:
            raise ValueError("independent starts are drawn per trial: pass its trial_seed")
        k = int(trial_seed)
        if not 0 <= k < MAX_TRIAL_SEED:
            raise ValueError(f"trial_seed must be in 0..{MAX_TRIAL_SEED - 1}, got {trial_seed!r}")
        n = self.n_draws * self.n_episodes
        return eval_seeds(n, offset=self.seed_offset + k * self.block)


PROTOCOLS: dict[str, Protocol] = {
    p.name: p
    for p in (
        Protocol(
            "printed",
            "the paper's Table 1 caption, literally (rgsc.evaluation): the default everywhere",
        ),
        Protocol(
            "feasible_T",
            "the printed rule with episodes long enough that the reference controller meets "
            "it at every test mass 1-10 on the printed starts (feasible_T), so that a failure "
            "at a heavy mass is the learner's, not the physics'",
            episode_steps=tuple(FEASIBLE_T.items()),
        ),
        Protocol(
            "independent_starts",
            "each trial meets its own 6 starts, drawn N_DRAWS times (draw d of the trial with "
            "seed k seeded by (k, d)), instead of the 6 shared ones: the score is the trial's "
            "success probability over draws, and a table is read as a distribution over draws, "
            "so no table rests on one draw of 3 bottom starts shared by every trial",
            starts="independent",
            n_draws=N_DRAWS,
            seed_offset=INDEPENDENT_OFFSET,
            engine_draws=tuple(ENGINE_DRAWS.items()),
        ),
        Protocol(
            "per_episode",
            "the printed episodes and starts, scored per episode: the fraction of the 6 "
            "episodes whose window maximum is below 15 degrees, so that a trial that holds the "
            "pendulum from the starts physics allows is not scored as one that never does",
            metric="episode",
        ),
    )
}
DEFAULT_PROTOCOL = "printed"


def protocol(name: str = DEFAULT_PROTOCOL) -> Protocol:
    """The declared protocol ``name``; ``ValueError`` naming the known ones."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r} (known: {', '.join(PROTOCOLS)})")
    return PROTOCOLS[name]


class ProtocolEval(NamedTuple):
    protocol: str
    env_id: str
    test_masses: list[float]
    max_deviation_deg: np.ndarray
    """``(n_masses, n_draws, n_episodes)``: each episode's max |deviation| over the window."""
    mean_max_deviation_deg: np.ndarray
    """``(n_masses, n_draws)``: per draw, the mean of those maxima."""
    score: dict[float, float]
    """test mass -> the trial's score in [0, 1] (printed: its success, 0 or 1)."""


def window_deviations(
    policy: Policy,
    env_id: str,
    masses: Sequence[float],
    seeds: Sequence[int],
    steps: int,
    window: int = WINDOW,
) -> np.ndarray:
    """``(n_masses, n_seeds)`` max |deviation| (degrees) over the last ``window`` of ``steps``
    steps, every (mass, seed) pair in one batched rollout, mass-major (as rgsc.evaluation)."""
    engine = ENGINE_OF[env_id]
    physics = [{"mass": float(m)} for m in masses for _ in seeds]
    ro = rollout(policy, env_id, physics, list(seeds) * len(masses), time_limit=steps)
    angles = pendulum_angle(ro.obs[:, 1:], engine)
    return max_deviation_deg(angles, window).reshape(len(masses), len(seeds))


def read_scores(p: Protocol, dev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From window maxima ``(n_masses, n_draws * n_episodes)``: the per-draw means
    ``(n_masses, n_draws)`` and the scores ``(n_masses,)`` under ``p``'s metric."""
    dev = np.asarray(dev)  # float32 from a rollout, kept so printed matches rgsc.evaluation
    dev = dev.reshape(len(dev), p.n_draws, p.n_episodes)
    mean = dev.mean(axis=2)
    if p.metric == "trial":
        score = (mean < p.threshold_deg).mean(axis=1)
    else:
        score = (dev < p.threshold_deg).mean(axis=(1, 2))
    return mean, score


def score(
    p: Protocol | str,
    policy: Policy,
    env_id: str,
    test_masses: Iterable[float] = TEST_MASSES,
    trial_seed: int | None = None,
) -> ProtocolEval:
    """Protocol ``p`` for one trained policy (one trial, whose seed is ``trial_seed``: needed
    by independent starts) on ``env_id``'s test masses.

    ``printed`` gives exactly :func:`rgsc.evaluation.pendulum_success`'s maxima and success
    (tested): same seeds, same batch, same code.
    """
    p = (protocol(p) if isinstance(p, str) else p).on(env_id)
    masses = [float(m) for m in test_masses]
    dev = window_deviations(policy, env_id, masses, p.seeds(trial_seed), p.steps(env_id), p.window)
    mean, sc = read_scores(p, dev)
    shaped = dev.reshape(len(masses), p.n_draws, p.n_episodes)
    scores = {m: float(s) for m, s in zip(masses, sc, strict=True)}
    return ProtocolEval(p.name, env_id, masses, shaped, mean, scores)


def ceiling(
    p: Protocol | str,
    env_id: str,
    test_masses: Iterable[float] = TEST_MASSES,
    trial_seeds: Iterable[int] = (0,),
) -> dict[float, float]:
    """The reference controller's score under ``p``, one controller per test mass. Under
    independent starts it is the mean over ``trial_seeds`` (each seed's own draws); shared
    starts ignore them."""
    from rgsc.controllers import make_controller

    p = protocol(p) if isinstance(p, str) else p
    seeds = [None] if p.starts == "shared" else [int(k) for k in trial_seeds]
    out: dict[float, float] = {}
    for m in test_masses:
        ctl = make_controller(env_id, {"mass": float(m)})
        vals = [score(p, ctl, env_id, [m], trial_seed=k).score[float(m)] for k in seeds]
        out[float(m)] = float(np.mean(vals))
    return out


# ----------------------------------------------------------------------------- feasibility
def shortest_feasible(
    met: Mapping[int, Mapping[float, bool]],
    bound_allows: Callable[[int], bool] | None = None,
    grid: Sequence[int] = T_GRID,
) -> int | None:
    """The rule, on a feasibility table: the shortest T of ``grid`` at which the controller
    met the criterion at every mass (``met[T][mass]``) and, where a bound exists,
    ``bound_allows(T)`` (no test mass excluded). None when no T of the grid qualifies.

    ``bound_allows`` is consulted only at T the controller passes, shortest first (it is the
    expensive part; a controller that meets the criterion already shows that no bound can
    exclude the mass, so it is a consistency check).
    """
    for T in sorted(grid):
        row = met.get(T)
        if row is None:
            raise ValueError(f"feasibility table has no row for T = {T}")
        if row and all(row.values()) and (bound_allows is None or bound_allows(T)):
            return int(T)
    return None


def feasibility_table(
    env_id: str, grid: Sequence[int] = T_GRID, test_masses: Iterable[float] = TEST_MASSES
) -> dict[int, dict[float, float]]:
    """``T -> mass -> mean over the printed starts of the controller's window maximum``.

    One rollout per mass, of ``max(grid)`` steps: the controller is memoryless and the
    physics deterministic, so the first T steps of it are the T-step episode (tested).
    """
    from rgsc.controllers import make_controller

    p = PROTOCOLS[DEFAULT_PROTOCOL]
    seeds = p.seeds()
    engine = ENGINE_OF[env_id]
    longest = max(grid)
    out: dict[int, dict[float, float]] = {int(T): {} for T in grid}
    for m in test_masses:
        ctl = make_controller(env_id, {"mass": float(m)})
        ro = rollout(ctl, env_id, [{"mass": float(m)}] * len(seeds), seeds, time_limit=longest)
        angles = pendulum_angle(ro.obs[:, 1:], engine)
        for T in grid:
            dev = max_deviation_deg(angles[:, : int(T)], p.window)
            out[int(T)][float(m)] = float(dev.mean())
    return out


def bound_allows(
    env_id: str, T: int, test_masses: Iterable[float] = TEST_MASSES, *, window: int = WINDOW
) -> bool:
    """Whether the swing-up bound leaves every test mass achievable with T-step episodes.

    gym: first the cheap sufficient check (greedy pumping reaches upright energy from every
    printed start by the window's first step), else :func:`rgsc.controllers.bound.
    bound_for_states` on the masses it leaves. pymunk has no bound: True (there the
    controller's success is itself the proof of feasibility).
    """
    if env_id == PYMUNK:
        return True
    from rgsc.controllers.bound import bound_for_states, eval_start_states
    from rgsc.controllers.swing_up import steps_to_energy

    first = int(T) - int(window) + 1
    states = eval_start_states(N_EPISODES)
    for m in test_masses:
        greedy = steps_to_energy(states, float(m), max_steps=first, refine=False)
        if np.all((greedy >= 0) & (greedy <= first)):
            continue
        b = bound_for_states(states, float(m), window=window, episode_steps=int(T), max_steps=first)
        if not b.achievable:
            return False
    return True


def load_feasibility(path: Path = FEASIBILITY_CSV) -> dict[str, dict[int, dict[float, float]]]:
    """The committed table: ``env_id -> T -> mass -> controller mean window max (deg)``."""
    import pandas as pd

    frame = pd.read_csv(path)
    out: dict[str, dict[int, dict[float, float]]] = {}
    for r in frame.itertuples(index=False):
        out.setdefault(r.env_id, {}).setdefault(int(r.T), {})[float(r.mass)] = float(
            r.controller_mean_max_dev_deg
        )
    return out


def write_feasibility(path: Path = FEASIBILITY_CSV) -> None:
    """Recompute the table for both engines and write it (``python -m rgsc.protocols``)."""
    import pandas as pd

    rows = []
    for env_id in (GYM, PYMUNK):
        for T, by_mass in feasibility_table(env_id).items():
            for m, d in by_mass.items():
                rows.append([env_id, T, m, round(d, 6), bool(d < THRESHOLD_DEG)])
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows, columns=FEASIBILITY_COLUMNS).to_csv(path, index=False)


def feasible_T(env_id: str, *, recompute: bool = False) -> int | None:
    """The feasibility rule for ``env_id`` (the shortest T of :data:`T_GRID` at which the
    reference controller meets the printed criterion on every test mass 1-10 from the
    printed starts, and the swing-up bound excludes no mass).

    The controller's table is read from :data:`FEASIBILITY_CSV` unless ``recompute`` (or the
    file is missing); the bound is checked at the chosen T only (cheap, under a second).
    """
    if env_id not in ENGINE_OF:
        raise ValueError(f"not a pendulum env: {env_id!r} (known: {', '.join(ENGINE_OF)})")
    table = None
    if not recompute and FEASIBILITY_CSV.is_file():
        table = load_feasibility().get(env_id)
    if table is None:
        table = feasibility_table(env_id)
    met = {T: {m: d < THRESHOLD_DEG for m, d in row.items()} for T, row in table.items()}
    return shortest_feasible(met, lambda T: bound_allows(env_id, T))


# ------------------------------------------------------------------------- dead cart-pole runs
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


# --------------------------------------------------------------- method comparisons, oracle
#: The equivalence margin for method comparisons, in success rate (the score averaged over
#: the test settings where the protocol's ceiling is above 0, then over trials). 0.10 is one
#: test setting in ten for every trial: the smallest difference the paper's pendulum tables
#: resolve per trial, and below the 1-2 test masses by which one converged policy's set of
#: successes moves between checkpoints (``shared/findings/pendulum-physics.md``), i.e. within
#: the noise of a single training run rather than a property of the method.
DELTA = 0.10
#: Two-sided level of the "different" interval and of the "equivalent" interval (two one-sided
#: 95 % tests, so a 90 % two-sided interval). Bootstraps as the claims': 2,000 resamples of the
#: trials within each group, seeded.
LEVEL_DIFFERENT = 0.95
LEVEL_EQUIVALENT = 0.90
N_BOOT = 2000
DIFFERENT, EQUIVALENT, INCONCLUSIVE, INSUFFICIENT = (
    "different",
    "equivalent",
    "inconclusive",
    "insufficient data",
)


class Comparison(NamedTuple):
    difference: float
    """mean(a) − mean(b)."""
    ci95: tuple[float, float]
    ci90: tuple[float, float]
    verdict: str
    n_a: int
    n_b: int


def equivalence_verdict(
    ci95: tuple[float, float], ci90: tuple[float, float], delta: float = DELTA
) -> str:
    """Different if the 95 % interval excludes 0; else equivalent if the 90 % interval lies
    inside ±``delta``; else inconclusive (checked in that order)."""
    lo95, hi95 = ci95
    lo90, hi90 = ci90
    if not all(np.isfinite(v) for v in (lo95, hi95, lo90, hi90)):
        return INCONCLUSIVE
    if lo95 > 0 or hi95 < 0:
        return DIFFERENT
    if -delta < lo90 and hi90 < delta:
        return EQUIVALENT
    return INCONCLUSIVE


def trial_scores(scores: np.ndarray, ceiling_scores: Sequence[float]) -> np.ndarray:
    """Each trial's score averaged over the test settings where the ceiling is above 0:
    ``scores`` ``(n_trials, n_tests)``, ``ceiling_scores`` ``(n_tests,)``."""
    s = np.asarray(scores, dtype=float)
    keep = np.asarray(ceiling_scores, dtype=float) > 0
    if s.ndim != 2 or s.shape[1] != keep.size:
        raise ValueError(f"scores must be (n_trials, {keep.size}), got shape {s.shape}")
    if not keep.any():
        raise ValueError("the ceiling is 0 on every test setting: nothing to compare")
    return s[:, keep].mean(axis=1)


def _interval(samples: np.ndarray, level: float) -> tuple[float, float]:
    lo, hi = np.quantile(samples, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def compare(
    a: Sequence[float],
    b: Sequence[float],
    *,
    delta: float = DELTA,
    n_boot: int = N_BOOT,
    seed: int = 0,
) -> Comparison:
    """Method ``a`` against method ``b`` from their trials' scores (:func:`trial_scores`):
    bootstrap (trials resampled within each group) of mean(a) − mean(b), and the verdict of
    :func:`equivalence_verdict`. Fewer than 2 trials in either group: insufficient data."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:
        nan = (float("nan"), float("nan"))
        diff = float(x.mean() - y.mean()) if x.size and y.size else float("nan")
        return Comparison(diff, nan, nan, INSUFFICIENT, int(x.size), int(y.size))
    rng = np.random.default_rng(seed)
    bx = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    by = y[rng.integers(0, y.size, size=(n_boot, y.size))].mean(axis=1)
    d = bx - by
    ci95, ci90 = _interval(d, LEVEL_DIFFERENT), _interval(d, LEVEL_EQUIVALENT)
    verdict = equivalence_verdict(ci95, ci90, delta)
    return Comparison(float(x.mean() - y.mean()), ci95, ci90, verdict, int(x.size), int(y.size))


@dataclass(frozen=True)
class CrossFitted:
    """The held-out oracle: per seed, the row chosen without it and that row's score on it."""

    seeds: tuple[int, ...]
    scores: np.ndarray
    """``(n_seeds,)`` held-out scores, one per seed (NaN where no row could be scored)."""
    chosen: tuple[tuple[int, ...], ...]
    """Per seed, the rows chosen (several when tied; their held-out scores are averaged)."""
    rows: tuple[str, ...] = field(default=())

    @property
    def mean(self) -> float:
        return float(np.nanmean(self.scores))


def cross_fitted_oracle(
    scores: np.ndarray, seeds: Sequence[int] | None = None, rows: Sequence[str] = ()
) -> CrossFitted:
    """Leave-one-seed-out oracle over a grid ``scores`` ``(n_rows, n_seeds)`` (each trial's
    :func:`trial_scores`; NaN: no such trial).

    For each seed ``s`` the oracle row is the one with the highest mean score over the other
    seeds, among the rows that have a trial with seed ``s``; that row's trial ``s`` is scored.
    So every seed is scored exactly once, never by a choice it took part in. Rows tied for
    the highest mean (to 1e-12) are all chosen and their trial-``s`` scores averaged, so the
    grid's order never decides.
    """
    s = np.asarray(scores, dtype=float)
    if s.ndim != 2:
        raise ValueError(f"scores must be (n_rows, n_seeds), got shape {s.shape}")
    n_rows, n_seeds = s.shape
    if n_seeds < 2:
        raise ValueError("a cross-fitted oracle needs at least 2 seeds")
    seed_ids = tuple(range(n_seeds)) if seeds is None else tuple(int(v) for v in seeds)
    if len(seed_ids) != n_seeds:
        raise ValueError(f"got {len(seed_ids)} seeds for {n_seeds} columns")
    held = np.full(n_seeds, np.nan)
    chosen: list[tuple[int, ...]] = []
    have = np.isfinite(s)
    for j in range(n_seeds):
        others = np.delete(s, j, axis=1)
        counts = np.isfinite(others).sum(axis=1)
        sel = np.where(counts > 0, np.nansum(others, axis=1) / np.maximum(counts, 1), np.nan)
        ok = have[:, j] & np.isfinite(sel)
        if not ok.any():
            chosen.append(())
            continue
        best = sel[ok].max()
        tied = np.flatnonzero(ok & (sel >= best - 1e-12))
        chosen.append(tuple(int(r) for r in tied))
        held[j] = s[tied, j].mean()
    return CrossFitted(seed_ids, held, tuple(chosen), tuple(rows))


if __name__ == "__main__":  # pragma: no cover
    write_feasibility()
    for env in (GYM, PYMUNK):
        print(env, feasible_T(env))
