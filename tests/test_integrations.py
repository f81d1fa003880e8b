"""The Gymnasium wrapper and Algorithm 1's schedule around a fake learner (no SB3 needed)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc.curriculum import BanditCurriculum, FixedCurriculum, JointCurriculum, make_curriculum
from rgsc.evaluation import EVAL_SEED
from rgsc.integrations.gymnasium import (
    CurriculumWrapper,
    evaluate_returns,
    set_cartpole_pole_mass,
)
from rgsc.integrations.schedule import CurriculumSchedule
from rgsc.names import setting_label

MASSES = [2.0, 4.0, 6.0, 8.0, 10.0]
STEPS = 20  # short pendulum episodes keep these tests fast


def pendulum(steps: int = STEPS) -> gym.Env:
    return gym.make("rgsc/Pendulum-v0", max_episode_steps=steps)


class ConstantPolicy:
    """The fake learner's policy: a constant torque that training moves."""

    def __init__(self, torque: float = -1.0):
        self.torque = torque

    def __call__(self, obs):
        return np.array([self.torque], dtype=np.float32)


class FakeLearner:
    """Trains episode after episode on ``env``, as SB3 does: a reset right after each end."""

    def __init__(self, env: gym.Env, policy: ConstantPolicy, log: list | None = None):
        self.env, self.policy, self.log = env, policy, log

    def learn(self, steps: int) -> None:
        obs, info = self.env.reset()
        for _ in range(steps):
            obs, _, term, trunc, _ = self.env.step(self.policy(obs))
            self.policy.torque = min(2.0, self.policy.torque + 0.01)  # "learning"
            if term or trunc:
                obs, info = self.env.reset()


class Logged(BanditCurriculum):
    """A bandit curriculum that writes its draws and feedback to a shared log."""

    log: list

    def next_setting(self):
        index, setting = super().next_setting()
        self.log.append(("draw", index))
        return index, setting

    def feedback(self, index, payoff):
        self.log.append(("feedback", index))
        super().feedback(index, payoff)


class LoggedEnv(gym.Wrapper):
    def __init__(self, env, log, tag):
        super().__init__(env)
        self.log, self.tag = log, tag

    def reset(self, *, seed=None, options=None):
        self.log.append((self.tag, seed))
        return self.env.reset(seed=seed, options=options)


