"""DDPG (Lillicrap et al., 2016) as the paper ran it: Patrick Emami's DDPG, with optional PER.

Read top to bottom: the config, the critic (the actor lives in :mod:`rgsc.agents.policy` so a
saved policy loads without this module), then :class:`DDPG` (setup, acting, the update, the
training loop), then :func:`train` for one fixed environment setting.

Per env step: act with the actor plus exploration noise (clipped to the action bounds),
store ``(s, a, r, s', terminated)``, and once the buffer holds ``learning_starts``
transitions run ``updates_per_step`` updates:

* critic: minimise ``w · (y − Q(s, a))²`` with ``y = r + γ (1 − terminated) Q'(s', μ'(s'))``
  (``w = 1`` unless prioritized). A time-limit truncation is *not* terminal, so it never
  cuts the bootstrap;
* actor: maximise ``Q(s, μ(s))``, i.e. follow ``∇_a Q · ∇_θ μ`` averaged over the batch;
* targets: ``θ' ← τ θ + (1 − τ) θ'``.

Everything random is drawn from generators owned by the agent (a ``torch.Generator`` for
the initial weights, ``numpy`` Generators for noise and replay), so the same config and seed
give bit-identical weights on the same machine.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from rgsc.agents import manual_grad, native
from rgsc.agents.noise import make_noise
from rgsc.agents.policy import Actor, Policy, fan_in_uniform_, save_policy
from rgsc.agents.replay import PrioritizedReplayBuffer, ReplayBuffer
from rgsc.evaluation import eval_seeds

#: Fixed evaluation starts used by :func:`train`: the paper protocols' own six
#: (:func:`rgsc.evaluation.eval_seeds`), disjoint from every training seed.
EVAL_SEEDS: tuple[int, ...] = tuple(eval_seeds(6))

NOISE_KINDS = ("ou", "gaussian", "none")
GRAD_KINDS = ("manual", "autograd")


# ----------------------------------------------------------------------------------------
# Configuration
# ----------------------------------------------------------------------------------------


def _bad(name: str, value: Any, why: str) -> ValueError:
    return ValueError(f"DDPGConfig.{name} {why}, got {value!r}")


def _check_float(name: str, value: Any, lo: float, hi: float, lo_open: bool, hi_open: bool):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _bad(name, value, "must be a number")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise _bad(name, value, f"must be in {lb}{lo}, {hi}{rb}")


def _check_int(name: str, value: Any, lo: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise _bad(name, value, "must be an integer")
    if value < lo:
        raise _bad(name, value, f"must be >= {lo}")


@dataclass
class DDPGConfig:
    """DDPG hyper-parameters. Defaults are Emami's DDPG code (the paper's base)."""

    actor_lr: float = 1e-4
    """Adam learning rate of the actor (Emami, Lillicrap: 1e-4)."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic (Emami, Lillicrap: 1e-3)."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.001
    """Soft target-update rate: ``θ' ← τ θ + (1 − τ) θ'`` after every update."""
    batch_size: int = 64
    """Minibatch size of each update."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (a ring: the oldest are overwritten)."""
    hidden_sizes: tuple[int, ...] = (400, 300)
    """Hidden widths of actor and critic; the critic's action joins at the second layer."""
    noise: str = "ou"
    """Exploration noise: ``"ou"`` (Ornstein-Uhlenbeck), ``"gaussian"`` or ``"none"``."""
    ou_theta: float = 0.15
    """OU mean-reversion rate θ."""
    ou_sigma: float = 0.3
    """OU volatility σ."""
    ou_dt: float = 1e-2
    """OU time step (Emami / OpenAI baselines use 1e-2, giving slowly drifting noise)."""
    gaussian_sigma: float = 0.2
    """Standard deviation of ``"gaussian"`` noise."""
    noise_relative: bool = False
    """If True, noise is multiplied by the half-range of the actions; False adds it in action
    units, as Emami's code does."""
    learning_starts: int = 64
    """Updates start once the buffer holds this many transitions (Emami: one batch)."""
    updates_per_step: int = 1
    """Gradient updates per env step once learning has started (0: collect only)."""
    critic_weight_decay: float = 0.0
    """L2 penalty on the critic's parameters (Emami: 0; Lillicrap et al.: 1e-2)."""
    prioritized: bool = False
    """Use proportional prioritized replay (Schaul et al., 2016) instead of uniform."""
    per_alpha: float = 0.6
    """PER priority exponent α."""
    per_beta0: float = 0.4
    """PER importance-sampling exponent at the start, annealed linearly to 1."""
    per_beta_steps: int = 100_000
    """Env steps over which β goes from ``per_beta0`` to 1 (then stays at 1)."""
    per_eps: float = 1e-6
    """PER priority floor: ``p = |δ| + ε``."""
    device: str = "auto"
    """Torch device: ``"auto"`` (CUDA when available, else CPU), ``"cpu"``, ``"cuda"``, ..."""
    torch_threads: int = 1
    """``torch.set_num_threads`` for this process (1 is fastest for these small nets)."""
    grad: str = "manual"
    """How the update's gradients are computed: ``"manual"`` (hand-written backward passes,
    :mod:`rgsc.agents.manual_grad`: bit-identical to autograd on the CPU and about
    1.3× faster per update; made from C++ where :mod:`rgsc.agents.native` is built, ~1.15×
    faster again with the same bits) or ``"autograd"`` (the reference; use it to change the
    losses). A batch of one always uses autograd: for one row autograd picks other kernels
    by layout."""

    def __post_init__(self) -> None:
        if isinstance(self.hidden_sizes, list):
            self.hidden_sizes = tuple(self.hidden_sizes)
        _check_float("actor_lr", self.actor_lr, 0.0, math.inf, True, True)
        _check_float("critic_lr", self.critic_lr, 0.0, math.inf, True, True)
        _check_float("gamma", self.gamma, 0.0, 1.0, False, False)
        _check_float("tau", self.tau, 0.0, 1.0, True, False)
        _check_int("batch_size", self.batch_size, 1)
        _check_int("buffer_size", self.buffer_size, 1)
        hs = self.hidden_sizes
        if (
            not isinstance(hs, tuple)
            or len(hs) < 2
            or any(isinstance(h, bool) or not isinstance(h, (int, np.integer)) for h in hs)
            or any(h < 1 for h in hs)
        ):
            raise _bad("hidden_sizes", hs, "must be a tuple of at least 2 positive integers")
        if self.noise not in NOISE_KINDS:
            raise _bad("noise", self.noise, f"must be one of {NOISE_KINDS}")
        _check_float("ou_theta", self.ou_theta, 0.0, math.inf, False, True)
        _check_float("ou_sigma", self.ou_sigma, 0.0, math.inf, False, True)
        _check_float("ou_dt", self.ou_dt, 0.0, math.inf, True, True)
        _check_float("gaussian_sigma", self.gaussian_sigma, 0.0, math.inf, False, True)
        for name in ("noise_relative", "prioritized"):
            if not isinstance(getattr(self, name), bool):
                raise _bad(name, getattr(self, name), "must be a bool")
        _check_int("learning_starts", self.learning_starts, 1)
        _check_int("updates_per_step", self.updates_per_step, 0)
        _check_float("critic_weight_decay", self.critic_weight_decay, 0.0, math.inf, False, True)
        _check_float("per_alpha", self.per_alpha, 0.0, math.inf, False, True)
        _check_float("per_beta0", self.per_beta0, 0.0, 1.0, False, False)
        _check_int("per_beta_steps", self.per_beta_steps, 1)
        _check_float("per_eps", self.per_eps, 0.0, math.inf, True, True)
        if not isinstance(self.device, str):
            raise _bad("device", self.device, "must be a string")
        if self.device != "auto":
            try:
                torch.device(self.device)
            except (RuntimeError, TypeError, ValueError):
                raise _bad("device", self.device, "must be 'auto' or a torch device") from None
        _check_int("torch_threads", self.torch_threads, 1)
        if self.grad not in GRAD_KINDS:
            raise _bad("grad", self.grad, f"must be one of {GRAD_KINDS}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (tuples become lists)."""
        d = dataclasses.asdict(self)
        d["hidden_sizes"] = list(self.hidden_sizes)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DDPGConfig:
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError`` naming them."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown DDPGConfig field(s): {', '.join(unknown)}")
        return cls(**dict(d))


