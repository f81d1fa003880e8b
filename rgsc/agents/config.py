"""DDPG's hyper-parameters: one dataclass, one docstring per field, validated on creation.

Defaults are Patrick Emami's DDPG code, the paper's base. Run specs store only the fields
that differ from these defaults (``rgsc.experiments.spec``), so a default never changes and
a field is never renamed: either would orphan stored runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rgsc.checks import check_choice, check_fraction, check_int, check_nonnegative, check_positive

if TYPE_CHECKING:
    import torch

NOISE_KINDS = ("ou", "gaussian", "none")
GRAD_KINDS = ("manual", "autograd")


def _bad(name: str, value: Any, why: str) -> ValueError:
    return ValueError(f"DDPGConfig.{name} {why}, got {value!r}")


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
    """How the update's gradients are computed; both give the same bits (tested over whole
    runs). ``"manual"``: hand-written backward passes in C++ (:mod:`rgsc.agents.native`) on
    the CPU where that is built, else autograd. ``"autograd"``: always the autograd
    reference (:meth:`rgsc.agents.DDPG.reference_update`), the one to edit to change the
    losses. A batch of one always uses autograd: for one row autograd picks other kernels."""

    def __post_init__(self) -> None:
        if isinstance(self.hidden_sizes, list):
            self.hidden_sizes = tuple(self.hidden_sizes)
        check_positive("DDPGConfig.actor_lr", self.actor_lr)
        check_positive("DDPGConfig.critic_lr", self.critic_lr)
        check_fraction("DDPGConfig.gamma", self.gamma)
        check_fraction("DDPGConfig.tau", self.tau, low_open=True)
        check_int("DDPGConfig.batch_size", self.batch_size, at_least=1)
        check_int("DDPGConfig.buffer_size", self.buffer_size, at_least=1)
        hs = self.hidden_sizes
        if (
            not isinstance(hs, tuple)
            or len(hs) < 2
            or any(isinstance(h, bool) or not isinstance(h, (int, np.integer)) for h in hs)
            or any(h < 1 for h in hs)
        ):
            raise _bad("hidden_sizes", hs, "must be a tuple of at least 2 positive integers")
        check_choice("DDPGConfig.noise", self.noise, NOISE_KINDS)
        check_nonnegative("DDPGConfig.ou_theta", self.ou_theta)
        check_nonnegative("DDPGConfig.ou_sigma", self.ou_sigma)
        check_positive("DDPGConfig.ou_dt", self.ou_dt)
        check_nonnegative("DDPGConfig.gaussian_sigma", self.gaussian_sigma)
        for name in ("noise_relative", "prioritized"):
            if not isinstance(getattr(self, name), bool):
                raise _bad(name, getattr(self, name), "must be a bool")
        check_int("DDPGConfig.learning_starts", self.learning_starts, at_least=1)
        check_int("DDPGConfig.updates_per_step", self.updates_per_step, at_least=0)
        check_nonnegative("DDPGConfig.critic_weight_decay", self.critic_weight_decay)
        check_nonnegative("DDPGConfig.per_alpha", self.per_alpha)
        check_fraction("DDPGConfig.per_beta0", self.per_beta0)
        check_int("DDPGConfig.per_beta_steps", self.per_beta_steps, at_least=1)
        check_positive("DDPGConfig.per_eps", self.per_eps)
        if not isinstance(self.device, str):
            raise _bad("device", self.device, "must be a string")
        if self.device != "auto":
            import torch  # only here: a run spec with the default device never imports torch

            try:
                torch.device(self.device)
            except (RuntimeError, TypeError, ValueError):
                raise _bad("device", self.device, "must be 'auto' or a torch device") from None
        check_int("DDPGConfig.torch_threads", self.torch_threads, at_least=1)
        check_choice("DDPGConfig.grad", self.grad, GRAD_KINDS)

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
    import torch

    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)
