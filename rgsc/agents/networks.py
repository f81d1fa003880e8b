"""DDPG's two networks: the actor ``μ(s)`` and the critic ``Q(s, a)``.

Both as Lillicrap et al. and Emami build them: ReLU hidden layers, fan-in uniform init for
the hidden layers and ``U[-3e-3, 3e-3]`` for the output layers. This module needs only
torch, so a saved policy (:mod:`rgsc.agents.policy`) loads without the training code.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F


def fan_in_uniform_(layer: nn.Linear, generator: torch.Generator, bound: float | None = None):
    """Lillicrap et al.'s init: weights and biases ~ U[-b, b], ``b = 1/√fan_in`` by default."""
    b = 1.0 / float(layer.in_features) ** 0.5 if bound is None else float(bound)
    with torch.no_grad():
        nn.init.uniform_(layer.weight, -b, b, generator=generator)
        nn.init.uniform_(layer.bias, -b, b, generator=generator)


class Actor(nn.Module):
    """``obs → h1 → h2 → … → act``: ReLU hidden layers, then ``tanh`` scaled to the bounds.

    The output is ``offset + scale · tanh(·)`` with ``scale = (high − low)/2`` and
    ``offset = (high + low)/2`` (for the usual symmetric bounds, ``high · tanh``).
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        action_low: Sequence[float] | np.ndarray,
        action_high: Sequence[float] | np.ndarray,
        hidden_sizes: Sequence[int] = (400, 300),
        *,
        generator: torch.Generator | None = None,
        final_init: float = 3e-3,
    ):
        super().__init__()
        low = torch.as_tensor(np.asarray(action_low, dtype=np.float32).reshape(act_dim))
        high = torch.as_tensor(np.asarray(action_high, dtype=np.float32).reshape(act_dim))
        self.obs_dim = int(obs_dim)
        self.act_dim = int(act_dim)
        self.hidden_sizes = tuple(int(h) for h in hidden_sizes)
        sizes = (self.obs_dim, *self.hidden_sizes)
        self.hidden = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(sizes))
        self.out = nn.Linear(sizes[-1], self.act_dim)
        self.register_buffer("action_scale", (high - low) / 2.0)
        self.register_buffer("action_offset", (high + low) / 2.0)
        if generator is not None:
            for layer in self.hidden:
                fan_in_uniform_(layer, generator)
            fan_in_uniform_(self.out, generator, final_init)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        # F.linear on the layers' own parameters is exactly nn.Linear.forward, without a
        # module call per layer: that overhead is ~10% of a 60-row evaluation step.
        x = obs
        for layer in self.hidden:
            x = torch.relu(F.linear(x, layer.weight, layer.bias))
        out = self.out
        y = torch.tanh(F.linear(x, out.weight, out.bias))
        return torch.addcmul(self.action_offset, self.action_scale, y)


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
