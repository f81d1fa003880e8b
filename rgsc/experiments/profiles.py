"""The paper's experiments as data, at three scales (profiles). One readable file.

Every table and figure of the paper is an :class:`Experiment`: which env, which training
settings and methods, which test settings, and how many trials. A :class:`Profile` sets the
sizes: training budget per env, trials per experiment and method, and evaluation episodes.

* ``paper`` — the paper's trials and settings. Train and test values exactly as in its
  tables; trial counts from its captions and from what its success-rate denominators imply
  (Table 3: 0.93 = 13/14 → 14 trials for joint, PER and RGSC; 0.85, 0.77, 0.69, 0.46 are
  elevenths..sixths of 13 → 13 for TD-guided; Table 4: 0.83 = 5/6 → 6 for joint, 0.93 = 13/14
  → 14 for RGSC; Table 6 and 7: sixths → 6). Budgets: long enough to converge (see
  ``docs/decisions.md``: heavy pendulums need 60k+ steps; the learning curves are plotted).
* ``quick`` — minutes per table on 2 cores, every table's shape kept (2 trials per cell).
* ``smoke`` — the whole pipeline in under 3 minutes, for tests (1 trial, tiny budgets).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product
from typing import Any

from rgsc.checks import check_choice
from rgsc.evaluation import N_BALLPUSH_TESTS, N_EPISODES
from rgsc.experiments.spec import RunSpec

PENDULUM_TRAIN = [2.0, 4.0, 6.0, 8.0, 10.0]
PENDULUM_TEST = [float(m) for m in range(1, 11)]
BALL_MASSES = [2.0, 4.0, 6.0, 8.0, 10.0]
CART_MASSES = [1.0, 3.0, 5.0]
POLE_MASSES = [0.1, 0.25, 0.5, 1.0]
#: Table 7's order: (pole, cart) pairs, pole-major, as the paper's row and column headings.
CARTPOLE_SETTINGS = [{"pole_mass": p, "cart_mass": c} for p, c in product(POLE_MASSES, CART_MASSES)]


@dataclass(frozen=True)
class Experiment:
    """One table or figure of the paper."""

    name: str
    title: str
    env_id: str
    kind: str
    """``grid`` (one fixed run per train setting), ``methods`` (a comparison), ``curricula``."""
    train_settings: list[dict[str, float]]
    """Grid: the rows. Methods: the bandit's / joint sampler's settings of interest."""
    test_settings: list[dict[str, float]]
    metric: str
    """``success`` (higher is better) or ``error`` (lower is better)."""
    methods: tuple[str, ...] = ("fixed",)
    grid: str | None = None
    """For ``methods``: the grid experiment whose best row is the oracle."""
    source: str | None = None
    """For ``curricula``: the methods experiment whose RGSC runs are drawn."""
    after: str | None = None
    """For ``curricula``: a figure whose runs come first; this one shows the next ones."""
    eps_beta: float = 0.05
    """Exp3.S ε and β from the paper's Appendix B for this env."""


#: Comparison columns that are a method run with non-default curriculum settings. Eq. 2 as
#: printed has no step size, i.e. η = 1; rgsc's default η is a documented choice
#: (``docs/decisions.md``), so the algorithm as written runs beside it. The paper gives no K
#: either: the K ablation runs RGSC with one initial state per bandit step beside the
#: profile's K, at the same training budget.
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "rgsc_eta1": ("rgsc", {"eta": 1.0}),
    "rgsc_k1": ("rgsc", {"K": 1}),
}


def column_of(spec: RunSpec) -> str:
    """The comparison column a run belongs to: a :data:`VARIANTS` name, else its method."""
    for name, (method, overrides) in VARIANTS.items():
        if spec.method == method and all(
            getattr(spec.curriculum, k) == v for k, v in overrides.items()
        ):
            return name
    return spec.method


