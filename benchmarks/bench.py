"""Side-by-side benchmark of rgsc against Stable-Baselines3 (issue #7): ``make bench``.

    python benchmarks/bench.py --size full --repeats 3      # the real bench (~15 min, 2 cores)
    python benchmarks/bench.py --size tiny --repeats 1      # seconds: what tests/test_bench.py runs

Everything runs in one invocation on one machine, with the paper's network (400, 300), batch
64, one update per env step and the gym pendulum at mass 1. Sections (``--sections``):

``train``       single-process training throughput (env steps/s with updates), rgsc's DDPG
                against SB3's DDPG, each in a fresh process with one torch thread, repeats
                interleaved (rgsc, SB3, rgsc, SB3, ...). SB3 is also run with
                ``torch.set_flush_denormal(True)`` (rgsc's DDPG sets it) as an extra row,
                so the table shows how much of the gap that one setting explains.
``sweep``       agent-updates/s of ``run_sweep(..., workers=2)`` (the local executor) over a
                few identical fixed-pendulum specs (``full``: 4 runs of 20 episodes, two per
                worker): gross (wall clock of the whole sweep, from a fresh pool, nothing
                subtracted), and separately the pool's start-up and the per-run
                times from each run's ``timings.json``.
                Before each repeat, two ceilings at that moment, both cores busy: rgsc's
                update alone (no env, no evaluation) and the update's own fp32 matmuls alone
                (captured from one update and replayed), so a miss can be read as the
                code's or the host's: this VM's speed drifts by up to 1.7× within an hour.
``success``     time to the paper's success criterion on test mass 1 (6 fixed test episodes,
                mean over episodes of the max |deviation| over the last 100 of 300 steps
                < 15°), checked at the first episode end at or after every ``check_every``
                env steps, up to a cap; env steps and wall clock (training only, checks
                excluded; and with checks). Runs go two at a time on the two cores (longest
                first), so these wall clocks are measured with two benchmark processes busy.
``eval``        the Table 1 protocol (10 test masses × 6 episodes × 300 steps) for one
                policy: batched (``pendulum_success``) against one episode at a time (a
                plain loop over ``gym.make`` envs, one actor forward per step). Per repeat
                the one-at-a-time protocol is timed once (1.3–3 s) and the batched one over
                15 whole protocols back to back, per protocol (one is ~0.1 s: too short to
                time alone on this host).
``curriculum``  RGSC over masses [2, 4, 6, 8, 10] against a fixed setting (mass 6) with the
                same training budget, both through ``rgsc.experiments.runner.execute``
                (``run_sweep``), the two of a pair at once, one per core, so that both see
                the same machine load (run one after the other, the ratio mostly measured
                the load's drift); overhead = median over pairs of the ``total_s`` ratio
                − 1, and the in-run share ``curriculum_eval_s / (train_s −
                curriculum_eval_s)``.
``quick``       the wall clock of the ``quick`` profile: read from
                ``benchmarks/results/quick_profile_wallclock.json`` when that file exists,
                otherwise an *estimate* from the per-run costs measured above (see
                :func:`section_quick`); never run here.

Each number is a median over ``--repeats`` (≥ 3 for the targets). ``--size tiny`` is a smoke
test of the script (seconds): short episodes, tiny budgets, measurements in the bench's own
process and one at a time; its numbers are not the benchmark's. Results go to
``<out>/bench_<size>.json`` and ``<out>/bench_<size>.md`` with the machine's CPU model,
core count, load averages, library versions and the date. Without SB3 installed (or with
``--no-sb3`` / ``RGSC_BENCH_NO_SB3=1``) the SB3 parts are marked skipped and the rest runs.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import importlib.metadata
import importlib.util
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
QUICK_WALLCLOCK_FILE = "quick_profile_wallclock.json"
ENV_ID = "rgsc/Pendulum-v0"
HIDDEN = (400, 300)
BATCH = 64
BUFFER = 1_000_000
LEARNING_STARTS = 64  # rgsc's default (one batch); SB3 gets the same number
ACTOR_LR, CRITIC_LR = 1e-4, 1e-3
TAU, GAMMA = 0.001, 0.99
OU_SIGMA, OU_THETA, OU_DT = 0.3, 0.15, 1e-2  # in action units (torque), as rgsc adds it
CURRICULUM_MASSES = [2.0, 4.0, 6.0, 8.0, 10.0]
TEST_MASSES = [float(m) for m in range(1, 11)]
RESULT_TAG = "BENCH_RESULT "
SECTIONS = ("train", "sweep", "success", "eval", "curriculum", "quick")

#: Pass/fail targets of issue #7.
TARGETS = {
    "train_ratio": 1.5,  # rgsc / SB3 env steps per second, single process: at least
    "sweep_updates_per_s": 600.0,  # agent-updates/s on 2 cores: at least
    "eval_speedup": 20.0,  # batched / one-at-a-time: at least
    "curriculum_overhead": 0.15,  # RGSC / fixed run time − 1: at most
}

SIZES: dict[str, dict[str, Any]] = {
    # Seconds: tests/test_bench.py. Training episodes are cut to 100 steps where the bench
    # makes the env itself (``max_episode_steps``); runs through the run store keep 300.
    "tiny": {
        "ep_len": 100,
        "train_warm_eps": 1,
        "train_eps": 1,
        "sweep_specs": 2,
        "sweep_eps": 1,
        "success_cap": 200,
        "success_every": 200,
        "eval_masses": [1.0, 2.0],
        "eval_batched_calls": 1,
        "curriculum_budget": 2,
        "curriculum_K": 1,
        "curriculum_parallel": True,
        "sweep_probe": False,
        "ceiling_s": 0.2,
        "inline": True,
    },
    # The real bench: about 15 minutes on 2 cores.
    "full": {
        "ep_len": None,
        "train_warm_eps": 1,
        "train_eps": 4,
        # 4 runs of 20 episodes (6,000 steps; the quick profile's are 60 episodes): with the
        # earlier 8 × 6 the pool's fixed ~2.5 s start-up was ~10% of a 26-s sweep, a share
        # no real sweep has; here it is ~5% (and reported on its own).
        "sweep_specs": 4,
        "sweep_eps": 20,
        "success_cap": 30_000,
        "success_every": 2_000,
        "eval_masses": TEST_MASSES,
        "eval_batched_calls": 15,  # ~1–2 s of batched protocols per repeat
        "curriculum_budget": 9,
        "curriculum_K": 3,
        "curriculum_parallel": True,
        "sweep_probe": True,
        "ceiling_s": 3.0,
        "inline": False,
    },
}


# ----------------------------------------------------------------------------------------
# Helpers
# ----------------------------------------------------------------------------------------


def sb3_available() -> bool:
    if os.environ.get("RGSC_BENCH_NO_SB3"):
        return False
    return importlib.util.find_spec("stable_baselines3") is not None


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def machine_info(sb3: bool) -> dict[str, Any]:
    flags = cpu_flags()
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "cpu_flags_of_note": sorted(
            f for f in flags if f.startswith(("amx", "avx512_bf16", "avx512f", "avx2"))
        ),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "torch": _version("torch"),
        "stable_baselines3": _version("stable-baselines3") if sb3 else None,
        "numpy": _version("numpy"),
        "gymnasium": _version("gymnasium"),
        "rgsc": _version("rgsc"),
        "torch_threads_per_process": 1,
        "rgsc_update": _update_impl(),
    }


def _update_impl() -> str:
    """Which implementation of rgsc's DDPG update this process runs (the tasks inherit
    ``RGSC_NATIVE`` and the built library)."""
    from rgsc.agents import native

    where = "C++ (rgsc.agents.native)" if native.extension() else "autograd"
    return f"{where}, RGSC_NATIVE={native.mode()}"


def median(values: list[float]) -> float | None:
    """Median; ``inf`` counts as larger than everything (a run that never got there)."""
    vals = [float(v) for v in values if v is not None]
    if not vals:
        return None
    m = statistics.median(vals)
    return None if math.isinf(m) else m


def summary(values: list[float], unit: str) -> dict[str, Any]:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return {
        "median": median(values),
        "values": [None if v is None or math.isinf(v) else v for v in values],
        "min": min(finite) if finite else None,
        "max": max(finite) if finite else None,
        "unit": unit,
    }


def ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


#: ``--size tiny`` runs the measurements in the bench's own process (no interpreter start-up
#: per measurement), so the test takes seconds; ``full`` gives each one a fresh process.
INLINE = {"value": False}


def run_task(task: str, params: dict[str, Any], timeout: float = 1800) -> dict[str, Any]:
    """Run one measurement in a fresh interpreter (one torch thread); return its JSON."""
    if INLINE["value"]:
        import torch

        torch.set_num_threads(1)
        torch.set_flush_denormal(False)  # the default a fresh process starts from
        return json.loads(json.dumps(TASKS[task](params), default=_json_default))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--task", task]
    cmd += ["--params", json.dumps(params)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(RESULT_TAG):
            return json.loads(line[len(RESULT_TAG) :])
    tail = (proc.stderr or proc.stdout)[-3000:]
    raise RuntimeError(f"bench task {task} failed (rc {proc.returncode}):\n{tail}")


def log(msg: str) -> None:
    la = loadavg()
    print(f"[bench {time.strftime('%H:%M:%S')} load {la}] {msg}", file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------------------
# Tasks: each runs in its own process (``--task NAME --params JSON``)
# ----------------------------------------------------------------------------------------


def _make_env(ep_len: int | None):
    import gymnasium as gym

    import rgsc  # noqa: F401  (registers the envs)

    kw: dict[str, Any] = {"mass": 1.0}
    if ep_len:
        kw["max_episode_steps"] = int(ep_len)
    return gym.make(ENV_ID, **kw)


def _rgsc_agent(seed: int):
    from rgsc.agents import DDPG, DDPGConfig

    cfg = DDPGConfig(
        actor_lr=ACTOR_LR,
        critic_lr=CRITIC_LR,
        tau=TAU,
        gamma=GAMMA,
        batch_size=BATCH,
        buffer_size=BUFFER,
        hidden_sizes=HIDDEN,
        noise="ou",
        ou_sigma=OU_SIGMA,
        ou_theta=OU_THETA,
        ou_dt=OU_DT,
        learning_starts=LEARNING_STARTS,
        updates_per_step=1,
        device="cpu",
        torch_threads=1,
    )
    return DDPG.for_env(ENV_ID, cfg, seed)


def _sb3_model(env, seed: int, flush_denormal: bool = False):
    """SB3's DDPG with rgsc's hyper-parameters, as far as SB3 allows.

    Same: net_arch [400, 300] for actor and critic, batch 64, buffer 1e6, train_freq 1,
    gradient_steps 1, learning_starts 64, γ, τ, OU θ and dt, and the two learning rates
    (SB3 has one ``learning_rate``; a two-line subclass gives the actor 1e-4 and the critic
    1e-3 as rgsc). Different, by SB3's design: SB3 works in actions rescaled to [-1, 1] and
    adds the noise there, so σ = 0.3 N·m is σ = 0.15 for the pendulum's ±2 torque; its
    critic takes the action at the input layer (rgsc: at the second layer, as the paper);
    its first ``learning_starts`` actions are uniform random (rgsc: the noisy actor);
    PyTorch's default init (rgsc: fan-in uniform); Adam with default (for-loop) kernels.
    """
    import numpy as np
    import torch
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
    from stable_baselines3.common.utils import update_learning_rate

    torch.set_num_threads(1)
    if flush_denormal:
        torch.set_flush_denormal(True)

    class TwoRateDDPG(SB3DDPG):
        def _update_learning_rate(self, optimizers) -> None:  # noqa: ARG002
            update_learning_rate(self.actor.optimizer, ACTOR_LR)
            update_learning_rate(self.critic.optimizer, CRITIC_LR)

    half_range = float((env.action_space.high - env.action_space.low)[0] / 2.0)
    noise = OrnsteinUhlenbeckActionNoise(
        mean=np.zeros(1),
        sigma=np.full(1, OU_SIGMA / half_range),
        theta=OU_THETA,
        dt=OU_DT,
    )
    return TwoRateDDPG(
        "MlpPolicy",
        env,
        learning_rate=CRITIC_LR,
        buffer_size=BUFFER,
        learning_starts=LEARNING_STARTS,
        batch_size=BATCH,
        tau=TAU,
        gamma=GAMMA,
        train_freq=1,
        gradient_steps=1,
        action_noise=noise,
        policy_kwargs={"net_arch": {"pi": list(HIDDEN), "qf": list(HIDDEN)}},
        device="cpu",
        seed=seed,
        verbose=0,
    )


def task_train_rgsc(p: dict[str, Any]) -> dict[str, Any]:
    seed = int(p["seed"])
    agent = _rgsc_agent(seed)
    env = _make_env(p["ep_len"])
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
    env = _make_env(p["ep_len"])
    ep_len = int(env.spec.max_episode_steps)
    model = _sb3_model(env, int(p["seed"]), flush_denormal=bool(p.get("flush_denormal")))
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
    """The success criterion on test mass 1: mean over 6 episodes of the max |deviation|."""
    from rgsc.evaluation import pendulum_success

    return float(pendulum_success(policy, [1.0]).mean_max_deviation_deg[0])


def task_success_rgsc(p: dict[str, Any]) -> dict[str, Any]:
    seed, cap, every = int(p["seed"]), int(p["cap"]), int(p["every"])
    agent = _rgsc_agent(seed)
    env = _make_env(p["ep_len"])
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
            if dev < 15.0:
                break
    total = time.perf_counter() - t0
    ok = dev < 15.0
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
    env = _make_env(p["ep_len"])
    model = _sb3_model(env, seed)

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
            return self.dev >= 15.0

    cb = Check()
    t0 = time.perf_counter()
    model.learn(cap, callback=cb)
    total = time.perf_counter() - t0
    ok = cb.dev < 15.0
    return {
        "success": ok,
        "env_steps": int(model.num_timesteps) if ok else math.inf,
        "train_s": (total - cb.eval_s) if ok else math.inf,
        "total_s": total if ok else math.inf,
        "steps_run": int(model.num_timesteps),
        "wall_run_s": total,
        "checks": cb.checks,
    }


def one_at_a_time(policy, masses: list[float], n_episodes: int = 6, window: int = 100):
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
    agent = _rgsc_agent(int(p["seed"]))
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

    agent = _rgsc_agent(0)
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


# ----------------------------------------------------------------------------------------
# Sections: run in the parent, each returns a JSON-able dict
# ----------------------------------------------------------------------------------------


def section_train(cfg: dict[str, Any], repeats: int, sb3: bool) -> dict[str, Any]:
    base = {"ep_len": cfg["ep_len"], "warm_eps": cfg["train_warm_eps"], "eps": cfg["train_eps"]}
    runs: dict[str, list[dict[str, Any]]] = {"rgsc": [], "sb3": [], "sb3_flush_denormal": []}
    for r in range(repeats):
        p = {**base, "seed": r}
        log(f"train: repeat {r + 1}/{repeats} rgsc")
        runs["rgsc"].append(run_task("train_rgsc", p))
        if sb3:
            log(f"train: repeat {r + 1}/{repeats} sb3")
            runs["sb3"].append(run_task("train_sb3", p))
            log(f"train: repeat {r + 1}/{repeats} sb3 + flush_denormal")
            runs["sb3_flush_denormal"].append(run_task("train_sb3", {**p, "flush_denormal": True}))
    out: dict[str, Any] = {"params": base, "unit": "env steps/s (one update per step)"}
    for name, rs in runs.items():
        if not sb3 and name != "rgsc":
            out[name] = {"skipped": "stable-baselines3 not installed"}
            continue
        out[name] = summary([x["steps_per_s"] for x in rs], "env steps/s")
        out[name]["updates_per_s"] = median([x["updates_per_s"] for x in rs])
        out[name]["timed_env_steps"] = rs[0]["env_steps"]
    out["ratio_rgsc_sb3"] = ratio(out["rgsc"]["median"], out["sb3"].get("median"))
    out["ratio_rgsc_sb3_flush_denormal"] = ratio(
        out["rgsc"]["median"], out["sb3_flush_denormal"].get("median")
    )
    out["target"] = TARGETS["train_ratio"]
    out["pass"] = None if out["ratio_rgsc_sb3"] is None else out["ratio_rgsc_sb3"] >= out["target"]
    return out


def _startup_probe(workers: int) -> float:
    """Seconds for a fresh spawn pool of ``workers`` to be ready to train (imports done).

    The sweep's own pool pays this too, but there the first agent's construction falls
    inside each worker's first ``train_s``. A separate pool: nothing is subtracted from the
    sweep's numbers.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from rgsc.experiments.executors import _init_worker

    t0 = time.perf_counter()
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_init_worker
    )
    try:
        # Imports, plus a first agent (its optimisers probe the fused Adam kernel once).
        ready = (
            "import rgsc.experiments.runner, rgsc.agents as A; "
            "A.DDPG.for_env('rgsc/Pendulum-v0', A.DDPGConfig(device='cpu'), 0)"
        )
        futs = [pool.submit(exec, ready) for _ in range(workers)]
        for f in futs:
            f.result()
        return time.perf_counter() - t0
    finally:
        pool.shutdown(wait=True)


