"""The declared protocol variants and rules (rgsc.protocols): the printed protocol unchanged,
the feasibility rule, the dead-run rule, the equivalence verdicts and the cross-fitted oracle.
No saved policy is scored here."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc import protocols as pr
from rgsc.controllers import make_controller
from rgsc.controllers.random_starts import N_STARTS, RANDOM_START_OFFSET
from rgsc.evaluation import (
    EVAL_SEED,
    N_EPISODES,
    PENDULUM_EPISODE_STEPS,
    THRESHOLD_DEG,
    WINDOW,
    eval_seeds,
    pendulum_success,
)
from rgsc.rollout import rollout

ENGINES = [pr.GYM, pr.PYMUNK]
CARTPOLE_SETTINGS = [
    {"cart_mass": c, "pole_mass": p} for c in (1.0, 3.0, 5.0) for p in (0.1, 0.25, 0.5, 1.0)
]


def pd_policy(env_id: str):
    """A cheap deterministic policy that balances near upright and fails elsewhere."""
    engine = pr.ENGINE_OF[env_id]

    def policy(obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if engine == "gym":
            th, thd = np.arctan2(obs[:, 1], obs[:, 0]), obs[:, 2]
        else:
            th, thd = obs[:, 0], obs[:, 1]
        return np.clip(-10 * th - 2 * thd, -2, 2).reshape(-1, 1)

    return policy


# ------------------------------------------------------------------------------ registry
def test_printed_is_the_evaluation_protocol():
    p = pr.PROTOCOLS["printed"]
    assert pr.DEFAULT_PROTOCOL == "printed" and pr.protocol() is p
    assert p.steps(pr.GYM) == p.steps(pr.PYMUNK) == PENDULUM_EPISODE_STEPS == 300
    assert (p.window, p.threshold_deg, p.n_episodes) == (WINDOW, THRESHOLD_DEG, N_EPISODES)
    assert (p.starts, p.n_draws, p.metric) == ("shared", 1, "trial")
    assert p.seeds() == eval_seeds(N_EPISODES)


def _aspects(p: pr.Protocol, env_id: str) -> dict[str, object]:
    return {
        "T": p.steps(env_id),
        "starts": (p.starts, p.n_draws, p.seed_offset),
        "metric": p.metric,
        "criterion": (p.window, p.threshold_deg, p.n_episodes),
    }


@pytest.mark.parametrize("env_id", ENGINES)
def test_each_variant_changes_one_thing(env_id):
    base = _aspects(pr.PROTOCOLS["printed"], env_id)
    assert set(pr.PROTOCOLS) == {"printed", "feasible_T", "independent_starts", "per_episode"}
    changed = {
        name: {k for k, v in _aspects(p, env_id).items() if v != base[k]}
        for name, p in pr.PROTOCOLS.items()
    }
    assert changed == {
        "printed": set(),
        "feasible_T": {"T"},
        "independent_starts": {"starts"},
        "per_episode": {"metric"},
    }
    assert pr.PROTOCOLS["feasible_T"].steps(env_id) == pr.FEASIBLE_T[env_id]
    assert pr.PROTOCOLS["independent_starts"].n_draws == pr.N_DRAWS == 200
    assert all(p.reason for p in pr.PROTOCOLS.values())


def test_protocol_validation():
    with pytest.raises(ValueError, match="unknown protocol"):
        pr.protocol("nope")
    with pytest.raises(ValueError, match="shared starts"):
        pr.Protocol("x", "y", n_draws=3)
    with pytest.raises(ValueError, match="window"):
        pr.Protocol("x", "y", episode_steps=50)
    with pytest.raises(ValueError, match="metric"):
        pr.Protocol("x", "y", metric="mean")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="not a pendulum"):
        pr.PROTOCOLS["printed"].steps("rgsc/BallPush-v0")


def test_seeds_are_disjoint_from_every_other_use():
    p = pr.PROTOCOLS["independent_starts"]
    per_trial = [set(p.seeds(k)) for k in (0, 1, 2, 13, pr.MAX_TRIAL_SEED - 1)]
    assert all(len(s) == pr.N_DRAWS * N_EPISODES for s in per_trial)
    for i, a in enumerate(per_trial):  # each trial seed its own starts
        for b in per_trial[i + 1 :]:
            assert not a & b
    ind = set().union(*per_trial)
    printed = set(eval_seeds(50))  # every protocol's own seeds (at most 50 a setting)
    random_ceiling = set(eval_seeds(N_STARTS, offset=RANDOM_START_OFFSET))
    dead = set(eval_seeds(pr.DEAD_N_STATES, offset=pr.DEAD_STATES_OFFSET))
    groups = [ind, printed, random_ceiling, dead]
    for i, a in enumerate(groups):
        assert min(a) >= EVAL_SEED  # training seeds are below EVAL_SEED
        for b in groups[i + 1 :]:
            assert not a & b
    # the highest allowed trial seed stays below the dead-run states
    assert max(p.seeds(pr.MAX_TRIAL_SEED - 1)) < EVAL_SEED + pr.DEAD_STATES_OFFSET
    with pytest.raises(ValueError, match="trial_seed"):
        p.seeds(pr.MAX_TRIAL_SEED)
    with pytest.raises(ValueError, match="per trial"):
        p.seeds()
    assert pr.PROTOCOLS["printed"].seeds(5) == eval_seeds(N_EPISODES)


def test_draw_d_of_trial_k_is_seeded_by_k_and_d():
    p = pr.PROTOCOLS["independent_starts"]
    k, d = 3, 7
    draw = p.seeds(k)[d * N_EPISODES : (d + 1) * N_EPISODES]
    base = EVAL_SEED + pr.INDEPENDENT_OFFSET + (k * pr.N_DRAWS + d) * N_EPISODES
    assert draw == list(range(base, base + N_EPISODES))


def test_pymunk_runs_the_first_draws_on_the_same_seeds():
    p = pr.PROTOCOLS["independent_starts"]
    assert p.on(pr.GYM) is p
    q = p.on(pr.PYMUNK)
    assert q.n_draws == pr.ENGINE_DRAWS[pr.PYMUNK] == 10
    for k in (0, 5):
        assert q.seeds(k) == p.seeds(k)[: q.n_draws * N_EPISODES]


def test_draw_spread():
    mean, lo, hi = pr.draw_spread(np.linspace(0, 1, 201))
    assert mean == pytest.approx(0.5) and lo == pytest.approx(0.025) and hi == pytest.approx(0.975)


# ------------------------------------------------------------------------- scoring
@pytest.mark.parametrize("env_id", ENGINES)
def test_printed_gives_the_evaluation_numbers(env_id):
    policy = pd_policy(env_id)
    masses = [1.0, 4.0, 9.0]
    ref = pendulum_success(policy, masses, pr.ENGINE_OF[env_id])
    got = pr.score("printed", policy, env_id, masses)
    np.testing.assert_array_equal(got.max_deviation_deg[:, 0, :], ref.max_deviation_deg)
    np.testing.assert_array_equal(got.mean_max_deviation_deg[:, 0], ref.mean_max_deviation_deg)
    assert got.score == {m: float(s) for m, s in ref.success.items()}
    assert set(got.score.values()) <= {0.0, 1.0}


@pytest.mark.parametrize("env_id", ENGINES)
def test_long_episodes_extend_the_same_trajectory(env_id):
    """A ``time_limit`` episode runs all its steps, and its first 300 are the printed ones:
    what lets feasibility_table slice one long rollout."""
    policy = pd_policy(env_id)
    seeds = eval_seeds(2)
    short = rollout(policy, env_id, [{"mass": 3.0}] * 2, seeds)
    long = rollout(policy, env_id, [{"mass": 3.0}] * 2, seeds, time_limit=400)
    assert long.obs.shape[1] == 401 and long.lengths.tolist() == [400, 400]
    np.testing.assert_array_equal(long.obs[:, :301], short.obs)
    with pytest.raises(ValueError, match="time_limit"):
        rollout(policy, env_id, [{}], [0], time_limit=0)


def test_read_scores_by_metric():
    dev = np.array([[1.0, 2.0, 40.0, 1.0, 1.0, 1.0], [30.0] * 5 + [1.0]])  # (2 masses, 6 eps)
    _, trial = pr.read_scores(pr.PROTOCOLS["printed"], dev)
    _, episode = pr.read_scores(pr.PROTOCOLS["per_episode"], dev)
    np.testing.assert_allclose(trial, [1.0, 0.0])  # means 7.67 and 25.2
    np.testing.assert_allclose(episode, [5 / 6, 1 / 6])
    two = dataclasses.replace(
        pr.PROTOCOLS["independent_starts"], n_draws=2, n_episodes=3
    )  # draws (1, 2, 40) -> 14.3 and (1, 1, 1) -> 1: both met; (30, 30, 30) and (30, 30, 1)
    mean, sc = pr.read_scores(two, dev)
    np.testing.assert_allclose(mean[1], [30.0, 61 / 3])
    np.testing.assert_allclose(sc, [1.0, 0.0])


def test_independent_starts_score_is_a_fraction_of_draws():
    p = dataclasses.replace(pr.PROTOCOLS["independent_starts"], n_draws=10)
    got = pr.score(p, pd_policy(pr.GYM), pr.GYM, [2.0], trial_seed=4)
    assert got.max_deviation_deg.shape == (1, 10, N_EPISODES)
    expected = float((got.mean_max_deviation_deg[0] < THRESHOLD_DEG).mean())
    assert got.score == {2.0: expected}
    # the first draw's starts are the declared seeds of trial 4, not the printed ones
    assert p.seeds(4)[:N_EPISODES] == eval_seeds(
        N_EPISODES, offset=pr.INDEPENDENT_OFFSET + 4 * 10 * N_EPISODES
    )
    other = pr.score(p, pd_policy(pr.GYM), pr.GYM, [2.0], trial_seed=5)
    assert not np.array_equal(other.max_deviation_deg, got.max_deviation_deg)


# --------------------------------------------------------------------- feasibility rule
def _table(rows: dict[int, list[bool]]) -> dict[int, dict[float, bool]]:
    return {T: {float(m + 1): v for m, v in enumerate(vals)} for T, vals in rows.items()}


def test_shortest_feasible_on_synthetic_tables():
    grid = (300, 400, 500)
    met = _table({300: [True, False], 400: [True, True], 500: [True, True]})
    assert pr.shortest_feasible(met, grid=grid) == 400
    asked: list[int] = []

    def bound(T):  # the bound still excludes a mass at 400
        asked.append(T)
        return T >= 500

    assert pr.shortest_feasible(met, bound, grid=grid) == 500
    assert asked == [400, 500]  # consulted only where the controller passed, shortest first
    assert pr.shortest_feasible(_table({T: [False, True] for T in grid}), grid=grid) is None
    # not monotone in T: still the shortest that passes
    odd = _table({300: [False], 400: [True], 500: [False]})
    assert pr.shortest_feasible(odd, grid=grid) == 400
    with pytest.raises(ValueError, match="no row"):
        pr.shortest_feasible(_table({300: [False]}), grid=grid)


@pytest.mark.parametrize("env_id", ENGINES)
def test_committed_table_gives_the_declared_T(env_id):
    table = pr.load_feasibility()[env_id]
    assert sorted(table) == list(pr.T_GRID)
    assert all(sorted(row) == list(pr.TEST_MASSES) for row in table.values())
    T = pr.FEASIBLE_T[env_id]
    assert pr.feasible_T(env_id) == T
    assert max(table[T].values()) < THRESHOLD_DEG  # every mass met at T ...
    before = pr.T_GRID[pr.T_GRID.index(T) - 1]
    assert max(table[before].values()) >= THRESHOLD_DEG  # ... and not at its predecessor
    assert max(table[300].values()) >= THRESHOLD_DEG  # the printed T is not feasible


@pytest.mark.parametrize("env_id", ENGINES)
def test_heaviest_mass_decides_and_matches_the_table(env_id):
    """The physics itself, at mass 10: met at the declared T, not at its predecessor; and the
    committed table's numbers are what the controller does now."""
    T = pr.FEASIBLE_T[env_id]
    before = pr.T_GRID[pr.T_GRID.index(T) - 1]
    fresh = pr.feasibility_table(env_id, grid=(before, T), test_masses=[10.0])
    assert fresh[T][10.0] < THRESHOLD_DEG <= fresh[before][10.0]
    table = pr.load_feasibility()[env_id]
    for t in (before, T):
        assert fresh[t][10.0] == pytest.approx(table[t][10.0], abs=1e-4)
    if env_id == pr.PYMUNK:  # slow there; the slicing itself is tested above on both engines
        return
    # the sliced long rollout is the direct T-step protocol
    ctl = make_controller(env_id, {"mass": 10.0})
    direct = pr.score(pr.PROTOCOLS["feasible_T"], ctl, env_id, [10.0])
    assert direct.mean_max_deviation_deg[0, 0] == pytest.approx(fresh[T][10.0], abs=1e-9)
    assert direct.score == {10.0: 1.0}


