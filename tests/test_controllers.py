"""Reference controllers and the pendulum bound (rgsc.controllers)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc.controllers import CONTROLLED_ENVS, make_controller
from rgsc.controllers.ball_push import BallPushController
from rgsc.controllers.bound import bound_for_states, eval_start_states
from rgsc.controllers.ceiling import ceiling_rows, pendulum_bound_rows
from rgsc.controllers.energy import (
    _ALPHA_GRID,
    _EMIN_GRID,
    A_GRAV,
    _e_shadow,
    mechanical_energy,
    min_angle_for_energy,
    shadow_energy,
    upright_energy,
)
from rgsc.controllers.pendulum import PendulumController
from rgsc.controllers.swing_up import _simulate, max_energy, steps_to_energy
from rgsc.envs.batch import make_batch
from rgsc.envs.pendulum import pendulum_step
from rgsc.evaluation import (
    ballpush_error,
    cartpole_success,
    eval_seeds,
    evaluate,
    pendulum_success,
)
from tests.pendulum_search import brute_force_steps

PEND = "rgsc/Pendulum-v0"
PYM = "rgsc/PymunkPendulum-v0"
CART = "rgsc/CartPoleContinuous-v0"
BALL = "rgsc/BallPush-v0"


@pytest.fixture(scope="module")
def starts() -> np.ndarray:
    return eval_start_states(6)


@pytest.fixture(scope="module")
def bounds(starts) -> dict:
    return {m: bound_for_states(starts, m) for m in (1.0, 5.0, 6.0, 8.0)}


# --------------------------------------------------------------------------- interface
@pytest.mark.parametrize(
    ("env_id", "physics", "obs_dim", "act_dim", "high"),
    [
        (PEND, {"mass": 3.0}, 3, 1, 2.0),
        (PYM, {"mass": 3.0}, 2, 1, 2.0),
        (CART, {"cart_mass": 3.0, "pole_mass": 0.5}, 4, 1, 1.0),
        (BALL, {"mass": 5.0}, 6, 2, 1.0),
    ],
)
def test_controller_is_a_batched_policy(env_id, physics, obs_dim, act_dim, high):
    ctrl = make_controller(env_id, physics)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, size=(7, obs_dim)).astype(np.float32)
    if env_id == PEND:  # (cos, sin, θ̇) on the unit circle
        th = rng.uniform(-np.pi, np.pi, 7)
        obs[:, 0], obs[:, 1] = np.cos(th), np.sin(th)
    act = ctrl(obs)
    assert act.shape == (7, act_dim)
    assert act.dtype == np.float32
    assert np.all(np.abs(act) <= high + 1e-6)
    # Each row depends on its own observation only.
    np.testing.assert_allclose(ctrl(obs[2:3]), act[2:3], rtol=1e-6, atol=1e-6)


def test_make_controller_fills_defaults():
    assert isinstance(make_controller(BALL, None), BallPushController)
    assert make_controller(BALL, {}).mass == CONTROLLED_ENVS[BALL]["mass"]
    c = make_controller(CART, {"pole_mass": 0.5})
    assert (c.cart_mass, c.pole_mass) == (1.0, 0.5)


@pytest.mark.parametrize(
    ("env_id", "physics", "named"),
    [
        ("rgsc/Nope-v0", {}, "rgsc/Nope-v0"),
        ("CartPole-v1", {}, "CartPole-v1"),
        (PEND, {"mass": -1.0}, "-1.0"),
        (PEND, {"mass": float("nan")}, "nan"),
        (PEND, {"mass": "heavy"}, "heavy"),
        (PYM, {"mass": True}, "True"),
        (PEND, {"length": 2.0}, "length"),
        (CART, {"cart_mass": 1.0, "pole_mass": 0.0}, "0.0"),
        (CART, {"mass": 1.0}, "'mass'"),
        (BALL, {"mass": math.inf}, "inf"),
        (BALL, {"friction": 0.1}, "friction"),
    ],
)
def test_bad_env_or_physics_raise_naming_the_value(env_id, physics, named):
    with pytest.raises(ValueError, match=named.replace(".", r"\.").replace("(", r"\(")):
        make_controller(env_id, physics)
    with pytest.raises(ValueError, match=named.replace(".", r"\.").replace("(", r"\(")):
        ceiling_rows(env_id, [physics])


def test_bad_engine_and_bound_arguments_raise():
    with pytest.raises(ValueError, match="unity"):
        PendulumController(1.0, "unity")
    with pytest.raises(ValueError, match="-2"):
        steps_to_energy((3.0, 0.0), -2)
    with pytest.raises(ValueError, match="start states"):
        steps_to_energy([[1.0, 2.0, 3.0]], 1.0)
    with pytest.raises(ValueError, match="window"):
        bound_for_states([(3.0, 0.0)], 1.0, window=0)


# --------------------------------------------------------------------------- solving the envs
@pytest.mark.parametrize("env_id", [PEND, PYM])
def test_pendulum_controller_solves_mass_1(env_id):
    engine = "gym" if env_id == PEND else "pymunk"
    res = pendulum_success(make_controller(env_id, {"mass": 1.0}), [1.0], engine)
    assert res.success[1.0]
    assert res.max_deviation_deg.max() < 1.0


def test_cartpole_lqr_survives_every_episode():
    settings = [{"cart_mass": 1.0, "pole_mass": 0.1}, {"cart_mass": 5.0, "pole_mass": 1.0}]
    for s in settings:
        res = cartpole_success(make_controller(CART, s), [s])
        assert res.success == [True]
        assert res.lengths.min() == 500


def test_ball_push_controller_parks_the_ball():
    res = ballpush_error(make_controller(BALL, {"mass": 2.0}), [2.0], n_tests=20)
    assert res.error[2.0] < 0.05  # the ball's radius is 0.5; doing nothing scores ~4
    res = ballpush_error(make_controller(BALL, {"mass": 10.0}), [10.0], n_tests=10)
    assert res.error[10.0] < 0.1


def test_ceiling_rows_match_evaluate():
    settings = [{"cart_mass": 1.0, "pole_mass": 0.1}, {"cart_mass": 3.0, "pole_mass": 0.25}]
    rows = ceiling_rows(CART, settings, n_episodes=2)
    assert [r["test"] for r in rows[::3]] == settings
    assert all(set(r) == {"test", "metric", "value"} for r in rows)
    one = evaluate(CART, make_controller(CART, settings[1]), [settings[1]], 2)
    assert rows[3:] == one
    assert [r["value"] for r in rows if r["metric"] == "success"] == [1.0, 1.0]


def test_pendulum_bound_rows():
    rows = pendulum_bound_rows([1.0])
    by = {r["metric"]: r["value"] for r in rows}
    assert by == {
        "bound_success": 1.0,
        "bound_mean_min_dev_deg": 0.0,
        "bound_max_steps_to_upright": 39.0,
    }


# --------------------------------------------------------------------------- energies
def test_the_bound_simulates_the_env_step_bit_for_bit():
    rng = np.random.default_rng(1)
    th0, thd0 = rng.uniform(-4, 4, 200), rng.uniform(-8, 8, 200)
    m = rng.uniform(0.5, 10, 200)
    U = rng.uniform(-2, 2, (200, 30))
    TH, THD = _simulate(th0, thd0, m, U)
    th, thd = th0, thd0
    for t in range(U.shape[1]):
        th, thd, _ = pendulum_step(th, thd, U[:, t], m)
        assert np.array_equal(TH[:, t + 1], th) and np.array_equal(THD[:, t + 1], thd)


def test_energies():
    m = 4.0
    assert upright_energy(m) == pytest.approx(20.0)  # m g l / 2
    assert mechanical_energy(0.0, 0.0, m) == pytest.approx(20.0)
    assert shadow_energy(0.0, 0.0, m) == pytest.approx(20.0)
    assert mechanical_energy(math.pi, 2.0, m) == pytest.approx(m / 3 * 2.0 - 20.0)
    # The shadow energy is what gym's integrator conserves; the mechanical one is not.
    th, thd = np.array([0.01]), np.array([0.0])
    e_sh, e_me = [], []
    for _ in range(300):
        th, thd, _ = pendulum_step(th, thd, np.float32(0.0), 1.0)
        e_sh.append(_e_shadow(th, thd)[0])
        e_me.append(0.5 * thd[0] ** 2 + A_GRAV * np.cos(th[0]))
    assert np.ptp(e_sh) < 0.03
    assert np.ptp(e_me) > 3.0


def test_min_angle_for_energy_inverts_the_least_energy_at_an_angle():
    assert np.all(np.diff(_EMIN_GRID) < 0)
    assert min_angle_for_energy(A_GRAV) == 0.0
    assert min_angle_for_energy(-100.0) == pytest.approx(math.pi)
    alpha = np.array([0.2, 0.7, 1.5, 2.5])
    e = np.interp(alpha, _ALPHA_GRID, _EMIN_GRID)
    np.testing.assert_allclose(min_angle_for_energy(e), alpha, atol=1e-4)
    # No state at that angle has less shadow energy (scan θ̇).
    for a in alpha:
        thd = np.linspace(-8, 8, 4001)
        assert _e_shadow(a, thd).min() >= np.interp(a, _ALPHA_GRID, _EMIN_GRID) - 1e-9


# --------------------------------------------------------------------------- the bound
@pytest.mark.parametrize(
    ("episode", "mass"),
    [(1, 1.0), (1, 4.0), (1, 10.0), (2, 1.0), (2, 10.0), (4, 1.0), (4, 2.0)],
)
def test_bound_matches_exhaustive_search(starts, episode, mass):
    """Every one of the 2^T bang-bang sequences: none reaches upright energy sooner."""
    bound = int(steps_to_energy(starts[episode], mass)[0])
    assert 0 <= bound <= 17
    assert brute_force_steps(starts[episode], mass, bound) == bound
    if bound <= 9:  # intermediate torques do not help either
        five = (-2.0, -1.0, 0.0, 1.0, 2.0)
        assert brute_force_steps(starts[episode], mass, bound, torques=five) == bound


@pytest.mark.parametrize(("episode", "expected"), [(0, 33), (3, 39), (5, 38)])
def test_bound_matches_switch_limited_search_on_long_swing_ups(starts, episode, expected):
    """Mass 1 from near the bottom: all ±2 sequences with up to 3 switches (~20 000)."""
    bound = int(steps_to_energy(starts[episode], 1.0)[0])
    assert bound == expected
    assert brute_force_steps(starts[episode], 1.0, bound + 3, max_switches=3) == bound
    # The textbook rule u = 2 sign(θ̇) alone is slower here: the refinement matters.
    assert steps_to_energy(starts[episode], 1.0, refine=False)[0] >= bound


def test_bound_on_random_short_problems_matches_exhaustive():
    rng = np.random.default_rng(3)
    for _ in range(12):
        state = (rng.uniform(-np.pi, np.pi), rng.uniform(-1, 1))
        mass = float(rng.choice([1.0, 3.0, 10.0]))
        T = int(rng.integers(6, 14))
        e_best = max_energy(state, mass, T)[0]
        # Exhaustive maximum of the shadow energy over steps <= T.
        th, thd = np.array([state[0]]), np.array([state[1]])
        best = _e_shadow(th, thd).max()
        for _ in range(T):
            th, thd = np.repeat(th, 2), np.repeat(thd, 2)
            u = np.tile(np.array([-2.0, 2.0], dtype=np.float32), len(th) // 2)
            th, thd, _ = pendulum_step(th, thd, u, mass)
            best = max(best, _e_shadow(th, thd).max())
        e_best /= mass / 3
        assert e_best >= best - 1e-9
        if best < A_GRAV:  # below upright energy (what the bound uses): the same optimum
            assert e_best == pytest.approx(best, abs=1e-9)


def test_bound_says_heavy_pendulums_cannot_succeed(bounds):
    for mass, achievable in ((1.0, True), (5.0, True), (6.0, False), (8.0, False)):
        b = bounds[mass]
        assert b.achievable is achievable
        assert b.best_success_rate == float(achievable)
        late = (b.steps_to_upright > 201) | (b.steps_to_upright < 0)
        assert np.all(b.min_window_deviation_deg[~late] == 0)
        assert np.all(b.min_window_deviation_deg[late] > 15)
    assert np.all(bounds[8.0].steps_to_upright[[0, 3, 5]] > 290)


def _controller_steps(mass: float, level: float, steps: int = 300) -> np.ndarray:
    """First step at which the controller's pendulum has shadow energy >= level (-1: never)."""
    ctrl = make_controller(PEND, {"mass": mass})
    batch = make_batch(PEND, [{"mass": mass}] * 6)
    obs = batch.reset(eval_seeds(6))
    first = np.full(6, -1)
    for t in range(steps):
        obs, *_ = batch.step(ctrl(obs))
        s = batch.state
        first = np.where((first < 0) & (_e_shadow(s[:, 0], s[:, 1]) >= level), t + 1, first)
    return first


@pytest.mark.parametrize("mass", [1.0, 3.0, 5.0, 6.0])
def test_controller_never_beats_the_bound_and_is_close_to_it(starts, mass):
    level = A_GRAV - 0.01  # the controller regulates to upright energy, not above it
    ctrl = _controller_steps(mass, level)
    bound = steps_to_energy(starts, mass, level=level * mass / 3)
    reached = ctrl >= 0
    assert np.all(ctrl[reached] >= bound[reached])
    assert np.all(bound[~reached] > 300 - 100)  # only physically late starts may miss
    # Swing-ups from near the bottom (episodes 0, 3, 5) pump within 7 % of the optimum.
    pump = [0, 3, 5]
    assert np.all(ctrl[pump] <= np.ceil(1.07 * bound[pump]) + 1)


def test_controller_succeeds_exactly_where_the_bound_allows(bounds):
    for mass in (5.0, 6.0, 8.0):
        res = pendulum_success(make_controller(PEND, {"mass": mass}), [mass], "gym")
        assert res.success[mass] is bounds[mass].achievable
