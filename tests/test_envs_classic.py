"""Tests of the classic-control envs: rgsc/Pendulum-v0 and rgsc/CartPoleContinuous-v0."""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import rgsc  # noqa: F401  (registers the envs)
from rgsc.envs import SerialBatch, make_batch
from rgsc.envs.cartpole import CartPoleBatch, ContinuousCartPoleEnv
from rgsc.envs.pendulum import PendulumBatch, PendulumEnv
from rgsc.rollout import rollout

PEND = "rgsc/Pendulum-v0"
CART = "rgsc/CartPoleContinuous-v0"
PEND_SETTINGS = [{"mass": m} for m in (1.0, 4.5, 10.0)]
CART_SETTINGS = [
    {"cart_mass": c, "pole_mass": p} for c, p in ((1.0, 0.1), (3.0, 0.25), (5.0, 1.0), (0.5, 2.0))
]
ALL_SETTINGS = [(PEND, p) for p in PEND_SETTINGS] + [(CART, p) for p in CART_SETTINGS]
SETTING_IDS = [
    f"{eid.split('/')[1]}-{'-'.join(f'{v:g}' for v in p.values())}" for eid, p in ALL_SETTINGS
]


def _cart_controller(obs: np.ndarray, rng: np.random.Generator, noise: float) -> float:
    """A crude balancing rule with random flips: long episodes that still end at varied times."""
    push = 1.0 if obs[2] + 0.5 * obs[3] + 0.05 * obs[1] > 0 else -1.0
    return -push if rng.random() < noise else push


# --------------------------------------------------------------------------- Gymnasium equality


@pytest.mark.parametrize("seed", [0, 1, 7, 123])
def test_pendulum_matches_gymnasium_v1(seed):
    ref = gym.make("Pendulum-v1", max_episode_steps=300)
    env = gym.make(PEND)
    obs_ref, _ = ref.reset(seed=seed)
    obs, _ = env.reset(seed=seed)
    np.testing.assert_array_equal(obs, obs_ref)
    rng = np.random.default_rng(seed)
    for t in range(300):
        action = rng.uniform(-2.5, 2.5, size=1).astype(np.float32)  # beyond bounds: clipping
        obs_ref, r_ref, term_ref, trunc_ref, _ = ref.step(action)
        obs, r, term, trunc, _ = env.step(action)
        assert obs.dtype == np.float32 and obs.shape == (3,)
        np.testing.assert_allclose(obs, obs_ref, rtol=0, atol=1e-6)
        assert r == pytest.approx(r_ref, rel=1e-9, abs=1e-9)
        assert (term, trunc) == (term_ref, trunc_ref) == (False, t == 299)
    np.testing.assert_allclose(env.unwrapped.state, ref.unwrapped.state, rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 3, 42])
def test_cartpole_matches_gymnasium_v1(seed):
    ref = gym.make("CartPole-v1")
    env = gym.make(CART)
    obs_ref, _ = ref.reset(seed=seed)
    obs, _ = env.reset(seed=seed)
    np.testing.assert_array_equal(obs, obs_ref)
    rng = np.random.default_rng(seed)
    steps = 0
    while True:
        push = _cart_controller(obs, rng, noise=0.3)
        obs_ref, r_ref, term_ref, trunc_ref, _ = ref.step(int(push > 0))
        obs, r, term, trunc, _ = env.step(np.array([push], dtype=np.float32))
        steps += 1
        np.testing.assert_allclose(obs, obs_ref, rtol=0, atol=1e-6)
        assert (r, term, trunc) == (r_ref, term_ref, trunc_ref)
        if term or trunc:
            break
    assert steps > 20  # the comparison covered a real trajectory


def test_cartpole_action_scales_and_clips_force():
    ref = gym.make("CartPole-v1").unwrapped
    env = ContinuousCartPoleEnv()
    ref.force_mag = 4.0  # Gymnasium's action 1 then pushes with 4 N, our action 0.4
    ref.reset(seed=5)
    env.reset(seed=5)
    for _ in range(10):
        obs_ref, *_ = ref.step(1)
        obs, *_ = env.step(np.array([0.4]))
        np.testing.assert_allclose(obs, obs_ref, atol=1e-6)
    a, b = ContinuousCartPoleEnv(), ContinuousCartPoleEnv()
    a.reset(seed=1)
    b.reset(seed=1)
    np.testing.assert_array_equal(a.step([3.0])[0], b.step([1.0])[0])
    np.testing.assert_array_equal(a.step([-7.0])[0], b.step([-1.0])[0])