def test_bound_allows_the_gym_T_and_excludes_the_printed_one():
    assert pr.bound_allows(pr.GYM, pr.FEASIBLE_T[pr.GYM])
    assert not pr.bound_allows(pr.GYM, 300, [6.0])  # the printed protocol's excluded mass
    assert pr.bound_allows(pr.PYMUNK, 300)  # no bound for pymunk


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENGINES)
def test_committed_table_is_reproduced(env_id):
    fresh = pr.feasibility_table(env_id)
    table = pr.load_feasibility()[env_id]
    for T, row in fresh.items():
        for m, d in row.items():
            assert d == pytest.approx(table[T][m], abs=1e-4)
    met = {T: {m: d < THRESHOLD_DEG for m, d in row.items()} for T, row in fresh.items()}
    assert pr.shortest_feasible(met) == pr.FEASIBLE_T[env_id]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENGINES)
def test_ceiling_under_feasible_T_is_one_everywhere(env_id):
    assert set(pr.ceiling("feasible_T", env_id).values()) == {1.0}


# ------------------------------------------------------------------------- dead runs
def test_dead_run_rule_on_synthetic_curves():
    alive = [10] * 90 + [500] * 10  # learned late: the tail is long
    dead = [200] * 90 + [12] * 10  # collapsed: the tail is short
    assert pr.tail_median_length(alive) == 500 and pr.tail_median_length(dead) == 12
    assert pr.tail_median_length([7]) == 7  # at least one episode
    assert not pr.dead_run(alive, saturated=1.0)
    assert pr.dead_run(dead, saturated=0.95)
    assert not pr.dead_run(dead, saturated=0.5)  # short but responsive: a weak learner
    assert pr.dead_run([29] * 20, 0.9) and not pr.dead_run([30] * 20, 0.9)
    with pytest.raises(ValueError):
        pr.tail_median_length([])


