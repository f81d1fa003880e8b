"""Prototype: the independent DDPG agents of a sweep as one batched network (issue #7).

A sweep trains many agents with the same architecture and hyper-parameters but their own
seeds, replay and env settings. Their updates are independent, so N of them can be run as
one: every weight gets a leading agent axis, each ``Linear`` becomes a ``baddbmm`` over the
stack, the losses are per-agent means *summed* over agents (so agent i's gradient is exactly
its own), and Adam (elementwise) steps the stacked tensors. Bigger matmuls amortise
PyTorch's per-op overhead, which dominates a single (400, 300) DDPG update on a CPU.

This file is a measurement, not a trainer: it checks that a stacked update equals N separate
``rgsc.agents.DDPG`` updates on the same minibatches (to ~1e-7: this prototype is not exact),
then measures agent-updates/s (update only, replay sampling included, no env stepping) for
N = 1, 2, 4, 8 stacked agents in one process with one torch thread, against rgsc's own
update, against :mod:`rgsc.agents.stacked` (the bit-identical version that was built from
this prototype), and on both vCPUs (two processes each) against two separate single-agent
processes, which is what the sweep does by default. Last, the raw fp32 matmul rate in one
process and in two at once.

    python benchmarks/stacked_prototype.py            # ~2 min; writes results/stacked_prototype.*
    python benchmarks/stacked_prototype.py --quick    # seconds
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
import torch

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
ENV_ID = "rgsc/Pendulum-v0"
BATCH = 64
TAG = "STACKED_RESULT "


def _agent(seed: int):
    from rgsc.agents import DDPG, DDPGConfig

    return DDPG.for_env(ENV_ID, DDPGConfig(device="cpu", torch_threads=1), seed)


def _fill(agent, n: int = 5000, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, agent.obs_dim)).astype(np.float32)
    nxt = rng.normal(size=(n, agent.obs_dim)).astype(np.float32)
    act = rng.uniform(-2, 2, size=(n, agent.act_dim)).astype(np.float32)
    rew = rng.normal(size=n)
    for i in range(n):
        agent.buffer.add(obs[i], act[i], float(rew[i]), nxt[i], False)


class StackedDDPG:
    """N DDPG agents (rgsc's architecture and update) with stacked weights.

    Weights are stored as ``(N, in, out)`` (``x @ W``), biases as ``(N, 1, out)``. Built
    from N :class:`rgsc.agents.DDPG` agents, copying their current weights, so the two can be
    compared update for update.
    """

    def __init__(self, agents: list[Any], capacity: int = 100_000, seed: int = 0):
        from rgsc.agents.ddpg import FastAdam

        a0 = agents[0]
        self.n = len(agents)
        self.cfg = a0.config
        self.obs_dim, self.act_dim = a0.obs_dim, a0.act_dim

        def stack_linear(layers):
            w = torch.stack([lay.weight.detach().t().contiguous() for lay in layers])
            b = torch.stack([lay.bias.detach()[None] for lay in layers])
            return w.clone(), b.clone()

        def actor_params(getter):
            nets = [getter(a) for a in agents]
            out = []
            for k in range(len(nets[0].hidden)):
                out += stack_linear([n.hidden[k] for n in nets])
            out += stack_linear([n.out for n in nets])
            return out

        def critic_params(getter):
            nets = [getter(a) for a in agents]
            wo, bo = stack_linear([n.fc_obs for n in nets])
            wh, bh = stack_linear([n.joint_h for n in nets])
            wa = torch.stack([n.joint_a.weight.detach().t().contiguous() for n in nets]).clone()
            wq, bq = stack_linear([n.out for n in nets])
            return [wo, bo, wh, bh, wa, wq, bq]

        self.actor = [p.requires_grad_() for p in actor_params(lambda a: a.actor)]
        self.critic = [p.requires_grad_() for p in critic_params(lambda a: a.critic)]
        self.actor_t = actor_params(lambda a: a.actor_target)
        self.critic_t = critic_params(lambda a: a.critic_target)
        self.scale = a0.actor.action_scale.detach().clone()
        self.offset = a0.actor.action_offset.detach().clone()
        self.actor_opt = FastAdam(self.actor, self.cfg.actor_lr, 0.0, torch.device("cpu"))
        self.critic_opt = FastAdam(
            self.critic, self.cfg.critic_lr, self.cfg.critic_weight_decay, torch.device("cpu")
        )
        self._online = self.actor + self.critic
        self._target = self.actor_t + self.critic_t
        # A stacked uniform replay: (N, capacity, dim), each agent sampling its own indices.
        g = torch.Generator().manual_seed(seed)
        n, c = self.n, capacity
        self.buf_obs = torch.randn(n, c, self.obs_dim, generator=g)
        self.buf_act = torch.rand(n, c, self.act_dim, generator=g) * 4 - 2
        self.buf_rew = torch.randn(n, c, 1, generator=g)
        self.buf_next = torch.randn(n, c, self.obs_dim, generator=g)
        self.buf_done = torch.zeros(n, c, 1)
        self.size = c
        self._rng = np.random.default_rng(seed)
        self._rows = torch.arange(n)[:, None]

    def actor_fw(self, p: list[torch.Tensor], x: torch.Tensor) -> torch.Tensor:
        for k in range(0, len(p) - 2, 2):
            x = torch.relu(torch.baddbmm(p[k + 1], x, p[k]))
        return torch.addcmul(self.offset, self.scale, torch.tanh(torch.baddbmm(p[-1], x, p[-2])))

    @staticmethod
    def critic_fw(p: list[torch.Tensor], x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        wo, bo, wh, bh, wa, wq, bq = p
        h = torch.relu(torch.baddbmm(bo, x, wo))
        h = torch.relu(torch.baddbmm(torch.baddbmm(bh, h, wh), a, wa))
        return torch.baddbmm(bq, h, wq)

    def sample(self, batch: int = BATCH):
        idx = torch.from_numpy(self._rng.integers(0, self.size, size=(self.n, batch)))
        r = self._rows
        return (
            self.buf_obs[r, idx],
            self.buf_act[r, idx],
            self.buf_rew[r, idx],
            self.buf_next[r, idx],
            self.buf_done[r, idx],
        )

    def update(self, b=None) -> torch.Tensor:
        """One update of every agent; returns |TD| of shape (N, batch)."""
        o, a, r, o2, d = self.sample() if b is None else b
        g = self.cfg.gamma
        with torch.no_grad():
            q_next = self.critic_fw(self.critic_t, o2, self.actor_fw(self.actor_t, o2))
            y = torch.addcmul(r, 1.0 - d, q_next, value=g)
        td = y - self.critic_fw(self.critic, o, a)
        critic_loss = td.square().mean(dim=(1, 2)).sum()  # Σ_agents of each agent's mean
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        actor_loss = -self.critic_fw(self.critic, o, self.actor_fw(self.actor, o))
        actor_loss = actor_loss.mean(dim=(1, 2)).sum()
        self.actor_opt.zero_grad()
        actor_loss.backward(inputs=self.actor)
        self.actor_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, self.cfg.tau)
        return td.detach().abs().reshape(self.n, -1)


def check_equivalence(n: int = 3, updates: int = 3) -> dict[str, float]:
    """Stacked updates vs N separate rgsc updates on the same minibatches: max |Δθ|."""
    agents = [_agent(s) for s in range(n)]
    for i, a in enumerate(agents):
        _fill(a, 500, seed=i)
    st = StackedDDPG(agents, capacity=16)
    max_td = 0.0
    for _ in range(updates):
        batches = [a.buffer.sample(BATCH, 1.0) for a in agents]
        for a, b in zip(agents, batches, strict=True):
            a.buffer.sample = lambda *_args, _b=b, **_kw: _b  # this update uses batch b
        tds = np.stack([a._update().copy() for a in agents])
        stacked = tuple(
            torch.stack([getattr(b, k) for b in batches])
            for k in ("obs", "actions", "rewards", "next_obs", "dones")
        )
        td = st.update(stacked).numpy()
        max_td = max(max_td, float(np.abs(td - tds).max()))
    ref = StackedDDPG(agents, capacity=16)  # the separate agents' weights, stacked
    diff = max(
        float((x.detach() - y.detach()).abs().max())
        for x, y in zip(st._online + st._target, ref._online + ref._target, strict=True)
    )
    return {"agents": n, "updates": updates, "max_abs_param_diff": diff, "max_abs_td_diff": max_td}


def _rate(step, n: int, reps: int = 3, warm: int = 30) -> float:
    for _ in range(warm):
        step()
    rates = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(n):
            step()
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def measure(kind: str, n_agents: int, updates: int, bf16: bool = False) -> dict[str, Any]:
    """agent-updates/s of one process: ``rgsc`` (one real agent) or ``stacked`` (N)."""
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    if kind == "matmul":  # the VM's raw fp32 rate at the update's biggest product
        a, b = torch.randn(BATCH, 400), torch.randn(400, 300)
        per_s = _rate(lambda: a @ b, 4000, warm=200)
        return {
            "kind": kind,
            "agents": 0,
            "bf16": False,
            "gflop_per_s": per_s * 2 * BATCH * 120e3 / 1e9,
        }
    if kind == "rgsc":
        agent = _agent(0)
        _fill(agent)
        step = agent._update
        n_agents = 1
    elif kind == "exact":  # rgsc.agents.stacked: the bit-identical stacked update
        from rgsc.agents.stacked import _Stack

        agents = [_agent(s) for s in range(n_agents)]
        for i, a in enumerate(agents):
            _fill(a, seed=i)
        st_exact = _Stack(agents)
        cfg = agents[0].config

        def step():
            return st_exact.update([a.buffer.sample(BATCH, 1.0) for a in agents], cfg)
    else:
        agents = [_agent(s) for s in range(n_agents)]
        st = StackedDDPG(agents)
        step = st.update
    if bf16:
        inner = step

        def step():
            with torch.autocast("cpu", dtype=torch.bfloat16):
                return inner()

    steps_per_s = _rate(step, max(10, updates // n_agents))
    return {
        "kind": kind,
        "agents": n_agents,
        "bf16": bf16,
        "steps_per_s": steps_per_s,
        "agent_updates_per_s": steps_per_s * n_agents,
    }


def _subprocess(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _collect(proc: subprocess.Popen) -> dict[str, Any]:
    out, err = proc.communicate(timeout=1800)
    for line in reversed(out.splitlines()):
        if line.startswith(TAG):
            return json.loads(line[len(TAG) :])
    raise RuntimeError(f"worker failed (rc {proc.returncode}):\n{err[-2000:]}")


def run_one(kind: str, n: int, updates: int, bf16: bool = False) -> dict[str, Any]:
    return _collect(_subprocess([kind, str(n), str(updates), "1" if bf16 else "0"]))


def run_two(kind: str, n: int, updates: int) -> dict[str, Any]:
    """Two processes at once (one per core): total agent-updates/s."""
    procs = [_subprocess([kind, str(n), str(updates), "0"]) for _ in range(2)]
    res = [_collect(p) for p in procs]
    return {
        "kind": kind,
        "agents_per_process": res[0]["agents"],
        "processes": 2,
        "agent_updates_per_s": sum(r["agent_updates_per_s"] for r in res),
    }


def run_two_matmul() -> list[float]:
    """GFLOP/s of each of two processes doing the (64, 400) @ (400, 300) product at once."""
    procs = [_subprocess(["matmul", "0", "0", "0"]) for _ in range(2)]
    return [_collect(p)["gflop_per_s"] for p in procs]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--quick", action="store_true", help="seconds instead of minutes")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--worker", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        kind, n, updates, bf16 = args.worker
        res = measure(kind, int(n), int(updates), bf16=bf16 == "1")
        print(TAG + json.dumps(res), flush=True)
        return 0

    updates = 120 if args.quick else 1200  # agent-updates per timed repeat
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    res: dict[str, Any] = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "torch": torch.__version__,
        "cores": os.cpu_count(),
        "load_start": [round(x, 2) for x in load0],
        "equivalence": check_equivalence(),
        "one_process": [],
        "two_processes": [],
    }
    print("equivalence", res["equivalence"], flush=True)
    ns = (1, 2, 4, 8)
    res["one_process"].append(run_one("rgsc", 1, updates))
    for n in ns:
        res["one_process"].append(run_one("stacked", n, updates))
    res["one_process"].append(run_one("stacked", 8, updates, bf16=True))
    for r in res["one_process"]:
        print(r, flush=True)
    for n in ns[1:]:
        res["one_process"].append(run_one("exact", n, updates))
    res["two_processes"].append(run_two("rgsc", 1, updates))
    res["two_processes"].append(run_two("stacked", 4, updates))
    res["two_processes"].append(run_two("exact", 2, updates))
    res["two_processes"].append(run_two("exact", 4, updates))
    res["matmul"] = {"one": run_one("matmul", 0, 0), "two": run_two_matmul()}
    for r in res["two_processes"]:
        print(r, flush=True)
    res["load_end"] = [round(x, 2) for x in os.getloadavg()]
    res["wall_s"] = time.perf_counter() - t0

    base = res["one_process"][0]["agent_updates_per_s"]
    lines = [
        "# Stacked-agents prototype (bmm over stacked weights)",
        "",
        f"{res['date']}, torch {res['torch']}, {res['cores']} cores, load "
        f"{res['load_start']} → {res['load_end']}. Update only (replay sampling included, no "
        "env steps), (400, 300), batch 64, one torch thread per process.",
        "",
        f"Equivalence with {res['equivalence']['agents']} separate rgsc agents after "
        f"{res['equivalence']['updates']} updates: max |Δθ| = "
        f"{res['equivalence']['max_abs_param_diff']:.2e}, max |ΔTD| = "
        f"{res['equivalence']['max_abs_td_diff']:.2e}.",
        "",
        "| one process, 1 thread | agents | agent-updates/s | vs rgsc |",
        "|---|---:|---:|---:|",
    ]
    names = {"rgsc": "rgsc DDPG._update", "stacked": "prototype stacked (not exact)",
             "exact": "rgsc.agents.stacked (bit-identical)"}  # fmt: skip
    for r in res["one_process"]:
        name = names[r["kind"]]
        name += " + bf16 autocast" if r["bf16"] else ""
        lines.append(
            f"| {name} | {r['agents']} | {r['agent_updates_per_s']:,.0f} "
            f"| {r['agent_updates_per_s'] / base:.2f}× |"
        )
    b2 = res["two_processes"][0]["agent_updates_per_s"]
    lines += ["", "| both cores (2 processes) | agents/process | agent-updates/s | vs separate |",
              "|---|---:|---:|---:|"]  # fmt: skip
    for r in res["two_processes"]:
        name = "separate rgsc agents" if r["kind"] == "rgsc" else names[r["kind"]]
        lines.append(
            f"| {name} | {r['agents_per_process']} | {r['agent_updates_per_s']:,.0f} "
            f"| {r['agent_updates_per_s'] / b2:.2f}× |"
        )
    mm = res["matmul"]
    lines += [
        "",
        f"fp32 (64, 400) @ (400, 300) matmul: {mm['one']['gflop_per_s']:.1f} GFLOP/s in one "
        f"process; {' and '.join(f'{g:.1f}' for g in mm['two'])} GFLOP/s in two at once "
        f"({sum(mm['two']) / mm['one']['gflop_per_s']:.2f}× one): the two vCPUs share the "
        "arithmetic units.",
    ]
    md = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "_quick" if args.quick else ""
    (args.out / f"stacked_prototype{suffix}.json").write_text(json.dumps(res, indent=1) + "\n")
    (args.out / f"stacked_prototype{suffix}.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