# --------------------------------------------------------------------------- Gymnasium API


def _check_env_strict(env, allowed: tuple[str, ...]) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    unexpected = [str(w.message) for w in caught if not any(a in str(w.message) for a in allowed)]
    assert not unexpected, unexpected


@pytest.mark.parametrize(("env_id", "physics"), ALL_SETTINGS, ids=SETTING_IDS)
def test_check_env(env_id, physics):
    # Pendulum keeps Pendulum-v1's torque range [-2, 2], which check_env flags as a mere
    # recommendation (Gymnasium's own Pendulum-v1 gets the same warning). Nothing else may warn.
    allowed = ("symmetric and normalized",) if env_id == PEND else ()
    _check_env_strict(gym.make(env_id, **physics).unwrapped, allowed)
    _check_env_strict(
        gym.make(env_id, render_mode="rgb_array", **physics),
        (*allowed, "different from the unwrapped version"),
    )


def test_spaces_and_registration():
    pend = gym.make(PEND)
    assert pend.spec.max_episode_steps == 300
    assert pend.action_space == gym.spaces.Box(-2.0, 2.0, (1,), np.float32)
    assert pend.observation_space.shape == (3,)
    cart = gym.make(CART)
    assert cart.spec.max_episode_steps == 500
    assert cart.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert cart.observation_space.shape == (4,)
    assert np.all(np.isfinite(cart.observation_space.high))
    for env in (pend, cart):
        for section in ("Description", "Action Space", "Observation Space", "Rewards"):
            assert f"## {section}" in type(env.unwrapped).__doc__
        for section in ("Starting State", "Episode End", "Arguments", "set_physics"):
            assert section in type(env.unwrapped).__doc__


# --------------------------------------------------------------------------- physics


def test_heavier_pendulum_accelerates_less_per_unit_torque():
    gains = []
    for mass in (0.5, 1.0, 4.5, 10.0):
        kicks = {}
        for u in (0.0, 2.0):
            env = PendulumEnv(mass=mass)
            env.reset(seed=11)
            env.state = np.array([2.0, 0.3])  # away from the speed clip
            env.step(np.array([u], dtype=np.float32))
            kicks[u] = env.state[1]
        gain = (kicks[2.0] - kicks[0.0]) / 2.0  # Δθ̇ per unit torque
        assert gain == pytest.approx(3.0 / mass * 0.05, rel=1e-6)  # 3u/(m l²) dt
        gains.append(gain)
    assert all(a > b > 0 for a, b in zip(gains, gains[1:], strict=False))


def test_heavier_cart_accelerates_less_per_unit_force():
    def cart_gain(cart_mass, pole_mass):
        dv = {}
        for a in (-1.0, 1.0):
            env = ContinuousCartPoleEnv(cart_mass=cart_mass, pole_mass=pole_mass)
            env.reset(seed=0)
            env.state = np.zeros(4)
            env.step(np.array([a]))
            dv[a] = env.state[1]
        return (dv[1.0] - dv[-1.0]) / 20.0  # Δẋ per newton

    for pole in (0.1, 1.0):
        gains = [cart_gain(c, pole) for c in (0.5, 1.0, 3.0, 5.0)]
        assert all(a > b > 0 for a, b in zip(gains, gains[1:], strict=False))
        for c, g in zip((0.5, 1.0, 3.0, 5.0), gains, strict=True):
            # Upright at rest: ẍ = 4F / (4M + m) for a uniform rod.
            assert g == pytest.approx(0.02 * 4.0 / (4.0 * c + pole), rel=1e-9)
    # The pole's mass loads the cart too.
    assert cart_gain(1.0, 0.1) > cart_gain(1.0, 1.0)


def test_cartpole_derived_quantities_follow_masses():
    env = gym.make(CART, cart_mass=3.0, pole_mass=0.5).unwrapped
    assert env.total_mass == pytest.approx(3.5)
    assert env.polemass_length == pytest.approx(0.25)
    env.set_physics(pole_mass=1.0)
    env.reset(seed=0)
    assert env.physics == {"cart_mass": 3.0, "pole_mass": 1.0}
    assert env.total_mass == pytest.approx(4.0)
    assert env.polemass_length == pytest.approx(0.5)