def resolve_device(device: str) -> torch.device:
    """``"auto"`` → CUDA when available, else CPU; anything else as given."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


#: ``torch.optim.Adam``'s defaults, which every optimiser here uses.
ADAM_BETAS, ADAM_EPS = (0.9, 0.999), 1e-8


def fused_adam_kernel(params, grads, exp_avgs, exp_avg_sqs, steps, lr, weight_decay) -> None:
    """The fused Adam kernel, called as ``torch.optim.Adam(fused=True)`` calls it.

    ``steps`` must already be incremented (torch increments them just before this call); one
    tensor may stand for several parameters, since the kernel only reads it.
    """
    torch._fused_adam_(
        params,
        grads,
        exp_avgs,
        exp_avg_sqs,
        [],
        steps,
        amsgrad=False,
        lr=float(lr),
        beta1=ADAM_BETAS[0],
        beta2=ADAM_BETAS[1],
        weight_decay=float(weight_decay),
        eps=ADAM_EPS,
        maximize=False,
        grad_scale=None,
        found_inf=None,
    )


def _fused_adam_step(params, grads, exp_avgs, exp_avg_sqs, steps, lr, weight_decay) -> None:
    """One step of the fused Adam kernel, exactly as ``torch.optim.Adam(fused=True)`` takes it."""
    torch._foreach_add_(steps, 1)
    fused_adam_kernel(params, grads, exp_avgs, exp_avg_sqs, steps, lr, weight_decay)


@functools.cache
def _fused_adam_works(device_type: str) -> bool:
    """Does the fused Adam kernel run on this device type? (probed once per process)

    Probed by calling the kernel, not by building ``torch.optim.Adam``: that imports
    ``torch._dynamo``, ~1.5 s of every fresh process's start.
    """
    try:
        p = torch.zeros(4, device=device_type)
        m, v = torch.zeros_like(p), torch.zeros_like(p)
        step = torch.zeros((), dtype=torch.float32, device=device_type)
        _fused_adam_step([p], [torch.ones_like(p)], [m], [v], [step], 1e-3, 0.0)
        return bool(torch.isfinite(p).all())
    except (RuntimeError, TypeError, ValueError, NotImplementedError):
        return False


def make_adam(params, lr: float, weight_decay: float, device: torch.device) -> torch.optim.Adam:
    """Fused Adam where the device supports it (much faster per step), else foreach Adam."""
    params = list(params)
    if _fused_adam_works(device.type):
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, foreach=True)


class FastAdam:
    """``torch.optim.Adam(fused=True)``'s arithmetic without ``torch.optim``'s costs.

    ``Optimizer.step`` spends about as long in per-call Python bookkeeping (grouping tensors
    by device, state look-ups, hooks) as the fused kernel itself needs for these small nets,
    and building a ``torch.optim.Adam`` imports ``torch._dynamo`` (~1.5 s per process).
    So this keeps Adam's state itself (zeros, as torch initialises it) and calls the same
    fused kernel with the same arguments: bit-identical results (tested against
    ``torch.optim.Adam``). A real ``torch.optim.Adam`` is built only to save or load state
    (:meth:`state_dict` is torch's format), or where the fused kernel is unavailable (then
    every step is its foreach ``step``).

    One step counter serves all parameters while they all get gradients (they always do in
    DDPG's losses): torch keeps one per parameter, all with the same value, and the kernel
    only reads them, so one scalar ``add_`` per step does. A step where a parameter has no
    gradient skips it, as torch does, and from then on each parameter counts its own steps.
    """

    def __init__(self, params, lr: float, weight_decay: float, device: torch.device):
        self.params = list(params)
        self.lr, self.weight_decay, self.device = float(lr), float(weight_decay), device
        self._opt: torch.optim.Adam | None = None
        self._state: tuple[list[torch.Tensor], list[torch.Tensor]] | None = None
        self._shared: torch.Tensor | None = None
        self._steps: list[torch.Tensor] = []
        if _fused_adam_works(device.type):
            self._state = (
                [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params],
                [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params],
            )
            zero = torch.zeros((), dtype=torch.float32, device=device)
            self._set_steps([zero] * len(self.params))
        else:
            self._opt = make_adam(self.params, lr, weight_decay, device)

    def _set_steps(self, steps: list[torch.Tensor]) -> None:
        """Per-parameter step tensors; one shared tensor if their counts are all equal."""
        if steps and all(torch.equal(s, steps[0]) for s in steps):
            self._shared = steps[0].detach().clone()
            self._steps = [self._shared] * len(steps)
        else:
            self._shared = None
            self._steps = [s.detach().clone() for s in steps]

    @property
    def opt(self) -> torch.optim.Adam:
        """A ``torch.optim.Adam`` holding this optimiser's state (built on first use)."""
        if self._opt is None:
            self._opt = torch.optim.Adam(
                self.params, lr=self.lr, weight_decay=self.weight_decay, fused=True
            )
        if self._state is not None:
            m, v = self._state
            for p, mp, vp, sp in zip(self.params, m, v, self._steps, strict=True):
                # Each its own copy of the count: torch increments each one it holds.
                self._opt.state[p] = {"step": sp.clone(), "exp_avg": mp, "exp_avg_sq": vp}
        return self._opt

    def zero_grad(self) -> None:
        """``zero_grad(set_to_none=True)`` without the optimiser's per-call overhead."""
        for p in self.params:
            p.grad = None

    def step(self, grads: list[torch.Tensor | None] | None = None) -> None:
        """One Adam step with each parameter's ``.grad``, or with ``grads`` (one per
        parameter, in order; ``.grad`` is then neither read nor set)."""
        if grads is not None and len(grads) != len(self.params):
            raise ValueError(f"got {len(grads)} gradients for {len(self.params)} parameters")
        if self._state is None:
            if grads is not None:
                for p, g in zip(self.params, grads, strict=True):
                    p.grad = g
            self.opt.step()
            return
        m, v = self._state
        if grads is None:
            grads = [p.grad for p in self.params]
        if self._shared is not None and all(g is not None for g in grads):
            self._shared.add_(1)
            fused_adam_kernel(self.params, grads, m, v, self._steps, self.lr, self.weight_decay)
            return
        if self._shared is not None:  # counts will diverge: one tensor per parameter
            self._steps = [self._shared.clone() for _ in self.params]
            self._shared = None
        # As torch: a parameter without a gradient is skipped.
        keep = [i for i, g in enumerate(grads) if g is not None]
        if keep:
            _fused_adam_step(
                [self.params[i] for i in keep],
                [grads[i] for i in keep],
                [m[i] for i in keep],
                [v[i] for i in keep],
                [self._steps[i] for i in keep],
                self.lr,
                self.weight_decay,
            )

    def state_dict(self) -> dict[str, Any]:
        return self.opt.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        opt = self.opt
        opt.load_state_dict(state)
        group = opt.param_groups[0]
        self.lr, self.weight_decay = float(group["lr"]), float(group["weight_decay"])
        if self._state is not None:  # take over the loaded tensors
            st = [opt.state[p] for p in self.params]
            self._state = ([s["exp_avg"] for s in st], [s["exp_avg_sq"] for s in st])
            self._set_steps([s["step"] for s in st])


# ----------------------------------------------------------------------------------------
# Critic
# ----------------------------------------------------------------------------------------


class Critic(nn.Module):
    """``Q(s, a)``: ``s → h1``, then ``[h1, a] → h2 → … → 1`` (ReLU hidden, linear output).

    As in Lillicrap et al. and Emami, the action enters at the second hidden layer. That
    layer is stored as Emami builds it, two weight matrices on ``h1`` and on ``a`` (one
    bias), ``W [h1; a] = W_h h1 + W_a a``: the actor's gradient then needs only ``W_a``,
    not a product with the whole ``W``. Hidden layers use fan-in uniform init (the joint
    layer's fan-in is ``h1 + act_dim``), the output layer ``U[-3e-3, 3e-3]``.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden_sizes: Sequence[int] = (400, 300),
        *,
        generator: torch.Generator | None = None,
        final_init: float = 3e-3,
    ):
        super().__init__()
        h = tuple(int(x) for x in hidden_sizes)
        self.fc_obs = nn.Linear(obs_dim, h[0])
        self.joint_h = nn.Linear(h[0], h[1])
        self.joint_a = nn.Linear(act_dim, h[1], bias=False)
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(h[1:]))
        self.out = nn.Linear(h[-1], 1)
        if generator is not None:
            fan_in_uniform_(self.fc_obs, generator)
            bound = 1.0 / float(h[0] + act_dim) ** 0.5
            fan_in_uniform_(self.joint_h, generator, bound)
            with torch.no_grad():
                nn.init.uniform_(self.joint_a.weight, -bound, bound, generator=generator)
            for layer in self.hidden:
                fan_in_uniform_(layer, generator)
            fan_in_uniform_(self.out, generator, final_init)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        # F.linear is nn.Linear.forward without the module call (as in Actor.forward).
        fc, jh = self.fc_obs, self.joint_h
        x = torch.relu(F.linear(obs, fc.weight, fc.bias))
        x = F.linear(x, jh.weight, jh.bias)
        x = torch.relu(torch.addmm(x, action, self.joint_a.weight.t()))
        for layer in self.hidden:
            x = torch.relu(F.linear(x, layer.weight, layer.bias))
        return F.linear(x, self.out.weight, self.out.bias)


# ----------------------------------------------------------------------------------------
# Agent
# ----------------------------------------------------------------------------------------


class TrainResult(NamedTuple):
    """What :meth:`DDPG.train_episodes` did."""

    episode_returns: np.ndarray
    """``(n_episodes,)`` float64 undiscounted training returns (with exploration noise)."""
    episode_lengths: np.ndarray
    """``(n_episodes,)`` int64."""
    td_errors: np.ndarray
    """|TD errors| of every transition used in the updates, before each update (1-d
    float64, concatenated in update order; empty if no update ran)."""
    env_steps: int
    """Env steps taken."""
    updates: int
    """Gradient updates made."""


class _GrowLog:
    """A float64 array that grows by doubling; ``extend`` copies, ``view`` returns a copy."""

    def __init__(self, capacity: int = 1024):
        self._a = np.empty(max(1, capacity), dtype=np.float64)
        self._n = 0

    def extend(self, x: np.ndarray) -> None:
        n = self._n + x.shape[0]
        if n > self._a.shape[0]:
            grown = np.empty(max(n, 2 * self._a.shape[0]), dtype=np.float64)
            grown[: self._n] = self._a[: self._n]
            self._a = grown
        self._a[self._n : n] = x
        self._n = n

    def array(self) -> np.ndarray:
        return self._a[: self._n].copy()


def _episode_cap(env: gym.Env) -> int | None:
    """The registered episode length of ``env`` (wrapped or unwrapped), if any."""
    spec = env.spec
    if spec is not None and spec.max_episode_steps is not None:
        return int(spec.max_episode_steps)
    spec = env.unwrapped.spec
    if spec is not None and spec.id in gym.registry:
        steps = gym.spec(spec.id).max_episode_steps
        return None if steps is None else int(steps)
    return None


class DDPG:
    """A DDPG agent: actor, critic, their targets and optimisers, replay and noise.

    ``action_high`` (and optionally ``action_low``, default ``-action_high``) are the
    bounds actions are scaled and clipped to.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        action_high: np.ndarray,
        config: DDPGConfig,
        seed: int,
        *,
        action_low: np.ndarray | None = None,
    ):
        if not isinstance(config, DDPGConfig):
            raise TypeError(f"config must be a DDPGConfig, got {type(config).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.config = config
        self.seed = int(seed)
        self.obs_dim = int(obs_dim)
        self.act_dim = int(act_dim)
        high = np.asarray(action_high, dtype=np.float32).reshape(self.act_dim)
        low = -high if action_low is None else np.asarray(action_low, np.float32).reshape(-1)
        if low.shape != high.shape or not np.all(np.isfinite(low) & np.isfinite(high)):
            raise ValueError(f"action bounds must be finite, shape ({act_dim},): {low}, {high}")
        if not np.all(high > low):
            raise ValueError(f"action_high must exceed action_low, got {low} and {high}")
        self.action_low, self.action_high = low, high

        # Process-wide torch settings for fast small-net CPU training.
        torch.set_num_threads(config.torch_threads)
        torch.set_flush_denormal(True)  # denormals in Adam's state slow CPU steps ~3x
        self.device = resolve_device(config.device)

        # Networks: initialised on the CPU from a seeded generator, then moved.
        gen = torch.Generator().manual_seed(self.seed)
        hs = config.hidden_sizes
        self.actor = Actor(self.obs_dim, self.act_dim, low, high, hs, generator=gen)
        self.critic = Critic(self.obs_dim, self.act_dim, hs, generator=gen)
        self.actor.to(self.device)
        self.critic.to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        self._actor_params = list(self.actor.parameters())
        self._critic_params = list(self.critic.parameters())
        self._online = self._actor_params + self._critic_params
        self._target = [*self.actor_target.parameters(), *self.critic_target.parameters()]
        self.actor_opt = FastAdam(self._actor_params, config.actor_lr, 0.0, self.device)
        self.critic_opt = FastAdam(
            self._critic_params, config.critic_lr, config.critic_weight_decay, self.device
        )
        # The hand-written update's view of the four nets (parameters change in place only).
        self._layers = manual_grad.Layers.of(self)
        self._seeds: Any = None  # its constant loss-gradient seeds, made at the first update
        self._native: native.NativeLearner | None = None  # the C++ update, at the first one

        # numpy generators for noise and replay, independent streams from the one seed.
        noise_ss, replay_ss = np.random.SeedSequence(self.seed).spawn(2)
        self.noise = make_noise(
            config.noise,
            self.act_dim,
            np.random.Generator(np.random.PCG64(noise_ss)),
            ou_theta=config.ou_theta,
            ou_sigma=config.ou_sigma,
            ou_dt=config.ou_dt,
            gaussian_sigma=config.gaussian_sigma,
        )
        self._noise_scale = (high - low) / 2.0 if config.noise_relative else np.ones_like(high)
        replay_rng = np.random.Generator(np.random.PCG64(replay_ss))
        if config.prioritized:
            self.buffer: ReplayBuffer = PrioritizedReplayBuffer(
                config.buffer_size,
                self.obs_dim,
                self.act_dim,
                replay_rng,
                self.device,
                alpha=config.per_alpha,
                eps=config.per_eps,
            )
        else:
            self.buffer = ReplayBuffer(
                config.buffer_size, self.obs_dim, self.act_dim, replay_rng, self.device
            )

        self.global_step = 0
        """Env steps taken by :meth:`train_episodes` so far."""
        self.num_updates = 0
        """Gradient updates so far."""

        # Preallocated buffers for the per-step acting path.
        self._obs_np = np.zeros((1, self.obs_dim), dtype=np.float32)
        self._obs_t = torch.from_numpy(self._obs_np)
        self._act_np = np.zeros(self.act_dim, dtype=np.float32)
        self._td_np = np.zeros(config.batch_size, dtype=np.float64)

    @classmethod
    def for_env(cls, env_id: str, config: DDPGConfig, seed: int, **kwargs: Any) -> DDPG:
        """An agent sized for ``env_id``'s observation and (Box) action spaces.

        ``kwargs`` go to the constructor (a subclass's own arguments)."""
        env = gym.make(env_id)
        try:
            obs_space, act_space = env.observation_space, env.action_space
        finally:
            env.close()
        if not isinstance(act_space, gym.spaces.Box):
            raise ValueError(f"DDPG needs a Box action space; {env_id} has {act_space}")
        return cls(
            int(np.prod(obs_space.shape)),
            int(np.prod(act_space.shape)),
            np.asarray(act_space.high, dtype=np.float32).reshape(-1),
            config,
            seed,
            action_low=np.asarray(act_space.low, dtype=np.float32).reshape(-1),
            **kwargs,
        )

    # -- acting ----------------------------------------------------------------------------

    def act(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """Actions for a batch ``(n, obs_dim) -> (n, act_dim)``, clipped to the bounds.

        ``explore=True`` adds the noise process (one OU state per row, drawn from the agent's
        noise generator, so it advances the training noise stream).
        """
        x = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs_dim)
        with torch.inference_mode():
            a = self.actor(torch.from_numpy(x).to(self.device)).cpu().numpy()
        if explore:
            a = a + self.noise.sample(a.shape[0]) * self._noise_scale
        return np.clip(a, self.action_low, self.action_high).astype(np.float32, copy=False)

    def _explore_one(self, obs: np.ndarray) -> np.ndarray:
        """The training loop's ``act(obs[None], explore=True)[0]`` without allocations.

        The actor's forward makes the same ops as ``Actor.forward`` (so the same bits)
        without the module call: from C++ once the agent's C++ update exists
        (:mod:`rgsc.agents.native`), else through the layers looked up once
        (:func:`rgsc.agents.manual_grad.actor_forward`). The forward to a numpy action,
        by hand here: module call ~73 µs, looked-up layers 46–51 µs, C++ 30 µs.
        """
        self._obs_np[0] = obs
        if self._native is not None:  # the same forward from C++ (CPU only: no copies)
            a = self._native.act(self._obs_t).numpy()
        else:
            with torch.inference_mode():
                x = self._obs_t.to(self.device)
                a = manual_grad.actor_forward(self._layers.actor, x)[0].cpu().numpy()
        noise = self.noise.sample(1)
        out = self._act_np
        np.multiply(noise[0], self._noise_scale, out=out, casting="same_kind")
        out += a[0]
        np.clip(out, self.action_low, self.action_high, out=out)
        return out

    def policy(self) -> Policy:
        """The deterministic policy, sharing this agent's live actor weights."""
        return Policy(self.actor, {"env_id": None, "config": self.config.to_dict()})

    # -- learning --------------------------------------------------------------------------

    def beta(self) -> float:
        """PER importance exponent now: linear from ``per_beta0`` to 1 over ``per_beta_steps``."""
        c = self.config
        frac = min(1.0, self.global_step / c.per_beta_steps)
        return c.per_beta0 + (1.0 - c.per_beta0) * frac

    def _update(self) -> np.ndarray:
        """One DDPG update on a replay minibatch; returns the batch's |TD| (a reused view)."""
        c = self.config
        b = self.buffer.sample(c.batch_size, self.beta())
        td = self._learn(b)
        self.num_updates += 1
        np.abs(td.detach().reshape(-1).cpu().numpy(), out=self._td_np, casting="same_kind")
        if c.prioritized:
            self.buffer.update_priorities(self.buffer._idx, self._td_np)
        return self._td_np

    def _learn(self, b: Any) -> torch.Tensor:
        """The gradient step on minibatch ``b``; returns its TD errors ``y − Q(s, a)``.

        The code below is the algorithm, with autograd (``grad="autograd"``); the default
        ``grad="manual"`` computes the same numbers with hand-written gradients
        (:func:`rgsc.agents.manual_grad.learn`).
        """
        c = self.config
        if c.grad == "manual" and c.batch_size > 1:
            # The same update from C++ where it is built (rgsc.agents.native: same bits).
            nat = self._native
            if nat is not None and nat.valid(self, b.rewards.shape[0]):
                return nat.learn(b)
            if native.NativeLearner.usable(self):
                self._native = native.NativeLearner(self, manual_grad.seeds_of(self, b.rewards))
                return self._native.learn(b)
            return manual_grad.learn(self, b)
        # Critic: regress Q(s, a) onto the bootstrapped target from the target networks.
        with torch.no_grad():
            q_next = self.critic_target(b.next_obs, self.actor_target(b.next_obs))
            y = torch.addcmul(b.rewards, 1.0 - b.dones, q_next, value=c.gamma)
        td = y - self.critic(b.obs, b.actions)
        sq = td.square()
        critic_loss = (b.weights * sq).mean() if c.prioritized else sq.mean()
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        # Actor: ascend Q(s, μ(s)); gradients flow through the critic into the actor only.
        actor_loss = -self.critic(b.obs, self.actor(b.obs)).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward(inputs=self._actor_params)
        self.actor_opt.step()

        # Targets: θ' ← θ' + τ (θ − θ').
        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, c.tau)
        return td

    def train_episodes(
        self,
        env: gym.Env,
        n_episodes: int,
        seeds: Sequence[int] | None = None,
        progress: Any = None,
    ) -> TrainResult:
        """Run ``n_episodes`` training episodes on ``env`` with its physics as set.

        ``env`` is a Gymnasium env, from ``gym.make`` (its ``TimeLimit`` truncates) or
        unwrapped: either way episodes are also cut at the registered
        ``max_episode_steps``. Truncation is not termination: only ``terminated`` is
        stored as the done flag. ``seeds[i]`` seeds the reset of episode ``i``; ``None``
        resets without a seed, continuing the env's RNG. The noise process is reset at each
        episode start. ``progress``: optional tqdm-like bar, ``update(1)`` per episode with
        the return as postfix.
        """
        if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)):
            raise ValueError(f"n_episodes must be an integer, got {n_episodes!r}")
        if n_episodes < 0:
            raise ValueError(f"n_episodes must be >= 0, got {n_episodes!r}")
        if seeds is not None and len(seeds) != n_episodes:
            raise ValueError(f"got {len(seeds)} seeds for {n_episodes} episodes")
        c = self.config
        cap = _episode_cap(env)
        returns = np.zeros(n_episodes, dtype=np.float64)
        lengths = np.zeros(n_episodes, dtype=np.int64)
        td_log = _GrowLog(n_episodes * (cap or 200) * c.updates_per_step * c.batch_size)
        steps0, updates0 = self.global_step, self.num_updates
        buffer = self.buffer

        for ep in range(n_episodes):
            seed = None if seeds is None else int(seeds[ep])
            obs, _ = env.reset(seed=seed)
            self.noise.reset()
            ep_return, ep_len = 0.0, 0
            while True:
                action = self._explore_one(obs)
                next_obs, reward, terminated, truncated, _ = env.step(action.copy())
                ep_len += 1
                truncated = truncated or (cap is not None and ep_len >= cap)
                buffer.add(obs, action, reward, next_obs, terminated)
                self.global_step += 1
                ep_return += float(reward)
                if len(buffer) >= c.learning_starts:
                    for _ in range(c.updates_per_step):
                        td_log.extend(self._update())
                if terminated or truncated:
                    break
                obs = next_obs
            returns[ep], lengths[ep] = ep_return, ep_len
            if progress is not None:
                progress.update(1)
                progress.set_postfix(ret=f"{ep_return:.1f}", refresh=False)

        return TrainResult(
            returns,
            lengths,
            td_log.array(),
            self.global_step - steps0,
            self.num_updates - updates0,
        )

    def td_errors(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> np.ndarray:
        """``|r + γ (1 − terminated) Q'(s', μ'(s')) − Q(s, a)|`` per transition (float64, 1-d)."""

        def t(x: Any, width: int) -> torch.Tensor:
            a = np.asarray(x, dtype=np.float32).reshape(-1, width)
            return torch.from_numpy(np.ascontiguousarray(a)).to(self.device)

        o, a = t(obs, self.obs_dim), t(actions, self.act_dim)
        r, o2, d = t(rewards, 1), t(next_obs, self.obs_dim), t(terminated, 1)
        if not (o.shape[0] == a.shape[0] == r.shape[0] == o2.shape[0] == d.shape[0]):
            raise ValueError("td_errors inputs must all have the same number of transitions")
        with torch.inference_mode():
            q_next = self.critic_target(o2, self.actor_target(o2))
            y = r + self.config.gamma * (1.0 - d) * q_next
            td = (y - self.critic(o, a)).abs()
        return td.reshape(-1).cpu().numpy().astype(np.float64)

    # -- persistence -----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """A snapshot (deep copy) of everything needed to resume bit-exactly: networks,
        optimisers, replay contents, noise state and RNG states, counters and config."""
        torch_state = copy.deepcopy(
            {
                "actor": self.actor.state_dict(),
                "critic": self.critic.state_dict(),
                "actor_target": self.actor_target.state_dict(),
                "critic_target": self.critic_target.state_dict(),
                "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict(),
            }
        )
        return {
            "config": self.config.to_dict(),
            "seed": self.seed,
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "action_low": self.action_low.copy(),
            "action_high": self.action_high.copy(),
            **torch_state,
            "buffer": self.buffer.state_dict(),  # copies
            "noise": copy.deepcopy(self.noise.state_dict()),
            "global_step": self.global_step,
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        """Restore :meth:`state_dict` output into this agent.

        The agent must have the same dimensions and the same config (``device`` and
        ``torch_threads`` may differ); otherwise ``ValueError`` names what differs.
        """
        for key in ("obs_dim", "act_dim"):
            if int(d[key]) != getattr(self, key):
                raise ValueError(f"state has {key}={d[key]}, agent has {getattr(self, key)}")
        cfg = DDPGConfig.from_dict(d["config"])
        # Where it runs may change; what it learns with may not.
        local = ("device", "torch_threads")
        diff = [
            f.name
            for f in dataclasses.fields(DDPGConfig)
            if f.name not in local and getattr(cfg, f.name) != getattr(self.config, f.name)
        ]
        if diff:
            raise ValueError(f"state was saved with a different config: {', '.join(diff)}")
        self.seed = int(d["seed"])
        self.actor.load_state_dict(d["actor"])
        self.critic.load_state_dict(d["critic"])
        self.actor_target.load_state_dict(d["actor_target"])
        self.critic_target.load_state_dict(d["critic_target"])
        self.actor_opt.load_state_dict(d["actor_opt"])
        self.critic_opt.load_state_dict(d["critic_opt"])
        self.buffer.load_state_dict(d["buffer"])
        self.noise.load_state_dict(d["noise"])
        self.global_step = int(d["global_step"])
        self.num_updates = int(d["num_updates"])

    def save_policy(self, path: Any, *, env_id: str, physics: Any) -> None:
        """Save the actor as a policy folder (``actor.pt`` + ``policy.json``)."""
        meta = {
            "algorithm": "ddpg",
            "env_id": env_id,
            "physics": physics,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "global_step": self.global_step,
        }
        save_policy(path, self.actor, metadata=meta)


# ----------------------------------------------------------------------------------------
# Training on one fixed setting
# ----------------------------------------------------------------------------------------


def train(
    env_id: str,
    physics: dict,
    total_steps: int,
    seed: int,
    config: DDPGConfig | None = None,
    eval_every: int | None = None,
    progress: bool = True,
    eval_seeds: Sequence[int] = EVAL_SEEDS,
) -> tuple[DDPG, list[dict]]:
    """Train DDPG on ``env_id`` with fixed ``physics`` for ``total_steps`` env steps.

    Runs whole episodes until at least ``total_steps`` steps are done; the first reset is
    seeded with ``seed``, later ones continue the env's RNG. Returns the agent and a learning
    curve, one dict per episode: ``episode``, ``env_step`` (after it), ``return`` (training
    return, with noise), ``wall_s``; every ``eval_every`` env steps the episode's dict also
    gets ``eval_return``, the mean deterministic return over ``eval_seeds``.
    """
    from tqdm.auto import tqdm

    from rgsc.rollout import rollout

    if isinstance(total_steps, bool) or not isinstance(total_steps, (int, np.integer)):
        raise ValueError(f"total_steps must be an integer, got {total_steps!r}")
    if total_steps < 0:
        raise ValueError(f"total_steps must be >= 0, got {total_steps!r}")
    if eval_every is not None and (isinstance(eval_every, bool) or eval_every < 1):
        raise ValueError(f"eval_every must be None or >= 1, got {eval_every!r}")
    config = DDPGConfig() if config is None else config
    env = gym.make(env_id)
    env.unwrapped.set_physics(**physics)
    agent = DDPG.for_env(env_id, config, seed)
    curve: list[dict] = []
    next_eval = eval_every
    t0 = time.perf_counter()
    bar = tqdm(total=total_steps, unit="step", disable=not progress, desc=f"ddpg {physics}")
    try:
        episode = 0
        while agent.global_step < total_steps:
            res = agent.train_episodes(env, 1, seeds=[seed] if episode == 0 else None)
            row = {
                "episode": episode,
                "env_step": agent.global_step,
                "return": float(res.episode_returns[0]),
                "wall_s": time.perf_counter() - t0,
            }
            if next_eval is not None and agent.global_step >= next_eval:
                ro = rollout(agent.policy(), env_id, [physics] * len(eval_seeds), eval_seeds)
                row["eval_return"] = float(ro.returns.mean())
                while next_eval <= agent.global_step:
                    next_eval += eval_every
            curve.append(row)
            bar.update(min(res.env_steps, total_steps - bar.n))
            bar.set_postfix(ret=f"{row['return']:.1f}", refresh=False)
            episode += 1
    finally:
        bar.close()
        env.close()
    return agent, curve
