"""Curricula (fixed, joint, bandit) and the training loop, with a small deterministic fake agent."""

from __future__ import annotations

import json
import math
import time
from typing import NamedTuple

import gymnasium as gym
import numpy as np
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc.curriculum import (
    BanditCurriculum,
    FixedCurriculum,
    JointCurriculum,
    make_curriculum,
    product_settings,
    train_with_curriculum,
)
from rgsc.names import setting_label
from rgsc.rollout import rollout

PENDULUM = "rgsc/Pendulum-v0"
MASSES = [2.0, 6.0, 10.0]

# --------------------------------------------------------------------------------------------
# Samplers


def test_product_settings_order():
    s = product_settings({"cart_mass": [1.0, 3.0], "pole_mass": [0.1, 0.5, 1.0]})
    assert len(s) == 6
    assert s[0] == {"cart_mass": 1.0, "pole_mass": 0.1}
    assert s[1] == {"cart_mass": 1.0, "pole_mass": 0.5}  # last variable fastest
    assert s[3] == {"cart_mass": 3.0, "pole_mass": 0.1}
    with pytest.raises(ValueError, match="repeated"):
        product_settings({"mass": [1.0, 1.0]})
    with pytest.raises(ValueError):
        product_settings({})
    with pytest.raises(ValueError, match="mass"):
        product_settings({"mass": []})


def test_fixed_always_the_same():
    c = FixedCurriculum({"mass": 4.0})
    for _ in range(20):
        assert c.next_setting() == (0, {"mass": 4.0})
        c.feedback(0, 123.0)  # no-op
    np.testing.assert_array_equal(c.probabilities(), [1.0])
    assert len(c.history) == 20
    assert all(r.index == 0 and math.isnan(r.raw_payoff) for r in c.history)
    assert c.uses_feedback is False


def test_joint_is_uniform():
    settings = product_settings({"cart_mass": [1.0, 3.0, 5.0], "pole_mass": [0.1, 0.25, 0.5, 1]})
    c = JointCurriculum(settings, seed=0)
    n = 12_000
    counts = np.bincount([c.next_setting()[0] for _ in range(n)], minlength=12)
    expected = n / 12
    # Chi-square with 11 degrees of freedom: the 0.999 quantile is 31.3.
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < 31.3, counts
    np.testing.assert_allclose(c.probabilities(), 1 / 12)
    cart, pole = c.marginals()
    np.testing.assert_allclose(cart, 1 / 3)
    np.testing.assert_allclose(pole, 1 / 4)
    assert len(c.history) == n
    assert c.history[-1].probabilities.shape == (12,)


def test_joint_determinism_and_state():
    settings = product_settings({"mass": MASSES})
    a, b = JointCurriculum(settings, seed=3), JointCurriculum(settings, seed=3)
    assert [a.next_setting() for _ in range(50)] == [b.next_setting() for _ in range(50)]
    c = JointCurriculum(settings, seed=99)
    c.load_state_dict(json.loads(json.dumps(a.state_dict())))
    assert [a.next_setting() for _ in range(50)] == [c.next_setting() for _ in range(50)]
    assert len(c.history) == len(a.history) == 100
    with pytest.raises(ValueError, match="settings"):
        JointCurriculum(product_settings({"mass": [1.0, 2.0]})).load_state_dict(a.state_dict())
    with pytest.raises(ValueError, match="fixed"):
        FixedCurriculum({"mass": 1.0}).load_state_dict(a.state_dict())


def test_settings_validation():
    with pytest.raises(ValueError):
        JointCurriculum([])
    with pytest.raises(ValueError, match="keys"):
        JointCurriculum([{"mass": 1.0}, {"cart_mass": 1.0}])
    with pytest.raises(ValueError, match="mass"):
        FixedCurriculum({"mass": float("nan")})


def _drive(c, n, payoff):
    for i in range(n):
        idx, setting = c.next_setting()
        c.feedback(idx, payoff(i, idx, setting))