def _sweep_once(n_specs: int, eps: int, seed0: int) -> dict[str, Any]:
    from rgsc.experiments import RunSpec, RunStore, run_sweep

    specs = [
        RunSpec.make(ENV_ID, "fixed", {"mass": [1.0]}, eps, seed=seed0 + i,
                     test_settings=[{"mass": 1.0}])
        for i in range(n_specs)
    ]  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="rgsc-bench-") as tmp:
        store = RunStore(tmp)
        t0 = time.perf_counter()
        res = run_sweep(specs, store, executor="local", workers=2, progress=False)
        wall = time.perf_counter() - t0
        if not res.ok:
            raise RuntimeError(f"sweep failed: {[f.error for f in res.failures]}")
        timings = [store.load_json(s, "timings.json") for s in specs]
    updates = sum(max(0, t["env_steps"] - LEARNING_STARTS + 1) for t in timings)
    busy: dict[int, float] = {}
    for t in timings:
        busy[t["pid"]] = busy.get(t["pid"], 0.0) + t["total_s"]
    return {
        "gross": updates / wall,
        # inside runs' train_s
        "per_worker": updates / sum(t["train_s"] for t in timings),
        "overhead": wall - max(busy.values()),
        "per_run_total": statistics.median(t["total_s"] for t in timings),
    }


