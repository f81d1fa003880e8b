"""DDPG: networks, config validation, determinism, PER path, persistence, and that it learns."""

from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

import rgsc  # noqa: F401  (registers the envs)
from rgsc.agents import (
    DDPG,
    DDPGConfig,
    GaussianNoise,
    NoNoise,
    OrnsteinUhlenbeckNoise,
    Policy,
    TrainResult,
    load_policy,
)
from rgsc.agents.networks import Actor, Critic
from rgsc.agents.optim import FastAdam
from rgsc.rollout import rollout
from rgsc.training import train

ENV = "rgsc/Pendulum-v0"
EVAL_SEEDS = list(range(10_000, 10_006))

#: A small, quick configuration for tests that train.
SMALL = dict(hidden_sizes=(64, 64), batch_size=32, learning_starts=32)


def make_env(mass: float = 1.0) -> gym.Env:
    env = gym.make(ENV)
    env.unwrapped.set_physics(mass=mass)
    return env


def params(agent: DDPG) -> list[torch.Tensor]:
    nets = (agent.actor, agent.critic, agent.actor_target, agent.critic_target)
    return [t for net in nets for t in net.state_dict().values()]


def eval_return(policy, mass: float = 1.0) -> float:
    return float(rollout(policy, ENV, [{"mass": mass}] * 6, EVAL_SEEDS).returns.mean())


# -- networks ------------------------------------------------------------------------------


def test_network_shapes_and_init_ranges():
    agent = DDPG.for_env(ENV, DDPGConfig(device="cpu"), seed=0)
    a, c = agent.actor, agent.critic
    assert [layer.weight.shape for layer in (*a.hidden, a.out)] == [(400, 3), (300, 400), (1, 300)]
    assert c.fc_obs.weight.shape == (400, 3)
    # The action joins at the second layer: W [h1; a] stored as W_h (300x400) and W_a (300x1).
    assert c.joint_h.weight.shape == (300, 400) and c.joint_a.weight.shape == (300, 1)
    assert c.joint_a.bias is None
    assert c.out.weight.shape == (1, 300)
    joint = 1.0 / np.sqrt(401)
    checks = [
        (t, 1.0 / np.sqrt(layer.in_features))
        for layer in (*a.hidden, c.fc_obs)
        for t in (layer.weight, layer.bias)
    ]
    checks += [(c.joint_h.weight, joint), (c.joint_h.bias, joint), (c.joint_a.weight, joint)]
    for t, bound in checks:
        assert t.abs().max() <= bound
        assert t.abs().max() > 0.9 * bound  # really spread over the fan-in range
    for layer in (a.out, c.out):
        for t in (layer.weight, layer.bias):
            assert t.abs().max() <= 3e-3
    obs = torch.randn(7, 3)
    assert a(obs).shape == (7, 1)
    assert c(obs, torch.randn(7, 1)).shape == (7, 1)
    # Targets start as exact copies and are not trained by backprop.
    for net, target in ((a, agent.actor_target), (c, agent.critic_target)):
        for x, y in zip(net.state_dict().values(), target.state_dict().values(), strict=True):
            assert torch.equal(x, y)
    assert not any(p.requires_grad for p in agent.actor_target.parameters())


def test_deeper_critic_and_asymmetric_bounds():
    c = Critic(4, 2, (32, 16, 8), generator=torch.Generator().manual_seed(0))
    assert c(torch.zeros(3, 4), torch.zeros(3, 2)).shape == (3, 1)
    actor = Actor(4, 2, [-1.0, 0.0], [3.0, 1.0], (8, 8), generator=torch.Generator())
    with torch.no_grad():
        actor.out.weight.fill_(10.0)
        out = torch.cat([actor(torch.full((1, 4), v)) for v in (-100.0, 100.0)])
    assert torch.all(out[:, 0] >= -1.0) and torch.all(out[:, 0] <= 3.0)
    assert torch.all(out[:, 1] >= 0.0) and torch.all(out[:, 1] <= 1.0)