def test_bandit_history_one_variable():
    c = BanditCurriculum({"mass": MASSES}, seed=0)
    assert c.uses_feedback is True and c.settings == [{"mass": m} for m in MASSES]
    _drive(c, 40, lambda i, idx, s: s["mass"] * 10.0)
    assert len(c.history) == 40
    r = c.history[0]
    assert r.step == 1 and r.probabilities.shape == (3,) and len(r.marginals) == 1
    np.testing.assert_allclose(r.probabilities, 1 / 3)  # drawn from π_1 (uniform)
    assert r.scaled_payoff == 0.0  # first payoff: equal quantiles
    assert [h.step for h in c.history] == list(range(1, 41))
    for h in c.history:
        assert h.raw_payoff == c.settings[h.index]["mass"] * 10.0
        assert -1.0 <= h.scaled_payoff <= 1.0
        np.testing.assert_allclose(h.probabilities.sum(), 1.0)
    assert c.scaler.history == [h.raw_payoff for h in c.history]
    # The heaviest mass pays most: the curriculum moves towards it.
    assert int(np.argmax(c.probabilities())) == 2


@pytest.mark.parametrize("multi", [True, False])
def test_bandit_history_two_variables(multi):
    variables = {"cart_mass": [1.0, 3.0, 5.0], "pole_mass": [0.1, 0.25, 0.5, 1.0]}
    c = BanditCurriculum(variables, eps=0.2, beta=0.2, seed=1, multi=multi)
    assert len(c.settings) == 12 and c.multi is multi
    _drive(c, 30, lambda i, idx, s: s["cart_mass"] - s["pole_mass"])
    assert len(c.history) == 30
    for h in c.history:
        assert h.probabilities.shape == (12,)
        assert [m.shape for m in h.marginals] == [(3,), (4,)]
        np.testing.assert_allclose(h.probabilities.sum(), 1.0)
        # The marginals are those of the joint distribution.
        joint = h.probabilities.reshape(3, 4)
        np.testing.assert_allclose(joint.sum(axis=1), h.marginals[0], atol=1e-12)
        np.testing.assert_allclose(joint.sum(axis=0), h.marginals[1], atol=1e-12)
        if multi:  # product distribution
            np.testing.assert_allclose(joint, np.outer(*h.marginals), atol=1e-12)
    if multi:
        assert [w.size for w in c.bandit.weights] == [3, 4]
    else:
        assert c.bandit.weights.size == 12


def test_bandit_determinism_and_state_round_trip():
    variables = {"cart_mass": [1.0, 3.0], "pole_mass": [0.1, 0.5, 1.0]}

    def payoff(i, idx, s):
        return math.sin(i) * s["cart_mass"] + s["pole_mass"]

    a = BanditCurriculum(variables, seed=5)
    b = BanditCurriculum(variables, seed=5)
    _drive(a, 25, payoff)
    _drive(b, 25, payoff)
    assert [h.index for h in a.history] == [h.index for h in b.history]
    # Round trip mid-step (a draw pending) and continue identically.
    idx, _ = a.next_setting()
    c = BanditCurriculum(variables, seed=123)
    c.load_state_dict(json.loads(json.dumps(a.state_dict())))
    a.feedback(idx, 0.5)
    c.feedback(idx, 0.5)
    for i in range(25):
        ia, sa = a.next_setting()
        ic, sc = c.next_setting()
        assert (ia, sa) == (ic, sc)
        a.feedback(ia, payoff(i, ia, sa))
        c.feedback(ic, payoff(i, ic, sc))
    np.testing.assert_array_equal(a.probabilities(), c.probabilities())
    assert [h.to_dict() for h in a.history] == [h.to_dict() for h in c.history]
    with pytest.raises(ValueError, match="multi"):
        BanditCurriculum(variables, multi=False).load_state_dict(a.state_dict())


