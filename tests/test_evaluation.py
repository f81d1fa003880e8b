"""The paper's protocols, checked on hand-made trajectories and on policies we understand."""

from __future__ import annotations

import numpy as np
import pytest

from rgsc.evaluation import (
    EVAL_SEED,
    ball_distance,
    ballpush_error,
    cartpole_success,
    eval_seeds,
    evaluate,
    max_deviation_deg,
    pendulum_angle,
    pendulum_success,
)


def test_max_deviation_uses_only_the_window():
    angles = np.zeros((2, 300))
    angles[0, 199] = np.pi  # just before the last-100 window: ignored
    angles[1, 250] = -np.radians(20.0)  # inside it, negative: |.| counts
    dev = max_deviation_deg(angles, 100)
    assert dev[0] == pytest.approx(0.0) and dev[1] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="301"):
        max_deviation_deg(angles, 301)


def test_pendulum_angle_from_both_observation_layouts():
    th = np.array([0.0, 0.5, -2.0, np.pi - 1e-6])
    gym_obs = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=-1)
    assert np.allclose(pendulum_angle(gym_obs, "gym"), th, atol=1e-5)
    pm_obs = np.stack([th, np.zeros_like(th)], axis=-1)
    assert np.array_equal(pendulum_angle(pm_obs, "pymunk"), th)
    with pytest.raises(ValueError, match="unity"):
        pendulum_angle(gym_obs, "unity")


def test_the_mean_of_maxima_rule():
    # Hand-made: 5 perfect episodes and one at 80° give a mean of 13.3° < 15° -> success;
    # at 95° the mean is 15.8° -> failure. The rule is the mean of maxima, not a vote.
    for worst, ok in [(80.0, True), (95.0, False)]:
        maxima = np.array([0, 0, 0, 0, 0, worst])
        assert (maxima.mean() < 15.0) == ok


def test_eval_seeds_are_fixed_and_disjoint_from_training():
    assert eval_seeds(3) == [EVAL_SEED, EVAL_SEED + 1, EVAL_SEED + 2]
    assert min(eval_seeds(50)) >= EVAL_SEED > 2**29
    with pytest.raises(ValueError, match="0"):
        eval_seeds(0)


def _zero(obs):
    return np.zeros((len(obs), 1), dtype=np.float32)


def test_pendulum_protocol_on_known_policies():
    from rgsc.controllers import make_controller

    # doing nothing never balances a pendulum that starts at random
    res = pendulum_success(_zero, [1.0, 2.0])
    assert res.success == {1.0: False, 2.0: False}
    assert res.max_deviation_deg.shape == (2, 6) and np.all(res.mean_max_deviation_deg > 15)
    # the reference controller for mass 1 does
    good = pendulum_success(make_controller("rgsc/Pendulum-v0", {"mass": 1.0}), [1.0])
    assert good.success == {1.0: True} and good.mean_max_deviation_deg[0] < 5.0


def test_every_policy_sees_the_same_test_states():
    seen = []

    def recorder(obs):
        if not seen:
            seen.append(obs.copy())
        return _zero(obs)

    pendulum_success(recorder, [1.0, 3.0])
    first = seen.pop()
    pendulum_success(recorder, [1.0, 3.0])
    assert np.array_equal(first, seen.pop())
    # the same 6 start states for each test mass (setting-major layout)
    assert np.array_equal(first[:6], first[6:])


def test_cartpole_rule_and_min_fraction():
    res = cartpole_success(lambda o: np.zeros((len(o), 1)), [{"cart_mass": 1.0, "pole_mass": 0.1}])
    assert res.lengths.shape == (1, 6) and np.all(res.lengths < 500)
    assert res.success == [False] and res.survived_fraction[0] == 0.0
    from rgsc.controllers import make_controller

    lqr = make_controller("rgsc/CartPoleContinuous-v0", {"cart_mass": 1.0, "pole_mass": 0.1})
    good = cartpole_success(lqr, [{"cart_mass": 1.0, "pole_mass": 0.1}])
    assert good.success == [True] and np.all(good.lengths == 500)
    with pytest.raises(ValueError, match="1.5"):
        cartpole_success(lqr, [{"cart_mass": 1.0, "pole_mass": 0.1}], min_fraction=1.5)


def test_ball_distance_and_error():
    obs = np.array([[0.0, 0.0, 3.0, 4.0, 9.0, 9.0]])
    assert ball_distance(obs)[0] == pytest.approx(5.0)
    still = ballpush_error(lambda o: np.zeros((len(o), 2)), [2.0], n_tests=5)
    # a ball that is never pushed stays where it started: the error is the start distance
    assert still.final_distance.shape == (1, 5) and still.error[2.0] > 1.0


def test_evaluate_rows_are_tidy():
    rows = evaluate("rgsc/Pendulum-v0", _zero, [{"mass": 1.0}, {"mass": 2.0}], n_episodes=2)
    assert {r["metric"] for r in rows} == {"success", "mean_max_dev_deg", "mean_return"}
    assert len(rows) == 6 and all(isinstance(r["value"], float) for r in rows)
    with pytest.raises(ValueError, match="CartPole-v1"):
        evaluate("CartPole-v1", _zero, [{}])


def test_stacked_policies_act_as_each_alone_and_are_not_asked_again_once_frozen():
    """StackedPolicy: each policy sees its own rows and gives what it gives alone; a policy
    whose rows did not change since the last step (all its episodes over) is not called."""
    from rgsc.rollout import StackedPolicy, rollout

    class Push:
        def __init__(self, force: float):
            self.force, self.calls = force, 0

        def __call__(self, obs):
            self.calls += 1
            return np.full((len(obs), 1), self.force, dtype=np.float32)

    env, physics, seeds = "rgsc/CartPoleContinuous-v0", [{}] * 2, [0, 1]
    alone = [rollout(Push(f), env, physics, seeds) for f in (1.0, 0.0)]
    pushes = [Push(1.0), Push(0.0)]
    both = rollout(StackedPolicy(pushes, [2, 2]), env, physics * 2, seeds * 2)
    for i, ro in enumerate(alone):
        rows = slice(2 * i, 2 * i + 2)
        assert np.array_equal(both.obs[rows], ro.obs)
        assert np.array_equal(both.actions[rows][ro.alive], ro.actions[ro.alive])
    # the constant push ends its episodes long before the unpushed pole falls
    assert alone[0].alive.sum(axis=1).max() < alone[1].alive.sum(axis=1).max()
    assert pushes[0].calls == alone[0].alive.sum(axis=1).max() + 1 < pushes[1].calls