def test_actor_output_within_bounds():
    agent = DDPG.for_env(ENV, DDPGConfig(device="cpu"), seed=1)
    with torch.no_grad():  # saturate the tanh
        agent.actor.out.weight.mul_(1e4)
    obs = np.random.default_rng(0).normal(scale=100.0, size=(256, 3)).astype(np.float32)
    for explore in (False, True):
        act = agent.act(obs, explore=explore)
        assert act.shape == (256, 1) and act.dtype == np.float32
        assert np.all(np.abs(act) <= 2.0)
    pol = agent.policy()
    a = pol(obs)
    assert a.shape == (256, 1) and np.all(np.abs(a) <= 2.0)
    assert np.abs(a).max() > 1.99  # really saturated, and scaled by the bound
    assert pol(obs[0]).shape == (1,)


# -- config --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("actor_lr", -1e-4),
        ("critic_lr", 0.0),
        ("gamma", 1.5),
        ("tau", 0.0),
        ("batch_size", 0),
        ("batch_size", 64.5),
        ("buffer_size", True),
        ("hidden_sizes", (400,)),
        ("hidden_sizes", (400, -3)),
        ("noise", "pink"),
        ("ou_sigma", -0.3),
        ("ou_dt", 0.0),
        ("learning_starts", 0),
        ("updates_per_step", -1),
        ("critic_weight_decay", float("nan")),
        ("per_alpha", -0.1),
        ("per_beta0", 1.2),
        ("per_beta_steps", 0),
        ("per_eps", 0.0),
        ("prioritized", "yes"),
        ("device", "gpu"),
        ("torch_threads", 0),
        ("grad", "fast"),
    ],
)
def test_bad_config_raises_naming_field(field, value):
    with pytest.raises(ValueError, match=field):
        DDPGConfig(**{field: value})


def test_config_defaults_and_round_trip():
    c = DDPGConfig()
    assert (c.actor_lr, c.critic_lr, c.gamma, c.tau) == (1e-4, 1e-3, 0.99, 0.001)
    assert (c.batch_size, c.buffer_size, c.hidden_sizes) == (64, 1_000_000, (400, 300))
    assert (c.noise, c.ou_theta, c.ou_sigma) == ("ou", 0.15, 0.3)
    assert c.critic_weight_decay == 0.0 and not c.prioritized
    d = json.loads(json.dumps(c.to_dict()))
    assert DDPGConfig.from_dict(d) == c
    with pytest.raises(ValueError, match="bogus"):
        DDPGConfig.from_dict({**d, "bogus": 1})
    for f in dataclasses.fields(DDPGConfig):
        assert isinstance(getattr(c, f.name), type(f.default)), f.name


# -- training ------------------------------------------------------------------------------


def test_train_episodes_result_and_truncation():
    agent = DDPG.for_env(ENV, DDPGConfig(device="cpu", **SMALL), seed=0)
    res = agent.train_episodes(make_env(), 2, seeds=[3, 4])
    assert isinstance(res, TrainResult)
    assert res.episode_returns.dtype == np.float64 and res.episode_returns.shape == (2,)
    assert res.episode_lengths.dtype == np.int64
    np.testing.assert_array_equal(res.episode_lengths, [300, 300])
    assert res.env_steps == 600 == agent.global_step
    assert res.updates == 600 - 32 + 1  # one per step once 32 transitions are stored
    assert res.td_errors.dtype == np.float64
    assert res.td_errors.shape == (res.updates * 32,)
    assert np.all(res.td_errors >= 0)
    # The time limit truncates but never terminates: no transition is stored as done.
    assert len(agent.buffer) == 600
    assert not agent.buffer.dones[:600].any()
    # An unwrapped env is cut at the registered length too.
    res2 = agent.train_episodes(make_env().unwrapped, 1, seeds=[5])
    assert res2.episode_lengths[0] == 300


def test_deterministic_bit_identical_weights():
    cfg = DDPGConfig(device="cpu", **SMALL)

    def run(seed: int) -> DDPG:
        agent = DDPG.for_env(ENV, cfg, seed=seed)
        agent.train_episodes(make_env(), 1, seeds=[11])
        return agent

    a, b, c = run(5), run(5), run(6)
    assert all(torch.equal(x, y) for x, y in zip(params(a), params(b), strict=True))
    assert not all(torch.equal(x, y) for x, y in zip(params(a), params(c), strict=True))
    # Adam's moment estimates too.
    sa, sb = a.critic_opt.state_dict()["state"], b.critic_opt.state_dict()["state"]
    assert all(torch.equal(sa[k]["exp_avg"], sb[k]["exp_avg"]) for k in sa)


