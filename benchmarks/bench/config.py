"""What the bench measures and at which size: the network, the budgets, the targets."""

from __future__ import annotations

from typing import Any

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

#: The pass/fail targets: what rgsc promises of its speed.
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
