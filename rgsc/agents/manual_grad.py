"""DDPG's update with hand-written gradients: autograd's exact arithmetic, without autograd.

Why: on a CPU, a (400, 300) update spent about a seventh of its time in autograd's
bookkeeping (graph nodes, saved tensors, transposed views, the engine's walk) rather than in
arithmetic; doing the backward by hand measured 1.16× faster per update
(``docs/decisions.md``, "Performance"). The two networks are small and fixed in shape
(:class:`rgsc.agents.policy.Actor`, :class:`rgsc.agents.ddpg.Critic`), so their backward
passes are short to write out.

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
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch
from torch.nn import functional as F

if TYPE_CHECKING:  # pragma: no cover
    from rgsc.agents.ddpg import DDPG, Critic
    from rgsc.agents.policy import Actor

_threshold_backward = torch.ops.aten.threshold_backward
_tanh_backward = torch.ops.aten.tanh_backward


def _linear_back(
    g: torch.Tensor, x: torch.Tensor, w: torch.Tensor, need_x: bool, need_w: bool = True
) -> tuple[torch.Tensor | None, torch.Tensor | None]:
    """Gradients of ``x Wᵀ (+ b)`` given the output's gradient ``g``: ``(g_x, g_W)``."""
    return (torch.mm(g, w) if need_x else None), (torch.mm(g.t(), x) if need_w else None)


def actor_forward(actor: Actor, obs: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """``actor(obs)`` computed as :meth:`Actor.forward` does; also the layers' outputs.

    Returns ``(action, [h_1, …, h_k, tanh_out])``.
    """
    saved = []
    x = obs
    for layer in actor.hidden:
        x = torch.relu(F.linear(x, layer.weight, layer.bias))
        saved.append(x)
    out = actor.out
    y = torch.tanh(F.linear(x, out.weight, out.bias))
    saved.append(y)
    return torch.addcmul(actor.action_offset, actor.action_scale, y), saved


def actor_grads(
    actor: Actor, obs: torch.Tensor, saved: list[torch.Tensor], g_action: torch.Tensor
) -> list[torch.Tensor]:
    """Gradients of the actor's parameters (``actor.parameters()`` order) from ``∂L/∂action``."""
    layers = [*actor.hidden, actor.out]
    inputs = [obs, *saved[:-1]]
    # action = offset + scale · tanh(z): autograd's addcmul gives g · (scale · 1).
    g = _tanh_backward(g_action * actor.action_scale, saved[-1])
    grads: list[torch.Tensor] = []
    for k in range(len(layers) - 1, -1, -1):
        gx, gw = _linear_back(g, inputs[k], layers[k].weight, need_x=k > 0)
        grads[:0] = [gw, g.sum(0)]
        if gx is not None:
            g = _threshold_backward(gx, inputs[k], 0)
    return grads


def critic_forward(
    critic: Critic, obs: torch.Tensor, action: torch.Tensor
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """``critic(obs, action)`` computed as :meth:`Critic.forward` does, and its hidden outputs."""
    fc, jh = critic.fc_obs, critic.joint_h
    h = torch.relu(F.linear(obs, fc.weight, fc.bias))
    saved = [h]
    x = torch.relu(torch.addmm(F.linear(h, jh.weight, jh.bias), action, critic.joint_a.weight.t()))
    saved.append(x)
    for layer in critic.hidden:
        x = torch.relu(F.linear(x, layer.weight, layer.bias))
        saved.append(x)
    return F.linear(x, critic.out.weight, critic.out.bias), saved


def critic_grads(
    critic: Critic,
    obs: torch.Tensor,
    action: torch.Tensor,
    saved: list[torch.Tensor],
    g_q: torch.Tensor,
    *,
    params: bool = True,
) -> tuple[list[torch.Tensor], torch.Tensor]:
    """Backward through the critic from ``∂L/∂Q``.

    Returns ``(parameter gradients in critic.parameters() order, ∂L/∂action)``; with
    ``params=False`` only ``∂L/∂action`` is computed (the actor's loss: autograd, asked for
    the actor's gradients only, skips the critic's weights and its observation branch).
    """
    top = [*critic.hidden, critic.out]  # layers above the joint layer, bottom to top
    g = g_q
    upper: list[torch.Tensor] = []
    for k in range(len(top) - 1, -1, -1):
        gx, gw = _linear_back(g, saved[k + 1], top[k].weight, need_x=True, need_w=params)
        if gw is not None:
            upper[:0] = [gw, g.sum(0)]
        g = _threshold_backward(gx, saved[k + 1], 0)
    # The joint layer: x = relu(W_h h + b + W_a a).
    g_action = torch.mm(g, critic.joint_a.weight)
    if not params:
        return [], g_action
    jh, fc = critic.joint_h, critic.fc_obs
    g_h, g_wh = _linear_back(g, saved[0], jh.weight, need_x=True)
    g_wa = torch.mm(g.t(), action)
    joint = [g_wh, g.sum(0), g_wa]
    g = _threshold_backward(g_h, saved[0], 0)
    _, g_wo = _linear_back(g, obs, fc.weight, need_x=False)
    return [g_wo, g.sum(0), *joint, *upper], g_action


def learn(agent: DDPG, b: Any) -> torch.Tensor:
    """:meth:`rgsc.agents.ddpg.DDPG._learn` with hand-written gradients (same results)."""
    c = agent.config
    actor, critic = agent.actor, agent.critic
    with torch.no_grad():
        # Critic: regress Q(s, a) onto the bootstrapped target from the target networks.
        mu_next, _ = actor_forward(agent.actor_target, b.next_obs)
        q_next, _ = critic_forward(agent.critic_target, b.next_obs, mu_next)
        y = torch.addcmul(b.rewards, 1.0 - b.dones, q_next, value=c.gamma)
        q, saved = critic_forward(critic, b.obs, b.actions)
        td = y - q
        # d/dQ of mean(w · δ²) (or mean(δ²)), in autograd's order: mean's 1/n, then the
        # product with w, then square's 2δ, then the difference's sign.
        g = torch.ones_like(td) / td.numel()
        if c.prioritized:
            g = g * b.weights
        g_q = torch.neg(g * (2.0 * td))
        grads, _ = critic_grads(critic, b.obs, b.actions, saved, g_q)
        for p, gp in zip(agent._critic_params, grads, strict=True):
            p.grad = gp
        agent.critic_opt.step()

        # Actor: ascend Q(s, μ(s)) through the updated critic; d/dQ of −mean(Q) is −1/n.
        mu, saved_a = actor_forward(actor, b.obs)
        q, saved_c = critic_forward(critic, b.obs, mu)
        g_q = torch.full_like(q, -1.0) / q.numel()
        _, g_mu = critic_grads(critic, b.obs, mu, saved_c, g_q, params=False)
        grads = actor_grads(actor, b.obs, saved_a, g_mu)
        for p, gp in zip(agent._actor_params, grads, strict=True):
            p.grad = gp
        agent.actor_opt.step()

        # Targets: θ' ← θ' + τ (θ − θ').
        torch._foreach_lerp_(agent._target, agent._online, c.tau)
    return td