@pytest.mark.parametrize(
    ("env_id", "episodes", "overrides"),
    [
        (ENV, 2, {}),
        (ENV, 2, {"hidden_sizes": (400, 300), "batch_size": 64, "learning_starts": 64}),
        (ENV, 2, {"prioritized": True, "critic_weight_decay": 1e-2}),
        (ENV, 2, {"hidden_sizes": (32, 24, 16), "batch_size": 37}),  # deeper; 1/37 inexact
        (ENV, 1, {"batch_size": 1, "learning_starts": 1}),  # falls back to autograd
        ("rgsc/BallPush-v0", 2, {"prioritized": True}),  # 2-d actions
        ("rgsc/CartPoleContinuous-v0", 8, {"batch_size": 20, "learning_starts": 20}),
    ],
)
def test_cpp_update_equals_autograd_bitwise(env_id, episodes, overrides, use_native, monkeypatch):
    """The default update, hand-written gradients in C++ (rgsc.agents.native), makes the
    autograd reference's bits over whole training runs."""
    from rgsc.agents import native

    use_native(True)
    calls = []
    learn = native.NativeLearner.learn
    monkeypatch.setattr(native.NativeLearner, "learn", lambda *a: calls.append(1) or learn(*a))

    def run(grad: str) -> tuple[DDPG, np.ndarray]:
        cfg = DDPGConfig(device="cpu", grad=grad, **{**SMALL, **overrides})
        agent = DDPG.for_env(env_id, cfg, seed=3)
        res = agent.train_episodes(gym.make(env_id), episodes, seeds=list(range(episodes)))
        return agent, res.td_errors

    (a, td_a), (m, td_m) = run("autograd"), run("manual")
    assert DDPGConfig().grad == "manual"
    assert a.num_updates == m.num_updates > 0
    assert len(calls) == (0 if overrides.get("batch_size") == 1 else m.num_updates)
    np.testing.assert_array_equal(td_a, td_m)
    assert all(torch.equal(x, y) for x, y in zip(params(a), params(m), strict=True))
    sa, sm = a.actor_opt.state_dict()["state"], m.actor_opt.state_dict()["state"]
    assert all(torch.equal(sa[k]["exp_avg_sq"], sm[k]["exp_avg_sq"]) for k in sa)


def assert_resumes_exactly(a: DDPG, seed: int) -> DDPG:
    """Snapshot ``a``, train it one more episode, and check that a fresh agent loaded from
    the snapshot trains that episode to the same bits; returns the fresh agent."""
    state = a.state_dict()
    ra = a.train_episodes(make_env(), 1, seeds=[seed])
    b = DDPG.for_env(ENV, a.config, seed=99)
    b.load_state_dict(state)
    rb = b.train_episodes(make_env(), 1, seeds=[seed])
    np.testing.assert_array_equal(ra.td_errors, rb.td_errors)
    assert all(torch.equal(x, y) for x, y in zip(params(a), params(b), strict=True))
    return b


def test_resume_from_state_dict_is_bit_exact():
    cfg = DDPGConfig(device="cpu", prioritized=True, **SMALL)
    a = DDPG.for_env(ENV, cfg, seed=2)
    a.train_episodes(make_env(), 1, seeds=[1])
    state = a.state_dict()
    b = assert_resumes_exactly(a, seed=2)
    assert a.global_step == b.global_step == 600
    other = DDPG.for_env(ENV, dataclasses.replace(cfg, tau=0.01), seed=2)
    with pytest.raises(ValueError, match="tau"):
        other.load_state_dict(state)


def test_per_path_runs_and_updates_priorities():
    cfg = DDPGConfig(device="cpu", prioritized=True, per_beta_steps=1000, **SMALL)
    agent = DDPG.for_env(ENV, cfg, seed=0)
    assert agent.beta() == pytest.approx(0.4)
    res = agent.train_episodes(make_env(), 1, seeds=[0])
    assert res.updates > 0 and np.all(np.isfinite(res.td_errors))
    leaves = agent.buffer.sum_tree[np.arange(len(agent.buffer))]
    # Replayed transitions got |TD| + eps priorities: no longer all at the initial max.
    assert len(np.unique(leaves)) > 10
    assert agent.buffer.sum_tree.total() == pytest.approx(leaves.sum(), rel=1e-9)
    assert agent.buffer.max_priority >= 1.0
    assert agent.beta() == pytest.approx(0.4 + 0.6 * 300 / 1000)