def _trajectory(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [np.append(obs, 0.0)]  # rows of (obs, reward)
    for a in actions:
        obs, r, term, _, _ = env.step(a)
        out.append(np.append(obs, r))
        if term:
            break
    return out


@pytest.mark.parametrize(
    ("env_id", "old", "new"),
    [
        (PEND, {"mass": 1.0}, {"mass": 10.0}),
        (CART, {"cart_mass": 1.0, "pole_mass": 0.1}, {"cart_mass": 5.0, "pole_mass": 1.0}),
    ],
)
def test_set_physics_takes_effect_at_next_reset(env_id, old, new):
    rng = np.random.default_rng(0)
    high = 2.0 if env_id == PEND else 1.0
    actions = [rng.uniform(-high, high, size=1).astype(np.float32) for _ in range(40)]
    env = gym.make(env_id, **old)
    env.reset(seed=3)
    first = [env.step(a)[0] for a in actions[:5]]
    env.unwrapped.set_physics(**new)
    assert env.unwrapped.physics == old  # staged, not in force
    rest = []
    for a in actions[5:]:
        obs, _, term, _, _ = env.step(a)
        rest.append(obs)
        if term:
            break
    expected = _trajectory(gym.make(env_id, **old), 3, actions)
    np.testing.assert_allclose(
        np.array(first + rest), np.array([e[:-1] for e in expected[1:]]), atol=1e-7
    )
    # At the next reset the new physics are in force and the dynamics are the new ones.
    got = _trajectory(env, 8, actions)
    assert env.unwrapped.physics == new
    want = _trajectory(gym.make(env_id, **new), 8, actions)
    np.testing.assert_allclose(np.array(got), np.array(want), atol=1e-7)
    assert not np.allclose(
        np.array(got[1:6]), np.array(_trajectory(gym.make(env_id), 8, actions)[1:6])
    )


def test_set_physics_partial_update_and_physics_copy():
    env = gym.make(CART).unwrapped
    env.set_physics(pole_mass=0.5)
    env.set_physics(cart_mass=2.0)
    env.reset()
    assert env.physics == {"cart_mass": 2.0, "pole_mass": 0.5}
    env.physics["cart_mass"] = 99.0  # a copy: no effect
    assert env.physics["cart_mass"] == 2.0
    assert gym.make(PEND).unwrapped.physics == {"mass": 1.0}


# --------------------------------------------------------------------------- bad input

BAD_VALUES = [-1.0, 0, float("nan"), float("inf"), -float("inf"), "heavy", None, True]


@pytest.mark.parametrize("bad", BAD_VALUES, ids=repr)
@pytest.mark.parametrize(
    ("env_id", "key"), [(PEND, "mass"), (CART, "cart_mass"), (CART, "pole_mass")]
)
def test_bad_physics_value_raises_naming_it(env_id, key, bad):
    pattern = rf"{key}.*{re.escape(repr(bad))}"
    with pytest.raises(ValueError, match=pattern):
        gym.make(env_id, **{key: bad})
    env = gym.make(env_id).unwrapped
    before = env.physics
    with pytest.raises(ValueError, match=pattern):
        env.set_physics(**{key: bad})
    env.reset(seed=0)
    assert env.physics == before  # nothing was staged
    batch_cls = PendulumBatch if env_id == PEND else CartPoleBatch
    with pytest.raises(ValueError, match=pattern):
        batch_cls([{}, {key: bad}])


@pytest.mark.parametrize(("env_id", "typo"), [(PEND, "masss"), (CART, "cartmass"), (CART, "mass")])
def test_unknown_physics_keyword_raises_naming_it(env_id, typo):
    with pytest.raises(ValueError, match=re.escape(repr(typo))):
        gym.make(env_id, **{typo: 2.0})
    with pytest.raises(ValueError, match=re.escape(repr(typo))):
        gym.make(env_id).unwrapped.set_physics(**{typo: 2.0})
    with pytest.raises(ValueError, match=re.escape(repr(typo))):
        make_batch(env_id, [{typo: 2.0}])


@pytest.mark.parametrize("env_id", [PEND, CART])
@pytest.mark.parametrize(
    "action", [np.zeros(2), np.zeros((2, 2)), np.zeros(0), [float("nan")], "left"], ids=repr
)
def test_bad_action_raises(env_id, action):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_bad_render_mode_and_batch_misuse():
    with pytest.raises(ValueError, match="human"):
        PendulumEnv(render_mode="human")
    with pytest.raises(ValueError, match="rgb"):
        ContinuousCartPoleEnv(render_mode="rgb")
    for batch in (PendulumBatch([{}, {}]), CartPoleBatch([{}, {}])):
        with pytest.raises(RuntimeError, match="reset"):
            batch.step(np.zeros((2, 1)))
        with pytest.raises(ValueError, match="seeds"):
            batch.reset([0])
        batch.reset([0, 1])
        with pytest.raises(ValueError, match="shape"):
            batch.step(np.zeros((3, 1)))
        with pytest.raises(ValueError, match="finite"):
            batch.step(np.array([[0.0], [np.nan]]))
    with pytest.raises(ValueError, match="at least one"):
        PendulumBatch([])


# --------------------------------------------------------------------------- seeding


@pytest.mark.parametrize(("env_id", "physics"), ALL_SETTINGS, ids=SETTING_IDS)
def test_reset_seed_reproduces(env_id, physics):
    env = gym.make(env_id, **physics)
    actions = [env.action_space.sample() for _ in range(30)]
    first = _trajectory(env, 17, actions)
    env.reset(seed=99)
    again = _trajectory(env, 17, actions)
    np.testing.assert_array_equal(np.array(first), np.array(again))
    other = env.reset(seed=18)[0]
    assert not np.array_equal(other, first[0])
    # The initial state does not depend on the physics: same seed, same start.
    np.testing.assert_array_equal(first[0][:-1], gym.make(env_id).reset(seed=17)[0])


# --------------------------------------------------------------------------- property test


@settings(max_examples=30, deadline=None)
@given(mass=st.floats(0.1, 20.0), seed=st.integers(0, 2**31 - 1))
def test_pendulum_observations_stay_finite(mass, seed):
    env = PendulumEnv(mass=mass)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(150):
        obs, r, *_ = env.step(rng.uniform(-2, 2, size=1))
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        assert obs in env.observation_space


@settings(max_examples=30, deadline=None)
@given(cart=st.floats(0.5, 10.0), pole=st.floats(0.05, 2.0), seed=st.integers(0, 2**31 - 1))
def test_cartpole_observations_stay_finite(cart, pole, seed):
    env = ContinuousCartPoleEnv(cart_mass=cart, pole_mass=pole)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(500):
        obs, r, term, *_ = env.step(rng.uniform(-1, 1, size=1))
        assert np.all(np.isfinite(obs)) and r == 1.0
        assert obs in env.observation_space
        if term:
            break


# --------------------------------------------------------------------------- batches


def _single_run(env_id, physics, seed, actions):
    """Step a gym.make env until done; per-step (obs, reward, term, trunc)."""
    env = gym.make(env_id, **physics)
    obs0, _ = env.reset(seed=seed)
    rows = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        rows.append((obs, r, term, trunc))
        if term or trunc:
            break
    return obs0, rows


def _check_batch_against_singles(env_id, physics, seeds, actions):
    """actions: (T, n, 1). Checks native and serial batches against single envs, per member."""
    native = make_batch(env_id, physics)
    serial = make_batch(env_id, physics, native=False)
    assert isinstance(serial, SerialBatch) and not isinstance(native, SerialBatch)
    n, steps = len(physics), actions.shape[0]
    singles = [_single_run(env_id, physics[i], seeds[i], actions[:, i]) for i in range(n)]
    obs_n, obs_s = native.reset(seeds), serial.reset(seeds)
    assert obs_n.dtype == np.float32 and obs_n.shape == (n, native.obs_dim)
    np.testing.assert_array_equal(obs_n, np.stack([s[0] for s in singles]))
    np.testing.assert_array_equal(obs_n, obs_s)
    for t in range(steps):
        out_n = native.step(actions[t])
        out_s = serial.step(actions[t])
        obs, rew, term, trunc = out_n
        assert obs.dtype == np.float32 and rew.dtype == np.float64
        assert term.dtype == bool and trunc.dtype == bool and rew.shape == (n,)
        np.testing.assert_allclose(out_n[0], out_s[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(out_n[1], out_s[1], rtol=0, atol=1e-9)
        np.testing.assert_array_equal(out_n[2], out_s[2])
        np.testing.assert_array_equal(out_n[3], out_s[3])
        for i, (_, rows) in enumerate(singles):
            if t < len(rows):
                s_obs, s_r, s_term, s_trunc = rows[t]
                np.testing.assert_allclose(obs[i], s_obs, rtol=0, atol=1e-6)
                assert rew[i] == pytest.approx(s_r, abs=1e-9)
                assert (term[i], trunc[i]) == (s_term, s_trunc)
            else:  # frozen: obs repeats, reward 0, flags stay
                s_obs, _, s_term, s_trunc = rows[-1]
                np.testing.assert_allclose(obs[i], s_obs, rtol=0, atol=1e-6)
                assert rew[i] == 0.0
                assert (term[i], trunc[i]) == (s_term, s_trunc)
        np.testing.assert_array_equal(native.done, term | trunc)
    return [len(rows) for _, rows in singles]


def test_pendulum_batch_matches_single_envs():
    physics = [{"mass": 1.0}, {"mass": 4.5}, {"mass": 10.0}, {}, {"mass": 0.3}]
    seeds = [0, 1, 2, 0, 99]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-3, 3, size=(302, len(physics), 1)).astype(np.float32)
    lengths = _check_batch_against_singles(PEND, physics, seeds, actions)
    assert lengths == [300] * len(physics)


def test_cartpole_batch_matches_single_envs_with_staggered_termination():
    physics = [
        {"cart_mass": c, "pole_mass": p}
        for c, p in ((1.0, 0.1), (3.0, 0.25), (5.0, 1.0), (0.5, 2.0), (1.0, 0.5), (3.0, 0.1))
    ]
    seeds = [0, 1, 2, 3, 4, 5]
    n = len(physics)
    # Actions come from a noisy controller run on the single envs' observations, so members
    # stay up for a while and fall at different times.
    rng = np.random.default_rng(1)
    noise = np.linspace(0.0, 0.45, n)
    actions = np.zeros((520, n, 1), dtype=np.float32)
    for i in range(n):
        env = gym.make(CART, **physics[i])
        obs, _ = env.reset(seed=seeds[i])
        for t in range(520):
            actions[t, i, 0] = _cart_controller(obs, rng, noise[i]) * rng.uniform(0.5, 1.0)
            obs, _, term, trunc, _ = env.step(actions[t, i])
            if term or trunc:
                break
    lengths = _check_batch_against_singles(CART, physics, seeds, actions)
    assert len(set(lengths)) >= 3, lengths  # terminations really are staggered
    assert min(lengths) < 500


@pytest.mark.parametrize(
    ("env_id", "cls", "steps", "low"),
    [(PEND, PendulumBatch, 300, -2.0), (CART, CartPoleBatch, 500, -1.0)],
)
def test_batch_attributes(env_id, cls, steps, low):
    batch = make_batch(env_id, [{}, {}, {}])
    assert type(batch) is cls
    assert batch.num_envs == 3 and batch.act_dim == 1
    assert batch.obs_dim == gym.make(env_id).observation_space.shape[0]
    assert batch.max_episode_steps == steps
    assert batch.action_low.dtype == np.float32 and batch.action_high.dtype == np.float32
    np.testing.assert_array_equal(batch.action_low, [low])
    np.testing.assert_array_equal(batch.action_high, [-low])
    assert batch.done.all()  # nothing running before reset
    batch.reset([1, 2, 3])
    assert not batch.done.any()
    assert batch.state.shape == (3, batch.obs_dim - (1 if env_id == PEND else 0))


@pytest.mark.parametrize("env_id", [PEND, CART])
def test_rollout_native_equals_serial(env_id):
    physics = [{}, {}] if env_id == PEND else [{"cart_mass": 3.0}, {"pole_mass": 1.0}]

    def policy(obs):
        return np.tanh(obs[:, -1:] + obs[:, :1])

    a = rollout(policy, env_id, physics, [4, 5])
    b = rollout(policy, env_id, physics, [4, 5], native=False)
    np.testing.assert_allclose(a.obs, b.obs, atol=1e-6)
    np.testing.assert_allclose(a.rewards, b.rewards, atol=1e-9)
    np.testing.assert_array_equal(a.alive, b.alive)


# --------------------------------------------------------------------------- rendering


@pytest.mark.parametrize(("env_id", "physics"), ALL_SETTINGS, ids=SETTING_IDS)
def test_render_rgb_array(env_id, physics):
    env = gym.make(env_id, render_mode="rgb_array", **physics)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3
    assert frame.min() != frame.max()
    assert frame.std() > 1.0


def test_render_grows_with_mass_and_none_mode_warns():
    def ink(**physics):
        env = PendulumEnv(render_mode="rgb_array", **physics)
        env.reset(seed=0)
        return int((env.render().sum(axis=2) < 600).sum())

    assert ink(mass=10.0) > ink(mass=1.0)
    env = PendulumEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