def _ceilings(seconds: float) -> dict[str, float]:
    """:func:`task_ceiling` on both cores at once (one process each), summed."""
    n = 1 if INLINE["value"] else 2
    with concurrent.futures.ThreadPoolExecutor(n) as pool:
        res = list(pool.map(lambda _: run_task("ceiling", {"seconds": seconds}), range(n)))
    return {
        "update_per_s": sum(r["update_per_s"] for r in res),
        "matmul_floor_per_s": sum(r["matmul_floor_per_s"] for r in res),
        "matmul_mflop_per_update": res[0]["matmul_mflop_per_update"],
        "processes": n,
    }


def section_sweep(cfg: dict[str, Any], repeats: int) -> dict[str, Any]:
    n_specs, eps = int(cfg["sweep_specs"]), int(cfg["sweep_eps"])
    plain: list[dict[str, Any]] = []
    startup = []
    ceilings = []
    for r in range(repeats):
        # What any executor could reach at this moment: the update alone and its matmuls
        # alone, both cores busy. This host's speed drifts by up to 1.7× within an hour.
        log(f"sweep: repeat {r + 1}/{repeats}, ceilings (update only, matmuls only; 2 at once)")
        ceilings.append(_ceilings(float(cfg["ceiling_s"])))
        log(f"sweep: repeat {r + 1}/{repeats} ({n_specs} runs × {eps} episodes, 2 workers)")
        plain.append(_sweep_once(n_specs, eps, 100 * r))
        if cfg["sweep_probe"]:
            startup.append(_startup_probe(2))
    out = {
        "params": {"workers": 2, "runs": n_specs, "episodes_per_run": eps},
        "gross_updates_per_s": summary(
            [x["gross"] for x in plain], "agent-updates/s (sweep wall clock)"
        ),
        "per_worker_train_updates_per_s": summary(
            [x["per_worker"] for x in plain], "updates/s per worker in train_s"
        ),
        "ceiling_update_only_per_s": summary(
            [c["update_per_s"] for c in ceilings], "agent-updates/s, update only, 2 processes"
        ),
        "floor_matmul_only_per_s": summary(
            [c["matmul_floor_per_s"] for c in ceilings],
            "agent-updates/s if an update were only its fp32 matmuls, 2 processes",
        ),
        "matmul_mflop_per_update": ceilings[0]["matmul_mflop_per_update"],
        "pool_startup_s": summary(startup, "s (spawn pool of 2, imports)"),
        "non_run_overhead_s": summary(
            [x["overhead"] for x in plain], "s (wall − busiest worker's Σ total_s)"
        ),
        "per_run_total_s": summary([x["per_run_total"] for x in plain], "s"),
        "target": TARGETS["sweep_updates_per_s"],
    }
    g = out["gross_updates_per_s"]["median"]
    # Per repeat (same moment), then the median: the sweep's share of each ceiling.
    out["share_of_update_only"] = median(
        [x["gross"] / c["update_per_s"] for x, c in zip(plain, ceilings, strict=True)]
    )
    out["share_of_matmul_floor"] = median(
        [x["gross"] / c["matmul_floor_per_s"] for x, c in zip(plain, ceilings, strict=True)]
    )
    out["pass"] = None if g is None else g >= out["target"]
    return out