def test_td_errors_match_definition():
    agent = DDPG.for_env(ENV, DDPGConfig(device="cpu", **SMALL), seed=0)
    agent.train_episodes(make_env(), 1, seeds=[0])
    buf, n = agent.buffer, 50
    term = np.zeros(n, dtype=bool)
    term[::5] = True
    args = (buf.obs[:n], buf.actions[:n], buf.rewards[:n, 0], buf.next_obs[:n], term)
    td = agent.td_errors(*args)
    assert td.shape == (n,) and td.dtype == np.float64 and np.all(td >= 0)
    with torch.no_grad():
        o2 = torch.from_numpy(buf.next_obs[:n])
        q2 = agent.critic_target(o2, agent.actor_target(o2))[:, 0].numpy()
        q = agent.critic(torch.from_numpy(buf.obs[:n]), torch.from_numpy(buf.actions[:n]))
    y = buf.rewards[:n, 0] + 0.99 * (1 - term) * q2
    np.testing.assert_allclose(td, np.abs(y - q[:, 0].numpy()), rtol=1e-5, atol=1e-5)


def test_save_load_policy_round_trip(tmp_path):
    agent = DDPG.for_env(ENV, DDPGConfig(device="cpu", **SMALL), seed=0)
    agent.train_episodes(make_env(mass=3.0), 1, seeds=[0])
    path = tmp_path / "policy"
    agent.save_policy(path, env_id=ENV, physics={"mass": 3.0})
    assert sorted(p.name for p in path.iterdir()) == ["actor.pt", "policy.json"]
    meta = json.loads((path / "policy.json").read_text())
    assert meta["env_id"] == ENV and meta["physics"] == {"mass": 3.0}
    assert meta["obs_dim"] == 3 and meta["act_dim"] == 1 and meta["hidden_sizes"] == [64, 64]
    assert meta["action_high"] == [2.0] and meta["config"]["batch_size"] == 32
    loaded = load_policy(path)
    assert isinstance(loaded, Policy)
    obs = np.random.default_rng(1).normal(size=(100, 3)).astype(np.float32)
    np.testing.assert_array_equal(loaded(obs), agent.policy()(obs))
    # A run folder holding the policy as policy/ (a record, `rgsc train --out`) loads too.
    np.testing.assert_array_equal(load_policy(tmp_path)(obs), agent.policy()(obs))
    # Overwriting is atomic and leaves no temp files behind.
    agent.save_policy(path, env_id=ENV, physics={"mass": 3.0})
    assert sorted(p.name for p in path.iterdir()) == ["actor.pt", "policy.json"]
    with pytest.raises(FileNotFoundError):
        load_policy(tmp_path / "nothing")


def test_train_one_setting_is_the_sweeps_fixed_run():
    """``train`` is the sweep's loop: its curve has a record's columns and numbers."""
    from rgsc.curriculum import FixedCurriculum, train_with_curriculum

    cfg = DDPGConfig(device="cpu", **SMALL)
    seen = []
    agent, res = train(
        ENV, {"mass": 2.0}, 500, seed=0, config=cfg, eval_every=300,
        eval_hook=lambda a, episode: seen.append((episode, a.global_step)) or a.global_step,
    )  # fmt: skip
    assert agent.global_step == 600  # whole episodes
    assert [row["episode"] for row in res.curve] == [1, 2]
    assert [row["env_step"] for row in res.curve] == [300, 600]
    columns = ["episode", "env_step", "setting_index", "setting", "mass", "return", "length"]
    assert list(res.curve[0]) == [*columns, "bandit_step", "wall_time"]
    assert seen == [(1, 300), (2, 600)] and res.evals == [(1, 300), (2, 600)]
    ref = DDPG.for_env(ENV, cfg, seed=0)
    loop = train_with_curriculum(
        ref, ENV, FixedCurriculum({"mass": 2.0}), "fixed", 0, seed=0, budget_steps=500
    )
    drop = [{k: v for k, v in r.items() if k != "wall_time"} for r in loop.curve]
    assert [{k: v for k, v in r.items() if k != "wall_time"} for r in res.curve] == drop
    assert all(torch.equal(x, y) for x, y in zip(params(agent), params(ref), strict=True))
    # stop_when ends it after the episode where it first holds.
    short, _ = train(ENV, {"mass": 2.0}, 5000, seed=0, config=cfg, stop_when=lambda: True)
    assert short.global_step == 300