def test_dead_run_thresholds_hold_on_the_physics():
    """A constant full push never lasts DEAD_MAX_LENGTH steps and is saturated everywhere;
    the reference LQR balances and is saturated on at most a tenth of the fixed states."""
    states = pr.dead_run_states()
    assert states.shape == (pr.DEAD_N_STATES, 4)
    seeds = eval_seeds(1000, offset=pr.DEAD_STATES_OFFSET)
    for sign in (1.0, -1.0):
        push = lambda obs, s=sign: np.full((len(obs), 1), s)  # noqa: E731
        assert pr.saturated_fraction(push, states) == 1.0
        for setting in CARTPOLE_SETTINGS:
            lengths = rollout(push, pr.CARTPOLE, [setting] * len(seeds), seeds).lengths
            assert lengths.max() < pr.DEAD_MAX_LENGTH
            assert pr.dead_run(lengths, pr.saturated_fraction(push, states))
    for setting in CARTPOLE_SETTINGS:
        lqr = make_controller(pr.CARTPOLE, setting)
        assert pr.saturated_fraction(lqr, states) <= 0.1
        assert not pr.dead_run([500] * 10, pr.saturated_fraction(lqr, states))


# ---------------------------------------------------------- comparisons and the oracle
def test_equivalence_verdict_order():
    assert pr.equivalence_verdict((0.01, 0.05), (0.02, 0.04)) == pr.DIFFERENT  # first rule
    assert pr.equivalence_verdict((-0.06, 0.08), (-0.05, 0.07)) == pr.EQUIVALENT
    assert pr.equivalence_verdict((-0.06, 0.2), (-0.05, 0.15)) == pr.INCONCLUSIVE
    assert pr.equivalence_verdict((-0.1, 0.1), (-0.1, 0.05)) == pr.INCONCLUSIVE  # not inside
    assert pr.equivalence_verdict((np.nan, 0.1), (0.0, 0.0)) == pr.INCONCLUSIVE