def test_bandit_feedback_protocol_errors():
    c = BanditCurriculum({"mass": MASSES}, seed=0)
    with pytest.raises(RuntimeError, match="pending"):
        c.feedback(0, 1.0)
    idx, _ = c.next_setting()
    with pytest.raises(RuntimeError, match="feedback"):
        c.next_setting()
    with pytest.raises(ValueError, match="pending draw"):
        c.feedback((idx + 1) % 3, 1.0)
    with pytest.raises(ValueError, match="payoff"):
        c.feedback(idx, float("nan"))
    c.feedback(idx, 1.0)
    assert len(c.history) == 1


def test_make_curriculum():
    v = {"mass": MASSES}
    assert isinstance(make_curriculum("joint", v, seed=0), JointCurriculum)
    assert isinstance(make_curriculum("per", v, seed=0), JointCurriculum)
    assert isinstance(make_curriculum("rgsc", v, seed=0), BanditCurriculum)
    assert isinstance(make_curriculum("td", v, seed=0, eta=0.1), BanditCurriculum)
    assert isinstance(make_curriculum("fixed", {"mass": [4.0]}), FixedCurriculum)
    with pytest.raises(ValueError, match="fixed"):
        make_curriculum("fixed", v)
    with pytest.raises(ValueError, match="method"):
        make_curriculum("oracle", v)


# --------------------------------------------------------------------------------------------
# Training loop, with a deterministic fake agent


class FakeTrainResult(NamedTuple):
    episode_returns: np.ndarray
    episode_lengths: np.ndarray
    td_errors: np.ndarray
    env_steps: int
    updates: int


class FakeAgent:
    """Runs real episodes with a linear policy whose gain grows with training.

    Training on mass ``m`` adds ``0.05 · m`` to the gain, so the returns, and hence the
    curriculum's payoffs, depend on which setting was trained.
    """

    def __init__(self):
        self.gain = 0.0
        self.global_step = 0
        self.trained: list[tuple[float, int, np.ndarray]] = []  # (mass, seed, initial obs)
        self.td_calls: list[tuple[int, float]] = []  # (n transitions, mean |TD|)

    def _act(self, obs, gain):
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, 3)
        # Push in the direction of motion (pumps energy), scaled by the gain.
        return np.clip(gain * obs[:, 2:3], -2.0, 2.0).astype(np.float32)

    def policy(self):
        gain = self.gain  # a snapshot, like a copied actor
        return lambda obs: self._act(obs, gain)

    def train_episodes(self, env, n_episodes, seeds=None, progress=None):
        returns, lengths = [], []
        for i in range(n_episodes):
            seed = None if seeds is None else int(seeds[i])
            obs, _ = env.reset(seed=seed)
            mass = env.unwrapped.physics["mass"]
            self.trained.append((mass, seed, np.asarray(obs).copy()))
            total, steps, done = 0.0, 0, False
            while not done:
                obs, r, term, trunc, _ = env.step(self._act(obs, self.gain)[0])
                total += float(r)
                steps += 1
                done = term or trunc
            self.gain += 0.05 * mass
            self.global_step += steps
            returns.append(total)
            lengths.append(steps)
        return FakeTrainResult(
            np.array(returns), np.array(lengths), np.zeros(0), int(sum(lengths)), 0
        )

    def td_errors(self, obs, actions, rewards, next_obs, terminated):
        assert obs.shape == next_obs.shape and obs.shape[1] == 3
        assert len(obs) == len(actions) == len(rewards) == len(terminated)
        v = lambda o: -self.gain * np.abs(o[:, 2])  # noqa: E731
        td = np.abs(rewards + 0.9 * (1.0 - terminated) * v(next_obs) - v(obs))
        self.td_calls.append((len(obs), float(td.mean())))
        return td