def test_learns_pendulum_small_budget():
    """3600 steps on mass 1 clearly beat the untrained policy on fixed evaluation starts.

    A small, fast-learning configuration (not the paper's): with it every one of seeds 0-4
    improved the mean return over ``EVAL_SEEDS`` by more than 1200 (from about -1650).
    """
    cfg = DDPGConfig(
        device="cpu",
        hidden_sizes=(64, 64),
        actor_lr=3e-3,
        critic_lr=3e-3,
        tau=0.01,
        noise="gaussian",
        gaussian_sigma=0.3,
    )
    agent = DDPG.for_env(ENV, cfg, seed=2)
    before = eval_return(agent.policy())
    res = agent.train_episodes(make_env(), 12, seeds=list(range(12)))
    after = eval_return(agent.policy())
    assert after > before + 800, (before, after)
    assert res.episode_returns[-3:].mean() > res.episode_returns[:3].mean() + 500


def test_fast_adam_matches_torch_adam_bitwise():
    def make():
        g = torch.Generator().manual_seed(0)
        return [torch.nn.Parameter(torch.randn(s, generator=g)) for s in [(40, 3), (40,), (1, 40)]]

    a, b = make(), make()
    fast = FastAdam(a, 1e-3, 1e-2, torch.device("cpu"))
    ref = torch.optim.Adam(b, lr=1e-3, weight_decay=1e-2, fused=fast.opt.defaults["fused"])
    g = torch.Generator().manual_seed(1)
    for _ in range(5):
        grads = [torch.randn(p.shape, generator=g) for p in a]
        fast.zero_grad()
        ref.zero_grad()
        for p, q, x in zip(a, b, grads, strict=True):
            p.grad, q.grad = x.clone(), x.clone()
        fast.step()
        ref.step()
        assert all(torch.equal(p, q) for p, q in zip(a, b, strict=True))
    # A parameter without a gradient is skipped, as torch's Adam skips it.
    fast.zero_grad()
    ref.zero_grad()
    a[0].grad, b[0].grad = torch.ones(40, 3), torch.ones(40, 3)
    fast.step()
    ref.step()
    assert all(torch.equal(p, q) for p, q in zip(a, b, strict=True))
    sa, sb = fast.state_dict()["state"], ref.state_dict()["state"]
    assert all(torch.equal(sa[k]["exp_avg_sq"], sb[k]["exp_avg_sq"]) for k in sa)
    assert [float(sa[k]["step"]) for k in sa] == [float(sb[k]["step"]) for k in sb] == [6, 5, 5]
    # torch increments every step tensor it holds: each parameter's must be its own.
    steps = [fast.opt.state[p]["step"] for p in a]
    assert len({id(t) for t in steps}) == len(steps)

    def step_both(opts, params_pairs):
        for o in opts:
            o.zero_grad()
        for p, q in params_pairs:
            x = torch.randn(p.shape, generator=g)
            p.grad, q.grad = x.clone(), x.clone()
        for o in opts:
            o.step()
        assert all(torch.equal(p, q) for p, q in params_pairs)

    # After the counts diverged, and after a state round trip (counts unequal, then equal).
    step_both([fast, ref], list(zip(a, b, strict=True)))
    again = FastAdam(a, 1e-3, 1e-2, torch.device("cpu"))
    again.load_state_dict(copy.deepcopy(fast.state_dict()))
    step_both([again, ref], list(zip(a, b, strict=True)))
    c, d = make(), make()
    fresh = FastAdam(c, 1e-3, 1e-2, torch.device("cpu"))
    ref2 = torch.optim.Adam(d, lr=1e-3, weight_decay=1e-2, fused=fast.opt.defaults["fused"])
    for _ in range(3):
        step_both([fresh, ref2], list(zip(c, d, strict=True)))
    loaded = FastAdam(c, 1e-3, 1e-2, torch.device("cpu"))
    loaded.load_state_dict(copy.deepcopy(fresh.state_dict()))
    assert loaded._shared is not None  # equal counts: one shared counter again
    for _ in range(2):
        step_both([loaded, ref2], list(zip(c, d, strict=True)))
    assert [float(s["step"]) for s in loaded.state_dict()["state"].values()] == [5, 5, 5]
    fast.zero_grad()
    assert all(p.grad is None for p in a)


