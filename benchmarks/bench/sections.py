"""The bench's sections: each runs its measurements (:mod:`benchmarks.bench.tasks`) in the
parent and returns a JSON-able dict."""

from __future__ import annotations

import concurrent.futures
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.bench.config import (
    CURRICULUM_MASSES,
    ENV_ID,
    LEARNING_STARTS,
    QUICK_WALLCLOCK_FILE,
    TARGETS,
)
from benchmarks.bench.measure import INLINE, log, median, ratio, run_task, summary
from rgsc.evaluation import N_EPISODES, THRESHOLD_DEG
from rgsc.evaluation import PENDULUM_EPISODE_STEPS as STEPS
from rgsc.paths import BENCH_RESULTS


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
        # The default executor, right after its ceilings.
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
        "params": {
            **base,
            "test_mass": 1.0,
            "episodes": N_EPISODES,
            "threshold_deg": THRESHOLD_DEG,
        },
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
    log(f"eval: {len(masses)} masses × {N_EPISODES} episodes × {STEPS} steps, batched vs plain")
    calls = int(cfg["eval_batched_calls"])
    res = run_task(
        "eval", {"masses": masses, "seed": 0, "repeats": repeats, "batched_calls": calls}
    )
    n = res["episode_steps"]
    batched = summary([n / s for s in res["batched_s"]], "episode-steps/s")
    single = summary([n / s for s in res["single_s"]], "episode-steps/s")
    speedups = [s1 / b for s1, b in zip(res["single_s"], res["batched_s"], strict=True)]
    out = {
        "params": {
            "test_masses": masses,
            "episodes": N_EPISODES,
            "steps": STEPS,
            "batched_calls": calls,
        },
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
    for d in dict.fromkeys([out_dir, BENCH_RESULTS]):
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