def _pendulum_curriculum(method, seed=0):
    return make_curriculum(
        method,
        {"mass": [4.0]} if method == "fixed" else {"mass": MASSES},
        seed=seed,
        eta=0.2,
    )


@pytest.mark.parametrize("method", ["fixed", "joint", "per"])
def test_loop_episode_methods(method):
    agent = FakeAgent()
    c = _pendulum_curriculum(method)
    calls = []
    res = train_with_curriculum(
        agent, PENDULUM, c, method, budget_episodes=6, seed=0, progress=lambda d, t: calls.append(d)
    )
    assert res.episodes == 6 and calls == [1, 2, 3, 4, 5, 6]
    assert [r["episode"] for r in res.curve] == [1, 2, 3, 4, 5, 6]
    assert res.env_steps == agent.global_step == 6 * 300
    assert [r["env_step"] for r in res.curve] == [300 * (i + 1) for i in range(6)]
    assert len(res.history) == 6 and not res.bandit_steps
    for row, h, (mass, seed, _) in zip(res.curve, res.history, agent.trained, strict=True):
        assert row["setting_index"] == h.index
        assert row["setting"] == f"mass={mass:g}" and row["mass"] == mass
        assert c.settings[h.index] == {"mass": mass}
        assert row["bandit_step"] == 0 and row["length"] == 300
        assert 0 <= seed < 1_000_000_000
    assert res.curriculum_eval_s == 0.0 and res.train_s > 0.0
    json.dumps(res.history_dict())
    frame = res.curve_frame()
    assert list(frame["episode"]) == [1, 2, 3, 4, 5, 6] and "return" in frame
    if method == "fixed":
        assert {m for m, _, _ in agent.trained} == {4.0}


def test_loop_rgsc_algorithm_1():
    agent = FakeAgent()
    c = _pendulum_curriculum("rgsc")
    K, per_step, budget = 3, 2, 14  # 6 episodes per bandit step; last step gets only 2
    res = train_with_curriculum(
        agent, PENDULUM, c, "rgsc", budget_episodes=budget, K=K, episodes_per_step=per_step, seed=1
    )
    assert res.episodes == budget == len(agent.trained)
    assert len(res.bandit_steps) == 3 == len(res.history) == len(c.history)
    assert [r["train_episodes"] for r in res.bandit_steps] == [6, 6, 2]
    done = 0
    for row, h in zip(res.bandit_steps, res.history, strict=True):
        setting = c.settings[row["index"]]
        assert row["index"] == h.index and row["setting"] == setting
        # Trained on the K sampled initial states, episodes_per_step passes, in order.
        trained = agent.trained[done : done + row["train_episodes"]]
        assert [s for _, s, _ in trained] == (row["seeds"] * per_step)[: row["train_episodes"]]
        assert {m for m, _, _ in trained} == {setting["mass"]}
        # Training starts exactly where the evaluation rollouts start.
        ro = rollout(
            lambda o: np.zeros((len(o), 1), np.float32), PENDULUM, [setting] * K, row["seeds"]
        )
        for k, (_, _, obs0) in enumerate(trained[:K]):
            np.testing.assert_allclose(obs0, ro.obs[k, 0], atol=1e-6)
        # δR = mean(R_post − R_pre), the raw payoff fed to the curriculum.
        pre, post = np.array(row["return_pre"]), np.array(row["return_post"])
        assert pre.shape == post.shape == (K,)
        assert row["payoff"] == pytest.approx(float(np.mean(post - pre)))
        assert h.raw_payoff == row["payoff"]
        done += row["train_episodes"]
        assert row["episodes_done"] == done
        assert [r["bandit_step"] for r in res.curve if r["bandit_step"] == row["step"]]
    # The pre-evaluation is the policy before training: recompute step 1's from scratch.
    ro = rollout(
        FakeAgent().policy(),
        PENDULUM,
        [res.bandit_steps[0]["setting"]] * K,
        res.bandit_steps[0]["seeds"],
    )
    np.testing.assert_allclose(ro.returns, res.bandit_steps[0]["return_pre"])
    assert res.curriculum_eval_s > 0.0
    assert res.total_s >= res.train_s + res.curriculum_eval_s
    assert not agent.td_calls
    json.dumps(res.history_dict())
    hist = res.history_frame()
    labels = [setting_label(s) for s in res.settings]
    assert list(hist.columns) == ["step", "index", "raw_payoff", "scaled_payoff", *labels]
    assert labels[0].startswith("mass=") and len(hist) == 3
    np.testing.assert_allclose(hist[labels].sum(axis=1), 1.0)


