"""The measurements, each run in its own process (``--task NAME --params JSON``)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

from benchmarks.bench.config import BATCH, ENV_ID
from benchmarks.bench.subjects import make_env, rgsc_agent, sb3_model
from rgsc.evaluation import N_EPISODES, THRESHOLD_DEG, WINDOW


def task_train_rgsc(p: dict[str, Any]) -> dict[str, Any]:
    seed = int(p["seed"])
    agent = rgsc_agent(seed)
    env = make_env(p["ep_len"])
    warm, n = int(p["warm_eps"]), int(p["eps"])
    agent.train_episodes(env, warm, seeds=[seed + k for k in range(warm)])
    t0 = time.perf_counter()
    res = agent.train_episodes(env, n, seeds=[seed + warm + k for k in range(n)])
    dt = time.perf_counter() - t0
    return {
        "steps_per_s": res.env_steps / dt,
        "updates_per_s": res.updates / dt,
        "env_steps": int(res.env_steps),
        "updates": int(res.updates),
        "wall_s": dt,
    }


def task_train_sb3(p: dict[str, Any]) -> dict[str, Any]:
    env = make_env(p["ep_len"])
    ep_len = int(env.spec.max_episode_steps)
    model = sb3_model(env, int(p["seed"]), flush_denormal=bool(p.get("flush_denormal")))
    model.learn(int(p["warm_eps"]) * ep_len)
    steps0, updates0 = model.num_timesteps, model._n_updates
    t0 = time.perf_counter()
    model.learn(int(p["eps"]) * ep_len, reset_num_timesteps=False)
    dt = time.perf_counter() - t0
    steps, updates = model.num_timesteps - steps0, model._n_updates - updates0
    return {
        "steps_per_s": steps / dt,
        "updates_per_s": updates / dt,
        "env_steps": int(steps),
        "updates": int(updates),
        "wall_s": dt,
    }


def _check(policy) -> float:
    """The success criterion's statistic on test mass 1: the mean over the test episodes of
    each one's max |deviation| over the window (success: below ``THRESHOLD_DEG``)."""
    from rgsc.evaluation import pendulum_success

    return float(pendulum_success(policy, [1.0]).mean_max_deviation_deg[0])


def task_success_rgsc(p: dict[str, Any]) -> dict[str, Any]:
    seed, cap, every = int(p["seed"]), int(p["cap"]), int(p["every"])
    agent = rgsc_agent(seed)
    env = make_env(p["ep_len"])
    policy = agent.policy()
    t0 = time.perf_counter()
    eval_s, next_check, checks, dev, ep = 0.0, every, [], math.inf, 0
    while agent.global_step < cap:
        agent.train_episodes(env, 1, seeds=[seed + ep])
        ep += 1
        if agent.global_step >= next_check:
            te = time.perf_counter()
            dev = _check(policy)
            eval_s += time.perf_counter() - te
            checks.append([int(agent.global_step), dev])
            while next_check <= agent.global_step:
                next_check += every
            if dev < THRESHOLD_DEG:
                break
    total = time.perf_counter() - t0
    ok = dev < THRESHOLD_DEG
    return {
        "success": ok,
        "env_steps": int(agent.global_step) if ok else math.inf,
        "train_s": (total - eval_s) if ok else math.inf,
        "total_s": total if ok else math.inf,
        "steps_run": int(agent.global_step),
        "wall_run_s": total,
        "checks": checks,
    }


def task_success_sb3(p: dict[str, Any]) -> dict[str, Any]:
    from stable_baselines3.common.callbacks import BaseCallback

    seed, cap, every = int(p["seed"]), int(p["cap"]), int(p["every"])
    env = make_env(p["ep_len"])
    model = sb3_model(env, seed)

    def policy(obs):
        return model.predict(obs, deterministic=True)[0]

    class Check(BaseCallback):
        """At the first episode end at or after each multiple of ``every`` (as for rgsc)."""

        def _init_callback(self) -> None:
            self.next_check, self.eval_s, self.checks, self.dev = every, 0.0, [], math.inf

        def _on_step(self) -> bool:
            if self.num_timesteps < self.next_check or not self.locals["dones"][0]:
                return True
            te = time.perf_counter()
            self.dev = _check(policy)
            self.eval_s += time.perf_counter() - te
            self.checks.append([int(self.num_timesteps), self.dev])
            while self.next_check <= self.num_timesteps:
                self.next_check += every
            return self.dev >= THRESHOLD_DEG

    cb = Check()
    t0 = time.perf_counter()
    model.learn(cap, callback=cb)
    total = time.perf_counter() - t0
    ok = cb.dev < THRESHOLD_DEG
    return {
        "success": ok,
        "env_steps": int(model.num_timesteps) if ok else math.inf,
        "train_s": (total - cb.eval_s) if ok else math.inf,
        "total_s": total if ok else math.inf,
        "steps_run": int(model.num_timesteps),
        "wall_run_s": total,
        "checks": cb.checks,
    }


