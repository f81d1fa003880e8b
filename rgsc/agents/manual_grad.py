"""DDPG's update with hand-written gradients: autograd's exact arithmetic, without autograd.

Why: on a CPU, a (400, 300) update spent about a seventh of its time in autograd's
bookkeeping (graph nodes, saved tensors, transposed views, the engine's walk) rather than in
arithmetic; doing the backward by hand measured 1.16× faster per update, and 1.34× with
the overhead cuts below (``docs/decisions.md``, "Performance"). The two networks are small
and fixed in shape (:class:`rgsc.agents.policy.Actor`, :class:`rgsc.agents.ddpg.Critic`),
so their backward passes are short to write out.

**Bit-identical to autograd** (``tests/test_ddpg.py`` checks whole training runs, uniform
and prioritized, several batch sizes, depths and action sizes). Each step calls the kernel
autograd's derivative formula calls, on operands of the same layout: for ``y = x Wᵀ + b``
(``addmm``) the input gradient is ``mm(g, W)``, the weight gradient ``mm(gᵀ, x)`` and the
bias gradient ``g.sum(0)``; ReLU's is ``threshold_backward(g, y, 0)`` and tanh's
``tanh_backward(g, y)``; the losses' gradients are formed in autograd's order (``mean``
divides a tensor of ones by the batch size; ``square`` gives ``g · (2 δ)``; ``w · δ²``
gives ``(g · w) · (2 δ)``). No tensor receives two gradient contributions in these graphs,
so there is no accumulation order to match. The parameters must be contiguous (they are:
``nn.Linear``'s own, or rows of a stack), since autograd picks its formula by layout.
``DDPGConfig(grad="autograd")`` runs the plain autograd version instead, the reference.
:mod:`rgsc.agents.native` makes this module's :func:`learn` call for call from C++ (where it
is built); this file stays the readable version of what it does.

**Per-op overhead.** An update is about a hundred small tensor ops, and at these sizes the
Python call and dispatcher cost of each is a measurable share of the update. So the
networks' tensors are looked up once (:class:`ActorLayers`, :class:`CriticLayers`; the
agent's parameters are updated in place and never replaced), the update runs under
``torch.inference_mode`` (no autograd bookkeeping on any op; same kernels, same bits), the
loss gradients' constant seeds (``1/n``, ``−1/n``) are made once per batch size, and the
gradients go to the optimisers as lists instead of through ``.grad``. Measured 1.13× per
update over the same code without these (paired A/B, by hand).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import torch
from torch.nn import functional as F

if TYPE_CHECKING:  # pragma: no cover
    from rgsc.agents.ddpg import DDPG, Critic
    from rgsc.agents.policy import Actor

_threshold_backward = torch.ops.aten.threshold_backward
_tanh_backward = torch.ops.aten.tanh_backward
_WB = tuple[torch.Tensor, torch.Tensor]


class ActorLayers(NamedTuple):
    """An :class:`~rgsc.agents.policy.Actor`'s tensors: ``(weight, bias)`` per layer."""

    hidden: tuple[_WB, ...]
    out: _WB
    offset: torch.Tensor
    scale: torch.Tensor

    @classmethod
    def of(cls, actor: Actor) -> ActorLayers:
        return cls(
            tuple((m.weight, m.bias) for m in actor.hidden),
            (actor.out.weight, actor.out.bias),
            actor.action_offset,
            actor.action_scale,
        )


class CriticLayers(NamedTuple):
    """A :class:`~rgsc.agents.ddpg.Critic`'s tensors, in its forward's order."""

    obs: _WB
    joint_h: _WB
    joint_a: torch.Tensor
    hidden: tuple[_WB, ...]
    out: _WB

    @classmethod
    def of(cls, critic: Critic) -> CriticLayers:
        return cls(
            (critic.fc_obs.weight, critic.fc_obs.bias),
            (critic.joint_h.weight, critic.joint_h.bias),
            critic.joint_a.weight,
            tuple((m.weight, m.bias) for m in critic.hidden),
            (critic.out.weight, critic.out.bias),
        )


class Layers(NamedTuple):
    """The four networks of a :class:`~rgsc.agents.ddpg.DDPG` agent, looked up once."""

    actor: ActorLayers
    critic: CriticLayers
    actor_target: ActorLayers
    critic_target: CriticLayers

    @classmethod
    def of(cls, agent: DDPG) -> Layers:
        return cls(
            ActorLayers.of(agent.actor),
            CriticLayers.of(agent.critic),
            ActorLayers.of(agent.actor_target),
            CriticLayers.of(agent.critic_target),
        )