def test_loop_td_payoff():
    agent = FakeAgent()
    c = _pendulum_curriculum("td")
    K = 2
    res = train_with_curriculum(agent, PENDULUM, c, "td", budget_episodes=6, K=K, seed=2)
    assert len(res.bandit_steps) == 3 and len(agent.td_calls) == 6
    for i, row in enumerate(res.bandit_steps):
        (n_pre, td_pre), (n_post, td_post) = agent.td_calls[2 * i : 2 * i + 2]
        assert n_pre == n_post == K * 300  # every alive step of the K pre-rollouts
        assert row["td_pre"] == td_pre and row["td_post"] == td_post
        assert row["payoff"] == pytest.approx(td_pre - td_post)
        assert res.history[i].raw_payoff == row["payoff"]
        assert row["return_post"] is None and len(row["return_pre"]) == K


def test_payoff_step_on_its_own():
    """Algorithm 1's bandit step called directly: R_pre, train, R_post and their mean
    difference; each phase timed; a method with no payoff is refused before any work."""
    from rgsc.curriculum.algorithm1 import Stopwatch, payoff_step

    agent, setting, seeds = FakeAgent(), {"mass": 6.0}, [3, 4]
    env = gym.make(PENDULUM, mass=6.0)
    clock = Stopwatch()
    rec = payoff_step(agent, PENDULUM, "rgsc", setting, seeds,
                      lambda: agent.train_episodes(env, 2, seeds), clock)  # fmt: skip
    before = rollout(FakeAgent().policy(), PENDULUM, [setting] * 2, seeds).returns
    after = rollout(agent.policy(), PENDULUM, [setting] * 2, seeds).returns
    np.testing.assert_allclose(rec["return_pre"], before)
    np.testing.assert_allclose(rec["return_post"], after)
    assert rec["payoff"] == pytest.approx(float(np.mean(after - before))) != 0.0
    assert len(agent.trained) == 2 and clock.seconds["eval"] > 0 and clock.seconds["train"] > 0
    with pytest.raises(ValueError, match="'fixed'"):
        payoff_step(FakeAgent(), PENDULUM, "fixed", setting, seeds, lambda: None)


def test_loop_determinism():
    def run():
        agent = FakeAgent()
        res = train_with_curriculum(
            agent, PENDULUM, _pendulum_curriculum("rgsc", seed=4), "rgsc", 9, K=3, seed=4
        )
        return [r["setting_index"] for r in res.curve], [s for _, s, _ in agent.trained]

    assert run() == run()


def test_loop_eval_hook_every():
    agent = FakeAgent()
    seen = []

    def hook(done):
        seen.append(done)
        return {"gain": agent.gain}

    res = train_with_curriculum(
        agent,
        PENDULUM,
        _pendulum_curriculum("rgsc"),
        "rgsc",
        10,
        K=3,
        seed=0,
        eval_hook=hook,
        eval_every=4,
    )
    # Chunks end at 3, 6, 9, 10: the hook runs where a multiple of 4 is reached or passed.
    assert seen == [6, 9]
    assert [e[0] for e in res.evals] == [6, 9]
    seen.clear()
    train_with_curriculum(
        FakeAgent(), PENDULUM, _pendulum_curriculum("joint"), "joint", 3, seed=0, eval_hook=hook
    )
    assert seen == [1, 2, 3]