def _masses(ms: list[float]) -> list[dict[str, float]]:
    return [{"mass": m} for m in ms]


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in [
        Experiment("table1", "Table 1: gym pendulum, train × test mass (success rate)",
                   "rgsc/Pendulum-v0", "grid", _masses(PENDULUM_TRAIN), _masses(PENDULUM_TEST),
                   "success"),
        Experiment("table2", "Table 2: ball-push, train × test mass (error)",
                   "rgsc/BallPush-v0", "grid", _masses(BALL_MASSES), _masses(BALL_MASSES),
                   "error"),
        Experiment("table6", "Table 6: pymunk pendulum (for Unity's), train × test mass",
                   "rgsc/PymunkPendulum-v0", "grid", _masses(PENDULUM_TRAIN),
                   _masses(PENDULUM_TEST), "success"),
        Experiment("table7", "Table 7: cart-pole, (pole, cart) train × test (success rate)",
                   "rgsc/CartPoleContinuous-v0", "grid", CARTPOLE_SETTINGS, CARTPOLE_SETTINGS,
                   "success", eps_beta=0.2),
        Experiment("table3", "Table 3: pendulum methods (success rate)",
                   "rgsc/Pendulum-v0", "methods", _masses(PENDULUM_TRAIN),
                   _masses(PENDULUM_TEST), "success",
                   methods=("joint", "per", "td", "rgsc", "rgsc_eta1"), grid="table1"),
        Experiment("table4", "Table 4: cart-pole methods (success rate)",
                   "rgsc/CartPoleContinuous-v0", "methods", CARTPOLE_SETTINGS,
                   CARTPOLE_SETTINGS, "success", methods=("joint", "rgsc"), grid="table7",
                   eps_beta=0.2),
        Experiment("table5", "Table 5: ball-push methods (error)",
                   "rgsc/BallPush-v0", "methods", _masses(BALL_MASSES), _masses(BALL_MASSES),
                   "error", methods=("joint", "per", "rgsc"), grid="table2"),
        Experiment("fig1", "Figure 1: two RGSC curricula (pendulum)",
                   "rgsc/Pendulum-v0", "curricula", _masses(PENDULUM_TRAIN),
                   _masses(PENDULUM_TEST), "success", methods=("rgsc",), source="table3"),
        Experiment("fig6", "Figure 6: more RGSC curricula (pendulum)",
                   "rgsc/Pendulum-v0", "curricula", _masses(PENDULUM_TRAIN),
                   _masses(PENDULUM_TEST), "success", methods=("rgsc",), source="table3",
                   after="fig1"),
        Experiment("fig_eta1", "RGSC curricula with η = 1, as eq. 2 is printed (pendulum)",
                   "rgsc/Pendulum-v0", "curricula", _masses(PENDULUM_TRAIN),
                   _masses(PENDULUM_TEST), "success", methods=("rgsc_eta1",),
                   source="table3"),
        # Not in the paper: its K column is Table 3's RGSC (the same runs); last, so that
        # `rgsc run all` trains its new runs after every table and figure of the paper.
        Experiment("ablation_k", "K ablation: RGSC with one initial state per bandit step "
                   "against the profile's K (pendulum)",
                   "rgsc/Pendulum-v0", "methods", _masses(PENDULUM_TRAIN),
                   _masses(PENDULUM_TEST), "success", methods=("rgsc", "rgsc_k1"),
                   grid="table1"),
    ]
}  # fmt: skip


@dataclass(frozen=True)
class Probe:
    """One env's part of a profile's budget study (see :func:`budget_specs`). An env may
    have several: a longer probe of the same settings supersedes a shorter one."""

    env_id: str
    grid: str
    """The grid experiment whose test settings every checkpoint evaluates."""
    settings: tuple[tuple[tuple[str, float], ...], ...]
    """The training settings probed (a light and a heavy one), as sorted (name, value) pairs."""
    budget_episodes: int = 0
    """Training episodes, or 0 where the study counts env steps."""
    budget_steps: int = 0
    """Training env steps, where the study counts steps."""
    every: int = 0
    """Checkpoint spacing, in the budget's unit."""
    seeds: tuple[int, ...] = (0, 1)


@dataclass(frozen=True)
class Profile:
    name: str
    budget_episodes: dict[str, int]
    """Training episodes per env id (pendulum episodes are 300 steps, cart-pole ≤ 500)."""
    trials: dict[str, int | dict[str, int]]
    """Trials per experiment; for ``methods`` experiments, per column (a method or a
    :data:`VARIANTS` name; a column left out has no runs in this profile)."""
    eval_episodes: dict[str, int]
    """Test episodes per test setting, per env id."""
    figure_runs: dict[str, int] = field(default_factory=lambda: {"fig1": 2, "fig6": 4})
    """How many RGSC runs each curriculum figure shows (a figure left out shows none). The
    paper's Figure 1 shows two; Figure 6 ("additional" curricula) shows runs after those, and
    how many is not in the paper's text (its image): ``paper`` shows six."""
    K: int = 3
    """Initial states per bandit step."""
    eval_every: int = 0
    """Checkpoint evaluations every this many episodes (0: final only)."""
    budget_steps: dict[str, int] = field(default_factory=dict)
    """Envs whose budget counts training env steps instead (then ``budget_episodes`` is not
    used for them), e.g. cart-pole, whose untrained episodes last ~10 steps."""
    eval_every_steps: dict[str, int] = field(default_factory=dict)
    """Checkpoint spacing in env steps, for the envs of ``budget_steps``."""
    budget_study: tuple[Probe, ...] = ()
    """The runs the budgets were chosen from (``rgsc run budgets``), env by env."""
    budget_cap: dict[str, int] = field(default_factory=dict)
    """The longest budget this profile affords per env, in that env's unit (episodes, or env
    steps for the envs of ``budget_steps``). Where the study's rule asks for more, the env
    keeps this budget, and the reports say that it did not settle within it."""
    save_weights: bool = False
    """Keep each run's final actor in its record, to re-evaluate without retraining."""
    learner_check_seeds: int = 0
    """Seeds per arm and setting of the learner check (:func:`learner_check_specs`; 0: none)."""