def actor_forward(net: ActorLayers, obs: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """``actor(obs)`` computed as :meth:`Actor.forward` does; also the layers' outputs.

    Returns ``(action, [h_1, …, h_k, tanh_out])``.
    """
    saved = []
    x = obs
    for w, b in net.hidden:
        x = torch.relu(F.linear(x, w, b))
        saved.append(x)
    y = torch.tanh(F.linear(x, *net.out))
    saved.append(y)
    return torch.addcmul(net.offset, net.scale, y), saved


def actor_grads(
    net: ActorLayers, obs: torch.Tensor, saved: list[torch.Tensor], g_action: torch.Tensor
) -> list[torch.Tensor]:
    """Gradients of the actor's parameters (``actor.parameters()`` order) from ``∂L/∂action``.

    For each layer ``y = x Wᵀ + b`` from the top: ``∂W = gᵀ x``, ``∂b = Σ_rows g``, and
    ``g ← relu'(x) · (g W)`` for the layer below.
    """
    weights = [w for w, _ in net.hidden] + [net.out[0]]
    inputs = [obs, *saved[:-1]]
    # action = offset + scale · tanh(z): autograd's addcmul gives g · (scale · 1).
    g = _tanh_backward(g_action * net.scale, saved[-1])
    grads: list[torch.Tensor] = []  # built top-down, reversed at the end
    for k in range(len(weights) - 1, -1, -1):
        x = inputs[k]
        grads += (g.sum(0), torch.mm(g.t(), x))
        if k > 0:
            g = _threshold_backward(torch.mm(g, weights[k]), x, 0)
    grads.reverse()
    return grads


def critic_forward(
    net: CriticLayers, obs: torch.Tensor, action: torch.Tensor
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """``critic(obs, action)`` computed as :meth:`Critic.forward` does, and its hidden outputs."""
    h = torch.relu(F.linear(obs, *net.obs))
    saved = [h]
    x = torch.relu(torch.addmm(F.linear(h, *net.joint_h), action, net.joint_a.t()))
    saved.append(x)
    for w, b in net.hidden:
        x = torch.relu(F.linear(x, w, b))
        saved.append(x)
    return F.linear(x, *net.out), saved


def _critic_top_back(
    net: CriticLayers, saved: list[torch.Tensor], g: torch.Tensor, params: bool
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Backward from ``∂L/∂Q`` down to the joint layer's pre-activation; with ``params``,
    also the weights' and biases' gradients of the layers above it (bottom to top)."""
    top = [w for w, _ in net.hidden] + [net.out[0]]  # above the joint layer, bottom to top
    upper: list[torch.Tensor] = []  # built top-down, reversed below
    for k in range(len(top) - 1, -1, -1):
        x = saved[k + 1]
        gx = torch.mm(g, top[k])
        if params:
            upper += (g.sum(0), torch.mm(g.t(), x))
        g = _threshold_backward(gx, x, 0)
    upper.reverse()
    return g, upper


def critic_grads(
    net: CriticLayers,
    obs: torch.Tensor,
    action: torch.Tensor,
    saved: list[torch.Tensor],
    g_q: torch.Tensor,
) -> list[torch.Tensor]:
    """The critic's parameter gradients (``critic.parameters()`` order) from ``∂L/∂Q``.

    The inputs' gradients are not computed (no parameter needs them; nor does autograd).
    """
    g, upper = _critic_top_back(net, saved, g_q, params=True)
    # The joint layer: x = relu(W_h h + b + W_a a).
    h = saved[0]
    g_h, g_wh = torch.mm(g, net.joint_h[0]), torch.mm(g.t(), h)
    joint = [g_wh, g.sum(0), torch.mm(g.t(), action)]
    g = _threshold_backward(g_h, h, 0)
    return [torch.mm(g.t(), obs), g.sum(0), *joint, *upper]


def critic_action_grad(
    net: CriticLayers, saved: list[torch.Tensor], g_q: torch.Tensor
) -> torch.Tensor:
    """``∂L/∂action`` through the critic from ``∂L/∂Q`` — the actor's loss: autograd, asked
    for the actor's gradients only, skips the critic's weights and its observation branch."""
    g, _ = _critic_top_back(net, saved, g_q, params=False)
    return torch.mm(g, net.joint_a)


class _Seeds:
    """The losses' constant gradient seeds for one batch size, made once.

    ``∂ mean(·)/∂x = ones/n`` (autograd divides a tensor of ones by ``n``) for the critic's
    loss, and ``−1/n`` (``full(−1)/n``) for the actor's ``−mean(Q)``; they do not change
    between updates, so computing them again each time is pure overhead.
    """

    def __init__(self, like: torch.Tensor):
        self.n = like.shape[0]
        self.mean = torch.ones_like(like) / like.numel()
        self.neg_mean = torch.full_like(like, -1.0) / like.numel()


def seeds_of(agent: DDPG, rewards: torch.Tensor) -> _Seeds:
    """The agent's seeds for a batch like ``rewards`` (made at its first update, and anew
    only if the batch size changes)."""
    seeds = agent._seeds
    if seeds is None or seeds.n != rewards.shape[0]:
        with torch.inference_mode():
            seeds = agent._seeds = _Seeds(rewards)
    return seeds


def learn(agent: DDPG, b: Any) -> torch.Tensor:
    """:meth:`rgsc.agents.ddpg.DDPG._learn` with hand-written gradients (same results)."""
    c = agent.config
    net = agent._layers
    with torch.inference_mode():
        seeds = seeds_of(agent, b.rewards)
        # Critic: regress Q(s, a) onto the bootstrapped target from the target networks.
        mu_next, _ = actor_forward(net.actor_target, b.next_obs)
        q_next, _ = critic_forward(net.critic_target, b.next_obs, mu_next)
        y = torch.addcmul(b.rewards, 1.0 - b.dones, q_next, value=c.gamma)
        q, saved = critic_forward(net.critic, b.obs, b.actions)
        td = y - q
        # d/dQ of mean(w · δ²) (or mean(δ²)), in autograd's order: mean's 1/n, then the
        # product with w, then square's 2δ, then the difference's sign.
        g = seeds.mean * b.weights if c.prioritized else seeds.mean
        g_q = torch.neg(g * (2.0 * td))
        agent.critic_opt.step(critic_grads(net.critic, b.obs, b.actions, saved, g_q))

        # Actor: ascend Q(s, μ(s)) through the updated critic; d/dQ of −mean(Q) is −1/n.
        mu, saved_a = actor_forward(net.actor, b.obs)
        q, saved_c = critic_forward(net.critic, b.obs, mu)
        g_mu = critic_action_grad(net.critic, saved_c, seeds.neg_mean)
        agent.actor_opt.step(actor_grads(net.actor, b.obs, saved_a, g_mu))

        # Targets: θ' ← θ' + τ (θ − θ').
        torch._foreach_lerp_(agent._target, agent._online, c.tau)
    return td