def test_compare_three_ways():
    rng = np.random.default_rng(1)
    # clearly equivalent: 40 trials each, same mean, small spread
    a, b = 0.8 + 0.05 * rng.standard_normal(40), 0.8 + 0.05 * rng.standard_normal(40)
    eq = pr.compare(a, b)
    assert eq.verdict == pr.EQUIVALENT and -pr.DELTA < eq.ci90[0] <= eq.ci90[1] < pr.DELTA
    # clearly different: one method fails where the other succeeds
    diff = pr.compare(np.full(8, 0.9) + 0.02 * rng.standard_normal(8), np.full(8, 0.3))
    assert diff.verdict == pr.DIFFERENT and diff.ci95[0] > 0 and diff.difference > 0.5
    # inconclusive: few, noisy trials with no clear difference
    inc = pr.compare([0.0, 1.0, 0.5, 0.2], [1.0, 0.0, 0.6, 0.4])
    assert inc.verdict == pr.INCONCLUSIVE
    assert inc.ci95[0] < 0 < inc.ci95[1] and (inc.ci90[0] <= -pr.DELTA or inc.ci90[1] >= pr.DELTA)
    # equal constants (both always succeed) are equivalent; one trial is not enough
    assert pr.compare([1.0] * 5, [1.0] * 6).verdict == pr.EQUIVALENT
    assert pr.compare([1.0], [0.0, 1.0]).verdict == pr.INSUFFICIENT
    # seeded: the same call gives the same interval
    assert pr.compare(a, b, seed=3) == pr.compare(a, b, seed=3)