def section_success(cfg: dict[str, Any], repeats: int, sb3: bool) -> dict[str, Any]:
    base = {"ep_len": cfg["ep_len"], "cap": cfg["success_cap"], "every": cfg["success_every"]}
    jobs = [("sb3", r) for r in range(repeats)] if sb3 else []
    jobs += [("rgsc", r) for r in range(repeats)]  # SB3 first: the longer runs (LPT order)
    concurrency = 1 if INLINE["value"] else 2  # inline tasks share one process: one at a time
    log(f"success: {len(jobs)} runs, {concurrency} at a time, cap {base['cap']} steps")
    with concurrent.futures.ThreadPoolExecutor(max_workers=concurrency) as pool:
        futs = {
            (lib, r): pool.submit(run_task, f"success_{lib}", {**base, "seed": r}, 7200)
            for lib, r in jobs
        }
        done = {k: f.result() for k, f in futs.items()}
    out: dict[str, Any] = {
        "params": {**base, "test_mass": 1.0, "episodes": 6, "threshold_deg": 15.0},
        "concurrency": concurrency,
    }
    for lib in ("rgsc", "sb3"):
        rs = [done[(lib, r)] for r in range(repeats)] if (lib == "rgsc" or sb3) else []
        if not rs:
            out[lib] = {"skipped": "stable-baselines3 not installed"}
            continue
        out[lib] = {
            "successes": sum(bool(x["success"]) for x in rs),
            "env_steps": summary([x["env_steps"] for x in rs], "env steps"),
            "train_wall_s": summary([x["train_s"] for x in rs], "s (checks excluded)"),
            "total_wall_s": summary([x["total_s"] for x in rs], "s (checks included)"),
            "runs": rs,
        }
    for key in ("env_steps", "train_wall_s"):
        a = out["rgsc"][key]["median"]
        b = out["sb3"][key]["median"] if "skipped" not in out["sb3"] else None
        out[f"ratio_rgsc_sb3_{key}"] = ratio(a, b)
    out["pass"] = None  # no target: information
    return out


