"""Measure, on this CPU, faster variants of one rgsc DDPG update (issue #7), without changing rgsc.

Each variant runs in a fresh process with one torch thread and is timed against rgsc's own
``DDPG._update`` *in the same process, interleaved* (eager, variant, eager, variant, ...),
so a busy machine moves both numbers alike and the ratio stays meaningful. Variants:

``autocast_bf16``        ``rgsc``'s ``_update`` under ``torch.autocast("cpu", bfloat16)``:
                         the matmuls run in bf16 (oneDNN uses AMX where the CPU has it),
                         weights stay fp32 and are cast at every op.
``compile_modules``      actor, critic and both targets wrapped in ``torch.compile`` (default
                         mode), the update unchanged.
``compile_losses``       the critic-loss and actor-loss computations as two compiled
                         functions (``fullgraph``), backward and the fused Adam as in rgsc.
``compile_losses_bf16``  the same under bf16 autocast.
``eval_forward_bf16``    the evaluation forward (60 rows: Table 1's batch) in bf16 autocast
                         against fp32 (forwards/s), since evaluation is actor-bound.

    python benchmarks/update_variants.py             # writes results/update_variants.{json,md}
    python benchmarks/update_variants.py --quick
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
TAG = "VARIANT_RESULT "
VARIANTS = (
    "autocast_bf16",
    "compile_modules",
    "compile_losses",
    "compile_losses_bf16",
    "eval_forward_bf16",
)


def _agent(seed: int = 0):
    import torch

    from rgsc.agents import DDPG, DDPGConfig

    torch.set_num_threads(1)
    agent = DDPG.for_env("rgsc/Pendulum-v0", DDPGConfig(device="cpu", torch_threads=1), seed)
    rng = np.random.default_rng(seed)
    n = 5000
    obs = rng.normal(size=(n, 3)).astype(np.float32)
    nxt = rng.normal(size=(n, 3)).astype(np.float32)
    act = rng.uniform(-2, 2, size=(n, 1)).astype(np.float32)
    for i in range(n):
        agent.buffer.add(obs[i], act[i], -1.0, nxt[i], False)
    return agent


def _compiled_loss_update(agent, bf16: bool):
    """An update equal to ``agent._update`` with the two loss computations compiled."""
    import contextlib

    import torch

    c = agent.config

    def critic_loss(o, a, r, d, o2):
        with torch.no_grad():
            q_next = agent.critic_target(o2, agent.actor_target(o2))
            y = torch.addcmul(r, 1.0 - d, q_next, value=c.gamma)
        td = y - agent.critic(o, a)
        return td.square().mean(), td.detach()

    def actor_loss(o):
        return -agent.critic(o, agent.actor(o)).mean()

    cl = torch.compile(critic_loss, fullgraph=True)
    al = torch.compile(actor_loss, fullgraph=True)

    def ctx():
        if bf16:
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def update():
        b = agent.buffer.sample(c.batch_size, 1.0)
        with ctx():
            loss, td = cl(b.obs, b.actions, b.rewards, b.dones, b.next_obs)
        agent.critic_opt.zero_grad()
        loss.backward()
        agent.critic_opt.step()
        with ctx():
            la = al(b.obs)
        agent.actor_opt.zero_grad()
        la.backward(inputs=agent._actor_params)
        agent.actor_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(agent._target, agent._online, c.tau)
        return td.float().abs().reshape(-1).numpy()

    return update


def _interleaved(base, variant, n: int, reps: int) -> tuple[list[float], list[float]]:
    for _ in range(max(5, n // 10)):
        base()
        variant()
    rb, rv = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            base()
        rb.append(n / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for _ in range(n):
            variant()
        rv.append(n / (time.perf_counter() - t0))
    return rb, rv


def measure(name: str, n: int, reps: int) -> dict[str, Any]:
    import torch

    agent = _agent()
    base = agent._update
    compile_s = 0.0
    if name == "autocast_bf16":
        # A second agent with the same weights, so the two do not share optimiser state.
        other = _agent()

        def variant():
            with torch.autocast("cpu", dtype=torch.bfloat16):
                return other._update()

    elif name == "compile_modules":
        other = _agent()
        for attr in ("actor", "critic", "actor_target", "critic_target"):
            setattr(other, attr, torch.compile(getattr(other, attr)))
        variant = other._update
    elif name in ("compile_losses", "compile_losses_bf16"):
        other = _agent()
        variant = _compiled_loss_update(other, bf16=name.endswith("bf16"))
    elif name == "eval_forward_bf16":
        x = torch.randn(60, agent.obs_dim)
        actor = agent.actor

        def base():
            with torch.inference_mode():
                return actor(x)

        def variant():
            with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16):
                return actor(x)

        n *= 10
    else:
        raise ValueError(f"unknown variant {name!r}")
    t0 = time.perf_counter()
    variant()
    variant()  # compiles (or warms up) here
    compile_s = time.perf_counter() - t0
    rb, rv = _interleaved(base, variant, n, reps)
    return {
        "variant": name,
        "unit": "forwards/s" if name == "eval_forward_bf16" else "updates/s",
        "eager": statistics.median(rb),
        "variant_rate": statistics.median(rv),
        "ratio": statistics.median(v / b for v, b in zip(rv, rb, strict=True)),
        "first_calls_s": compile_s,
        "eager_values": rb,
        "variant_values": rv,
    }


def run_worker(name: str, n: int, reps: int) -> dict[str, Any]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", name, str(n), str(reps)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(TAG):
            return json.loads(line[len(TAG) :])
    return {"variant": name, "error": (proc.stderr or proc.stdout)[-2000:]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        name, n, reps = args.worker
        print(TAG + json.dumps(measure(name, int(n), int(reps))), flush=True)
        return 0
    n, reps = (60, 3) if args.quick else (400, 5)
    import torch

    flags = set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                break
    except OSError:
        pass
    res: dict[str, Any] = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "torch": torch.__version__,
        "cores": os.cpu_count(),
        "amx_bf16": "amx_bf16" in flags,
        "avx512_bf16": "avx512_bf16" in flags,
        "load_start": [round(x, 2) for x in os.getloadavg()],
        "variants": [],
    }
    for name in [v for v in args.variants.split(",") if v]:
        r = run_worker(name, n, reps)
        print(r, flush=True)
        res["variants"].append(r)
    res["load_end"] = [round(x, 2) for x in os.getloadavg()]
    lines = [
        "# DDPG update variants on this CPU",
        "",
        f"{res['date']}, torch {res['torch']}, {res['cores']} cores, amx_bf16 "
        f"{res['amx_bf16']}, load {res['load_start']} → {res['load_end']}. One torch thread; "
        "each variant timed interleaved with rgsc's eager `DDPG._update` in the same process.",
        "",
        "| variant | eager | variant | ratio (median of pairs) | first two calls (s) |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in res["variants"]:
        if "error" in r:
            lines.append(f"| {r['variant']} | error | | | |")
            continue
        lines.append(
            f"| {r['variant']} ({r['unit']}) | {r['eager']:,.0f} | {r['variant_rate']:,.0f} "
            f"| {r['ratio']:.2f}× | {r['first_calls_s']:.1f} |"
        )
    md = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "_quick" if args.quick else ""
    (args.out / f"update_variants{suffix}.json").write_text(json.dumps(res, indent=1) + "\n")
    (args.out / f"update_variants{suffix}.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