def test_trial_scores_use_only_settings_the_ceiling_reaches():
    scores = np.array([[1.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(pr.trial_scores(scores, [1, 1, 0, 0]), [1.0, 0.5])
    np.testing.assert_allclose(pr.trial_scores(scores, [1, 1, 0.1, 0.1]), [0.5, 0.25])
    with pytest.raises(ValueError, match="ceiling is 0"):
        pr.trial_scores(scores, [0, 0, 0, 0])
    with pytest.raises(ValueError, match="n_trials"):
        pr.trial_scores(scores, [1, 1, 1])


def test_cross_fitted_oracle_scores_every_seed_once():
    grid = np.array(
        [
            [0.2, 0.3, 0.1, 0.2],
            [0.9, 0.8, 1.0, 0.7],  # the best row on any three seeds
            [0.5, 0.5, 0.5, 0.5],
        ]
    )
    cf = pr.cross_fitted_oracle(grid, seeds=[10, 11, 12, 13], rows=["a", "b", "c"])
    assert cf.seeds == (10, 11, 12, 13) and cf.rows == ("a", "b", "c")
    assert cf.chosen == ((1,), (1,), (1,), (1,))
    np.testing.assert_allclose(cf.scores, grid[1])
    assert cf.mean == pytest.approx(0.85)


def test_cross_fitted_oracle_is_held_out():
    """A seed's own score never picks its row: here the in-sample oracle (row 0, mean 0.625)
    rests on seed 0 alone, and the held-out one does not profit from it."""
    grid = np.array([[1.0, 0.5, 0.5, 0.5], [0.6, 0.6, 0.6, 0.6]])
    cf = pr.cross_fitted_oracle(grid)
    assert cf.chosen[0] == (1,)  # without seed 0, row 1 is better (0.6 > 0.5)
    assert cf.chosen[1:] == ((0,), (0,), (0,))  # with seed 0 in, row 0 looks better
    np.testing.assert_allclose(cf.scores, [0.6, 0.5, 0.5, 0.5])
    assert cf.mean < grid.mean(axis=1).max()
    # on pure noise the held-out oracle is unbiased, the in-sample maximum is not
    rng = np.random.default_rng(0)
    noise = rng.random((400, 12, 8))
    held = np.mean([pr.cross_fitted_oracle(g).mean for g in noise])
    in_sample = np.mean([g.mean(axis=1).max() for g in noise])
    assert abs(held - 0.5) < 0.02 and in_sample > 0.6


def test_cross_fitted_oracle_ties_and_missing_trials():
    tied = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    cf = pr.cross_fitted_oracle(tied)
    assert cf.chosen[2] == (0, 1)  # tied on seeds 0-1: both, averaged
    assert cf.scores[2] == pytest.approx(0.5)
    missing = np.array([[0.9, np.nan, 0.9], [0.1, 0.2, 0.3]])
    cf = pr.cross_fitted_oracle(missing)
    assert cf.chosen[1] == (1,)  # row 0 has no trial with seed 1: the best row that does
    assert cf.chosen[0] == (0,) and cf.chosen[2] == (0,)
    np.testing.assert_allclose(cf.scores, [0.9, 0.2, 0.9])
    assert pr.cross_fitted_oracle(np.array([[np.nan, 1.0]])).chosen == ((), ())
    with pytest.raises(ValueError, match="2 seeds"):
        pr.cross_fitted_oracle(np.ones((3, 1)))


def test_cartpole_episode_ends_from_lengths_and_last_states():
    """Survived: every step; track: the cart's last position beyond the track; else the pole."""
    from rgsc.envs.cartpole import X_THRESHOLD
    from rgsc.evaluation import CARTPOLE_STEPS

    lengths = np.array([CARTPOLE_STEPS, 10, 12])
    obs = np.zeros((3, CARTPOLE_STEPS + 1, 4), dtype=np.float32)
    obs[1, 10, 0] = -(X_THRESHOLD + 0.01)  # the cart left the track
    obs[2, 12, 2] = 0.3  # the pole fell, the cart on the track
    obs[0, CARTPOLE_STEPS, 0] = X_THRESHOLD + 1  # ended by the time limit: survived
    assert pr.cartpole_episode_ends(lengths, obs).tolist() == ["survived", "track", "pole"]