def section_eval(cfg: dict[str, Any], repeats: int) -> dict[str, Any]:
    masses = cfg["eval_masses"]
    log(f"eval: {len(masses)} masses × 6 episodes × 300 steps, batched vs one at a time")
    calls = int(cfg["eval_batched_calls"])
    res = run_task(
        "eval", {"masses": masses, "seed": 0, "repeats": repeats, "batched_calls": calls}
    )
    n = res["episode_steps"]
    batched = summary([n / s for s in res["batched_s"]], "episode-steps/s")
    single = summary([n / s for s in res["single_s"]], "episode-steps/s")
    speedups = [s1 / b for s1, b in zip(res["single_s"], res["batched_s"], strict=True)]
    out = {
        "params": {"test_masses": masses, "episodes": 6, "steps": 300, "batched_calls": calls},
        "batched": {**batched, "protocol_s": summary(res["batched_s"], "s")},
        "one_at_a_time": {**single, "protocol_s": summary(res["single_s"], "s")},
        "speedup": summary(speedups, "×"),
        "max_abs_diff_deg": res["max_abs_diff_deg"],
        "target": TARGETS["eval_speedup"],
    }
    sp = out["speedup"]["median"]
    out["pass"] = None if sp is None else sp >= out["target"]
    return out


def section_curriculum(cfg: dict[str, Any], repeats: int) -> dict[str, Any]:
    from rgsc.experiments import RunSpec, RunStore, run_sweep

    budget, K = int(cfg["curriculum_budget"]), int(cfg["curriculum_K"])
    parallel = bool(cfg["curriculum_parallel"])
    rows = []
    for r in range(repeats):
        log(f"curriculum: repeat {r + 1}/{repeats} (rgsc vs fixed, {budget} episodes)")
        rg = RunSpec.make(
            ENV_ID,
            "rgsc",
            {"mass": CURRICULUM_MASSES},
            budget,
            seed=r,
            test_settings=[{"mass": 1.0}],
            curriculum={"K": K},
        )
        fx = RunSpec.make(ENV_ID, "fixed", {"mass": [6.0]}, budget, seed=r,
                          test_settings=[{"mass": 1.0}])  # fmt: skip
        with tempfile.TemporaryDirectory(prefix="rgsc-bench-") as tmp:
            store = RunStore(tmp)
            if parallel:
                res = [run_sweep([rg, fx], store, executor="local", workers=2, progress=False)]
            else:  # one at a time: neither run slows the other down
                res = [run_sweep([s], store, executor="local", workers=1, progress=False)
                       for s in (rg, fx)]  # fmt: skip
            if not all(x.ok for x in res):
                raise RuntimeError("curriculum runs failed")
            trg, tfx = store.load_json(rg, "timings.json"), store.load_json(fx, "timings.json")
        rows.append(
            {
                "rgsc": trg,
                "fixed": tfx,
                "overhead": trg["total_s"] / tfx["total_s"] - 1.0,
                "in_run_share": trg["curriculum_eval_s"]
                / max(1e-9, trg["train_s"] - trg["curriculum_eval_s"]),
            }
        )
    out = {
        "params": {
            "masses": CURRICULUM_MASSES,
            "K": K,
            "budget_episodes": budget,
            "fixed_mass": 6.0,
            "concurrent": parallel,
        },  # fmt: skip
        "overhead": summary([x["overhead"] for x in rows], "fraction (total_s rgsc/fixed − 1)"),
        "in_run_share": summary(
            [x["in_run_share"] for x in rows], "fraction (curriculum_eval_s / training)"
        ),
        "rgsc_total_s": summary([x["rgsc"]["total_s"] for x in rows], "s"),
        "fixed_total_s": summary([x["fixed"]["total_s"] for x in rows], "s"),
        "rgsc_curriculum_eval_s": summary([x["rgsc"]["curriculum_eval_s"] for x in rows], "s"),
        "runs": rows,
        "target": TARGETS["curriculum_overhead"],
    }
    o = out["overhead"]["median"]
    out["pass"] = None if o is None else o <= out["target"]
    return out


