"""The pymunk envs: rgsc/PymunkPendulum-v0 and rgsc/BallPush-v0."""

from __future__ import annotations

import hashlib
import math
import platform
import warnings

import gymnasium as gym
import numpy as np
import pymunk
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import rgsc.envs  # noqa: F401  (registers the ids)
from rgsc.envs import make_batch
from rgsc.envs.ball_push import BallPushEnv
from rgsc.envs.pymunk_pendulum import PymunkPendulumEnv, wrap_angle

PEND = "rgsc/PymunkPendulum-v0"
BALL = "rgsc/BallPush-v0"
SETTINGS = [(PEND, 0.5), (PEND, 1.0), (PEND, 10.0), (BALL, 2.0), (BALL, 6.0), (BALL, 10.0)]
IDS = [f"{e.split('/')[1]}-m{m:g}" for e, m in SETTINGS]


def make(env_id, **kw):
    return gym.make(env_id, **kw).unwrapped


def random_actions(env, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = env.action_space.low, env.action_space.high
    return rng.uniform(lo, hi, size=(n, *env.action_space.shape)).astype(np.float32)


def run(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out, rew = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        assert not term and not trunc
        out.append(obs)
        rew.append(r)
    return np.array(out), np.array(rew)


# -- reference controllers (test-only) ------------------------------------------------------


def swing_up(state, mass=1.0):
    """Energy pumping far from upright, PD near it (pendulum, theta from upright)."""
    th, w = float(state[0]), float(state[1])
    if abs(th) < 0.6 and abs(w) < 4.0:
        return [float(np.clip(-(10.0 * th + 2.0 * w) * mass, -2.0, 2.0))]
    energy = 0.5 * (mass / 3.0) * w * w + mass * 5.0 * math.cos(th)  # rod: I = m l^2 / 3
    target = mass * 5.0  # upright at rest
    return [float(np.clip(5.0 * (target - energy) * (1.0 if w >= 0 else -1.0), -2.0, 2.0))]


def ball_pd(obs, mass, kp=4.0, kd=4.0):
    """Mass-aware PD: desired acceleration kp * error - kd * velocity, as a force."""
    goal, pos, vel = obs[:2], obs[2:4], obs[4:6]
    return np.clip(mass * (kp * (goal - pos) - kd * vel) / BallPushEnv.MAX_FORCE, -1.0, 1.0)


# -- API ------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized.*")
@pytest.mark.parametrize(("env_id", "mass"), SETTINGS, ids=IDS)
def test_check_env(env_id, mass):
    check_env(make(env_id, mass=mass, render_mode="rgb_array"), skip_render_check=False)
    check_env(make(env_id, mass=mass))


@pytest.mark.parametrize(("env_id", "mass"), SETTINGS, ids=IDS)
def test_reset_reproducible_and_bit_identical(env_id, mass):
    a, b = make(env_id, mass=mass), make(env_id, mass=mass)
    acts = random_actions(a, 60, seed=1)
    oa, ra = run(a, 7, acts)
    ob, rb = run(b, 7, acts)
    assert np.array_equal(oa, ob) and np.array_equal(ra, rb)
    # A used env reset with the same seed starts and continues exactly as before.
    oa2, ra2 = run(a, 7, acts)
    assert np.array_equal(oa, oa2) and np.array_equal(ra, ra2)
    # Other seeds give other starts.
    assert not np.array_equal(a.reset(seed=8)[0], oa[0])
    assert np.all(np.isfinite(oa)) and oa.dtype == np.float32


def test_pendulum_observation_and_state():
    env = make(PEND)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (2,) and env.state.shape == (2,)
    assert np.allclose(obs, env.state, atol=1e-6)
    for a in random_actions(env, 100, seed=3):
        obs, r, *_ = env.step(a)
        assert -math.pi <= env.state[0] < math.pi
        assert abs(env.state[1]) <= env.MAX_SPEED
        assert r <= 0.0
    # Upright at rest, no torque: zero cost; the reward uses the state before the step.
    env.reset(options={"state": (0.0, 0.0)})
    assert env.step([0.0])[1] == 0.0
    assert wrap_angle(math.pi) == -math.pi and wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_pendulum_start_distribution():
    env = make(PEND)
    starts = np.array([env.reset(seed=s)[0] for s in range(300)])
    assert starts[:, 0].min() < -2.8 and starts[:, 0].max() > 2.8
    assert np.all(np.abs(starts[:, 1]) <= 1.0)


def test_pendulum_gravity_matches_gym_scale():
    """From rest at theta0, with no torque, theta'' = 3 g / (2 l) sin(theta0) = 15 sin(theta0)."""
    env = make(PEND)
    for th0 in (0.3, 1.0, 2.0):
        env.reset(options={"state": (th0, 0.0)})
        env.step([0.0])
        assert env.state[1] / env.DT == pytest.approx(15.0 * math.sin(th0), rel=0.05)


def test_pendulum_speed_limit_and_spin():
    env = make(PEND, mass=0.2)
    env.reset(seed=0)
    speeds = [abs(env.step([2.0])[0][1]) for _ in range(100)]
    assert max(speeds) == pytest.approx(8.0)  # it spins up to the limit and stays there


def test_ball_push_info_and_bounds():
    env = make(BALL)
    obs, info = env.reset(seed=0)
    assert info["distance"] == pytest.approx(np.linalg.norm(obs[:2] - obs[2:4]), abs=1e-5)
    assert np.all(obs[4:] == 0.0)  # at rest
    for a in random_actions(env, 200, seed=0):
        obs, r, _, _, info = env.step(a)
        assert info["distance"] == pytest.approx(np.linalg.norm(obs[:2] - obs[2:4]), abs=1e-5)
        assert r == pytest.approx(-info["distance"] - 0.01 * float(np.sum(np.clip(a, -1, 1) ** 2)))
        assert np.all(np.abs(obs[2:4]) < BallPushEnv.HALF_SIZE - 0.4)  # the walls hold
        assert env.observation_space.contains(obs)


# -- physics --------------------------------------------------------------------------------


def test_pendulum_heavier_means_less_torque_acceleration():
    """Torque-induced change of theta_dot in one step, (+2) minus (0), scales as 1 / mass."""
    gains = {}
    for m in (1.0, 2.0, 5.0, 10.0):
        dw = []
        for u in (0.0, 2.0):
            env = make(PEND, mass=m)
            env.reset(seed=0, options={"state": (0.3, 0.0)})
            env.step([u])
            dw.append(env.state[1])
        gains[m] = dw[1] - dw[0]
        # Gravity's part does not depend on the mass, as in the gym pendulum.
        assert dw[0] == pytest.approx(15.0 * math.sin(0.3) * env.DT, rel=0.05)
    assert gains[1.0] > gains[2.0] > gains[5.0] > gains[10.0] > 0.0
    # 3 u / (m l^2) * dt = 0.3 / m
    for m, g in gains.items():
        assert g * m == pytest.approx(0.3, rel=0.03)
    # The same happens from a random start with the same seed (same start for every mass).
    diffs = []
    for m in (1.0, 10.0):
        d = []
        for u in (0.0, 2.0):
            env = make(PEND, mass=m)
            env.reset(seed=11)
            env.step([u])
            d.append(env.state[1])
        diffs.append(d[1] - d[0])
    assert diffs[0] > 5.0 * diffs[1]


def test_ball_heavier_means_less_acceleration():
    vel = {}
    for m in (2.0, 4.0, 10.0):
        env = make(BALL, mass=m)
        env.reset(seed=0, options={"ball": (0.0, 0.0), "goal": (3.0, 3.0)})
        obs, *_ = env.step([1.0, 0.0])
        vel[m] = obs[4]
        assert obs[5] == 0.0
    assert vel[2.0] > vel[4.0] > vel[10.0] > 0.0
    for m, v in vel.items():  # F dt / m, less a little drag
        assert v * m == pytest.approx(BallPushEnv.MAX_FORCE * BallPushEnv.DT, rel=0.03)


def test_ball_drag_slows_a_coasting_ball():
    env = make(BALL, mass=2.0)
    env.reset(seed=0, options={"ball": (-3.0, 0.0), "goal": (3.0, 3.0)})
    for _ in range(5):
        obs, *_ = env.step([1.0, 0.0])
    v0 = obs[4]
    for _ in range(20):  # one second coasting
        obs, *_ = env.step([0.0, 0.0])
    assert obs[4] == pytest.approx(v0 * math.exp(-0.5), rel=0.02)
    nodrag = BallPushEnv(mass=2.0, drag=0.0)
    nodrag.reset(seed=0, options={"ball": (-3.0, 0.0), "goal": (3.0, 3.0)})
    nodrag.step([1.0, 0.0])
    v = nodrag.step([0.0, 0.0])[0][4]
    assert nodrag.step([0.0, 0.0])[0][4] == v


@pytest.mark.parametrize(("env_id", "mass"), [(PEND, 1.0), (BALL, 2.0)])
def test_set_physics_takes_effect_at_next_reset(env_id, mass):
    new = 7.0
    env, ref, fresh = make(env_id, mass=mass), make(env_id, mass=mass), make(env_id, mass=new)
    acts = random_actions(env, 40, seed=2)
    env.reset(seed=5)
    ref.reset(seed=5)
    for i, a in enumerate(acts):
        if i == 10:
            env.set_physics(mass=new)
            assert env.physics == {"mass": mass}  # staged, not in force
        assert np.array_equal(env.step(a)[0], ref.step(a)[0])  # mid-episode: unchanged
    assert env.physics == {"mass": mass}
    env.reset(seed=9)
    assert env.physics == {"mass": new}
    oe, re = run(env, 9, acts)
    of, rf = run(fresh, 9, acts)
    assert np.array_equal(oe, of) and np.array_equal(re, rf)


@pytest.mark.parametrize("env_id", [PEND, BALL])
@pytest.mark.parametrize("bad", [-1.0, 0.0, float("nan"), float("inf"), "heavy", None, True])
def test_bad_mass_raises(env_id, bad):
    with pytest.raises(ValueError, match="mass"):
        gym.make(env_id, mass=bad)
    env = make(env_id)
    with pytest.raises(ValueError, match="mass"):
        env.set_physics(mass=bad)
    env.reset(seed=0)
    assert env.physics == make(env_id).physics  # nothing staged


@pytest.mark.parametrize("env_id", [PEND, BALL])
def test_bad_keyword_and_action_raise(env_id):
    with pytest.raises(ValueError, match="length"):
        gym.make(env_id, length=2.0)
    env = make(env_id)
    with pytest.raises(ValueError, match="friction"):
        env.set_physics(friction=0.3)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    for bad in (np.zeros(n + 1), np.zeros((2, 2)), [np.nan] * n, "push"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    with pytest.raises(RuntimeError):
        make(env_id).step(np.zeros(n))


def test_ball_push_bad_drag_and_options():
    for bad in (-0.1, float("nan"), "x"):
        with pytest.raises(ValueError, match="drag"):
            BallPushEnv(drag=bad)
    env = make(BALL)
    with pytest.raises(ValueError, match="ball"):
        env.reset(options={"ball": (9.0, 0.0)})
    with pytest.raises(ValueError, match="state"):
        make(PEND).reset(options={"state": (0.0,)})


@pytest.mark.parametrize("env_id", [PEND, BALL])
@settings(max_examples=25, deadline=None)
@given(mass=st.floats(0.1, 20.0), seed=st.integers(0, 2**31 - 1))
def test_observations_stay_finite(env_id, mass, seed):
    env = make(env_id, mass=mass)
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    rng = np.random.default_rng(seed)
    lo, hi = env.action_space.low, env.action_space.high
    for _ in range(60):
        a = rng.uniform(1.5 * lo, 1.5 * hi).astype(np.float32)  # out of bounds gets clipped
        obs, r, *_ = env.step(a)
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        assert env.observation_space.contains(obs)


# -- solvability ----------------------------------------------------------------------------


@pytest.mark.parametrize("mass", [2.0, 10.0])
def test_ball_push_reachable_by_pd(mass):
    env = make(BALL, mass=mass)
    steps = gym.spec(BALL).max_episode_steps
    finals, arrivals = [], []
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        arrived = None
        for t in range(steps):
            obs, _, _, _, info = env.step(ball_pd(obs, mass))
            if arrived is None and info["distance"] < 0.2:
                arrived = t
        finals.append(info["distance"])
        arrivals.append(steps if arrived is None else arrived)
    assert max(finals) < 0.02  # parked on the goal, well under the paper's best error (~0.2)
    assert max(arrivals) < 0.8 * steps  # with time to spare


def test_ball_push_error_scale_of_doing_nothing():
    """A policy that does nothing scores the paper's 'bad' error scale (~4-5 plane units)."""
    env = make(BALL, mass=6.0)
    d = []
    for seed in range(300):
        env.reset(seed=seed)
        for _ in range(3):
            *_, info = env.step([0.0, 0.0])
        d.append(info["distance"])
    assert 3.5 < np.mean(d) < 5.0


def test_pymunk_pendulum_swing_up_and_balance():
    env = make(PEND, mass=1.0)
    steps = gym.spec(PEND).max_episode_steps
    for seed in range(6):
        env.reset(seed=seed)
        dev = []
        for _ in range(steps):
            env.step(swing_up(env.state))
            dev.append(abs(env.state[0]))
        # The paper's success criterion: within 15 degrees over the last 100 steps.
        assert max(dev[-100:]) < math.radians(15)


def test_heavy_pendulum_cannot_swing_straight_up():
    """At mass 10 the torque limit (2) is far below the gravity torque (m g l / 2 = 50)."""
    env = make(PEND, mass=10.0)
    env.reset(options={"state": (math.pi - 0.1, 0.0)})  # hanging down
    for _ in range(20):
        env.step([2.0])
    assert abs(env.state[0]) > math.pi / 2


# -- batch and render -----------------------------------------------------------------------


@pytest.mark.parametrize(("env_id", "masses"), [(PEND, [1.0, 4.0, 10.0]), (BALL, [2.0, 5.0, 10.0])])
def test_serial_batch_equals_single_envs(env_id, masses):
    physics = [{"mass": m} for m in masses]
    seeds = [3, 4, 5]
    batch = make_batch(env_id, physics)
    steps = 50
    singles = [make(env_id, **p) for p in physics]
    acts = random_actions(singles[0], steps * len(masses), seed=0).reshape(steps, len(masses), -1)
    obs = batch.reset(seeds)
    for i, (env, s) in enumerate(zip(singles, seeds, strict=True)):
        assert np.array_equal(obs[i], env.reset(seed=s)[0])
    for t in range(steps):
        obs, rew, term, trunc = batch.step(acts[t])
        for i, env in enumerate(singles):
            o, r, *_ = env.step(acts[t, i])
            assert np.array_equal(obs[i], o) and rew[i] == r
        assert not term.any() and not trunc.any()


@pytest.mark.parametrize(("env_id", "mass"), SETTINGS, ids=IDS)
def test_render(env_id, mass):
    env = make(env_id, mass=mass, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.high)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 100 and frame.shape[1] > 100
    assert len(np.unique(frame.reshape(-1, 3)[::37], axis=0)) > 3  # not uniform
    other = make(env_id, mass=mass, render_mode="rgb_array")
    other.reset(seed=1)
    assert not np.array_equal(frame, other.render())  # the picture follows the state
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        quiet = make(env_id, mass=mass)
        quiet.reset(seed=0)
        assert quiet.render() is None


# -- pendulum: energy and the pivot joint ---------------------------------------------------
#
# The rigid rod's mechanical energy about the pivot, from the env's own state and constants:
# E = (1/2) (m l^2 / 3) theta_dot^2 + m g (l / 2) cos(theta). The tests below use E in units
# of m g l / 2 (hanging at rest -1, upright at rest +1), which makes them mass-free.
#
# Chipmunk integrates each substep of h = DT / SUBSTEPS with semi-implicit (symplectic) Euler.
# Its energy is not constant: it oscillates about a modified energy E~ that the scheme keeps,
# with |E - E~| <= (h / 2) |theta_dot| |dV/dtheta| + O(h^2) <= (h / 2) MAX_SPEED (in these
# units, |dV/dtheta| <= 1). So if nothing adds energy (E~ does not grow), E can rise above its
# start by at most twice that, h * MAX_SPEED (0.08 at h = 0.01), however long the run.
# The pivot joint holds the rod's centre at l / 2 only up to an error: every position update
# moves the centre along its tangent, off the circle by (l / 2) (theta_dot h)^2 / 2, and the
# joint's error correction removes the fraction 1 - error_bias**h of the error per substep
# (error_bias: the fraction left after 1 s), so the error settles below their ratio.

PEND_SHAPES = [(0.5, 1.0), (1.0, 1.0), (10.0, 1.0), (1.0, 2.0)]
SHAPE_IDS = [f"m{m:g}-l{length:g}" for m, length in PEND_SHAPES]


def pendulum(mass, length=1.0, **consts):
    """The registered env, or the same class with another rod length (or substeps)."""
    if length == 1.0 and not consts:
        return make(PEND, mass=mass)
    cls = type("PymunkPendulumVariant", (PymunkPendulumEnv,), {"LENGTH": length, **consts})
    return cls(mass=mass)


def rod_energy(env):
    """Mechanical energy of the rigid rod about the pivot, in units of m g l / 2."""
    th, w = float(env.state[0]), float(env.state[1])
    m, g, length = env.mass, env.GRAVITY, env.LENGTH
    e = 0.5 * (m * length**2 / 3.0) * w * w + m * g * (length / 2.0) * math.cos(th)
    return e / (m * g * length / 2.0)


def energy_tolerance(env):
    """The symplectic-Euler bound h * MAX_SPEED on a rise of ``rod_energy``."""
    return env.DT / env.SUBSTEPS * env.MAX_SPEED


def joint_error(env):
    """|distance of the rod's centre from the pivot - l / 2|."""
    return abs(math.hypot(*env._body.position) - env.LENGTH / 2.0)


def joint_tolerance(env):
    h, half = env.DT / env.SUBSTEPS, env.LENGTH / 2.0
    bias = pymunk.PivotJoint(pymunk.Body(), pymunk.Body(), (0.0, 0.0)).error_bias
    return half * (env.MAX_SPEED * h) ** 2 / 2.0 / (1.0 - bias**h)


# Near the top (at rest and at the speed limit), at the bottom at the limit, and the starts
# whose energy swings most (horizontal, moving up at 4 rad/s).
HARD_STARTS = [
    (0.0, 0.0), (1e-3, 0.0), (-0.05, 0.0), (0.05, 8.0), (-0.05, -8.0), (0.0, 8.0),
    (math.pi - 0.05, 8.0), (-math.pi, -8.0), (math.pi / 2, -4.0), (-math.pi / 2, 4.0),
]  # fmt: skip


def coast(env, start, steps):
    """Start at ``start``, no torque for ``steps``; the largest rise of energy and joint error."""
    env.reset(options={"state": start})
    e0, rise, err = rod_energy(env), 0.0, joint_error(env)
    for _ in range(steps):
        env.step([0.0])
        rise, err = max(rise, rod_energy(env) - e0), max(err, joint_error(env))
    return rise, err


@pytest.mark.parametrize(("mass", "length"), PEND_SHAPES, ids=SHAPE_IDS)
def test_pymunk_pendulum_zero_torque_never_gains_energy(mass, length):
    env = pendulum(mass, length)
    rng = np.random.default_rng(0)
    starts = HARD_STARTS + [
        (rng.uniform(-math.pi, math.pi), rng.uniform(-env.MAX_SPEED, env.MAX_SPEED))
        for _ in range(12)
    ]
    episode = gym.spec(PEND).max_episode_steps
    results = [coast(env, s, episode) for s in starts]
    results += [coast(env, s, 2000) for s in ((1e-3, 0.0), (0.0, 8.0))]  # long runs
    worst = max(r for r, _ in results)
    # Measured 0.034 (l = 1, every mass) and 0.022 (l = 2) at h = 0.01; the bound is 0.08.
    assert worst <= energy_tolerance(env), worst


def test_pymunk_pendulum_energy_rise_is_integration_error():
    """The rise halves when h halves: it is the integrator's O(h) wobble, not an energy source."""
    rises = [coast(pendulum(1.0, SUBSTEPS=n), (math.pi / 2, -4.0), 40)[0] for n in (5, 10, 20)]
    assert rises[0] > rises[1] > rises[2] > 0.0
    assert rises[1] / rises[0] == pytest.approx(0.5, abs=0.05)
    assert rises[2] / rises[1] == pytest.approx(0.5, abs=0.05)


@pytest.mark.parametrize("torque", [2.0, -2.0])
@pytest.mark.parametrize(
    ("mass", "length"), [(0.2, 1.0), *PEND_SHAPES], ids=["m0.2-l1", *SHAPE_IDS]
)
def test_pymunk_pendulum_rod_stays_on_its_pivot(mass, length, torque):
    env = pendulum(mass, length)
    env.reset(seed=0)
    err, at_limit = joint_error(env), 0
    for _ in range(2000):
        env.step([torque])
        err = max(err, joint_error(env))
        at_limit += abs(env.state[1]) == env.MAX_SPEED
    # Measured at most 0.013 (l = 1) and 0.025 (l = 2); the bounds are 0.026 and 0.052.
    assert err <= joint_tolerance(env), err
    if mass <= 0.5 and length == 1.0:
        assert at_limit > 500  # light rods spin at the speed limit for much of the run


def test_pymunk_pendulum_released_at_the_speed_limit_slows_down():
    """Driven to the speed limit and then left alone, the rod does not spin on at the limit
    gaining energy: the limit stops binding within a few steps and the energy only falls."""
    env = pendulum(1.0)
    env.reset(options={"state": (math.pi - 0.1, 7.9)})
    at_limit = 0
    for _ in range(100):
        env.step([2.0])
        at_limit += abs(env.state[1]) == env.MAX_SPEED
    assert at_limit > 10  # the limit engaged
    e0, energies, limit_steps, err = rod_energy(env), [], [], 0.0
    for t in range(2000):
        env.step([0.0])
        energies.append(rod_energy(env))
        err = max(err, joint_error(env))
        if abs(env.state[1]) == env.MAX_SPEED:
            limit_steps.append(t)
    assert max(energies) <= e0 + energy_tolerance(env)
    assert limit_steps and max(limit_steps) < 20  # measured: the last at step 5
    assert min(t for t, e in enumerate(energies) if e < 1.0) < 50  # no longer over the top
    assert abs(env.state[1]) < env.MAX_SPEED / 2
    assert err <= joint_tolerance(env), err


def test_pymunk_pendulum_damps_fast_swings():
    """Chipmunk's velocity-level joint solve takes energy out of fast swings, hardly of slow."""

    def first_pass_loss(theta0):
        env = pendulum(1.0)
        env.reset(options={"state": (theta0, 0.0)})
        e0 = rod_energy(env)
        env.step([0.0])
        w = env.state[1]
        while env.state[1] * w > 0.0:  # on to the far turning point, once through the bottom
            env.step([0.0])
        return e0 - rod_energy(env)

    # Measured 0.154 (7.5 rad/s at the bottom), 0.034 (5.4 rad/s) and 0.0002 (2 rad/s).
    assert 0.1 < first_pass_loss(0.3) < 0.2
    assert 0.02 < first_pass_loss(math.pi / 2) < 0.05
    assert 0.0 <= first_pass_loss(2.6) < 0.003


# Digests of rgsc/PymunkPendulum-v0 trajectories (observations and rewards, seed 123, random
# torques with 100 steps of full torque that drive the light rod to the speed limit), taken
# with pymunk 7.4.0 on x86_64 from the code the committed records were made with. v0's
# dynamics must never change: a fix goes into a new env version.
V0_DIGESTS = {0.2: "be6a3b9e27d2028e", 1.0: "29d9f944221a7cb8", 10.0: "50d4ce66d16e1387"}


@pytest.mark.skipif(
    pymunk.version != "7.4.0" or platform.machine() != "x86_64",
    reason="the digests belong to pymunk 7.4.0 on x86_64; another build may round differently",
)
@pytest.mark.parametrize("mass", sorted(V0_DIGESTS))
def test_pymunk_pendulum_v0_trajectory_is_unchanged(mass):
    env = make(PEND, mass=mass)
    acts = np.random.default_rng(123).uniform(-2.0, 2.0, size=(300, 1)).astype(np.float32)
    acts[100:200] = 2.0
    obs, _ = env.reset(seed=123)
    digest = hashlib.sha256(obs.tobytes())
    for a in acts:
        obs, r, *_ = env.step(a)
        digest.update(obs.tobytes())
        digest.update(np.float64(r).tobytes())
    assert digest.hexdigest()[:16] == V0_DIGESTS[mass]