def test_loop_progress_bar():
    class Bar:
        n = 0

        def update(self, k):
            self.n += k

    bar = Bar()
    train_with_curriculum(
        FakeAgent(), PENDULUM, _pendulum_curriculum("rgsc"), "rgsc", 7, K=3, progress=bar
    )
    assert bar.n == 7


@pytest.mark.parametrize("method", ["fixed", "joint", "rgsc"])
def test_loop_budget_in_env_steps(method):
    """A step budget stops after the episode (bandit step) that reaches it; checkpoints and
    progress count env steps."""
    agent, seen, progress = FakeAgent(), [], []
    res = train_with_curriculum(
        agent, PENDULUM, _pendulum_curriculum(method), method, budget_episodes=0, K=3, seed=0,
        budget_steps=1000, eval_every_steps=500, eval_hook=seen.append,
        progress=lambda done, total: progress.append((done, total)),
    )  # fmt: skip
    # Pendulum episodes are 300 steps: 4 episodes reach 1,000; a bandit step is 3 episodes.
    episodes = 6 if method == "rgsc" else 4
    assert res.episodes == episodes and res.env_steps == 300 * episodes
    assert res.budget_steps == 1000 and res.history_dict()["budget_steps"] == 1000
    assert seen == ([3, 6] if method == "rgsc" else [2, 4])  # env steps 600 / 900+, 1200+
    assert progress[-1] == (1000, 1000)
    # An episode budget's history has no budget_steps key (stored records keep their bytes).
    plain = train_with_curriculum(FakeAgent(), PENDULUM, _pendulum_curriculum(method), method, 3)
    assert "budget_steps" not in plain.history_dict()


def test_loop_step_budget_arguments():
    c = _pendulum_curriculum("joint")
    with pytest.raises(ValueError, match="not both"):
        train_with_curriculum(FakeAgent(), PENDULUM, c, "joint", 3, budget_steps=10)
    with pytest.raises(ValueError, match="budget_steps"):
        train_with_curriculum(FakeAgent(), PENDULUM, c, "joint", 0, budget_steps=-5)
    with pytest.raises(ValueError, match="not both"):
        train_with_curriculum(
            FakeAgent(), PENDULUM, c, "joint", 3, eval_every=2, eval_every_steps=100
        )


def test_loop_rejects_bad_arguments():
    agent = FakeAgent()
    with pytest.raises(ValueError, match="method"):
        train_with_curriculum(agent, PENDULUM, _pendulum_curriculum("joint"), "oracle", 3)
    with pytest.raises(ValueError, match="bandit"):
        train_with_curriculum(agent, PENDULUM, _pendulum_curriculum("joint"), "rgsc", 3)
    with pytest.raises(ValueError, match="no feedback"):
        train_with_curriculum(agent, PENDULUM, _pendulum_curriculum("rgsc"), "joint", 3)
    for kw in ({"budget_episodes": 0}, {"K": 0}, {"episodes_per_step": 0}):
        args = {"budget_episodes": 3} | kw
        with pytest.raises(ValueError, match=next(iter(kw))):
            train_with_curriculum(agent, PENDULUM, _pendulum_curriculum("joint"), "joint", **args)
    assert agent.global_step == 0


# --------------------------------------------------------------------------------------------
# End to end with the real DDPG agent (once it exists)