# -- the wrapper ---------------------------------------------------------------------------
def test_wrapper_applies_each_setting_at_reset_and_reports_it():
    cur = JointCurriculum([{"mass": m} for m in MASSES], seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    for _ in range(6):
        _, info = env.reset(seed=1)
        assert env.unwrapped.physics == info["rgsc_setting"]
        assert cur.settings[info["rgsc_setting_index"]] == info["rgsc_setting"]
    assert len(cur.history) == 6  # joint: one draw per episode


def test_a_bandit_keeps_its_draw_until_feedback():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    settings = {env.reset()[1]["rgsc_setting_index"] for _ in range(4)}
    assert len(settings) == 1 and env.awaiting_feedback
    env.feedback(1.0)
    env.reset()
    assert len(cur.history) == 1 and env.awaiting_feedback
    with pytest.raises(RuntimeError, match="no feedback"):
        env.draw()


def test_a_custom_setter_on_gymnasiums_cartpole_reaches_its_dynamics():
    cur = FixedCurriculum({"pole_mass": 1.0})
    env = CurriculumWrapper(gym.make("CartPole-v1"), cur, setter=set_cartpole_pole_mass)
    _, info = env.reset(seed=0)
    cp = env.unwrapped
    assert info["rgsc_setting"] == {"pole_mass": 1.0}
    assert cp.masspole == 1.0 and cp.total_mass == 1.0 + cp.masscart
    assert cp.polemass_length == pytest.approx(1.0 * cp.length)


@pytest.mark.parametrize(
    "env_id, settings, setter, needles",
    [
        ("rgsc/Pendulum-v0", [{"mas": 4.0}], None, ["'mas'", "known: mass"]),
        ("rgsc/Pendulum-v0", [{"mass": 2.0}, {"mass": -1.0}], None, ["mass", "-1.0"]),
        ("CartPole-v1", [{"pole_mass": 0.1}], None, ["set_physics", "setter="]),
        ("CartPole-v1", [{"pole_mas": 0.1}], set_cartpole_pole_mass, ["KeyError", "pole_mass"]),
    ],
)
def test_bad_settings_are_one_line_before_anything_runs(env_id, settings, setter, needles):
    cur = JointCurriculum(settings, seed=0)
    kw = {"setter": setter} if setter else {}
    with pytest.raises(ValueError) as e:
        CurriculumWrapper(gym.make(env_id), cur, **kw)
    msg = str(e.value)
    assert "\n" not in msg and all(n in msg for n in needles), msg
    assert cur.history == []


def test_a_setter_that_raises_is_named_with_the_setting():
    def broken(env, setting):
        raise RuntimeError("no such\nlever")

    with pytest.raises(ValueError) as e:
        CurriculumWrapper(pendulum(), FixedCurriculum({"mass": 3.0}), setter=broken)
    msg = str(e.value)
    assert "broken" in msg and "{'mass': 3.0}" in msg and "no such lever" in msg
    assert "\n" not in msg


def test_evaluate_returns_matches_the_batched_rollout():
    from rgsc.rollout import rollout

    policy = ConstantPolicy(0.7)
    seeds = [EVAL_SEED, EVAL_SEED + 1, EVAL_SEED + 2]
    returns, lengths = evaluate_returns(policy, gym.make("rgsc/Pendulum-v0"), {"mass": 6}, seeds)
    ro = rollout(
        lambda obs: np.full((len(obs), 1), 0.7), "rgsc/Pendulum-v0", [{"mass": 6}] * 3, seeds
    )
    np.testing.assert_allclose(returns, ro.returns, rtol=1e-6)
    assert list(lengths) == [300] * 3


# -- the schedule: Algorithm 1's order -----------------------------------------------------
def _run(K=2, steps=8 * STEPS, seed=0, log=None, curriculum=None):
    log = [] if log is None else log
    cur = curriculum or Logged({"mass": MASSES}, seed=seed)
    cur.log = log
    env = CurriculumWrapper(LoggedEnv(pendulum(), log, "train"), cur)
    eval_env = LoggedEnv(pendulum(), log, "eval")
    schedule = CurriculumSchedule(env, K, seed=seed, eval_env=eval_env)
    policy = ConstantPolicy()
    schedule.start(policy, budget_steps=steps)
    FakeLearner(env, policy).learn(steps)
    return schedule.finish(), log, cur


def test_each_bandit_step_is_draw_pre_train_post_feedback():
    K = 2
    result, log, cur = _run(K=K, steps=6 * STEPS)  # 3 whole bandit steps
    rows = result.bandit_steps
    assert len(rows) == 3 == len(cur.history)
    i = 0
    for row in rows:
        seeds = row["seeds"]
        expected = (
            [("draw", row["index"])]
            + [("eval", s) for s in seeds]  # R_pre
            + [("train", s) for s in seeds]  # K training episodes, episode j from seeds[j]
            + [("eval", s) for s in seeds]  # R_post, the same starts
            + [("feedback", row["index"])]
        )
        assert log[i : i + len(expected)] == expected, (row["step"], log[i : i + len(expected)])
        i += len(expected)
        assert row["train_episodes"] == K
        assert all(0 <= s < EVAL_SEED for s in seeds)
    # the learner's reset after the last episode opened a 4th step; the budget ended first
    tail = log[i:]
    assert [t for t, _ in tail] == ["draw"] + ["eval"] * K + ["train"]
    assert tail[-1][1] == tail[1][1]  # its first training episode starts from its first seed
    assert [c["bandit_step"] for c in result.curve] == [1, 1, 2, 2, 3, 3]
    assert [c["setting_index"] for c in result.curve[::K]] == [r["index"] for r in rows]


def test_payoffs_are_the_mean_return_change_fed_through_eq4():
    result, _, cur = _run(K=2, steps=6 * STEPS)
    replay = BanditCurriculum({"mass": MASSES}, seed=0)
    for row in result.bandit_steps:
        delta = np.mean(np.subtract(row["return_post"], row["return_pre"]))
        assert row["payoff"] == pytest.approx(delta)
        index, _ = replay.next_setting()
        assert index == row["index"]
        replay.feedback(index, row["payoff"])
    for a, b in zip(replay.history, result.history, strict=True):
        np.testing.assert_array_equal(a.probabilities, b.probabilities)
        assert a.scaled_payoff == b.scaled_payoff
    # the learner improved between pre and post (its torque rose), so δR is not all zero
    assert any(r["payoff"] != 0 for r in result.bandit_steps)
    frame = result.history_frame()
    assert list(frame.columns) == ["step", "index", "raw_payoff", "scaled_payoff"] + [
        f"mass={m:g}" for m in MASSES
    ]


def test_a_step_cut_short_by_the_budget_is_closed_on_what_it_trained():
    result, _, _ = _run(K=3, steps=4 * STEPS)  # one whole step, then one episode of the next
    assert [r["train_episodes"] for r in result.bandit_steps] == [3, 1]
    assert result.env_steps == 4 * STEPS and result.budget_steps == 4 * STEPS


def test_same_seed_same_history_other_seed_other_draws():
    a, _, _ = _run(seed=3)
    b, _, _ = _run(seed=3)
    c, _, _ = _run(seed=4)
    assert a.history_frame().equals(b.history_frame())
    assert [r["seeds"] for r in a.bandit_steps] == [r["seeds"] for r in b.bandit_steps]
    assert [r["seeds"] for r in a.bandit_steps] != [r["seeds"] for r in c.bandit_steps]


@pytest.mark.parametrize("method", ["fixed", "joint"])
def test_curricula_without_feedback_are_recorded_per_episode(method):
    variables = {"mass": [4.0]} if method == "fixed" else {"mass": MASSES}
    cur = make_curriculum(method, variables, seed=0)
    result, log, _ = _run(curriculum=cur, steps=5 * STEPS)
    assert result.method == method and result.bandit_steps == []
    assert len(result.history) == 6 == len(cur.history)  # 5 episodes + the reset after them
    assert len(result.curve) == 5 and not any(tag == "eval" for tag, _ in log)
    assert [c["setting_index"] for c in result.curve] == [h.index for h in cur.history[:5]]


def test_a_draw_made_before_start_is_evaluated_before_any_training():
    log = []
    cur = Logged({"mass": MASSES}, seed=0)
    cur.log = log
    env = CurriculumWrapper(LoggedEnv(pendulum(), log, "train"), cur)
    schedule = CurriculumSchedule(env, 2, seed=0, eval_env=LoggedEnv(pendulum(), log, "eval"))
    env.reset()  # SB3's learn resets the env before any callback runs
    policy = ConstantPolicy()
    schedule.start(policy, budget_steps=4 * STEPS)
    assert [t for t, _ in log] == ["draw", "train", "eval", "eval"]
    assert log[1][1] == log[2][1]  # the episode started from the step's first seed


def test_k_larger_than_the_budget_is_refused_and_nothing_is_left_drawn():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    before = cur.state_dict()
    env = CurriculumWrapper(pendulum(), cur)
    schedule = CurriculumSchedule(env, 4, seed=0)
    env.reset()  # a draw, as SB3's first reset makes
    with pytest.raises(ValueError) as e:
        schedule.start(ConstantPolicy(), budget_steps=3 * STEPS)
    msg = str(e.value)
    assert "K=4" in msg and f"{3 * STEPS}" in msg and "\n" not in msg
    assert cur.state_dict() == before and env.current is None
    CurriculumSchedule(env, 3, seed=0)  # detached: a fresh schedule may attach


def test_eval_env_with_other_spaces_is_refused():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    schedule = CurriculumSchedule(env, 1, eval_env=lambda: gym.make("rgsc/CartPoleContinuous-v0"))
    with pytest.raises(ValueError, match="eval env's action space"):
        schedule.start(
            ConstantPolicy(),
            100,
            observation_space=env.observation_space,
            action_space=env.action_space,
        )
    other = CurriculumWrapper(pendulum(), BanditCurriculum({"mass": MASSES}, seed=0))
    with pytest.raises(ValueError, match="separate env"):
        CurriculumSchedule(other, 1, eval_env=other.unwrapped).start(ConstantPolicy(), 100)


def test_a_second_schedule_continues_the_curriculum_where_the_first_stopped():
    cur = BanditCurriculum({"mass": MASSES}, seed=0)
    env = CurriculumWrapper(pendulum(), cur)
    policy = ConstantPolicy()
    for seed in (0, 1):  # two training runs in a row, as two learn() calls with two callbacks
        schedule = CurriculumSchedule(env, 2, seed=seed)
        schedule.start(policy, budget_steps=4 * STEPS)
        FakeLearner(env, policy).learn(4 * STEPS)  # its last reset opens a step, untrained
        schedule.finish()
    assert [h.step for h in cur.history] == [1, 2, 3, 4]
    assert env.awaiting_feedback  # the second run's untrained draw, for a third to take over


def test_a_bandit_per_variable_runs_through_the_wrapper():
    """Eqs. 5-6 (one bandit per physics variable) on rgsc's two-variable cart-pole."""
    variables = {"cart_mass": [1.0, 3.0], "pole_mass": [0.1, 0.5]}
    cur = BanditCurriculum(variables, eps=0.2, beta=0.2, seed=0)
    make = lambda: gym.make("rgsc/CartPoleContinuous-v0", max_episode_steps=STEPS)  # noqa: E731
    env = CurriculumWrapper(make(), cur)
    schedule = CurriculumSchedule(env, 2, seed=0, eval_env=make)
    policy = ConstantPolicy(0.3)
    schedule.start(policy, budget_steps=400)
    FakeLearner(env, policy).learn(400)  # untrained cart-poles fall fast: many episodes
    result = schedule.finish()
    assert result.bandit_steps and len(result.history) == len(result.bandit_steps)
    assert (
        list(result.history_frame().columns[4:])
        == [setting_label(s) for s in env.curriculum.settings]
        and len(env.curriculum.settings) == 4
    )
    for row in result.bandit_steps:
        assert env.curriculum.settings[row["index"]] == row["setting"]
    for c in result.curve:
        assert {"cart_mass", "pole_mass"} <= set(c)


# -- pinned bits: the schedule's draws, payoffs and π for one seed --------------------------
PINNED_SEEDS = [
    [295307185, 280407403], [673493652, 920240071], [621837639, 469765680], [862124188, 377605891]
]  # fmt: skip
PINNED_ROW_KEYS = [
    "step", "index", "setting", "seeds", "return_pre", "return_post", "td_pre", "td_post",
    "payoff", "train_episodes", "eval_s", "train_s", "episodes_done",
]  # fmt: skip


@pytest.mark.parametrize(
    "eta, final_pi",
    [
        (0.03, [0.1884963877306787, 0.1983140159800593] + [0.20439653209642067] * 3),
        # eq. 2 as the paper prints it (η = 1) runs through the same step
        (1.0, [0.09068806460201373, 0.1903433739214462] + [0.23965618715884668] * 3),
    ],
)
def test_the_schedule_draws_the_pinned_settings_seeds_and_probabilities(eta, final_pi):
    """Bit for bit on this CPU: a change here changes what an SB3 run under rgsc trains on."""
    cur = Logged({"mass": MASSES}, seed=0, eta=eta)
    result, _, _ = _run(K=2, steps=8 * STEPS, seed=0, curriculum=cur)
    rows = result.bandit_steps
    assert [r["index"] for r in rows] == [3, 1, 0, 0]
    assert [r["seeds"] for r in rows] == PINNED_SEEDS
    assert [r["payoff"] for r in rows] == [
        0.43782026134054775, -1.182539419747691, -4.847982794496913, 1.4253985025999825
    ]  # fmt: skip
    assert [h.scaled_payoff for h in result.history] == [0.0, -1.0, -1.0, 1.0]
    assert result.history[-1].probabilities.tolist() == final_pi
    assert all(list(r) == PINNED_ROW_KEYS for r in rows)