def one_at_a_time(policy, masses: list[float], n_episodes: int = N_EPISODES, window: int = WINDOW):
    """Table 1's protocol the plain way: one env, one episode, one forward per step."""
    import gymnasium as gym
    import numpy as np

    from rgsc.evaluation import eval_seeds

    seeds = eval_seeds(n_episodes)
    dev = np.zeros((len(masses), n_episodes))
    steps = 0
    for i, m in enumerate(masses):
        env = gym.make(ENV_ID, mass=m)
        for j, s in enumerate(seeds):
            obs, _ = env.reset(seed=s)
            angles = []
            while True:
                action = policy(obs[None])[0]
                obs, _r, terminated, truncated, _ = env.step(action)
                angles.append(math.atan2(float(obs[1]), float(obs[0])))
                steps += 1
                if terminated or truncated:
                    break
            dev[i, j] = math.degrees(float(np.abs(angles[-window:]).max()))
        env.close()
    return dev.mean(axis=1), steps


def task_eval(p: dict[str, Any]) -> dict[str, Any]:
    import numpy as np

    from rgsc.evaluation import pendulum_success

    masses = [float(m) for m in p["masses"]]
    agent = rgsc_agent(int(p["seed"]))
    policy = agent.policy()  # untrained weights: the cost of a forward does not depend on them
    pendulum_success(policy, masses[:1])  # warm-up
    one_at_a_time(policy, masses[:1], n_episodes=1)
    batched_s, single_s, diffs, steps = [], [], [], 0
    calls = int(p.get("batched_calls", 1))
    for _ in range(int(p["repeats"])):
        # The batched protocol takes ~0.1 s, the one-at-a-time one 1.3–3 s: timed once, the
        # short one is at the mercy of a single scheduler hiccup. So it is timed over
        # ``calls`` whole protocols back to back (about as long as the other), per call.
        t0 = time.perf_counter()
        for _ in range(calls):
            res = pendulum_success(policy, masses)
        batched_s.append((time.perf_counter() - t0) / calls)
        t0 = time.perf_counter()
        dev, steps = one_at_a_time(policy, masses)
        single_s.append(time.perf_counter() - t0)
        diffs.append(float(np.abs(dev - res.mean_max_deviation_deg).max()))
    return {
        "batched_s": batched_s,
        "single_s": single_s,
        "episode_steps": steps,
        "max_abs_diff_deg": max(diffs),
    }


def task_ceiling(p: dict[str, Any]) -> dict[str, Any]:
    """The sweep's ceilings at this moment, in one process: rgsc's update alone (no env, no
    evaluation), and the same update's matmuls alone (each ``mm``/``addmm``/``linear`` it
    dispatches, with its shapes and layouts, replayed on stored operands): the fp32
    arithmetic floor.
    """
    import numpy as np

    agent = rgsc_agent(0)
    rng = np.random.default_rng(0)
    for _ in range(2 * BATCH):
        o, o2 = rng.normal(size=(2, agent.obs_dim)).astype(np.float32)
        agent.buffer.add(o, rng.uniform(-2, 2, size=1).astype(np.float32), -1.0, o2, False)
    for _ in range(20):
        agent._update()
    calls, flops = capture_matmuls(agent._update)

    def rate(step, seconds: float) -> float:
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            for _ in range(10):
                step()
            n += 10
        return n / (time.perf_counter() - t0)

    def replay() -> None:
        for f, a, kw in calls:
            f(*a, **kw)

    seconds = float(p["seconds"])
    return {
        "update_per_s": rate(agent._update, seconds),
        "matmul_floor_per_s": rate(replay, seconds),
        "matmul_mflop_per_update": flops / 1e6,
    }


def _matmul_flops(func: Any, args: Sequence[Any]) -> int | None:
    """FLOPs of one dispatched matmul (``mm``, ``addmm`` or ``linear``), else ``None``."""
    import torch

    aten = torch.ops.aten
    if func in (aten.mm.default, aten.addmm.default):
        a, b = args[-2], args[-1]  # (M, K) @ (K, N)
        return 2 * a.shape[0] * a.shape[1] * b.shape[1]
    if func is aten.linear.default:  # (M, K) @ W(N, K)ᵀ; seen as one op under inference_mode
        x, w = args[0], args[1]
        return 2 * x.shape[0] * x.shape[1] * w.shape[0]
    return None


def capture_matmuls(step: Any) -> tuple[list[tuple[Any, list[Any], dict[str, Any]]], int]:
    """Run ``step()`` once and record every matmul it dispatches, on fresh random operands
    of the same shapes and strides (to replay), with their total FLOPs."""
    import torch
    from torch.utils._python_dispatch import TorchDispatchMode

    calls: list[tuple[Any, list[Any], dict[str, Any]]] = []

    class Capture(TorchDispatchMode):
        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            kwargs = kwargs or {}
            if _matmul_flops(func, args) is not None:
                ops = [torch.empty_strided(a.shape, a.stride()).normal_()
                       if isinstance(a, torch.Tensor) else a for a in args]  # fmt: skip
                calls.append((func, ops, dict(kwargs)))
            return func(*args, **kwargs)

    with Capture():
        step()
    return calls, sum(_matmul_flops(f, a) or 0 for f, a, _ in calls)


TASKS = {
    "ceiling": task_ceiling,
    "train_rgsc": task_train_rgsc,
    "train_sb3": task_train_sb3,
    "success_rgsc": task_success_rgsc,
    "success_sb3": task_success_sb3,
    "eval": task_eval,
}