def test_end_to_end_rgsc_with_ddpg():
    ddpg = pytest.importorskip("rgsc.agents.ddpg")
    if not hasattr(ddpg, "DDPG") or not hasattr(ddpg.DDPG, "for_env"):
        pytest.skip("rgsc.agents.ddpg.DDPG.for_env not available yet")
    config = ddpg.DDPGConfig(hidden_sizes=(32, 32), batch_size=32, learning_starts=32)
    agent = ddpg.DDPG.for_env(PENDULUM, config, seed=0)
    c = BanditCurriculum({"mass": MASSES}, seed=0)
    t0 = time.perf_counter()
    res = train_with_curriculum(agent, PENDULUM, c, "rgsc", budget_episodes=4, K=2, seed=0)
    assert res.episodes == 4 and len(res.history) == 2
    for h in res.history:
        assert h.probabilities.shape == (3,) and len(h.marginals) == 1
        assert np.isfinite(h.raw_payoff) and -1.0 <= h.scaled_payoff <= 1.0
    assert res.env_steps == 4 * 300
    assert all(np.isfinite(r["return"]) for r in res.curve)
    assert time.perf_counter() - t0 < 120
    # The TD-guided variant runs on the same agent API.
    c = BanditCurriculum({"mass": MASSES}, seed=1)
    res = train_with_curriculum(agent, PENDULUM, c, "td", budget_episodes=2, K=2, seed=1)
    assert len(res.history) == 1 and np.isfinite(res.bandit_steps[0]["td_pre"])


def test_env_physics_follow_curriculum():
    # The loop stages the physics before each reset; check on a real env it builds itself.
    agent = FakeAgent()
    env = gym.make(PENDULUM, mass=MASSES[0])
    train_with_curriculum(
        agent, PENDULUM, _pendulum_curriculum("joint", seed=7), "joint", 8, seed=7, env=env
    )
    assert env.unwrapped.physics["mass"] == agent.trained[-1][0]


_PINNED_SEEDS = [
    [295307185, 280407403], [673493652, 920240071], [621837639, 469765680], [862124188, 377605891]
]  # fmt: skip
_PINNED_ROW_KEYS = [
    "step", "index", "setting", "seeds", "return_pre", "return_post", "td_pre", "td_post",
    "payoff", "train_episodes", "eval_s", "train_s", "episodes_done",
]  # fmt: skip
_PINNED_PAYOFFS = {
    "rgsc": [299.39749945407436, 22.0117508739429, -1.3359573312363864, -0.7511570317221867],
    "td": [0.15372677567430415, 0.09957258870607788, 0.12237751676390562, 0.11273593536019177],
}
_PINNED_SCALED = {
    "rgsc": [0.0, -1.0, -1.0, -0.9965073810986793],
    "td": [0.0, -1.0, -0.15777784379966775, -0.616321575089281],
}


@pytest.mark.parametrize(
    "method, eta, final_pi",
    [
        ("rgsc", 0.2, [0.26306063887920134, 0.3684696805603993, 0.3684696805603993]),
        ("rgsc", 1.0, [0.17866637169665905, 0.4106668141516704, 0.4106668141516704]),
        ("td", 0.2, [0.30953212144121706, 0.34523393927939144, 0.34523393927939144]),
        ("td", 1.0, [0.2537188611278827, 0.37314056943605867, 0.37314056943605867]),
    ],
)
def test_loop_bandit_draws_the_pinned_settings_seeds_and_probabilities(method, eta, final_pi):
    """Bit for bit on this CPU: the loop's Algorithm 1 (η = 1 is eq. 2 as printed)."""
    c = make_curriculum(method, {"mass": MASSES}, seed=0, eta=eta)
    res = train_with_curriculum(FakeAgent(), PENDULUM, c, method, budget_episodes=8, K=2, seed=0)
    assert [r["index"] for r in res.bandit_steps] == [1, 0, 0, 0]
    assert [r["seeds"] for r in res.bandit_steps] == _PINNED_SEEDS
    assert [r["payoff"] for r in res.bandit_steps] == _PINNED_PAYOFFS[method]
    assert [h.scaled_payoff for h in res.history] == _PINNED_SCALED[method]
    assert res.history[-1].probabilities.tolist() == final_pi
    assert all(list(r) == _PINNED_ROW_KEYS for r in res.bandit_steps)  # the records' order