#: The paper's test episodes per test setting (its protocols'; ``smoke`` uses fewer).
_EVAL = {
    "rgsc/Pendulum-v0": N_EPISODES,
    "rgsc/PymunkPendulum-v0": N_EPISODES,
    "rgsc/CartPoleContinuous-v0": N_EPISODES,
    "rgsc/BallPush-v0": N_BALLPUSH_TESTS,
}


def _s(**kw: float) -> tuple[tuple[str, float], ...]:
    return tuple(sorted(kw.items()))


_LIGHT_HEAVY = (_s(mass=2.0), _s(mass=10.0))
_CARTPOLE_PROBES = (_s(pole_mass=0.1, cart_mass=1.0), _s(pole_mass=1.0, cart_mass=5.0))


def _study(episodes: int, every: int, steps: int, every_steps: int) -> tuple[Probe, ...]:
    """Light and heavy settings of every env, two seeds: ``episodes`` (pendulums, ball-push)
    or ``steps`` (cart-pole) each, checkpoints every ``every`` / ``every_steps``."""
    return (
        Probe("rgsc/Pendulum-v0", "table1", _LIGHT_HEAVY, episodes, every=every),
        Probe("rgsc/PymunkPendulum-v0", "table6", _LIGHT_HEAVY, episodes, every=every),
        Probe("rgsc/BallPush-v0", "table2", _LIGHT_HEAVY, episodes, every=every),
        Probe("rgsc/CartPoleContinuous-v0", "table7", _CARTPOLE_PROBES, budget_steps=steps,
              every=every_steps),
    )  # fmt: skip


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        "smoke",
        budget_episodes={k: 4 for k in _EVAL},
        trials={"table1": 1, "table2": 1, "table6": 1, "table7": 1,
                "table3": {"joint": 1, "per": 1, "td": 1, "rgsc": 3, "rgsc_eta1": 1},
                "table4": {"joint": 1, "rgsc": 1}, "table5": {"joint": 1, "per": 1, "rgsc": 1},
                "ablation_k": {"rgsc": 1, "rgsc_k1": 1}},
        eval_episodes={"rgsc/Pendulum-v0": 2, "rgsc/PymunkPendulum-v0": 2,
                       "rgsc/CartPoleContinuous-v0": 2, "rgsc/BallPush-v0": 5},
        figure_runs={"fig1": 2, "fig6": 1, "fig_eta1": 1},
        K=2,
        budget_study=_study(episodes=4, every=2, steps=200, every_steps=100),
        # its actors are kept so that the smoke pipeline runs the notebooks that read them
        # (the learner check, the protocols, the explorer) as paper does
        save_weights=True,
        learner_check_seeds=1,
    ),
    "quick": Profile(
        "quick",
        budget_episodes={"rgsc/Pendulum-v0": 60, "rgsc/PymunkPendulum-v0": 60,
                         "rgsc/CartPoleContinuous-v0": 60, "rgsc/BallPush-v0": 60},
        trials={"table1": 2, "table2": 2, "table6": 2, "table7": 2,
                "table3": {"joint": 2, "per": 2, "td": 2, "rgsc": 2},
                "table4": {"joint": 2, "rgsc": 2}, "table5": {"joint": 2, "per": 2, "rgsc": 2},
                "ablation_k": {"rgsc": 2, "rgsc_k1": 2}},
        eval_episodes=_EVAL,
        # its 2 RGSC runs are Figure 1's; Figure 6 shows other runs, so none here
        figure_runs={"fig1": 2},
        eval_every=20,
    ),
    "paper": Profile(
        "paper",
        # From the budget study (notebook 00, docs/decisions.md, "Budgets"): 1.5 × the latest
        # plateau of a probed setting that learns. Cart-pole counts env steps (below).
        budget_episodes={"rgsc/Pendulum-v0": 300, "rgsc/PymunkPendulum-v0": 750,
                         "rgsc/CartPoleContinuous-v0": 300, "rgsc/BallPush-v0": 300},
        trials={"table1": 8, "table2": 6, "table6": 6, "table7": 6,
                "table3": {"joint": 14, "per": 14, "td": 13, "rgsc": 14, "rgsc_eta1": 14},
                "table4": {"joint": 6, "rgsc": 14}, "table5": {"joint": 6, "per": 6, "rgsc": 6},
                # K = 3: Table 3's 14 RGSC runs (the same records); K = 1: 6 new runs
                "ablation_k": {"rgsc": 14, "rgsc_k1": 6}},
        eval_episodes=_EVAL,
        figure_runs={"fig1": 2, "fig6": 6, "fig_eta1": 4},
        eval_every=50,
        budget_steps={"rgsc/CartPoleContinuous-v0": 320_000},
        eval_every_steps={"rgsc/CartPoleContinuous-v0": 10_000},
        # Cart-pole had not plateaued by the study's 120k steps (the rule gave 140k), so it
        # was probed again to twice that; a longer probe of the same setting and seed
        # supersedes the shorter one once it is finished (rgsc.reporting.budgets). The rule
        # read off the 280k probe gives 320k, so it is probed once more, to twice that: the
        # last probe (docs/decisions.md, "Budgets", says what its answer then decides).
        budget_study=(
            *_study(episodes=800, every=50, steps=120_000, every_steps=10_000),
            Probe("rgsc/CartPoleContinuous-v0", "table7", _CARTPOLE_PROBES,
                  budget_steps=280_000, every=10_000),
            Probe("rgsc/CartPoleContinuous-v0", "table7", _CARTPOLE_PROBES,
                  budget_steps=640_000, every=10_000),
        ),
        # Fixed before the 640k probe ran (docs/decisions.md, "Budgets"): cart-pole's 164
        # table runs at 320k are already ~26 h on 2 workers; no longer budget is affordable.
        budget_cap={"rgsc/CartPoleContinuous-v0": 320_000},
        save_weights=True,
        learner_check_seeds=6,
    ),
}  # fmt: skip


