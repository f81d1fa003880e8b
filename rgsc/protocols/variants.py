"""The declared variants of the pendulum test protocol, and how one is run on a policy.

:class:`Protocol` and :data:`PROTOCOLS`: ``printed`` (today's evaluation, identical numbers),
``feasible_T`` (the printed rule with longer episodes, T from
:func:`rgsc.protocols.feasible.feasible_T`), ``independent_starts`` (each trial's own draws of 6
starts, :data:`N_DRAWS` of them, seeded by trial seed and draw) and ``per_episode`` (the fraction
of a trial's episodes that succeed). Each variant changes one thing of the printed protocol.
:func:`score` runs one on a policy, batched through :func:`rgsc.rollout.rollout`;
:func:`ceiling` runs it on the reference controllers.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Literal, NamedTuple

import numpy as np

from rgsc.evaluation import (
    N_EPISODES,
    PENDULUM_ENVS,
    PENDULUM_EPISODE_STEPS,
    THRESHOLD_DEG,
    WINDOW,
    eval_seeds,
    max_deviation_deg,
    pendulum_angle,
)
from rgsc.rollout import Policy, rollout

GYM, PYMUNK = PENDULUM_ENVS["gym"], PENDULUM_ENVS["pymunk"]
ENGINE_OF = {env_id: engine for engine, env_id in PENDULUM_ENVS.items()}
#: The pendulum test masses every table uses.
TEST_MASSES = tuple(float(m) for m in range(1, 11))

# ------------------------------------------------------------------------ feasible_T
#: The declared feasible T per engine: :func:`rgsc.protocols.feasible.feasible_T` computes it
#: (the rule, from the reference controllers and the swing-up bound, never from learned
#: policies), and a test checks that the rule on the committed table
#: :data:`rgsc.protocols.feasible.FEASIBILITY_CSV` gives these values.
FEASIBLE_T = {GYM: 600, PYMUNK: 800}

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