def section_quick(results: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """The ``quick`` profile's wall clock: a measured file if there is one, else an estimate.

    Estimate (never run here): for each of ``all_specs("quick")``, training env steps =
    ``budget_episodes × max_episode_steps`` (an upper bound: cart-pole episodes end early
    when the pole falls), at the per-worker training rate measured in the ``sweep`` section
    (two workers busy), × (1 + the curriculum's in-run share) for ``rgsc`` and ``td``; plus
    its evaluations (final + every ``every_episodes``) at the batched pendulum evaluation rate
    of the ``eval`` section (pymunk envs are not natively batched, so theirs are
    underestimated). Sum / 2 workers + one pool start-up.
    """
    for d in dict.fromkeys([out_dir, RESULTS]):
        f = d / QUICK_WALLCLOCK_FILE
        if f.is_file():
            data = json.loads(f.read_text())
            wall = next(
                (data[k] for k in ("wall_s", "wallclock_s", "total_s", "seconds") if k in data),
                None,
            )
            return {"kind": "measured", "source": str(f), "wall_s": wall, "data": data}

    import gymnasium as gym

    from rgsc.experiments import all_specs

    sweep, ev, cur = results.get("sweep"), results.get("eval"), results.get("curriculum")
    if not sweep or "per_worker_train_updates_per_s" not in sweep:
        return {"kind": "estimate", "wall_s": None, "note": "needs the sweep section"}
    rate = sweep["per_worker_train_updates_per_s"]["median"]
    eval_rate = ev["batched"]["median"] if ev and "batched" in ev else None
    share = cur["in_run_share"]["median"] if cur and "in_run_share" in cur else 0.0
    startup = sweep["pool_startup_s"]["median"] or 0.0
    specs = all_specs("quick")
    train_s = eval_s = 0.0
    steps_total = 0
    for s in specs:
        T = int(gym.spec(s.env_id).max_episode_steps)
        steps = s.budget_episodes * T
        steps_total += steps
        t = steps / rate
        if s.method in ("rgsc", "td"):
            t *= 1.0 + (share or 0.0)
        train_s += t
        every = s.eval.every_episodes
        n_evals = 1 + (s.budget_episodes // every if every else 0)
        if eval_rate:
            eval_s += len(s.eval.test_settings) * s.eval.n_episodes * T * n_evals / eval_rate
    workers = 2
    wall = (train_s + eval_s) / workers + startup
    return {
        "kind": "estimate",
        "wall_s": wall,
        "runs": len(specs),
        "workers": workers,
        "train_env_steps_upper_bound": steps_total,
        "train_s_sum": train_s,
        "eval_s_sum": eval_s,
        "per_worker_rate_updates_per_s": rate,
        "note": "ESTIMATE, not a run: Σ per-run cost / 2 workers; see section_quick's docstring",
    }


# ----------------------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------------------


def _f(x: Any, fmt: str = "{:,.0f}") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "PASS" if x else "FAIL"
    return fmt.format(x)


def _pf(x: bool | None) -> str:
    return "n/a" if x is None else ("**PASS**" if x else "**FAIL**")


def table_rows(res: dict[str, Any]) -> list[dict[str, str]]:
    s = res["sections"]
    rows: list[dict[str, str]] = []

    def row(name, rgsc, sb3, rat, target, passed):
        rows.append({"measure": name, "rgsc": rgsc, "sb3": sb3, "ratio": rat,
                     "target": target, "result": passed})  # fmt: skip

    if "train" in s:
        t = s["train"]
        sb = t["sb3"].get("median")
        row("Training, 1 process, 1 thread (env steps/s)", _f(t["rgsc"]["median"]),
            _f(sb) if sb else "skipped", _f(t["ratio_rgsc_sb3"], "{:.2f}×"),
            f"≥ {t['target']}×", _pf(t["pass"]))  # fmt: skip
        sbf = t["sb3_flush_denormal"].get("median")
        row("  same, SB3 with torch.set_flush_denormal(True) (info)", _f(t["rgsc"]["median"]),
            _f(sbf) if sbf else "skipped", _f(t["ratio_rgsc_sb3_flush_denormal"], "{:.2f}×"),
            "—", "info")  # fmt: skip
    if "sweep" in s:
        w = s["sweep"]
        row("Sweep, local executor, 2 workers (agent-updates/s, gross)",
            _f(w["gross_updates_per_s"]["median"]), "—", "—", f"≥ {w['target']:.0f}",
            _pf(w["pass"]))  # fmt: skip
        row("  ceiling at the same moments: the update alone, 2 processes (agent-updates/s)",
            _f(w["ceiling_update_only_per_s"]["median"]), "—",
            _f(w["share_of_update_only"], "sweep {:.0%} of it"), "—", "info")  # fmt: skip
        row(f"  fp32 floor: the update's matmuls alone ({w['matmul_mflop_per_update']:.0f} "
            "MFLOP), 2 processes (agent-updates/s)",
            _f(w["floor_matmul_only_per_s"]["median"]), "—",
            _f(w["share_of_matmul_floor"], "sweep {:.0%} of it"), "—", "info")  # fmt: skip
        row(
            "  per-worker training rate inside runs (updates/s)",
            _f(w["per_worker_train_updates_per_s"]["median"]),
            "—",
            "—",
            "—",
            "info",
        )
        row(
            "  pool start-up (s) / non-run overhead per sweep (s)",
            f"{_f(w['pool_startup_s']['median'], '{:.1f}')} / "
            f"{_f(w['non_run_overhead_s']['median'], '{:.1f}')}",
            "—",
            "—",
            "—",
            "info",
        )
    if "success" in s:
        u = s["success"]
        for key, name, fmt in (("env_steps", "env steps", "{:,.0f}"),
                               ("train_wall_s", "wall s, training only", "{:,.1f}"),
                               ("total_wall_s", "wall s, with checks", "{:,.1f}")):  # fmt: skip
            a = u["rgsc"][key]["median"]
            if "skipped" in u["sb3"]:
                b_txt = "skipped"
                rat = None
            else:
                b = u["sb3"][key]["median"]
                b_txt = _f(b, fmt) if b is not None else "not reached"
                rat = ratio(a, b)
            row(f"Time to success, mass 1 ({name}; lower is better)",
                _f(a, fmt) if a is not None else "not reached", b_txt,
                _f(rat, "{:.2f}×"), "—", "info")  # fmt: skip
        sb_ok = "" if "skipped" in u["sb3"] else f", SB3 {u['sb3']['successes']}"
        row("  runs that succeeded within the cap", f"{u['rgsc']['successes']}{sb_ok}",
            "—", "—", f"cap {u['params']['cap']:,} steps", "info")  # fmt: skip
    if "eval" in s:
        e = s["eval"]
        row("Evaluation, Table 1 protocol: batched vs one at a time (episode-steps/s)",
            f"{_f(e['batched']['median'])} vs {_f(e['one_at_a_time']['median'])}", "—",
            _f(e["speedup"]["median"], "{:.1f}×"), f"≥ {e['target']:.0f}×",
            _pf(e["pass"]))  # fmt: skip
    if "curriculum" in s:
        c = s["curriculum"]
        row("Curriculum overhead: RGSC vs fixed, same budget (total_s)",
            _f(c["overhead"]["median"], "{:+.1%}"), "—", "—",
            f"≤ {c['target']:.0%}", _pf(c["pass"]))  # fmt: skip
        row(
            "  in-run share: curriculum_eval_s / training",
            _f(c["in_run_share"]["median"], "{:.1%}"),
            "—",
            "—",
            "—",
            "info",
        )
    if "quick" in s:
        q = s["quick"]
        label = "measured" if q.get("kind") == "measured" else "ESTIMATE"
        w = q.get("wall_s")
        row(f"Quick profile wall clock ({label})",
            "—" if w is None else f"{w / 60:.0f} min", "—", "—", "—", "info")  # fmt: skip
    return rows


def to_markdown(res: dict[str, Any]) -> str:
    m = res["meta"]
    lines = [
        f"# rgsc benchmark (`--size {res['size']}`, {res['repeats']} repeats)",
        "",
        f"* date: {m['date']}; bench wall clock {res['wall_s'] / 60:.1f} min",
        f"* CPU: {m['cpu_model']}, {m['cores']} cores; flags of note: "
        f"{', '.join(m['cpu_flags_of_note']) or '—'}",
        f"* load average (1, 5, 15 min): start {res['load_start']}, end {res['load_end']} "
        "(it counts the bench's own processes: 1 in `train` and `eval`, 2 in `sweep`, "
        "`success` and `curriculum`; per section in the JSON)",
        f"* torch {m['torch']}, stable-baselines3 {m['stable_baselines3'] or 'not installed'}, "
        f"numpy {m['numpy']}, gymnasium {m['gymnasium']}, Python {m['python']}",
        "* network (400, 300), batch 64, one update per env step, pendulum mass 1; "
        "each process one torch thread; medians over repeats",
        f"* rgsc's DDPG update: {m.get('rgsc_update', 'not recorded')}",
        "",
        "| measure | rgsc | SB3 | ratio rgsc/SB3 | target | result |",
        "|---|---:|---:|---:|---|---|",
    ]
    for r in table_rows(res):
        lines.append(
            f"| {r['measure']} | {r['rgsc']} | {r['sb3']} | {r['ratio']} | {r['target']} "
            f"| {r['result']} |"
        )
    lines += ["", "Targets: " + ", ".join(f"{k} {_pf(v)}" for k, v in res["targets"].items())]
    q = res["sections"].get("quick", {})
    if q.get("kind") == "estimate" and q.get("wall_s") is not None:
        lines += ["", f"Quick profile: {q['note']}; {q['runs']} runs, "
                      f"≤ {q['train_env_steps_upper_bound']:,} training env steps."]  # fmt: skip
    lines += ["", "Per-section loads and raw values: the JSON file next to this one.", ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------
# Main
# ----------------------------------------------------------------------------------------


def run_bench(size: str, repeats: int, out_dir: Path, sections: list[str], sb3: bool):
    cfg = SIZES[size]
    INLINE["value"] = bool(cfg["inline"])
    t_start = time.perf_counter()
    res: dict[str, Any] = {
        "size": size,
        "repeats": repeats,
        "meta": machine_info(sb3),
        "sb3": sb3,
        "params": cfg,
        "load_start": loadavg(),
        "sections": {},
        "section_loads": {},
        "section_wall_s": {},
    }
    import torch

    torch.set_num_threads(1)
    runners = {
        "train": lambda: section_train(cfg, repeats, sb3),
        "sweep": lambda: section_sweep(cfg, repeats),
        "success": lambda: section_success(cfg, repeats, sb3),
        "eval": lambda: section_eval(cfg, repeats),
        "curriculum": lambda: section_curriculum(cfg, repeats),
        "quick": lambda: section_quick(res["sections"], out_dir),
    }
    for name in SECTIONS:
        if name not in sections:
            continue
        t0, la0 = time.perf_counter(), loadavg()
        res["sections"][name] = runners[name]()
        res["section_wall_s"][name] = time.perf_counter() - t0
        res["section_loads"][name] = {"start": la0, "end": loadavg()}
        log(f"{name}: done in {res['section_wall_s'][name]:.0f} s")
    res["load_end"] = loadavg()
    res["wall_s"] = time.perf_counter() - t_start
    res["targets"] = {
        k: res["sections"][k].get("pass")
        for k in ("train", "sweep", "eval", "curriculum")
        if k in res["sections"]
    }
    res["table"] = table_rows(res)
    out_dir.mkdir(parents=True, exist_ok=True)
    jf, mf = out_dir / f"bench_{size}.json", out_dir / f"bench_{size}.md"
    jf.write_text(json.dumps(_clean(res), indent=1, default=_json_default, allow_nan=False) + "\n")
    md = to_markdown(res)
    mf.write_text(md)
    print(md)
    print(f"wrote {jf} and {mf}")
    return res


def _clean(o: Any) -> Any:
    """JSON without NaN/inf: a run that never reached success has ``null`` steps and time."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    return o


def _json_default(o: Any) -> Any:
    if hasattr(o, "item"):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--size", choices=sorted(SIZES), default="full")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per measurement (≥ 3)")
    ap.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    ap.add_argument("--sections", default=",".join(SECTIONS), help="comma-separated subset")
    ap.add_argument("--no-sb3", action="store_true", help="skip the SB3 parts")
    ap.add_argument("--task", help=argparse.SUPPRESS)
    ap.add_argument("--params", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.task:  # a worker process: one measurement, result as a tagged JSON line
        import torch

        torch.set_num_threads(1)
        out = TASKS[args.task](json.loads(args.params))
        print(RESULT_TAG + json.dumps(out, default=_json_default), flush=True)
        return 0
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        ap.error(f"unknown sections {unknown} (known: {', '.join(SECTIONS)})")
    sb3 = sb3_available() and not args.no_sb3
    if not sb3:
        log("stable-baselines3 not available: its parts are skipped")
    run_bench(args.size, args.repeats, args.out, sections, sb3)
    return 0


if __name__ == "__main__":
    sys.exit(main())