def test_update_with_the_foreach_adam_fallback(monkeypatch):
    """Where the fused kernel is missing, FastAdam steps torch's foreach Adam (and the C++
    update, which needs the fused state, stays off): training must still work, save and
    resume exactly."""
    from rgsc.agents import optim

    monkeypatch.setattr(optim, "_fused_adam_works", lambda device_type: False)
    cfg = DDPGConfig(device="cpu", **SMALL)
    a = DDPG.for_env(ENV, cfg, seed=4)
    assert a.critic_opt._state is None and a.critic_opt.fused is None  # the fallback
    before = [p.clone() for p in a._online]
    a.train_episodes(make_env(), 1, seeds=[0])
    assert a.num_updates > 0
    assert not all(torch.equal(x, y) for x, y in zip(before, a._online, strict=True))
    assert_resumes_exactly(a, seed=1)


def test_training_never_imports_torch_dynamo():
    """Building torch.optim.Adam imports torch._dynamo (~1.5 s per fresh process); the
    training path's FastAdam calls the fused kernel itself and must not pay that."""
    code = (
        "import sys, gymnasium as gym, rgsc\n"
        "from rgsc.agents import DDPG, DDPGConfig\n"
        "cfg = DDPGConfig(device='cpu', hidden_sizes=(16, 16), batch_size=8, learning_starts=8)\n"
        "a = DDPG.for_env('rgsc/Pendulum-v0', cfg, 0)\n"
        "a.train_episodes(gym.make('rgsc/Pendulum-v0'), 1, seeds=[0])\n"
        "assert a.num_updates > 0\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stdout + out.stderr


def test_noise_processes():
    rng = np.random.default_rng(0)
    ou = OrnsteinUhlenbeckNoise(2, rng, theta=0.15, sigma=0.3, dt=1e-2)
    x = np.stack([ou.sample().copy() for _ in range(3000)])[:, 0]
    assert x.shape == (3000, 2)
    # Slowly drifting: consecutive samples are almost equal; the process moves over time.
    assert np.abs(np.diff(x, axis=0)).max() < 0.2 and np.ptp(x) > 0.2
    ou.reset()
    assert np.all(ou.sample() == pytest.approx(0.0, abs=0.2))
    a = OrnsteinUhlenbeckNoise(1, np.random.default_rng(5))
    b = OrnsteinUhlenbeckNoise(1, np.random.default_rng(5))
    assert np.array_equal(
        [a.sample().copy() for _ in range(5)], [b.sample().copy() for _ in range(5)]
    )
    gauss = GaussianNoise(1, np.random.default_rng(1), sigma=0.2).sample(20000)
    assert gauss.shape == (20000, 1) and gauss.std() == pytest.approx(0.2, rel=0.05)
    assert np.all(NoNoise(3, rng).sample(4) == 0)


@pytest.mark.slow
def test_default_config_solves_mass_1():
    """The paper's criterion with the default (Emami) config: 18k steps, seed 2, mass 1.

    Over 6 fixed starts the mean of the max |θ| over steps 201-300 must be below 15°. Measured
    here: first success at 8.1k steps, successful at every 2k check from 18k to 30k.
    """
    agent = DDPG.for_env(ENV, DDPGConfig(device="cpu"), seed=2)
    env = make_env()
    agent.train_episodes(env, 1, seeds=[2])
    agent.train_episodes(env, 59)
    ro = rollout(agent.policy(), ENV, [{"mass": 1.0}] * 6, EVAL_SEEDS)
    theta = np.arctan2(ro.obs[:, 201:301, 1], ro.obs[:, 201:301, 0])
    assert np.degrees(np.abs(theta)).max(axis=1).mean() < 15.0