@dataclass(frozen=True)
class LearnerArm:
    """One arm of the learner check: a DDPG implementation and its overrides of the
    profile's agent settings (everything else as in Table 7's runs)."""

    name: str
    title: str
    learner: str = "rgsc"
    agent: tuple[tuple[str, Any], ...] = ()


#: The learner check (``rgsc run learner_check``): does DDPG itself, or rgsc's DDPG, leave a
#: fifth of the cart-pole runs saturated and unlearnt? Its first arm *is* Table 7's runs of
#: the two settings (the same specs, so the same records); the peer and the noise change
#: train anew. Not a table of the paper.
LEARNER_ARMS = (
    LearnerArm("rgsc_ou", "rgsc DDPG, OU noise (Table 7's runs)"),
    LearnerArm("sb3_ou", "Stable-Baselines3 DDPG, OU noise", learner="sb3"),
    LearnerArm("rgsc_gaussian", "rgsc DDPG, Gaussian noise σ = 0.2",
               agent=(("noise", "gaussian"),)),
)  # fmt: skip
#: The settings it trains on: the one whose runs die most (pole 0.1, cart 5) and the one
#: the grid rates best (pole 1, cart 1).
LEARNER_CHECK_SETTINGS = (
    {"pole_mass": 0.1, "cart_mass": 5.0},
    {"pole_mass": 1.0, "cart_mass": 1.0},
)
LEARNER_CHECK_ENV = "rgsc/CartPoleContinuous-v0"


def learner_arm_of(spec: RunSpec) -> str | None:
    """The learner-check arm a run belongs to (None for a run of no arm)."""
    for a in LEARNER_ARMS:
        if spec.learner == a.learner and dict(spec.agent) == dict(a.agent):
            return a.name
    return None


def get_profile(name: str) -> Profile:
    return PROFILES[check_choice("profile", name, PROFILES)]


def get_experiment(name: str) -> Experiment:
    try:
        return EXPERIMENTS[name]
    except KeyError:
        known = ", ".join([*EXPERIMENTS, "all"])
        raise ValueError(f"unknown experiment {name!r} (known: {known})") from None
